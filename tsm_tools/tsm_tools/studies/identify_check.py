"""Hidden rigs to check an identification on: plants drawn from the documented ranges, their
excitation bags recorded by the plant as its node runs it, and what an identified plant
predicts of closed-loop runs. No rclpy.

- :func:`draws`: plant values drawn at random from docs/design.md §7's ranges (those of
  tsm_tools.studies.held_out, less the command latency, which a rig's user knows and gives
  in the base scenario, plus :data:`EXTRA_RANGES`), by a seeded generator.
- :func:`record`: the excitation program of ``rig-identify`` played into a
  tsm_plant.plant.TsmPlant with those values (``measure()`` then ``step()`` each sample,
  as the plant node does), written as a bag of what a rig gives: commands, encoders,
  loadcells. The values are never written into it.
- :func:`prediction`: the closed-loop encoder MSE of a controller scenario on a plant
  with given values, for the true and the identified plant alike.
"""

from __future__ import annotations

import json
import math
import re
from pathlib import Path
from typing import Mapping, Sequence

import numpy as np

from tsm_model import controllers
from tsm_model.controllers import excitation
from tsm_model.engine import python
from tsm_msgs_py import contract as c
from tsm_msgs_py.cdr import encode_joint_state
from tsm_msgs_py.contract import sample_ns
from tsm_plant.plant import TsmPlant
from tsm_tools import scenarios
from tsm_tools.studies.held_out import RANGES, draw
from tsm_tools.studies.simulator import run_trial

_update = python(excitation.update)

# The joint's and the motor's values the rig scenarios take as given (the paper's
# identified m, c, k_e; the motor datasheet's Coulomb friction): for the check, drawn too,
# a factor of two either way (log-uniform).
EXTRA_RANGES: dict[str, tuple[float, float, bool]] = {
    'joint.m': (0.0349 / 2, 0.0349 * 2, True),
    'joint.c': (0.0105 / 2, 0.0105 * 2, True),
    'environment.k_e': (0.4185 / 2, 0.4185 * 2, True),
    'motor.coulomb': (6.5e-3 / 2, 6.5e-3 * 2, True),
}
DRAWN = {k: v for k, v in {**RANGES, **EXTRA_RANGES}.items() if k != 'command_latency'}
BASE = 'rig-identify'


def draws(n: int, seed: int) -> list[dict[str, float]]:
    """n plants' tsm_plant values (each a dict of DRAWN's names)."""
    rng = np.random.default_rng(seed)
    return [draw(rng, DRAWN) for _ in range(n)]


def record(bag: Path, values: Mapping[str, float], seed: int, *, base: str = BASE, loop: bool = False) -> Path:
    """The base scenario's excitation played into the plant with ``values`` (plant seed
    ``seed``), as a bag of commands, encoders and loadcells. ``loop``: the closed-loop
    variant's commands (a PID on the joint encoder plus the program as a dither)."""
    from rosbags.typesys import Stores, get_typestore
    from tsm_tools.bags.bag_writer import BagWriter
    sections: dict = {'tsm_plant': dict(values)}
    if loop:
        sections['tsm_controller'] = {'excitation': {'closed_loop': True}}
    scenario = scenarios.load(base, values=sections).with_seed(seed)
    plant = TsmPlant(scenario.plant, engine='compiled')
    p = scenario.controller.excitation.coeffs()
    n = int(round(scenario.sim.duration / scenario.plant.period))
    controller = {'kind': 'excitation', 'excitation': {'closed_loop': loop}}
    writer = BagWriter(bag, custom={'scenario': scenario.name, 'controller': 'excitation', 'mode': 'lockstep',
                                    'parameters': json.dumps({'tsm_controller': controller})})
    writer.open()
    store = get_typestore(Stores.ROS2_JAZZY)
    conns = {t: writer.add_connection(t, c.JOINT_STATE, typestore=store) for t in (c.ENCODERS, c.LOADCELLS, c.COMMAND)}
    state = [0.0] * controllers.N_STATE
    previous = 0.0
    try:
        for k in range(n):
            t_ns = sample_ns(k, scenario.plant.period)
            m = plant.measure()
            writer.write(conns[c.ENCODERS], t_ns, encode_joint_state(t_ns, c.ENCODER_NAMES,
                                                                     position=(m.actuator, m.joint)))
            writer.write(conns[c.LOADCELLS], t_ns, encode_joint_state(t_ns, c.LOADCELL_NAMES,
                                                                      effort=(m.tension_1, m.tension_2)))
            # The excitation law itself; the joint's speed by a backward difference (the
            # closed-loop variant's PID reads it; open loop, nothing is read).
            speed = (m.joint - previous) / scenario.plant.period if k else 0.0
            previous = m.joint
            u, _ = _update(p, state, 0.0, 0.0, 0.0, m.actuator, 0.0, 0.0, m.joint, speed)
            writer.write(conns[c.COMMAND], t_ns, encode_joint_state(t_ns, c.COMMAND_NAMES, effort=(u,)))
            plant.step(u)
    finally:
        writer.close()
    return bag


def prediction(scenario_name: str, values: Mapping[str, float], seed: int, *,
               params: Path | None = None, duration: float | None = None) -> float:
    """The encoder MSE of ``scenario_name`` (its controller, its reference) on the plant with
    ``values`` over the scenario's, plant seed ``seed``."""
    sc = scenarios.load(scenario_name, overrides=params, values={'tsm_plant': dict(values)}).with_seed(seed)
    r = run_trial(sc, duration)
    return r.mse_encoder if r.status == 'ok' else math.inf


# The check of docs/identification.md: hidden draws, the five parameters the goals name,
# and three controllers whose closed-loop MSE the identified plant must predict.
DRAW_SEED = 2027
SEED_BASE = 5000                    # draw i's plant seed: SEED_BASE + i
GOALS = ('tendon.stiffness', 'sensors.pretension', 'configuration.mu', 'joint.m', 'environment.k_e')
PREDICTED = {                       # label: (scenario, controller parameter file or None)
    'adaptive backstepping': ('rig-experiment', None),
    'PID, latency-tuned': ('rig-experiment', 'pid-latency-tuned.yaml'),
    'cascade, latency-tuned': ('rig-experiment', 'cascade-latency-tuned.yaml'),
}
PREDICT_DURATION = 20.0
# What the bags cannot fix (identify.UNKNOWNS' held ones) and a user reads off the motor's
# and the amplifier's datasheets: the predictions again with the draw's values of these in
# place of the base scenario's (the fit itself not rerun).
DATASHEET = ('motor.viscous', 'motor.bandwidth')


def true_value(values: Mapping[str, float], name: str, theta_0: float) -> float:
    """A draw's value of an identified parameter: μ as the identification writes it, the
    product μ·Θ_0 at the base Θ_0; the base scenario's where the draw does not say."""
    from tsm_msgs_py.params import to_flat
    if name == 'configuration.mu':
        return values['configuration.mu'] * values['configuration.theta_0'] / theta_0
    if name in values:
        return float(values[name])
    return float(to_flat(scenarios.load(BASE).plant)[name])


def _one(args: tuple[int, dict, str]) -> dict:
    """Draw i: record, identify, predict (a worker's job)."""
    from tsm_tools.studies import identify, rig_data
    from tsm_tools.studies.compare import GAINS
    i, values, folder = args
    base = scenarios.load(BASE).plant
    bag = record(Path(folder) / f'draw-{i}', values, SEED_BASE + i)
    data = rig_data.read(bag, base.period)
    try:
        ident = identify.identify(base, [data])
    except identify.IdentifyError as exc:
        return {'draw': i, 'refused': str(exc)}
    theta_0 = base.configuration.theta_0
    names = [u.name for u in identify.UNKNOWNS]
    # The fit's cost at the drawn values: where it is low and the fit's high, the search
    # stopped short; where both are high, the model does not describe the bag.
    at_truth = identify.Problem(base, [data], {}).residuals({k: true_value(values, k, theta_0) for k in names})
    errors = {k: ident.values[k] / true_value(values, k, theta_0) - 1.0 for k in names}
    covered = {k: ident.intervals[k][0] <= true_value(values, k, theta_0) <= ident.intervals[k][1] for k in names}
    noise = {'identified': ident.values[identify.NOISE], 'true': values['sensors.encoder_noise']}
    predicted, given = {}, {}
    datasheet = {**ident.values, **{k: values[k] for k in DATASHEET}}
    for label, (scenario, gains) in PREDICTED.items():
        path = GAINS / gains if gains else None
        truth = prediction(scenario, values, SEED_BASE + i, params=path, duration=PREDICT_DURATION)
        mine = prediction(scenario, ident.values, SEED_BASE + i, params=path, duration=PREDICT_DURATION)
        predicted[label] = {'true_mse': truth, 'identified_mse': mine, 'error': mine / truth - 1.0}
        told = prediction(scenario, datasheet, SEED_BASE + i, params=path, duration=PREDICT_DURATION)
        given[label] = {'true_mse': truth, 'identified_mse': told, 'error': told / truth - 1.0}
    return {'draw': i, 'errors': errors, 'covered': covered, 'not_identified': ident.not_identified,
            'cost': ident.cost, 'cost_at_truth': float(np.mean(at_truth ** 2)), 'poor_fit': ident.poor_fit,
            'encoder_noise': noise, 'seconds': ident.seconds,
            'predicted': predicted, 'datasheet_given': given}


def screen(values: Mapping[str, float], i: int, folder: str) -> str | None:
    """Why tsm-identify refuses draw i's bag before fitting (None: it takes it)."""
    from tsm_tools.studies import identify, rig_data
    base = scenarios.load(BASE).plant
    bag = record(Path(folder) / f'screen-{i}', values, SEED_BASE + i)
    try:
        identify.check_data(identify.Problem(base, [rig_data.read(bag, base.period)], {}))
    except identify.IdentifyError as exc:
        return str(exc)
    return None


def check(accepted: int = 20, seed: int = DRAW_SEED, workers: int = 2, limit: int = 200) -> dict:
    """Draw plants until ``accepted`` of them are identified (tsm-identify refuses a bag whose
    joint the excitation cannot move: those are counted, not fitted); each identified
    plant's errors, interval coverage and closed-loop predictions."""
    import tempfile
    from concurrent.futures import ProcessPoolExecutor
    import multiprocessing
    candidates = draws(limit, seed)
    taken: list[int] = []
    refused: list[int] = []
    with tempfile.TemporaryDirectory() as folder:
        for i, values in enumerate(candidates):
            if len(taken) == accepted:
                break
            why = screen(values, i, folder)
            (refused if why else taken).append(i)
        jobs = [(i, candidates[i], folder) for i in taken]
        ctx = multiprocessing.get_context('fork' if 'fork' in multiprocessing.get_all_start_methods() else 'spawn')
        with ProcessPoolExecutor(workers, mp_context=ctx) as pool:
            results = list(pool.map(_one, jobs))
    fitted = [r for r in results if 'errors' in r]
    out: dict = {'draws': len(taken) + len(refused), 'refused': len(refused), 'identified': len(fitted),
                 'poor_fits': sum(r['poor_fit'] for r in fitted), 'results': results}
    good = [r for r in fitted if not r['poor_fit']]
    out['goals'] = {k: {'median': float(np.median([abs(r['errors'][k]) for r in fitted])),
                        'worst': float(max(abs(r['errors'][k]) for r in fitted)),
                        'worst_good': float(max((abs(r['errors'][k]) for r in good), default=math.nan))}
                    for k in GOALS}

    def span(rows: list[dict], key: str) -> tuple[float, float]:
        return min((r[key] for r in rows), default=math.nan), max((r[key] for r in rows), default=math.nan)
    out['cost_good'] = span(good, 'cost')
    out['poor_cost_at_truth'] = span([r for r in fitted if r['poor_fit']], 'cost_at_truth')
    off = [r['encoder_noise']['identified'] - r['encoder_noise']['true'] for r in good]
    out['noise_off'] = (min(off, default=math.nan), max(off, default=math.nan))    # counts, good fits
    out['coverage'] = {k: float(np.mean([r['covered'][k] for r in fitted])) for k in fitted[0]['errors']}
    for key, source in (('prediction', 'predicted'), ('prediction_given', 'datasheet_given')):
        out[key] = {label: {'median': float(np.median([abs(r[source][label]['error']) for r in fitted])),
                            'worst': float(max(abs(r[source][label]['error']) for r in fitted)),
                            'worst_good': float(max((abs(r[source][label]['error']) for r in good), default=math.nan))}
                    for label in PREDICTED}
    return out


def table(result: dict) -> list[str]:
    """The check as the README shows it."""
    good = result['identified'] - result['poor_fits']
    out = [f"{result['identified']} hidden draws identified ({result['refused']} of {result['draws']} refused: the "
           f"excitation could not move their joint); {result['poor_fits']} flagged as a poor fit",
           f"{'parameter':26s}{'median |error|':>15s}{'worst |error|':>14s}{f'worst of {good} not flagged':>24s}"
           f"{'interval covers':>16s}"]
    for k, g in result['goals'].items():
        out.append(f"{k:26s}{g['median']:>15.1%}{g['worst']:>14.1%}{g['worst_good']:>24.1%}"
                   f"{result['coverage'][k]:>16.0%}")
    out.append(f"{'closed-loop MSE predicted':26s}{'median |error|':>15s}{'worst |error|':>14s}"
               f"{f'worst of {good} not flagged':>24s}")
    for key in ('prediction', 'prediction_given'):
        if key == 'prediction_given':
            out.append(f"the same, {' and '.join(DATASHEET)} given (the datasheets' values):")
        for label, g in result[key].items():
            out.append(f"{label:26s}{g['median']:>15.1%}{g['worst']:>14.1%}{g['worst_good']:>24.1%}")
    return out


# Another machine of the same kind moves the fits' last digits (the CPU's BLAS and LAPACK
# kernels sum in another order, and a least-squares path amplifies that), and a poor fit's
# more: seen between two machines, a median by 0.5 points, a poor fit's worst by 1.6 points
# (15.1 % against 13.5 %), an interval's coverage by one draw in 20. A shown figure is this
# run's when within SAME_POINTS percentage points or SAME_SHARE of itself, whichever is
# larger; a coverage within SAME_COVERAGE points; words and counts alike.
SAME_POINTS = 1.0
SAME_SHARE = 0.15
SAME_COVERAGE = 10.0
SAME_NOISE = 0.01        # counts: the read-head noise estimate's range
_FIGURE = r'(\d+(?:\.\d+)?) ?%'


def same_figure(shown: float, run: float, *, coverage: bool = False) -> bool:
    """Whether a figure shown [%] is this run's [%], as another machine moves it (SAME_*)."""
    if coverage:
        return abs(shown - run) <= SAME_COVERAGE
    return abs(shown - run) <= max(SAME_POINTS, SAME_SHARE * abs(shown))


def _split(line: str) -> tuple[str, list[str]]:
    """A line's words (the figures cut out, white space as one) and its figures as written."""
    figures = re.findall(_FIGURE, line)
    return ' '.join(re.sub(_FIGURE, '#', line).split()), figures


def table_differences(shown: Sequence[str], result: dict) -> list[str]:
    """Where the table ``shown`` (as the docs hold it) is not ``result``'s :func:`table`: the
    same words and counts, each figure within :func:`same_figure` (a figure with no decimals
    is a coverage). One line each; [] when it matches."""
    run = table(result)
    if len(shown) != len(run):
        return [f'{len(shown)} lines shown, the run has {len(run)}']
    out = []
    for a, b in zip(shown, run):
        (words_a, figs_a), (words_b, figs_b) = _split(a), _split(b)
        if words_a != words_b or len(figs_a) != len(figs_b):
            out.append(f'shown {a.strip()!r}, the run {b.strip()!r}')
            continue
        for x, y in zip(figs_a, figs_b):
            if not same_figure(float(x), float(y), coverage='.' not in x):
                out.append(f'{words_a}: shown {x} %, the run {y} %')
    return out


def figures_said(text: str, template: str) -> list[float] | None:
    """The figures [%] where ``text`` says ``template`` ("... {} ...": each {} a figure
    such as 12.6 % or 0.7 before a range's dash, white space as one), or None where it
    does not say it."""
    figure = r'(\d+(?:\.\d+)?)(?: ?%)?'
    pattern = r'\s+'.join(figure.join(re.escape(w) for w in part.split('{}')) for part in template.split())
    found = re.search(pattern, text)
    return None if found is None else [float(x) for x in found.groups()]

if __name__ == '__main__':
    import argparse
    p = argparse.ArgumentParser(description='the identification check of docs/identification.md')
    def at_least_one(text: str) -> int:
        if not text.isdigit() or int(text) < 1:
            raise argparse.ArgumentTypeError(f'must be a whole number of at least 1 (got {text!r})')
        return int(text)
    p.add_argument('--draws', type=at_least_one, default=20, help='identified draws to reach (default 20)')
    p.add_argument('--workers', type=at_least_one, default=2)
    p.add_argument('--json', action='store_true')
    a = p.parse_args()
    res = check(a.draws, workers=a.workers)
    print('\n'.join(table(res)))
    if a.json:
        print(json.dumps(res))
