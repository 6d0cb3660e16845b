"""tsm-identify: the rig plant from a rig's own bags (docs/identification.md).

The bags are recorded by the plant class the plant node runs (tsm_plant.plant.TsmPlant),
with values the identification is never told (tsm_tools.studies.identify_check).
"""

from __future__ import annotations

import contextlib
import io
import json
import math
import re
import shutil
from pathlib import Path

import numpy as np
import pytest
import yaml

from tsm_model import replay
from tsm_model.engine import python
from tsm_plant.plant import TsmPlant
from tsm_tools import scenarios
from tsm_tools.studies import identify, identify_check as ic, identify_cli, rig_data
from tsm_tools.studies.simulator import run_trial

README = Path(__file__).resolve().parents[1] / 'docs' / 'rig-plant.md'     # the README's identification page


def cli(*args) -> tuple[int, str, str]:
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            code = identify_cli.main([str(a) for a in args])
        except SystemExit as exc:
            code = int(exc.code or 0)
    return code, out.getvalue(), err.getvalue()


def one_line_error(code: int, err: str, pattern: str) -> None:
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1, err
    assert re.search(pattern, lines[0]), lines[0]


@pytest.fixture(scope='module')
def default_bag(tmp_path_factory) -> Path:
    """rig-identify's program on the default rig plant (plant seed 3)."""
    return ic.record(tmp_path_factory.mktemp('bags') / 'default', {}, seed=3)


def _program_commands(n: int) -> np.ndarray:
    from tsm_model.controllers.excitation import program
    p = scenarios.load('rig-identify').controller.excitation.coeffs()
    return np.array([python(program)(p, k * 0.01) for k in range(n)])


@pytest.mark.parametrize('engine', ['compiled', 'python'])
def test_the_replay_is_the_plant_sample_for_sample(engine):
    """tsm_model.replay.replay on a command sequence gives the plant class's truth (actuator
    and joint angle, both tensions) bit for bit, command latency and amplifier included."""
    n = 3000 if engine == 'compiled' else 150
    sc = scenarios.load('rig-identify')
    commands = _program_commands(n)
    plant = TsmPlant(sc.plant, engine='compiled')
    want = np.zeros((n, 4))
    for k in range(n):
        t = plant.truth()
        want[k] = (t.x, t.y, t.tension_1, t.tension_2)
        plant.step(float(commands[k]))
    other = TsmPlant(sc.plant, engine=engine)
    s, work = other.buffers()
    out = np.zeros((n, 4)) if engine == 'compiled' else [[0.0] * 4 for _ in range(n)]
    done = (replay.replay if engine == 'compiled' else python(replay.replay))(
        other.coeffs(), 10_000_000, other.tones, s, work, commands if engine == 'compiled' else list(commands), out)
    assert done == n
    assert np.array_equal(np.asarray(out), want)


def test_the_joint_alone_follows_the_joint_under_its_tensions():
    """Driven by the plant's own tensions, the joint alone stays within two counts RMS of the
    plant's joint over the whole program (the tensions taken linear between samples)."""
    sc = scenarios.load('rig-identify')
    commands = _program_commands(9000)
    plant = TsmPlant(sc.plant, engine='compiled')
    s, work = plant.buffers()
    out = np.zeros((9000, 4))
    replay.replay(plant.coeffs(), 10_000_000, plant.tones, s, work, commands, out)
    fresh = TsmPlant(sc.plant, engine='compiled')
    y = np.zeros(9000)
    replay.joint_driven(fresh.coeffs(), 10_000_000, fresh.tones, out[:, 2].copy(), out[:, 3].copy(), y)
    count = 2 * math.pi / (4 * 3600)
    assert np.sqrt(np.mean((y - out[:, 1]) ** 2)) < 2 * count
    assert np.ptp(out[:, 1]) > 0.5          # and the joint moved


@pytest.mark.parametrize('noise', [0.3, 0.8])
def test_the_read_head_noise_comes_from_the_residuals_white_part(noise, tmp_path):
    """The encoders' noise from a bag of the default rig with ``noise`` counts of read-head
    noise: within 5 % at the true plant, and still within 5 % when the joint's inertia is
    10 % off (a model error ten times the noise in RMS), where the residuals' RMS would read
    it tenfold."""
    values = {'sensors.encoder_noise': noise}
    bag = ic.record(tmp_path / 'noisy', values, seed=4)
    base = scenarios.load(ic.BASE).plant
    problem = identify.Problem(base, [rig_data.read(bag, base.period)], {})
    true: dict[str, float] = {}                       # the base plant's values: the bag's but its noise
    wrong = {'joint.m': base.joint.m * 1.1}
    for plant in (true, wrong):
        got, (low, high) = identify.encoder_noise(problem, plant)
        assert abs(got / noise - 1.0) < 0.05 and low <= high, (plant is wrong, got, low, high)
    error = problem.simulate(wrong, problem.data[0])[:, replay.O_Y] - problem.measured[0][:, replay.O_Y]
    rms = math.sqrt(max(0.0, float(np.mean(error ** 2)) - problem.resolution ** 2 / 12)) / problem.resolution
    assert rms > 10 * noise


def _check_result(worst_m: float = 0.275, coverage: float = 0.65) -> dict:
    goal = {'median': 0.001, 'worst': 0.11, 'worst_good': 0.007}
    mse = {'median': 0.02, 'worst': 208.2, 'worst_good': 0.126}
    return {'identified': 20, 'refused': 19, 'draws': 39, 'poor_fits': 5,
            'goals': {k: {**goal, 'worst': worst_m} if k == 'joint.m' else goal for k in ic.GOALS},
            'coverage': {k: coverage for k in ic.GOALS},
            'prediction': {k: mse for k in ic.PREDICTED}, 'prediction_given': {k: mse for k in ic.PREDICTED}}


def test_a_shown_table_matches_a_run_as_another_machine_moves_it():
    """The check's table in the docs against a run: words and counts exact, each figure
    within identify_check.same_figure (a point, or 15 % of itself; a coverage 10 points)."""
    shown = ic.table(_check_result())
    assert ic.table_differences(shown, _check_result(worst_m=0.277, coverage=0.70)) == []
    assert ic.table_differences(shown, _check_result(worst_m=0.33)) == ['joint.m # # # #: shown 27.5 %, the run 33.0 %']
    assert ic.table_differences(shown, _check_result(coverage=0.80)) == [
        f'{k} # # # #: shown 65 %, the run 80 %' for k in ic.GOALS]
    fewer = {**_check_result(), 'poor_fits': 4}
    assert len(ic.table_differences(shown, fewer)) == 3     # the head line and both column heads
    assert ic.table_differences(shown[:-1], fewer) == [f'{len(shown) - 1} lines shown, the run has {len(shown)}']
    assert ic.figures_said("the PID's 3.8 % (goal met)", "the PID's {} (goal met)") == [3.8]
    assert ic.figures_said("the PID's 3.8 % (goal not met)", "the PID's {} (goal met)") is None
    assert ic.same_figure(2.2, 2.7) and not ic.same_figure(2.2, 3.3) and ic.same_figure(15.1, 13.5)


def test_fix_names_and_values_are_checked():
    assert identify.parse_fix(['tsm_plant.joint.m=0.03', 'tendon.stiffness=3000']) == {
        'joint.m': 0.03, 'tendon.stiffness': 3000.0}
    for bad, message in (('joint.mass=1', 'not an identified parameter'), ('joint.m', 'NAME=VALUE'),
                         ('joint.m=x', 'not a number'), ('joint.m=nan', 'finite number'),
                         ('joint.m=1e300', 'finite number'), ('joint.m=-1', 'finite number')):
        with pytest.raises(identify.IdentifyError, match=message):
            identify.parse_fix([bad])
    with pytest.raises(identify.IdentifyError, match='given twice'):
        identify.parse_fix(['joint.m=0.03', 'tsm_plant.joint.m=0.04'])


@pytest.fixture(scope='module')
def identified(default_bag, tmp_path_factory) -> tuple[Path, dict, Path]:
    """tsm-identify --json --plot on the default rig's bag: (its file, its summary, the figures)."""
    folder = tmp_path_factory.mktemp('identified')
    out = folder / 'rig.yaml'
    code, stdout, err = cli(default_bag, '--out', out, '--json', '--plot', folder / 'figures')
    assert code == 0, err
    return out, json.loads(stdout.strip().splitlines()[-1]), folder / 'figures'


def test_the_default_rig_is_identified_and_its_file_runs_everywhere(identified):
    """The default rig's bag: every goal parameter within 1 %, --json's last line names the
    parameters as a --params file does, and the file is taken by the scenarios (tsm-sim,
    tsm-launch, tsm-sweep and tsm-tune load it so)."""
    from tsm_msgs_py.params import to_flat
    out, summary, figures = identified
    defaults = to_flat(scenarios.load('rig-identify').plant)
    for name in ic.GOALS:
        got = summary['parameters'][f'tsm_plant.{name}']
        assert abs(got / defaults[name] - 1) < 0.01, (name, got)
        lo, hi = summary['intervals'][f'tsm_plant.{name}']
        assert lo <= got <= hi
    assert 'tsm_plant.motor.viscous' in summary['not_identified']
    assert summary['inseparable']['names'] == ['tsm_plant.configuration.mu', 'tsm_plant.configuration.theta_0']
    assert not summary['poor_fit']
    assert (figures / 'default-identification.png').stat().st_size > 10_000
    sc = scenarios.load('rig-experiment', overrides=out)
    assert sc.plant.tendon.stiffness == pytest.approx(summary['parameters']['tsm_plant.tendon.stiffness'], rel=1e-6)
    assert run_trial(sc, 1.0).status == 'ok'
    assert set(yaml.safe_load(out.read_text())) == {'tsm_plant', 'tsm_identify'}


def test_sweeps_and_tunings_draw_their_conditions_from_the_identification(identified, tmp_path):
    """``identified: FILE``: each identified parameter an axis over its interval (log), the
    ones the data could not fix at their value, Θ_0 at the identification's."""
    from tsm_tools.studies import sweep_spec, tune
    out, summary, _ = identified
    spec = sweep_spec.parse(f'scenario: rig-experiment\nidentified: {out}\nsampling: {{method: lhs, n: 8, seed: 0}}\n',
                            base_dir=tmp_path)
    axes = {a.name: a for a in spec.axes}
    lo, hi = summary['intervals']['tsm_plant.tendon.stiffness']
    k = axes['tsm_plant.tendon.stiffness']
    assert (k.low, k.high, k.log) == (pytest.approx(lo, rel=1e-6), pytest.approx(hi, rel=1e-6), True)
    assert axes['tsm_plant.motor.viscous'].values == (summary['parameters']['tsm_plant.motor.viscous'],)
    assert axes['tsm_plant.configuration.theta_0'].values == (pytest.approx(math.pi),)
    assert len(spec.points) == 8
    for point in spec.points:
        value = dict(zip([a.name for a in spec.axes], point))['tsm_plant.tendon.stiffness']
        assert lo <= value <= hi
    tuned = tune.parse_tune(f'scenario: rig-experiment\ncontroller: {{kind: pid}}\n'
                            f'gains: {{pid.kp: {{low: 1, high: 10}}}}\n'
                            f'configurations: {{identified: {out}, sampling: {{method: lhs, n: 4, seed: 1}}}}\n'
                            'trials: 2\n', base_dir=tmp_path)
    assert len(tuned.configurations) == 4
    broken = tmp_path / 'broken.yaml'        # an interval end a typo made 1e300
    record = yaml.safe_load(out.read_text())
    record['tsm_identify']['ros__parameters']['intervals']['tendon.stiffness'][1] = 1e300
    broken.write_text(yaml.safe_dump(record))
    for text, message in ((f'identified: {broken}\nsampling: {{method: lhs, n: 2}}\n',
                           r'tsm_plant.tendon.stiffness or its interval is outside \[100, 60000\]'),
                          (f'identified: {out}\n', 'needs sampling'),
                          (f'identified: {out}\naxes: {{tsm_plant.joint.m: [0.03]}}\nsampling: {{method: lhs, n: 2}}\n',
                           'also drawn from identified'),
                          ('identified: nothing.yaml\nsampling: {method: lhs, n: 2}\n', 'cannot read'),
                          ('identified: ' + str(tsm_gains()) + '\nsampling: {method: lhs, n: 2}\n',
                           'not a parameter file tsm-identify wrote')):
        with pytest.raises(sweep_spec.SpecError, match=message):
            sweep_spec.parse('scenario: rig-experiment\n' + text, base_dir=tmp_path)


def tsm_gains() -> Path:
    from tsm_tools.studies.compare import GAINS
    return GAINS / 'pid-latency-tuned.yaml'


def _drop_topic(bag: Path, topic: str, out: Path) -> Path:
    """A copy of ``bag`` without ``topic`` (rewritten message by message)."""
    from rosbags.rosbag2 import Reader
    from rosbags.typesys import Stores, get_typestore
    from tsm_tools.bags.bag_writer import BagWriter
    store = get_typestore(Stores.ROS2_JAZZY)
    writer = BagWriter(out, custom={'controller': 'excitation'})
    writer.open()
    with Reader(bag) as reader:
        conns = {}
        for conn in reader.connections:
            if conn.topic != topic:
                conns[conn.id] = writer.add_connection(conn.topic, conn.msgtype, typestore=store)
        for conn, stamp, raw in reader.messages():
            if conn.id in conns:
                writer.write(conns[conn.id], stamp, raw)
    writer.close()
    return out


def test_bad_input_is_one_line_and_a_non_zero_exit(default_bag, tmp_path):
    out = tmp_path / 'x.yaml'
    # a bag without loadcells
    bare = _drop_topic(default_bag, '/tsm/loadcells', tmp_path / 'no-loadcells')
    one_line_error(*cli(bare, '--out', out)[::2], r'no-loadcells: no loadcells \(/tsm/loadcells\)')
    # a closed-loop bag given as open loop: its recorded parameters say so ...
    closed = ic.record(tmp_path / 'closed', {}, seed=3, loop=True)
    one_line_error(*cli(closed, '--out', out)[::2], r'recorded closed loop .*--loop closed')
    # ... and where they say open loop, its commands do
    for name in ('metadata.yaml', 'tsm_run.json'):
        f = closed / name
        if f.is_file():
            f.write_text(f.read_text().replace('true', 'false'))
    one_line_error(*cli(closed, '--out', out)[::2], r'commands are not the open-loop excitation program')
    # a bag of the rigid model
    rigid = ic.record(tmp_path / 'rigid', {}, seed=3, base='experiment')
    one_line_error(*cli(rigid, '--out', out)[::2], r'no tendon stretch .* rigid model')
    # a damaged bag
    damaged = tmp_path / 'damaged'
    shutil.copytree(default_bag, damaged)
    mcap = next(damaged.glob('*.mcap'))
    mcap.write_bytes(mcap.read_bytes()[: mcap.stat().st_size // 2])
    one_line_error(*cli(damaged, '--out', out)[::2], r'truncated MCAP file')
    # an unknown --fix name, a base without tendons, a missing bag, an --out in no folder
    one_line_error(*cli(default_bag, '--out', out, '--fix', 'joint.mass=1')[::2], 'not an identified parameter')
    one_line_error(*cli(default_bag, '--out', out, '--scenario', 'experiment')[::2], 'rigid model')
    one_line_error(*cli(tmp_path / 'nothing', '--out', out)[::2], 'no such bag')
    one_line_error(*cli(default_bag, '--out', tmp_path / 'none' / 'x.yaml')[::2], 'does not exist')
    # a rig whose joint the program cannot move (draw 0 of the check: 20 N·m of holding torque)
    stuck = ic.record(tmp_path / 'stuck', ic.draws(1, ic.DRAW_SEED)[0], seed=ic.SEED_BASE)
    one_line_error(*cli(stuck, '--out', out)[::2], r'the joint moved 0\.\d+ rad .* --fix')
    assert not out.exists()       # nothing written on any of them


def _on_the_rig(scenario: str, seconds: float, bag: Path, values: Path, params: Path | None = None) -> dict:
    """``scenario`` run by tsm-launch --plant external against the stand-in rig with tendons
    (tests/rig_standin_tendons.py: its values only it reads), in real time; the run's --json."""
    from graph_helpers import on_standin
    here = Path(__file__).resolve().parent
    run, _ = on_standin([here / 'rig_standin_tendons.py', '/rig', int(round(seconds / 0.01)), values, 7],
                        ['--scenario', scenario, '--duration', seconds, '--bag', bag, '--json', '--no-progress',
                         *(['--params', params] if params else [])])
    assert run.returncode == 0, run.stderr
    return json.loads(run.stdout)


@pytest.mark.slow
def test_the_workflow_from_a_rigs_bags_to_tuned_gains_on_the_rig(tmp_path):
    """The README's workflow, end to end, on a stand-in rig whose values only it reads (draw
    2 of the check): record rig-identify with --plant external, identify, tune a PID on the
    rig as identified, run the tuned gains on the rig; the rig's MSE is the one tsm-sim
    predicts on the identified plant within 25 %."""
    import subprocess
    import sys
    bin_dir = Path(sys.executable).parent
    secret = ic.draws(3, ic.DRAW_SEED)[2]
    values = tmp_path / 'rig-values.json'
    values.write_text(json.dumps(secret))
    _on_the_rig('rig-identify', 90.0, tmp_path / 'identify', values)
    # The stand-in applies each command over the period after its sample: no latency.
    latency = tmp_path / 'latency.yaml'
    latency.write_text('tsm_plant:\n  ros__parameters:\n    command_latency: 0.0\n')
    rig = tmp_path / 'rig.yaml'
    code, stdout, err = cli(tmp_path / 'identify', '--out', rig, '--params', latency, '--json')
    assert code == 0, err
    found = json.loads(stdout.strip().splitlines()[-1])['parameters']
    theta_0 = scenarios.load('rig-identify').plant.configuration.theta_0
    for name in ic.GOALS:
        assert abs(found[f'tsm_plant.{name}'] / ic.true_value(secret, name, theta_0) - 1) < 0.10, name
    spec = tmp_path / 'tune.yaml'
    spec.write_text('scenario: rig-experiment\nduration: 20.0\ncontroller: {kind: pid}\n'
                    'gains:\n  pid.kp: {low: 0.5, high: 64.0, log: true}\n'
                    '  pid.ki: {low: 1.0, high: 1024.0, log: true}\n'
                    '  pid.kd: {low: 0.01, high: 8.0, log: true}\n'
                    f'configurations:\n  identified: {rig}\n  axes: {{tsm_plant.command_latency: [0.0]}}\n'
                    '  sampling: {method: lhs, n: 2, seed: 0}\n'
                    'objective: worst\nmax_clipped: 0.25\ntrials: 12\nseed: 0\n')
    gains = tmp_path / 'gains.yaml'
    tuned = subprocess.run([bin_dir / 'tsm-tune', spec, '--params', gains, '--no-progress', '--workers', '2'],
                           capture_output=True, text=True, timeout=1800)
    assert tuned.returncode == 0, tuned.stderr
    on_rig = _on_the_rig('rig-experiment', 20.0, tmp_path / 'tuned', values, gains)
    both = tmp_path / 'identified-tuned.yaml'
    plant = yaml.safe_load(rig.read_text())['tsm_plant']
    plant['ros__parameters']['command_latency'] = 0.0
    both.write_text(yaml.safe_dump({'tsm_plant': plant, **yaml.safe_load(gains.read_text())}))
    predicted = run_trial(scenarios.load('rig-experiment', overrides=both).with_seed(7)).mse_encoder
    assert on_rig['mse_encoder'] == pytest.approx(predicted, rel=0.25), (on_rig['mse_encoder'], predicted)
