"""The controller node: /tsm/estimate → control law → /tsm/command, plus reference and internals.

Reacts to each estimate; the command, reference and controller state carry its stamp.

Watchdog: when no fresh estimate has come for ``watchdog.periods`` control periods, the
node commands zero torque, warns once, counts the event and reports it on /diagnostics;
it resumes with the first fresh estimate. Time is the sample clock: the node's sim time in lockstep
(the plant keeps stepping on its command time-out), a steady wall clock in realtime.
"""

from __future__ import annotations

import sys
import time

from sensor_msgs.msg import JointState

from tsm_controller.base import Feedback
from tsm_controller.config import ControllerConfig, make_controller
from tsm_controller.reference import Reference
from tsm_estimator.velocity_estimator import Estimate
from tsm_msgs_py import contract as c
from tsm_msgs_py.cdr import encode_joint_state
from tsm_msgs_py.node_support import (
    InputGuard, ParameterGroup, ReadyGate, TsmNode, declare_peers, main_for)
from tsm_controller.watchdog import WatchdogParams


class ControllerNode(TsmNode):
    def __init__(self) -> None:
        super().__init__(c.NODE_NAMES[c.CONTROLLER])
        self.config = ParameterGroup(self, ControllerConfig, on_change=self.reconfigure).value
        peers = declare_peers(self, [c.PLANT, c.ESTIMATOR, c.CONTROLLER])
        self.controller = make_controller(self.config)
        self.reference = Reference(self.config.reference)
        qos = c.qos_profile()
        self.pubs = {t: self.create_publisher(JointState, t, qos)
                     for t in (c.COMMAND, c.REFERENCE, c.CONTROLLER_STATE)}
        self.watchdog = ParameterGroup(self, WatchdogParams, prefix='watchdog.',
                                       on_change=self._set_watchdog).value
        self.sub = self.create_subscription(JointState, c.ESTIMATE, self.on_estimate, qos, raw=True)
        self.diag = self.create_publisher(c.message_class(c.DIAGNOSTIC_TYPE), c.DIAGNOSTICS, qos)
        self.pubs[c.DIAGNOSTICS] = self.diag
        self.gate = ReadyGate(self, c.CONTROLLER, peers)
        self.gate.publishers.update(self.pubs)
        self.gate.subscriptions[c.ESTIMATE] = self.sub
        self.guard = InputGuard(self, 'estimate', self.diag)
        self.period_ns = c.sample_ns(1, self.config.period)
        self.last_ns: int | None = None       # stamp of the last accepted estimate
        self.last_wall = 0.0
        self.tripped = False
        self.trips = 0
        if self.get_parameter('use_sim_time').value:
            # Every /clock update the node's TimeSource applies is a forward jump: the
            # watchdog rides on it instead of a second /clock subscription.
            from rclpy.clock import JumpThreshold
            from rclpy.duration import Duration
            self._jump = self.get_clock().create_jump_callback(
                JumpThreshold(min_forward=Duration(nanoseconds=1), min_backward=None,
                              on_clock_change=False), post_callback=self.on_clock)
        else:
            from rclpy.clock import Clock as RosClock, ClockType
            self.create_timer(self.config.period, self.on_wall_tick,
                              clock=RosClock(clock_type=ClockType.STEADY_TIME))

    def _set_watchdog(self, params: WatchdogParams) -> None:
        self.watchdog = params

    # -- watchdog ---------------------------------------------------------------------
    def on_clock(self, _jump) -> None:
        now = self.get_clock().now().nanoseconds
        n = self.watchdog.periods
        if n and self.last_ns is not None and now - self.last_ns >= n * self.period_ns:
            self.trip(now)

    def on_wall_tick(self) -> None:
        n = self.watchdog.periods
        if n and self.last_ns is not None and time.monotonic() - self.last_wall >= n * self.config.period:
            late = int((time.monotonic() - self.last_wall) / self.config.period)
            self.trip(self.last_ns + late * self.period_ns)

    def trip(self, stamp_ns: int) -> None:
        if not self.tripped:
            self.tripped = True
            self.trips += 1
            self.get_logger().warning(f'watchdog: no fresh estimate for {self.watchdog.periods} '
                                      'periods, commanding zero torque')
            self.diag.publish(c.diagnostic(stamp_ns, self.get_name(), 2, 'watchdog tripped: zero torque',
                                           {'trips': self.trips, 'last_estimate_ns': self.last_ns}))
        self.pubs[c.COMMAND].publish(encode_joint_state(stamp_ns, c.COMMAND_NAMES, effort=(0.0,)))

    def reconfigure(self, config: ControllerConfig) -> None:
        """New gains take effect on the next sample; adaptive states are kept."""
        if config.kind != self.config.kind:
            self.controller = make_controller(config)
        else:
            self.controller.reconfigure(getattr(config, config.kind))
        self.reference = Reference(config.reference)
        self.config = config

    def on_estimate(self, raw: bytes) -> None:
        got = self.guard.read(raw, c.ESTIMATE_NAMES, ('position', 'velocity', 'effort'),
                              report_ns=self.last_ns or 0, after_ns=self.last_ns)
        if got is None:
            return
        ns, (pos, vel, acc) = got
        self.last_ns, self.last_wall = ns, time.monotonic()
        if self.tripped:
            self.tripped = False
            self.get_logger().info('watchdog: estimates are back, control resumed')
            self.diag.publish(c.diagnostic(ns, self.get_name(), 0, 'watchdog cleared: control resumed',
                                           {'trips': self.trips}))
        ref = self.reference.sample(ns / 1e9)
        fb = Feedback(actuator=Estimate(pos[0], vel[0], acc[0]), joint=Estimate(pos[1], vel[1], acc[1]))
        u = self.controller.update(ref, fb)
        self.pubs[c.COMMAND].publish(encode_joint_state(ns, c.COMMAND_NAMES, effort=(u,)))
        self.pubs[c.REFERENCE].publish(encode_joint_state(
            ns, c.REFERENCE_NAMES, position=(ref.position,), velocity=(ref.velocity,),
            effort=(ref.acceleration,)))
        diag = self.controller.diagnostics()
        self.pubs[c.CONTROLLER_STATE].publish(encode_joint_state(ns, tuple(diag), position=tuple(diag.values())))


def main(args: list[str] | None = None) -> int:
    return main_for('tsm_controller', ControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
