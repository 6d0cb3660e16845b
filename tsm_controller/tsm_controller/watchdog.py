"""Watchdog parameters of the controller node; no rclpy."""

from __future__ import annotations

from dataclasses import dataclass

from tsm_msgs_py.params import ParamGroup, spec


@dataclass(frozen=True)
class WatchdogParams(ParamGroup):
    periods: int = spec(5, low=0, high=100000, doc='periods without a fresh estimate before zero '
                        'torque is commanded (0: no watchdog)')
