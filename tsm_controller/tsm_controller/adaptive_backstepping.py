"""Adaptive backstepping control of the TSM joint, eq. (6)–(14) of Do et al.

The equations and their discrete-time form are in tsm_model.controllers; this module
holds the gains (one spec each) and the controller object the node and tools use.

Two standard robust-adaptive additions, both switchable and off in the paper's
configuration:

- ``projection``: m̂ is kept inside [m_min, m_max] and D̂* inside [0, D_max]. m̂
  multiplies the whole feedback gain, so an unbounded m̂ multiplies the loop gain;
  at 100 Hz with a noisy, lagging velocity estimate that is what destabilises the loop.
- ``dead_zone``: laws (12)–(14) pause while |ξ_2| is inside the dead-zone. The m̂ and
  D̂* laws are sign-definite in ξ_2 (−ξ_2·ū ≈ α_2·ξ_2², ξ_2·tanh(ξ_2/ε) ≥ 0), so
  estimator noise on ξ_2 alone makes them drift upwards; the dead-zone stops that.
- ``saturation_aware``: the controller clips its command to ±u_max and freezes the
  m̂ and D̂* updates while clipped, so the adaptation does not wind up on torque the
  actuator cannot give.
"""

from __future__ import annotations

from dataclasses import dataclass

from tsm_controller.base import Feedback, KernelLaw
from tsm_controller.reference import ReferenceSample
from tsm_model import controllers as model
from tsm_model.controllers import AdaptiveCoeffs
from tsm_model.engine import python
from tsm_msgs_py.params import ParameterError, ParamGroup, spec

_law, _reset = python(model.adaptive_backstepping), python(model.adaptive_reset)
_project_m, _project_d = python(model.project_m), python(model.project_d)

_POS = {'low': 0.0, 'low_open': True}
_NONNEG = {'low': 0.0}


@dataclass(frozen=True)
class AdaptiveBacksteppingParams(ParamGroup):
    """Defaults: the paper's §IV gains, no projection, no saturation awareness."""

    period: float = spec(0.01, high=1.0, doc='control period T [s]', **_POS, read_only=True)
    alpha_1: float = spec(10.0, doc='backstepping gain alpha_v1 [1/s]', **_POS)
    alpha_2: float = spec(15.0, doc='backstepping gain alpha_v2 [1/s]', **_POS)
    k_theta: float = spec(0.5, doc='adaptation gain k_Theta', **_NONNEG)
    k_m: float = spec(0.5, doc='adaptation gain k_m', **_NONNEG)
    k_D: float = spec(1.0, doc='adaptation gain k_D', **_NONNEG)
    sigma_1: float = spec(0.01, doc='sigma-modification of Theta_hat [1/s]', **_NONNEG)
    sigma_2: float = spec(0.01, doc='sigma-modification of m_hat [1/s]', **_NONNEG)
    sigma_3: float = spec(0.01, doc='sigma-modification of D_hat [1/s]', **_NONNEG)
    epsilon: float = spec(0.05, doc='smoothing width epsilon of tanh(xi_2/epsilon)', **_POS)
    r_i: float = spec(0.025, doc='actuator pulley radius r_i [m]', **_POS)
    r_o: float = spec(0.025, doc='joint pulley radius r_o [m]', **_POS)
    m_hat_0: float = spec(0.0, doc='initial m_hat [kg·m²]')
    D_hat_0: float = spec(0.0, doc='initial D_hat [N·m]')
    projection: bool = spec(False, doc='project m_hat onto [m_min, m_max]')
    m_min: float = spec(0.0, doc='lower bound of m_hat under projection [kg·m²]', **_NONNEG)
    m_max: float = spec(1.0, doc='upper bound of m_hat under projection [kg·m²]', **_POS)
    D_max: float = spec(10.0, doc='upper bound of D_hat under projection (lower bound 0) [N·m]', **_POS)
    dead_zone: float = spec(0.0, doc='adaptation dead-zone: laws (12)-(14) pause while |xi_2| <= dead_zone', **_NONNEG)
    saturation_aware: bool = spec(False, doc='clip u to u_max and freeze m_hat, D_hat while clipped')
    u_max: float = spec(1.0, doc='torque limit the controller assumes [N·m]', **_POS)

    def coeffs(self) -> AdaptiveCoeffs:
        return AdaptiveCoeffs(*(getattr(self, f) for f in AdaptiveCoeffs._fields))

    def check(self) -> None:
        if self.m_min > self.m_max:
            raise ParameterError(
                f'parameter m_min = {self.m_min!r} is invalid: must be <= m_max ({self.m_max!r})')


class AdaptiveBackstepping(KernelLaw):
    """The paper's adaptive backstepping controller, eq. (10)–(14) (tsm_model.controllers)."""

    Params, DIAGNOSTICS = AdaptiveBacksteppingParams, model.AB_DIAGNOSTICS

    def reconfigure(self, params: AdaptiveBacksteppingParams) -> None:
        super().reconfigure(params)
        # New bounds hold at once: the estimates are projected onto them.
        self.m_hat, self.D_hat = self.m_hat, self.D_hat

    def reset(self) -> None:
        super().reset()
        _reset(self.coeffs, self._s, self.params.m_hat_0, self.params.D_hat_0)

    @property
    def theta_hat(self) -> list[float]:
        return self._s[model.THETA:model.THETA + 3]

    @theta_hat.setter
    def theta_hat(self, values) -> None:
        self._s[model.THETA:model.THETA + 3] = [float(v) for v in values]

    @property
    def m_hat(self) -> float:
        return self._s[model.M_HAT]

    @m_hat.setter
    def m_hat(self, value: float) -> None:
        self._s[model.M_HAT] = _project_m(self.coeffs, float(value))

    @property
    def D_hat(self) -> float:
        return self._s[model.D_HAT]

    @D_hat.setter
    def D_hat(self, value: float) -> None:
        self._s[model.D_HAT] = _project_d(self.coeffs, float(value))

    def update(self, reference: ReferenceSample, feedback: Feedback) -> float:
        j, a = feedback.joint, feedback.actuator
        u, self.saturated = _law(self.coeffs, self._s, reference.position, reference.velocity,
                                 reference.acceleration, a.position, a.velocity, a.acceleration,
                                 j.position, j.velocity)
        return u
