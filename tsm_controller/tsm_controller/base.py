"""The interface every controller implements."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Protocol

from tsm_controller.reference import ReferenceSample
from tsm_model import controllers as model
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


class KernelLaw:
    """A control law whose state is a model kernel's state vector (tsm_model.controllers)."""

    Params: type
    DIAGNOSTICS: tuple[str, ...]

    def __init__(self, params=None) -> None:
        self.params = params or self.Params()
        self.coeffs = self.params.coeffs()
        self.reset()

    def reconfigure(self, params) -> None:
        self.params, self.coeffs = params, params.coeffs()

    def reset(self) -> None:
        self._s = [0.0] * model.N_STATE
        self.saturated = False

    def diagnostics(self) -> dict[str, float]:
        return dict(zip(self.DIAGNOSTICS, self._s))
