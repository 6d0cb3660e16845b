"""Velocity (and acceleration) estimators from a quantized encoder stream.

Each takes the encoder reading at t_k and its state (a vector of N_STATE floats,
updated in place) and returns (position, velocity, acceleration) at t_k.
- Tilli–Montanari low-noise estimator, the paper's §V-B (wiring: docs/design.md §2):
      e = x_enc − x̂,  ω_fast = K·DZ(e),  ω_slow = ω̂/(τs + 1),  ω̂ = ω_fast + ω_slow,
      ẋ̂ = ω̂,  α̂ = ω̇_slow = ω_fast/τ
  discretized by the trapezoidal rule with the reading held over the sample; the
  implicit dead-zone equation is piecewise linear and monotone, solved exactly.
- Euler: backward differences. Low-pass: a backward difference through a first-order
  low-pass (exact discretization).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from tsm_model.engine import kernel

TILLI, EULER, LOWPASS = 0, 1, 2
KINDS = ('tilli', 'euler', 'lowpass')
N_STATE = 4
# State layout. Tilli: x̂, ω_slow, DZ(e) and ω̂ at the last sample. Euler, low-pass:
# the last reading and velocity.
X_HAT, SLOW, D, W = 0, 1, 2, 3
LAST_X, LAST_V = 0, 1


class Estimate(NamedTuple):
    """Estimated position [rad], velocity [rad/s] and acceleration [rad/s²] of one channel."""

    position: float
    velocity: float
    acceleration: float


class EstimatorCoeffs(NamedTuple):
    period: float
    K: float
    tau: float
    dead_band: float   # Δx/2 = π/(2·cpr) for a ×4 encoder of cpr cycles
    h: float           # T·K/(2τ)
    b: float           # T·(K + h)/2
    alpha: float       # low-pass: 1 − e^(−2π·f_c·T)


def tilli_coeffs(period: float, tau: float, K: float, cpr: int) -> EstimatorCoeffs:
    h = period * K / (2 * tau)
    return EstimatorCoeffs(period, K, tau, math.pi / (2 * cpr), h, 0.5 * period * (K + h), 0.0)


def euler_coeffs(period: float) -> EstimatorCoeffs:
    return EstimatorCoeffs(period, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0)


def lowpass_coeffs(period: float, cutoff: float) -> EstimatorCoeffs:
    return EstimatorCoeffs(period, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0 - math.exp(-2 * math.pi * cutoff * period))


@kernel
def dead_zone(e: float, width: float) -> float:
    """DZ(e) = sign(e)·max(|e| − Δx, 0)."""
    if e > width:
        return e - width
    if e < -width:
        return e + width
    return 0.0


@kernel
def reset(kind: int, s, position: float) -> None:
    for i in range(len(s)):
        s[i] = 0.0
    s[X_HAT] = position       # X_HAT == LAST_X


@kernel
def tilli(p: EstimatorCoeffs, s, position: float) -> tuple[float, float, float]:
    # x̂⁺ = A + b·d⁺ with d⁺ = DZ(x − x̂⁺): solve the piecewise-linear equation.
    a = s[X_HAT] + 0.5 * p.period * (s[W] + s[SLOW] + p.h * s[D])
    d = dead_zone(position - a, p.dead_band) / (1.0 + p.b)
    s[SLOW] += p.h * (s[D] + d)
    s[W] = p.K * d + s[SLOW]
    s[X_HAT] = a + p.b * d
    s[D] = d
    return position, s[W], p.K * d / p.tau


@kernel
def euler(p: EstimatorCoeffs, s, position: float) -> tuple[float, float, float]:
    v = (position - s[LAST_X]) / p.period
    a = (v - s[LAST_V]) / p.period
    s[LAST_X], s[LAST_V] = position, v
    return position, v, a


@kernel
def lowpass(p: EstimatorCoeffs, s, position: float) -> tuple[float, float, float]:
    raw = (position - s[LAST_X]) / p.period
    v = s[LAST_V] + p.alpha * (raw - s[LAST_V])
    a = (v - s[LAST_V]) / p.period
    s[LAST_X], s[LAST_V] = position, v
    return position, v, a


@kernel
def update(kind: int, p: EstimatorCoeffs, s, position: float) -> tuple[float, float, float]:
    """The estimate at t_k of the estimator ``kind`` (TILLI, EULER, LOWPASS)."""
    if kind == TILLI:
        return tilli(p, s, position)
    if kind == EULER:
        return euler(p, s, position)
    if kind == LOWPASS:
        return lowpass(p, s, position)
    raise ValueError('estimators.update: unknown estimator kind')   # never another kind's result
