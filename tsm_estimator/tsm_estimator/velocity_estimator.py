"""Velocity (and acceleration) estimators from a quantized encoder stream.

All estimators share one interface: :meth:`VelocityEstimator.update` takes the encoder
reading at t_k and returns the :class:`Estimate` at t_k. Available:

- :class:`TilliMontanariEstimator` — the low-noise estimator of the paper's §V-B.
- :class:`EulerDifferentiator` — backward differences (the naive baseline).
- :class:`LowPassDifferentiator` — backward difference through a first-order low-pass.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from tsm_model import estimators as model
from tsm_model.engine import python
from tsm_model.estimators import Estimate, EstimatorCoeffs, dead_zone  # noqa: F401  (re-exported)
from tsm_msgs_py.params import ParamGroup, spec

_reset = python(model.reset)
# Each kind's own update kernel, bound once (the node calls it twice a sample).
_UPDATES = {model.TILLI: python(model.tilli), model.EULER: python(model.euler), model.LOWPASS: python(model.lowpass)}


class VelocityEstimator(Protocol):
    def reset(self, position: float = 0.0) -> None: ...

    def reconfigure(self, params) -> None:
        """New parameters from the next sample on; state kept, derived constants rebuilt."""
        ...

    def update(self, position: float) -> Estimate: ...


class _KernelEstimator:
    """An estimator whose update is a model kernel (tsm_model.estimators) on a state vector."""

    Params: type
    KIND: int

    def __init__(self, params=None) -> None:
        self._update = _UPDATES[self.KIND]
        self.reconfigure(params or self.Params())
        self.reset()

    def reconfigure(self, params) -> None:
        self.params, self.coeffs = params, params.coeffs()

    def reset(self, position: float = 0.0) -> None:
        self._s = [0.0] * model.N_STATE
        _reset(self.KIND, self._s, position)

    def update(self, position: float) -> Estimate:
        return Estimate(*self._update(self.coeffs, self._s, position))


@dataclass(frozen=True)
class TilliParams(ParamGroup):
    """Paper §V-B values: T = 0.01, τ = 0.2, K = 20, n = 3600."""

    period: float = spec(0.01, low=0.0, low_open=True, high=1.0, doc='sample time T [s]', read_only=True)
    tau: float = spec(0.2, low=0.0, low_open=True, doc='filter time constant tau of G(s) = s/(tau·s + 1) [s]')
    K: float = spec(20.0, low=0.0, low_open=True, doc='gain K of the fast part [1/s]')
    cpr: int = spec(3600, low=1, doc='encoder cycles per revolution n (dead-zone = pi/(2n))', read_only=True)

    def coeffs(self) -> EstimatorCoeffs:
        return model.tilli_coeffs(self.period, self.tau, self.K, self.cpr)


class TilliMontanariEstimator(_KernelEstimator):
    """Low-noise estimator (Tilli & Montanari), wiring of docs/design.md §2; the update is
    tsm_model.estimators.tilli:

        e = x_enc − x̂,  ω_fast = K·DZ(e),  ω_slow = ω̂/(τs + 1),  ω̂ = ω_fast + ω_slow,
        ẋ̂ = ω̂,  α̂ = ω̇_slow = ω_fast/τ

    Outside the dead-zone this is a type-2 loop with ω_n = √(K/τ), ζ = √(K·τ)/2.
    The returned position is the encoder reading itself (the controller's position
    feedback, as in the paper); the filtered position x̂ is :attr:`position_estimate`.
    """

    Params, KIND = TilliParams, model.TILLI

    def reconfigure(self, params: TilliParams) -> None:
        super().reconfigure(params)
        self.dead_band = self.coeffs.dead_band

    @property
    def position_estimate(self) -> float:
        """The filtered position x̂ [rad]."""
        return self._s[model.X_HAT]


@dataclass(frozen=True)
class EulerParams(ParamGroup):
    period: float = spec(0.01, low=0.0, low_open=True, high=1.0, doc='sample time T [s]', read_only=True)

    def coeffs(self) -> EstimatorCoeffs:
        return model.euler_coeffs(self.period)


class EulerDifferentiator(_KernelEstimator):
    """v_k = (x_k − x_{k−1})/T, a_k = (v_k − v_{k−1})/T (tsm_model.estimators.euler)."""

    Params, KIND = EulerParams, model.EULER


@dataclass(frozen=True)
class LowPassParams(ParamGroup):
    period: float = spec(0.01, low=0.0, low_open=True, high=1.0, doc='sample time T [s]', read_only=True)
    cutoff: float = spec(5.0, low=0.0, low_open=True, doc='low-pass cut-off frequency [Hz]')

    def coeffs(self) -> EstimatorCoeffs:
        return model.lowpass_coeffs(self.period, self.cutoff)


class LowPassDifferentiator(_KernelEstimator):
    """Backward difference through a first-order low-pass (tsm_model.estimators.lowpass)."""

    Params, KIND = LowPassParams, model.LOWPASS


# The registry: kind -> (estimator, its parameter group). A new estimator adds its class
# here, a parameter group of that name in config.EstimatorConfig, and its tests.
ESTIMATORS = {
    'tilli': (TilliMontanariEstimator, TilliParams),
    'euler': (EulerDifferentiator, EulerParams),
    'lowpass': (LowPassDifferentiator, LowPassParams),
}
