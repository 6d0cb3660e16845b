"""Velocity (and acceleration) estimators from a quantized encoder stream.

All estimators share one interface: :meth:`VelocityEstimator.update` takes the encoder
reading at t_k and returns the :class:`Estimate` at t_k. Available:

- :class:`TilliMontanariEstimator` — the low-noise estimator of the paper's §V-B.
- :class:`EulerDifferentiator` — backward differences (the naive baseline).
- :class:`LowPassDifferentiator` — backward difference through a first-order low-pass.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

from tsm_msgs_py.params import ParamGroup, spec


@dataclass(frozen=True)
class Estimate:
    """Estimated position [rad], velocity [rad/s] and acceleration [rad/s²] of one channel."""

    position: float
    velocity: float
    acceleration: float


class VelocityEstimator(Protocol):
    def reset(self, position: float = 0.0) -> None: ...

    def reconfigure(self, params) -> None:
        """New parameters from the next sample on; state kept, derived constants rebuilt."""
        ...

    def update(self, position: float) -> Estimate: ...


def dead_zone(e: float, width: float) -> float:
    """DZ(e) = sign(e)·max(|e| − Δx, 0)."""
    if e > width:
        return e - width
    if e < -width:
        return e + width
    return 0.0


@dataclass(frozen=True)
class TilliParams(ParamGroup):
    """Paper §V-B values: T = 0.01, τ = 0.2, K = 20, n = 3600."""

    period: float = spec(0.01, low=0.0, low_open=True, high=1.0, doc='sample time T [s]', read_only=True)
    tau: float = spec(0.2, low=0.0, low_open=True, doc='filter time constant tau of G(s) = s/(tau·s + 1) [s]')
    K: float = spec(20.0, low=0.0, low_open=True, doc='gain K of the fast part [1/s]')
    cpr: int = spec(3600, low=1, doc='encoder cycles per revolution n (dead-zone = pi/(2n))', read_only=True)


class TilliMontanariEstimator:
    """Low-noise estimator (Tilli & Montanari), wiring of docs/design.md §2.

        e = x_enc − x̂,  ω_fast = K·DZ(e),  ω_slow = ω̂/(τs + 1),  ω̂ = ω_fast + ω_slow,
        ẋ̂ = ω̂,  α̂ = ω̇_slow = ω_fast/τ

    Outside the dead-zone this is a type-2 loop with ω_n = √(K/τ), ζ = √(K·τ)/2.
    The returned position is the encoder reading itself (the controller's position
    feedback, as in the paper); the filtered position x̂ is :attr:`position_estimate`.

    Discretization: trapezoidal rule with the encoder reading held over the sample;
    the implicit dead-zone equation is solved exactly (it is piecewise linear and
    monotone), so the update needs no iteration.
    """

    def __init__(self, params: TilliParams | None = None) -> None:
        self.reconfigure(params or TilliParams())
        self.reset()

    def reconfigure(self, params: TilliParams) -> None:
        self.params = p = params
        self.dead_band = math.pi / (2 * p.cpr)
        self._h = p.period * p.K / (2 * p.tau)
        self._b = 0.5 * p.period * (p.K + self._h)

    @property
    def position_estimate(self) -> float:
        """The filtered position x̂ [rad]."""
        return self._x

    def reset(self, position: float = 0.0) -> None:
        self._x = position   # x̂
        self._slow = 0.0     # ω_slow
        self._d = 0.0        # DZ(e) at the last sample
        self._w = 0.0        # ω̂ at the last sample

    def update(self, position: float) -> Estimate:
        p, db = self.params, self.dead_band
        # x̂⁺ = A + b·d⁺ with d⁺ = DZ(x − x̂⁺): solve the piecewise-linear equation.
        a = self._x + 0.5 * p.period * (self._w + self._slow + self._h * self._d)
        r = position - a
        d = dead_zone(r, db) / (1.0 + self._b)
        self._slow += self._h * (self._d + d)
        self._w = p.K * d + self._slow
        self._x = a + self._b * d
        self._d = d
        return Estimate(position, self._w, p.K * d / p.tau)


@dataclass(frozen=True)
class EulerParams(ParamGroup):
    period: float = spec(0.01, low=0.0, low_open=True, high=1.0, doc='sample time T [s]', read_only=True)


class EulerDifferentiator:
    """v_k = (x_k − x_{k−1})/T, a_k = (v_k − v_{k−1})/T."""

    def __init__(self, params: EulerParams | None = None) -> None:
        self.reconfigure(params or EulerParams())
        self.reset()

    def reconfigure(self, params: EulerParams) -> None:
        self.params = params

    def reset(self, position: float = 0.0) -> None:
        self._x = position
        self._v = 0.0

    def update(self, position: float) -> Estimate:
        v = (position - self._x) / self.params.period
        a = (v - self._v) / self.params.period
        self._x, self._v = position, v
        return Estimate(position, v, a)


@dataclass(frozen=True)
class LowPassParams(ParamGroup):
    period: float = spec(0.01, low=0.0, low_open=True, high=1.0, doc='sample time T [s]', read_only=True)
    cutoff: float = spec(5.0, low=0.0, low_open=True, doc='low-pass cut-off frequency [Hz]')


class LowPassDifferentiator:
    """Backward difference through a first-order low-pass (exact discretization)."""

    def __init__(self, params: LowPassParams | None = None) -> None:
        self.reconfigure(params or LowPassParams())
        self.reset()

    def reconfigure(self, params: LowPassParams) -> None:
        self.params = params
        self._alpha = 1.0 - math.exp(-2 * math.pi * params.cutoff * params.period)

    def reset(self, position: float = 0.0) -> None:
        self._x = position
        self._v = 0.0

    def update(self, position: float) -> Estimate:
        raw = (position - self._x) / self.params.period
        v = self._v + self._alpha * (raw - self._v)
        a = (v - self._v) / self.params.period
        self._x, self._v = position, v
        return Estimate(position, v, a)


ESTIMATORS = {
    'tilli': (TilliMontanariEstimator, TilliParams),
    'euler': (EulerDifferentiator, EulerParams),
    'lowpass': (LowPassDifferentiator, LowPassParams),
}
