"""Controller selection: one parameter group for the node, the simulator and the tools."""

from __future__ import annotations

from dataclasses import dataclass, field

from tsm_controller.adaptive_backstepping import AdaptiveBackstepping, AdaptiveBacksteppingParams
from tsm_controller.base import Controller
from tsm_controller.cascade import Cascade, CascadeParams
from tsm_controller.pid import Pid, PidParams
from tsm_controller.reference import ReferenceParams
from tsm_msgs_py.params import ParamGroup, spec


# The registry: kind -> control law. A new law adds its module, its line here, its
# parameter group below (named as its kind) and its tests.
CONTROLLERS: dict[str, type[Controller]] = {
    'adaptive_backstepping': AdaptiveBackstepping,
    'pid': Pid,
    'cascade': Cascade,
}
KINDS = tuple(CONTROLLERS)


@dataclass(frozen=True)
class ControllerConfig(ParamGroup):
    kind: str = spec('adaptive_backstepping', choices=KINDS,
                     doc='control law', read_only=True)
    reference: ReferenceParams = field(default_factory=ReferenceParams)
    adaptive_backstepping: AdaptiveBacksteppingParams = field(default_factory=AdaptiveBacksteppingParams)
    pid: PidParams = field(default_factory=PidParams)
    cascade: CascadeParams = field(default_factory=CascadeParams)

    @property
    def period(self) -> float:
        return getattr(self, self.kind).period


def make_controller(config: ControllerConfig) -> Controller:
    """A fresh controller of the configured kind (an unknown kind is an error, never a PID)."""
    try:
        law = CONTROLLERS[config.kind]
    except KeyError:
        raise ValueError(f'unknown controller kind {config.kind!r} (one of {", ".join(KINDS)})') from None
    return law(getattr(config, config.kind))
