"""Cascade control beyond the paper: an outer PI on the joint sets the actuator angle,
an inner PD on the actuator encoder holds it (the law: tsm_model.controllers.cascade).

It uses what the rig measures besides the joint: the actuator encoder. The outer
integral takes up the tendons' stretch and the sheath's dead band; the inner loop acts
where the transmission is stiff.
"""

from __future__ import annotations

from dataclasses import dataclass

from tsm_controller.base import Feedback, KernelLaw
from tsm_controller.reference import ReferenceSample
from tsm_model import controllers as model
from tsm_model.controllers import CascadeCoeffs
from tsm_model.engine import python
from tsm_msgs_py.params import ParamGroup, spec

_law = python(model.cascade)


@dataclass(frozen=True)
class CascadeParams(ParamGroup):
    period: float = spec(0.01, low=0.0, low_open=True, high=1.0, doc='control period T [s]', read_only=True)
    k_po: float = spec(1.0, low=0.0, doc='outer proportional gain on the joint error [rad/rad]')
    k_io: float = spec(2.0, low=0.0, doc='outer integral gain on the joint error [1/s]')
    k_pa: float = spec(2.0, low=0.0, doc='inner proportional gain on the actuator angle [N·m/rad]')
    k_da: float = spec(0.02, low=0.0, doc='inner derivative gain on the actuator velocity [N·m·s/rad]')
    x_int_max: float = spec(0.2, low=0.0, low_open=True, doc='clamp of k_io times the error integral [rad]')
    r_i: float = spec(0.025, low=0.0, low_open=True, doc='actuator pulley radius r_i [m]')
    r_o: float = spec(0.025, low=0.0, low_open=True, doc='joint pulley radius r_o [m]')
    u_max: float = spec(1.0, low=0.0, low_open=True, doc='output limit [N·m]')

    def coeffs(self) -> CascadeCoeffs:
        return CascadeCoeffs(self.period, self.k_po, self.k_io, self.k_pa, self.k_da,
                             self.r_o / self.r_i, self.x_int_max, self.u_max)


class Cascade(KernelLaw):
    Params, DIAGNOSTICS = CascadeParams, model.CASCADE_DIAGNOSTICS

    def update(self, reference: ReferenceSample, feedback: Feedback) -> float:
        a, j = feedback.actuator, feedback.joint
        u, self.saturated = _law(self.coeffs, self._s, reference.position, reference.velocity,
                                 a.position, a.velocity, j.position)
        return u
