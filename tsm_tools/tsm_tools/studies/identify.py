"""Identify the rig plant's uncertain parameters from a rig's own bags (``tsm-identify``). No rclpy.

Only what a rig measures is read (tsm_tools.studies.rig_data: commands, encoders,
loadcells); the plant model is the base scenario's (its effects and known constants: the
period, the pulleys, the motor's datasheet values, the command latency), and the
:data:`UNKNOWNS` are fitted on the compiled simulator (tsm_model.replay) in five steps:

1. **From the loadcells directly** (both tendons taut): the pretension, (T_1 + T_2)/2 = T_pre;
   the tendon stiffness, (T_2 − T_1)/2 = k_t·δ + c_t·δ̇ with the stretch δ = r_i·x − r_o·y
   of the two encoders (least squares); the motor's Coulomb friction, u − r_i·(T_2 − T_1) =
   τ_C·sgn(ẋ) + b·ẋ while the rotor turns.
2. **The joint alone**, driven by the measured tensions (tsm_model.replay.joint_driven):
   m, c, k_e, μ·Θ_0 and the sheath's presliding fitted to the joint encoder by
   scipy.optimize.least_squares, from MULTI_START starting inertias (the best kept): the
   tendon and the actuator do not enter, so the fit is small and its minima few.
3. **The actuator side, globally**: the tendon damping and the motor's Coulomb friction and
   presliding angle all damp the actuator's tendon mode and trade off against each other in
   a local fit; an Optuna TPE search (seeded: the same result every run) over
   :data:`ACTUATOR` on the whole plant over the first ACTUATOR_WINDOW of each bag, the
   joint's values from step 2.
4. **The whole plant** (tsm_model.replay.replay) from there: every fitted unknown at once,
   residuals on both encoders and both loadcells, each over its noise (an encoder's
   quantization Δx/√12, a loadcell's noise estimated from the data). Steps 3 and 4 run
   ROUNDS times, each from the best optimum so far with another seed, and up to
   MAX_ROUNDS while the fit is poor (:data:`POOR_FIT`), those trying a wider
   finite-difference step too (:data:`DIFF_STEPS`); the best is kept. The encoders'
   read-head noise then follows from the white part of the residuals (:func:`encoder_noise`).
5. **Intervals** from the Jacobian at the optimum, J over every unknown (the fitted ones
   and those held at the base value because they barely move an output):
   cov = s²·(JᵀJ)⁻¹, s² the residuals' variance, inflated by (1 + ρ)/(1 − ρ) for the
   residuals' lag-one autocorrelation ρ (they are not white: quantization and the model's
   error over the stick phases), plus the share of the encoders' unknown sub-count phase: it
   offsets every reading of a bag alike by up to half a count (a bias the residuals cannot
   show), plus the square of the spread between the optima of the rounds within
   SAME_OPTIMUM of the best cost (the search's own resolution). 95 % intervals, in log
   space (every unknown is positive and fitted as its logarithm).
   An unknown whose interval spans more than a factor NOT_IDENTIFIED either way is
   reported as not identified by the data; pairs correlated beyond CORRELATED are named.

μ and Θ_0 enter the fixed configuration only as the product μ·Θ_0 (capstan,
docs/design.md §3): the product is identified, written as ``configuration.mu`` at the base
scenario's Θ_0.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Sequence

import numpy as np
from scipy.optimize import least_squares

from tsm_model import replay
from tsm_msgs_py.params import ParameterError, build, nest, to_flat
from tsm_msgs_py.contract import sample_ns
from tsm_plant.plant import PlantParams, TsmPlant
from tsm_plant.sensors import encoder_resolution
from tsm_tools.scenarios import IDENTIFICATION
from tsm_tools.studies.rig_data import RigData, RigDataError

NODE = 'tsm_plant'
PRODUCT = 'configuration.mu'       # fitted as μ·Θ_0, written as μ at the base Θ_0
MULTI_START = (1.0, 0.5, 2.0)      # the joint fit's starting inertias, times the base value
NOT_IDENTIFIED = 1.5               # an interval wider than ×/÷ this: the data cannot fix it
CORRELATED = 0.95
TAUT = 0.5                         # N: a tendon above this is taut (steps 1's regressions)
MOVING = 0.05                      # rad/s: the rotor turns (step 1's motor friction)
MIN_STRETCH_COUNTS = 3.0           # the tendons' stretch must show in more counts than this
MIN_JOINT_TRAVEL = 0.1             # rad: a joint that moved less cannot give m, c, k_e
Z95 = 1.959964
POOR_FIT = 25.0                    # a whole-plant cost (mean squared residual over the noise) above this: suspect


@dataclass(frozen=True)
class Unknown:
    """One fitted parameter of tsm_plant, with the bounds the fit searches in."""

    name: str
    low: float
    high: float
    doc: str
    fitted: bool = True   # False: held at the base value, its interval still reported

    @property
    def full(self) -> str:
        return f'{NODE}.{self.name}'


# Search bounds a decade around docs/design.md §7's ranges: a user's rig may lie outside them.
UNKNOWNS: tuple[Unknown, ...] = (
    Unknown('tendon.stiffness', 100.0, 60000.0, 'one tendon\'s stiffness k_t [N/m]'),
    Unknown('tendon.damping', 1e-3, 50.0, 'one tendon\'s damping c_t [N·s/m]'),
    Unknown('tendon.presliding', 5e-6, 5e-3, 'the sheath\'s presliding displacement s_0 [m]'),
    Unknown(PRODUCT, 0.005, 10.0, 'μ·Θ_0 of the sheath, written as μ at the base Θ_0'),
    Unknown('sensors.pretension', 0.2, 200.0, 'the tendons\' pretension T_pre [N]'),
    Unknown('joint.m', 1e-3, 1.0, 'the joint\'s inertia m [kg·m²]'),
    Unknown('joint.c', 1e-5, 1.0, 'the joint\'s damping c [N·m·s/rad]'),
    Unknown('environment.k_e', 0.005, 20.0, 'the environment\'s stiffness k_e [N·m/rad]'),
    Unknown('motor.coulomb', 1e-5, 0.2, 'the motor\'s Coulomb friction [N·m]'),
    Unknown('motor.viscous', 1e-8, 1e-3, 'the motor\'s viscous friction [N·m·s/rad]', fitted=False),
    Unknown('motor.presliding', 1e-4, 0.1, 'the rotor angle over which the motor friction reverses [rad]'),
    Unknown('motor.bandwidth', 50.0, 50000.0, 'the current loop\'s bandwidth [Hz]', fitted=False),
)
BY_NAME = {u.name: u for u in UNKNOWNS}
JOINT = ('joint.m', 'joint.c', 'environment.k_e', PRODUCT, 'tendon.presliding')
# Step 3's global search: what damps the actuator's tendon mode, confounded in a local fit
# (log-uniform over these bounds), on the first ACTUATOR_WINDOW of each bag.
ACTUATOR = {'tendon.damping': (1e-2, 20.0), 'motor.coulomb': (1e-3, 5e-2), 'motor.presliding': (1e-4, 5e-2)}
ACTUATOR_TRIALS = 150
ROUNDS = 2                         # steps 3 and 4 again from the best optimum so far (the best kept) ...
MAX_ROUNDS = 4                     # ... and again, up to this many, while the fit is poor
# The whole-plant fit's finite-difference steps (of each internal coordinate) by round,
# the best fit of a round's kept: a poor fit's rounds try a wider one too, which steps over
# the small-scale roughness that the stick-slip transitions give the simulation error.
DIFF_STEPS = ((1e-3,), (1e-3,), (1e-3, 1e-2), (1e-3, 3e-2))
SAME_OPTIMUM = 1.5                 # rounds within this factor of the best cost count for its spread
NOISE = 'sensors.encoder_noise'    # from the residuals, not fitted (encoder_noise)
ACTUATOR_WINDOW = 48.0             # s: the triangles and the steps of the rig-identify program


class IdentifyError(ValueError):
    """Input an identification cannot use (one line)."""


@dataclass
class Identification:
    """What :func:`identify` found."""

    values: dict[str, float]                       # every unknown's value (name without the node)
    intervals: dict[str, tuple[float, float]]      # its 95 % interval
    not_identified: list[str]
    correlated: list[tuple[str, str, float]]
    held: dict[str, float]                         # given with --fix
    theta_0: float                                 # the base Θ_0 the product is written at
    rms: dict[str, float]                          # RMS residual of each channel
    cost: float                                    # mean squared residual over the noise (1: a perfect fit)
    joint_travel: float                            # rad, peak to peak of the joint encoder (smallest bag)
    bags: list[str]
    seconds: float
    steps: list[str] = field(default_factory=list)  # one line per step: its cost

    @property
    def poor_fit(self) -> bool:
        """The residuals are well above the sensors' noise: the model does not describe these
        bags, or the search ended short of the optimum; the values are suspect."""
        return self.cost > POOR_FIT

    @property
    def product(self) -> float:
        return self.values[PRODUCT] * self.theta_0

    def parameters(self) -> dict[str, float]:
        """Full parameter name → value, as a --params file names it."""
        return {f'{NODE}.{k}': v for k, v in self.values.items()}


def resolve(name: str) -> Unknown:
    """An unknown by its name, with or without the node (``tsm_plant.tendon.stiffness``)."""
    short = name[len(NODE) + 1:] if name.startswith(NODE + '.') else name
    if short not in BY_NAME:
        raise IdentifyError(f'--fix {name}: not an identified parameter (one of '
                            f'{", ".join(u.full for u in UNKNOWNS)})')
    return BY_NAME[short]


def parse_fix(items: Sequence[str]) -> dict[str, float]:
    """``--fix NAME=VALUE`` arguments as {name: value}, each checked against its bounds."""
    out: dict[str, float] = {}
    for item in items:
        name, sep, text = item.partition('=')
        if not sep:
            raise IdentifyError(f'--fix {item}: give NAME=VALUE')
        u = resolve(name.strip())
        try:
            value = float(text)
        except ValueError:
            raise IdentifyError(f'--fix {item}: {text!r} is not a number') from None
        if not (math.isfinite(value) and u.low <= value <= u.high):
            raise IdentifyError(f'--fix {item}: must be a finite number in [{u.low:g}, {u.high:g}]')
        if u.name in out:
            raise IdentifyError(f'--fix {u.full} is given twice')
        out[u.name] = value
    return out


class Problem:
    """The base plant, the bags and the internal coordinates of the unknowns (each value's
    logarithm; for ``configuration.mu`` the product μ·Θ_0's)."""

    def __init__(self, base: PlantParams, data: Sequence[RigData], held: dict[str, float]) -> None:
        if not base.tendon.compliant:
            raise IdentifyError('the base scenario\'s plant is the rigid model (tendon.compliant: false): it has '
                                'no tendons to identify; use a rig scenario (rig-identify)')
        self.base, self.data = base, list(data)
        self.flat = to_flat(base)
        self.theta_0 = base.configuration.theta_0
        self.period_ns = sample_ns(1, base.period)
        self.held = dict(held)
        self.resolution = encoder_resolution(base.sensors)
        self.evaluations = 0
        quantization = self.resolution / math.sqrt(12)
        loadcell = max(1e-3, float(np.median([_noise(np.r_[d.tension_1, d.tension_2]) for d in self.data])))
        self.scale = np.array([quantization, quantization, loadcell, loadcell])
        self.measured = [np.c_[d.actuator, d.joint, d.tension_1, d.tension_2] for d in self.data]

    def to_internal(self, u: Unknown, value: float) -> float:
        if u.name == PRODUCT:
            value *= self.theta_0
        return math.log(value)

    def to_value(self, u: Unknown, z: float) -> float:
        v = math.exp(z)
        return v / self.theta_0 if u.name == PRODUCT else v

    def base_value(self, u: Unknown) -> float:
        return float(self.held.get(u.name, self.flat[u.name]))

    def bounds(self, u: Unknown) -> tuple[float, float]:
        return self.to_internal(u, u.low), self.to_internal(u, u.high)

    def params(self, values: dict[str, float]) -> PlantParams:
        try:
            return build(PlantParams, {**self.flat, **values, **self.held})
        except ParameterError as exc:
            raise IdentifyError(f'the base scenario with the identified values: {exc}') from None

    def _coeffs(self, values: dict[str, float]) -> tuple[Any, Any, Any, Any]:
        plant = TsmPlant(self.params(values), engine='compiled')
        s, work = plant.buffers()
        return plant.coeffs(), plant.tones, s, work

    def simulate(self, values: dict[str, float], data: RigData, samples: int | None = None) -> np.ndarray:
        """The whole plant's (x, y, T_1, T_2) on ``data``'s (first ``samples``) commands; NaN
        after a blow-up."""
        self.evaluations += 1
        n = data.samples if samples is None else min(samples, data.samples)
        pc, tones, s, work = self._coeffs(values)
        out = np.full((n, len(replay.OUTPUTS)), np.nan)
        replay.replay(pc, self.period_ns, tones, s, work, np.ascontiguousarray(data.command[:n]), out)
        return out

    def joint_alone(self, values: dict[str, float], data: RigData) -> np.ndarray:
        self.evaluations += 1
        pc, tones, _, _ = self._coeffs(values)
        out = np.full(data.samples, np.nan)
        replay.joint_driven(pc, self.period_ns, tones, np.ascontiguousarray(data.tension_1),
                            np.ascontiguousarray(data.tension_2), out)
        return out

    def residuals(self, values: dict[str, float], seconds: float | None = None) -> np.ndarray:
        """The whole plant's scaled residuals, over every sample (or the first ``seconds``)."""
        n = None if seconds is None else int(round(seconds / self.base.period))
        parts = [((self.simulate(values, d, n) - m[:n]) / self.scale).ravel() for d, m in zip(self.data, self.measured)]
        return _finite(np.concatenate(parts))

    def joint_residuals(self, values: dict[str, float]) -> np.ndarray:
        parts = [(self.joint_alone(values, d) - d.joint) / self.scale[1] for d in self.data]
        return _finite(np.concatenate(parts))


def _finite(r: np.ndarray) -> np.ndarray:
    """A blown-up simulation's residuals: large, never NaN (the fit steps back from it)."""
    return np.where(np.isfinite(r), r, 1e6)


def _noise(x: np.ndarray) -> float:
    """A white noise's standard deviation from the second differences (robust: MAD)."""
    d2 = np.diff(x, 2)
    return float(1.4826 * np.median(np.abs(d2 - np.median(d2))) / math.sqrt(6.0))


def _speed(a: np.ndarray, period: float, w: int = 5) -> np.ndarray:
    v = np.zeros_like(a)
    v[w:-w] = (a[2 * w:] - a[:-2 * w]) / (2 * w * period)
    return v


def check_data(problem: Problem) -> float:
    """Refuse bags that cannot identify the rig plant; returns the smallest joint travel."""
    jp = problem.base.joint
    count = problem.resolution * max(jp.r_i, jp.r_o)
    travel = math.inf
    for d in problem.data:
        stretch = jp.r_i * d.actuator - jp.r_o * d.joint
        if np.ptp(stretch) <= MIN_STRETCH_COUNTS * count:
            raise IdentifyError(f'{d.name}: the encoders show no tendon stretch (r_i·x − r_o·y spans '
                                f'{np.ptp(stretch) * 1e3:.3f} mm, {MIN_STRETCH_COUNTS:g} counts or less): a bag of '
                                'the rigid model, which has no tendons to identify')
        if not ((d.tension_1 > TAUT) & (d.tension_2 > TAUT)).any():
            raise IdentifyError(f'{d.name}: no sample with both tendons above {TAUT:g} N: the loadcells read no '
                                'pretension')
        travel = min(travel, float(np.ptp(d.joint)))
        if travel < MIN_JOINT_TRAVEL and not {'joint.m', 'joint.c', 'environment.k_e'} <= set(problem.held):
            raise IdentifyError(f'{d.name}: the joint moved {travel:.3f} rad peak to peak, under '
                                f'{MIN_JOINT_TRAVEL:g}: the excitation does not overcome the sheath\'s holding torque, '
                                'so m, c and k_e cannot be identified; raise the excitation\'s amplitudes '
                                '(excitation.triangle_high, excitation.step) or give them with --fix')
    return travel


def direct(problem: Problem) -> dict[str, float]:
    """Step 1: pretension, tendon stiffness and damping, motor Coulomb friction."""
    jp = problem.base.joint
    rows_t, rows_k, rows_m = [], [], []
    for d in problem.data:
        taut = (d.tension_1 > TAUT) & (d.tension_2 > TAUT)
        rows_t.append(((d.tension_1 + d.tension_2) / 2)[taut])
        delta = jp.r_i * d.actuator - jp.r_o * d.joint
        a = np.c_[delta, np.gradient(delta, d.period), np.ones_like(delta)]
        rows_k.append((a[taut], ((d.tension_2 - d.tension_1) / 2)[taut]))
        xd = _speed(d.actuator, d.period)
        moving = np.abs(xd) > MOVING
        friction = d.command - jp.r_i * (d.tension_2 - d.tension_1)
        rows_m.append((np.c_[np.sign(xd), xd][moving], friction[moving]))
    out = {'sensors.pretension': float(np.mean(np.concatenate(rows_t)))}
    k_t, c_t, _ = np.linalg.lstsq(np.vstack([a for a, _ in rows_k]), np.concatenate([b for _, b in rows_k]),
                                  rcond=None)[0]
    out['tendon.stiffness'] = float(k_t)
    out['tendon.damping'] = float(c_t)
    a_m = np.vstack([a for a, _ in rows_m])
    if a_m.shape[0] > 10:
        out['motor.coulomb'] = float(np.linalg.lstsq(a_m, np.concatenate([b for _, b in rows_m]), rcond=None)[0][0])
    return out


def _fit(problem: Problem, start: dict[str, float], free: Sequence[str], residuals, max_nfev: int,
         diff_step: float = 1e-3) -> tuple[dict[str, float], float]:
    units = [BY_NAME[n] for n in free if n not in problem.held]
    if not units:
        return dict(start), float(np.mean(residuals(start) ** 2))
    lo, hi = zip(*(problem.bounds(u) for u in units))
    z0 = np.clip([problem.to_internal(u, start[u.name]) for u in units], np.array(lo) + 1e-9, np.array(hi) - 1e-9)

    def values(z: np.ndarray) -> dict[str, float]:
        return {**start, **{u.name: problem.to_value(u, float(v)) for u, v in zip(units, z)}}

    fit = least_squares(lambda z: residuals(values(z)), z0, bounds=(lo, hi), diff_step=diff_step, x_scale='jac',
                        max_nfev=max_nfev)
    return values(fit.x), float(np.mean(fit.fun ** 2))


def _actuator_search(problem: Problem, start: dict[str, float], steps: list[str], seed: int) -> dict[str, float]:
    """Step 3 (the module doc)."""
    import optuna
    free = {k: v for k, v in ACTUATOR.items() if k not in problem.held}
    if not free:
        return start
    optuna.logging.set_verbosity(optuna.logging.WARNING)

    def cost(trial) -> float:
        values = {**start, **{k: trial.suggest_float(k, lo, hi, log=True) for k, (lo, hi) in free.items()}}
        return float(np.mean(problem.residuals(values, ACTUATOR_WINDOW) ** 2))

    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed))
    study.enqueue_trial({k: min(max(start[k], lo), hi) for k, (lo, hi) in free.items()})
    study.optimize(cost, n_trials=ACTUATOR_TRIALS)
    steps.append(f'actuator side, {ACTUATOR_TRIALS} trials over the first {ACTUATOR_WINDOW:g} s: cost '
                 f'{study.best_value:.4g}')
    return {**start, **study.best_params}


def _clip(u: Unknown, value: float) -> float:
    return min(max(value, u.low), u.high)


def intervals(problem: Problem, values: dict[str, float], optima: Sequence[dict[str, float]] = ()
              ) -> tuple[dict[str, tuple[float, float]], list[str], list[tuple[str, str, float]], dict[str, float]]:
    """Step 5: the 95 % intervals, the unknowns not identified, the correlated pairs, RMS residuals."""
    units = [u for u in UNKNOWNS if u.name not in problem.held]
    z = np.array([problem.to_internal(u, values[u.name]) for u in units])
    r0 = problem.residuals(values)
    jac = np.empty((r0.size, len(units)))
    for i, u in enumerate(units):
        step = 1e-3 * max(1.0, abs(z[i]))
        zi = z.copy()
        zi[i] += step
        jac[:, i] = (problem.residuals({**values, u.name: problem.to_value(u, zi[i])}) - r0) / step
    channels = r0.reshape(-1, len(replay.OUTPUTS))
    rho = max(float(np.corrcoef(c[:-1], c[1:])[0, 1]) if np.std(c) > 0 else 0.0 for c in channels.T)
    rho = min(max(rho, 0.0), 0.999)
    s2 = float(r0 @ r0) / max(1, r0.size - len(units)) * (1 + rho) / (1 - rho)
    inverse = np.linalg.pinv(jac.T @ jac)
    # The encoders' unknown sub-count phase offsets each reading by up to half a count, the
    # same all bag long: a bias, not noise. Its share, G·Σ_b·Gᵀ with G = (JᵀJ)⁻¹Jᵀ·J_b the
    # estimate's sensitivity to the offsets (two a bag) and Σ_b their variance (Δx²/12).
    offsets = np.zeros((r0.size, 2 * len(problem.data)))
    start = 0
    for b, d in enumerate(problem.data):
        rows = slice(start, start + d.samples * len(replay.OUTPUTS))
        for channel in (0, 1):
            offsets[rows, 2 * b + channel][channel::len(replay.OUTPUTS)] = -1.0 / problem.scale[channel]
        start += d.samples * len(replay.OUTPUTS)
    g = inverse @ jac.T @ offsets
    cov = s2 * inverse + (problem.resolution ** 2 / 12.0) * (g @ g.T)
    # The search's own resolution: the rounds' optima differ by as much as the fit pins a value.
    for i, u in enumerate(units):
        ends = [problem.to_internal(u, o[u.name]) for o in optima]
        if len(ends) > 1:
            cov[i, i] += (max(ends) - min(ends)) ** 2
    sd = np.sqrt(np.clip(np.diag(cov), 0.0, None))
    out, loose = {}, []
    for u, zi, si in zip(units, z, sd):
        # Clipped to the search bounds: an interval that reaches one is not identified anyway.
        b_lo, b_hi = problem.bounds(u)
        lo_z, hi_z = max(zi - Z95 * si, b_lo), min(zi + Z95 * si, b_hi)
        lo_v, hi_v = problem.to_value(u, lo_z), problem.to_value(u, hi_z)
        wide = Z95 * si > math.log(NOT_IDENTIFIED)
        if not np.isfinite(si) or si == 0.0 and not np.any(jac[:, units.index(u)]):
            wide = True
        out[u.name] = (lo_v, hi_v)
        if wide:
            loose.append(u.name)
    with np.errstate(invalid='ignore', divide='ignore'):
        corr = cov / np.outer(sd, sd)
    pairs = [(units[i].name, units[j].name, float(corr[i, j])) for i in range(len(units))
             for j in range(i + 1, len(units)) if np.isfinite(corr[i, j]) and abs(corr[i, j]) > CORRELATED]
    scaled = channels * problem.scale
    rms = {name: float(np.sqrt(np.mean(scaled[:, i] ** 2))) for i, name in enumerate(replay.OUTPUTS)}
    return out, loose, pairs, rms


def identify(base: PlantParams, data: Sequence[RigData], *, held: dict[str, float] | None = None,
             max_nfev: int = 100) -> Identification:
    """The unknowns of the rig plant ``base`` from the bags ``data`` (the module doc's steps)."""
    t0 = time.monotonic()
    problem = Problem(base, data, held or {})
    travel = check_data(problem)
    start = {u.name: problem.base_value(u) for u in UNKNOWNS}
    steps = []
    for name, value in direct(problem).items():
        if name not in problem.held:
            start[name] = _clip(BY_NAME[name], value)
    if start['tendon.damping'] <= 0.0:      # the 100 Hz stretch barely shows the tendon's fast mode
        start['tendon.damping'] = problem.base_value(BY_NAME['tendon.damping'])
    steps.append('loadcells: ' + ', '.join(f'{k} {start[k]:.4g}' for k in ('sensors.pretension', 'tendon.stiffness',
                                                                              'motor.coulomb')))
    best: tuple[dict[str, float], float] | None = None
    m0 = start['joint.m']
    for factor in MULTI_START if 'joint.m' not in problem.held else (1.0,):
        trial = {**start, 'joint.m': _clip(BY_NAME['joint.m'], m0 * factor)}
        got = _fit(problem, trial, JOINT, problem.joint_residuals, max_nfev)
        steps.append(f'joint alone from m = {trial["joint.m"]:.4g}: cost {got[1]:.4g}')
        if best is None or got[1] < best[1]:
            best = got
    assert best is not None
    fitted = [u.name for u in UNKNOWNS if u.fitted]
    values = best[0]
    rounds: list[tuple[dict[str, float], float]] = []
    while len(rounds) < ROUNDS or len(rounds) < MAX_ROUNDS and min(r[1] for r in rounds) > POOR_FIT:
        values = _actuator_search(problem, values, steps, len(rounds))
        tries = []
        for step in DIFF_STEPS[min(len(rounds), len(DIFF_STEPS) - 1)]:
            tries.append(_fit(problem, values, fitted, problem.residuals, max_nfev, step))
            steps.append(f'whole plant (difference step {step:g}): cost {tries[-1][1]:.4g} '
                         f'({problem.evaluations} simulations so far)')
        values, cost = min(tries, key=lambda t: t[1])
        rounds.append((values, cost))
        values = min(rounds, key=lambda r: r[1])[0]      # the next round from the best so far
    values, cost = min(rounds, key=lambda r: r[1])
    values = {**values, **problem.held}
    near = [r[0] for r in rounds if r[1] <= SAME_OPTIMUM * cost]
    bands, loose, pairs, rms = intervals(problem, values, near)
    for name, value in problem.held.items():
        bands[name] = (value, value)
    noise, noise_band = encoder_noise(problem, values)
    values[NOISE], bands[NOISE] = noise, noise_band
    return Identification(values={**{u.name: values[u.name] for u in UNKNOWNS}, NOISE: noise}, intervals=bands,
                          not_identified=loose, correlated=pairs, held=dict(problem.held),
                          theta_0=problem.theta_0, rms=rms, cost=cost, joint_travel=travel,
                          bags=[d.name for d in data], seconds=time.monotonic() - t0, steps=steps)


def encoder_noise(problem: Problem, values: dict[str, float]) -> tuple[float, tuple[float, float]]:
    """The encoders' read-head noise [counts] from the white part of the whole plant's
    residuals on the encoders. A white error w of variance σ² gives the second differences
    Δ²w_k = w_k − 2·w_(k−1) + w_(k−2) a lag-one autocovariance of −4σ²; a smooth model
    error (what the fit leaves) barely moves it, where it adds to the residuals' RMS. A
    reading's error variance is Δx²/12 (quantization) plus the noise's; the two encoders'
    estimates give its interval, their mean its value (at most the parameter's 10 counts)."""
    q = problem.resolution ** 2 / 12.0
    white: dict[int, list[float]] = {replay.O_X: [], replay.O_Y: []}
    for d, m in zip(problem.data, problem.measured):
        error = problem.simulate(values, d) - m
        for channel, got in white.items():
            second = np.diff(error[:, channel], 2)
            second = second - second.mean()
            got.append(-float(np.mean(second[1:] * second[:-1])) / 4.0)
    each = [min(10.0, math.sqrt(max(0.0, float(np.mean(w)) - q)) / problem.resolution) for w in white.values()]
    return float(np.mean(each)), (min(each), max(each))


def params_text(ident: Identification, base_name: str) -> str:
    """The ROS 2 parameter file tsm-sim, tsm-launch, tsm-sweep and tsm-tune take (--params)."""
    import yaml
    head = [f'# tsm-identify: {len(ident.bags)} bag(s) ({", ".join(ident.bags)}) on the {base_name} plant.',
            f'# mu and theta_0 enter only as their product: mu*theta_0 = {ident.product:.6g} '
            f'(mu at theta_0 = {ident.theta_0:.6g}).',
            '# 95 % intervals:']
    for u in UNKNOWNS:
        lo, hi = ident.intervals[u.name]
        note = (' (given)' if u.name in ident.held else ' (not identified by these bags)'
                if u.name in ident.not_identified else '')
        head.append(f'#   {u.name}: {ident.values[u.name]:.6g} in [{lo:.6g}, {hi:.6g}]{note}')
    lo, hi = ident.intervals[NOISE]
    head.append(f'#   {NOISE}: {ident.values[NOISE]:.3g} counts in [{lo:.3g}, {hi:.3g}] (from the residuals)')
    values = {k: float(f'{v:.8g}') for k, v in ident.values.items()}
    record = {'theta_0': float(ident.theta_0),
              'intervals': {k: [float(f'{lo:.8g}'), float(f'{hi:.8g}')] for k, (lo, hi) in ident.intervals.items()},
              'not_identified': list(ident.not_identified), 'held': sorted(ident.held)}
    return '\n'.join(head) + '\n' + yaml.safe_dump(
        {NODE: {'ros__parameters': nest(values)}, IDENTIFICATION: {'ros__parameters': record}}, sort_keys=False)


@dataclass(frozen=True)
class Record:
    """An identification as its parameter file keeps it."""

    values: dict[str, float]
    intervals: dict[str, tuple[float, float]]
    not_identified: tuple[str, ...]
    theta_0: float

    def axes(self) -> dict[str, Any]:
        """Sweep axes for the rig as identified: each identified parameter over its interval
        (log-uniform), the unknowns the data could not fix (and those given) and the encoders'
        noise at their value, Θ_0 at the one the product μ·Θ_0 was written at."""
        out: dict[str, Any] = {f'{NODE}.configuration.theta_0': [self.theta_0]}
        for name, value in self.values.items():
            lo, hi = self.intervals.get(name, (value, value))     # the encoders' noise: at its value
            out[f'{NODE}.{name}'] = ([value] if name in self.not_identified or not lo < hi
                                     else {'start': lo, 'stop': hi, 'log': True})
        return out


def read_record(path: Path, key: str = 'identified') -> Record:
    """The identification a tsm-identify parameter file holds (``key``: the spec key that
    named it, for the one-line errors)."""
    from tsm_tools import safe_yaml
    try:
        raw = safe_yaml.load(safe_yaml.read_text(path, f'{key}: {path}'), f'{key}: {path}')
    except OSError as exc:
        raise IdentifyError(f'{key}: cannot read {path} ({exc.strerror})') from None
    except safe_yaml.YamlError as exc:
        raise IdentifyError(str(exc)) from None
    try:
        values = raw[NODE]['ros__parameters']
        rec = raw[IDENTIFICATION]['ros__parameters']
        flat = {u.name: float(_get(values, u.name)) for u in UNKNOWNS}
        intervals = {u.name: (float(rec['intervals'][u.name][0]), float(rec['intervals'][u.name][1]))
                     for u in UNKNOWNS}
        noise = float(_get(values, NOISE))
        loose = tuple(str(n) for n in rec['not_identified'])
        theta_0 = float(rec['theta_0'])
    except (KeyError, TypeError, IndexError, ValueError):
        raise IdentifyError(f'{key}: {path} is not a parameter file tsm-identify wrote (its {NODE} values and '
                            f'its {IDENTIFICATION} record)') from None
    if not (math.isfinite(theta_0) and theta_0 > 0):
        raise IdentifyError(f'{key}: {path}: theta_0 is not a finite positive number')
    scale = {PRODUCT: theta_0}      # μ's bounds are μ·Θ_0's
    for u in UNKNOWNS:
        lo, hi, value = (v * scale.get(u.name, 1.0) for v in (*intervals[u.name], flat[u.name]))
        if not all(math.isfinite(v) and u.low <= v <= u.high for v in (lo, hi, value)) or not lo <= value <= hi:
            raise IdentifyError(f'{key}: {path}: {u.full} or its interval is outside [{u.low:g}, {u.high:g}] '
                                'or does not hold its value')
    if not (math.isfinite(noise) and 0.0 <= noise <= 10.0):
        raise IdentifyError(f'{key}: {path}: {NOISE} is not a number in [0, 10]')
    return Record({**flat, NOISE: noise}, intervals, loose, theta_0)


def _get(tree: Any, dotted: str) -> Any:
    for part in dotted.split('.'):
        tree = tree[part]
    return tree


def summary(ident: Identification) -> dict[str, Any]:
    """The --json object."""
    return {'bags': ident.bags, 'parameters': ident.parameters(),
            'intervals': {f'{NODE}.{k}': list(v) for k, v in ident.intervals.items()},
            'not_identified': [f'{NODE}.{k}' for k in ident.not_identified],
            'correlated': [[f'{NODE}.{a}', f'{NODE}.{b}', r] for a, b, r in ident.correlated],
            'inseparable': {'names': [f'{NODE}.configuration.mu', f'{NODE}.configuration.theta_0'],
                            'product': ident.product, 'theta_0': ident.theta_0},
            'held': {f'{NODE}.{k}': v for k, v in ident.held.items()},
            'rms_residuals': ident.rms, 'cost': ident.cost, 'poor_fit': ident.poor_fit,
            'joint_travel': ident.joint_travel, 'seconds': ident.seconds,
            'steps': ident.steps}


__all__ = ['Identification', 'IdentifyError', 'Record', 'RigDataError', 'UNKNOWNS', 'identify', 'params_text',
           'parse_fix', 'read_record', 'summary']
