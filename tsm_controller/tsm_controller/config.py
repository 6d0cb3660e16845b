"""Controller selection: one parameter group for the node, the simulator and the tools."""

from __future__ import annotations

from dataclasses import dataclass, field

from tsm_controller.adaptive_backstepping import AdaptiveBackstepping, AdaptiveBacksteppingParams
from tsm_controller.base import Controller
from tsm_controller.cascade import Cascade, CascadeParams
from tsm_controller.pid import Pid, PidParams
from tsm_controller.reference import ReferenceParams
from tsm_msgs_py.params import ParamGroup, spec


@dataclass(frozen=True)
class ControllerConfig(ParamGroup):
    kind: str = spec('adaptive_backstepping', choices=('adaptive_backstepping', 'pid', 'cascade'),
                     doc='control law', read_only=True)
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    adaptive_backstepping: AdaptiveBacksteppingParams = field(default_factory=AdaptiveBacksteppingParams)
    pid: PidParams = field(default_factory=PidParams)
    cascade: CascadeParams = field(default_factory=CascadeParams)

    @property
    def period(self) -> float:
        return getattr(self, self.kind).period


def make_controller(config: ControllerConfig) -> Controller:
    """A fresh controller of the configured kind."""
    if config.kind == 'adaptive_backstepping':
        return AdaptiveBackstepping(config.adaptive_backstepping)
    if config.kind == 'cascade':
        return Cascade(config.cascade)
    return Pid(config.pid)
