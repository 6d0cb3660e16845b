"""PID on the joint encoder: the paper's "no compensation" baseline.

    u = K_p·e + K_i·∫e dt + K_d·ė,   e = y_r − y,   ė = ẏ_r − ŷ̇

No model of friction, hysteresis or the environment; the integrator is clamped so
that K_i·∫e stays within ±u_max (anti-windup).
"""

from __future__ import annotations

from dataclasses import dataclass

from tsm_controller.base import Feedback
from tsm_controller.reference import ReferenceSample
from tsm_msgs_py.params import ParamGroup, spec


@dataclass(frozen=True)
class PidParams(ParamGroup):
    period: float = spec(0.01, low=0.0, low_open=True, high=1.0, doc='control period T [s]', read_only=True)
    kp: float = spec(1.0, low=0.0, doc='proportional gain [N·m/rad]')
    ki: float = spec(1.0, low=0.0, doc='integral gain [N·m/(rad·s)]')
    kd: float = spec(0.02, low=0.0, doc='derivative gain [N·m·s/rad]')
    u_max: float = spec(1.0, low=0.0, low_open=True, doc='integrator clamp and output limit [N·m]')


class Pid:
    def __init__(self, params: PidParams | None = None) -> None:
        self.params = params or PidParams()
        self.reset()

    def reconfigure(self, params: PidParams) -> None:
        self.params = params

    def reset(self) -> None:
        self.integral = 0.0
        self._error = 0.0

    def update(self, reference: ReferenceSample, feedback: Feedback) -> float:
        p = self.params
        e = reference.position - feedback.joint.position
        de = reference.velocity - feedback.joint.velocity
        self.integral += e * p.period
        if p.ki > 0.0:
            limit = p.u_max / p.ki
            self.integral = max(-limit, min(limit, self.integral))
        self._error = e
        u = p.kp * e + p.ki * self.integral + p.kd * de
        return max(-p.u_max, min(p.u_max, u))

    def diagnostics(self) -> dict[str, float]:
        return {'error': self._error, 'integral': self.integral}
