"""PID on the joint encoder: the paper's "no compensation" baseline.

    u = K_p·e + K_i·∫e dt + K_d·ė,   e = y_r − y,   ė = ẏ_r − ŷ̇

No model of friction, hysteresis or the environment; the integrator is clamped so
that K_i·∫e stays within ±u_max (anti-windup).
"""

from __future__ import annotations

from dataclasses import dataclass

from tsm_controller.base import Feedback, KernelLaw
from tsm_controller.reference import ReferenceSample
from tsm_model import controllers as model
from tsm_model.controllers import PidCoeffs
from tsm_model.engine import python
from tsm_msgs_py.params import ParamGroup, spec

_law = python(model.pid)


@dataclass(frozen=True)
class PidParams(ParamGroup):
    period: float = spec(0.01, low=0.0, low_open=True, high=1.0, doc='control period T [s]', read_only=True)
    kp: float = spec(1.0, low=0.0, doc='proportional gain [N·m/rad]')
    ki: float = spec(1.0, low=0.0, doc='integral gain [N·m/(rad·s)]')
    kd: float = spec(0.02, low=0.0, doc='derivative gain [N·m·s/rad]')
    u_max: float = spec(1.0, low=0.0, low_open=True, doc='integrator clamp and output limit [N·m]')

    def coeffs(self) -> PidCoeffs:
        return PidCoeffs(self.period, self.kp, self.ki, self.kd, self.u_max)


class Pid(KernelLaw):
    """The PID law of tsm_model.controllers.pid."""

    Params, DIAGNOSTICS = PidParams, model.PID_DIAGNOSTICS

    @property
    def integral(self) -> float:
        return self._s[model.INTEGRAL]

    def update(self, reference: ReferenceSample, feedback: Feedback) -> float:
        u, self.saturated = _law(self.coeffs, self._s, reference.position, reference.velocity,
                                 feedback.joint.position, feedback.joint.velocity)
        return u
