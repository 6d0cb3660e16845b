"""The interface every controller implements."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from tsm_controller.reference import ReferenceSample
from tsm_model.estimators import Estimate


@dataclass(frozen=True)
class Feedback:
    """What a controller sees at t_k: estimates of the distal joint and the actuator."""

    joint: Estimate
    actuator: Estimate


class Controller(Protocol):
    def reset(self) -> None: ...

    def reconfigure(self, params) -> None:
        """New gains from the next sample on; adaptive and integrator states kept."""
        ...

    def update(self, reference: ReferenceSample, feedback: Feedback) -> float:
        """Torque command u_k [N·m] for the sample t_k."""
        ...

    def diagnostics(self) -> dict[str, float]:
        """Internal signals worth recording (adaptive estimates, integrator state, ...)."""
        ...
