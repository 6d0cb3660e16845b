"""Estimator selection: one parameter group for the node, the simulator and the tools."""

from __future__ import annotations

from dataclasses import dataclass, field

from tsm_estimator.velocity_estimator import (
    ESTIMATORS, EulerParams, LowPassParams, TilliParams, VelocityEstimator)
from tsm_msgs_py.params import ParamGroup, spec


@dataclass(frozen=True)
class EstimatorConfig(ParamGroup):
    kind: str = spec('tilli', choices=tuple(ESTIMATORS), doc='velocity estimator', read_only=True)
    tilli: TilliParams = field(default_factory=TilliParams)
    euler: EulerParams = field(default_factory=EulerParams)
    lowpass: LowPassParams = field(default_factory=LowPassParams)
    max_speed: float = spec(50.0, low=0.0, low_open=True,
                            doc='fastest physically possible joint speed [rad/s]: a larger '
                                'jump between two encoder samples is refused')

    @property
    def period(self) -> float:
        return getattr(self, self.kind).period


def make_estimator(config: EstimatorConfig) -> VelocityEstimator:
    """A fresh estimator of the configured kind (an unknown kind is an error)."""
    try:
        cls, _ = ESTIMATORS[config.kind]
    except KeyError:
        raise ValueError(f'unknown estimator kind {config.kind!r} (one of {", ".join(ESTIMATORS)})') from None
    return cls(getattr(config, config.kind))
