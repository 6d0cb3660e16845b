"""The controller node: /tsm/estimate → control law → /tsm/command, plus reference and internals.

Reacts to each estimate; the command, reference and controller state carry its stamp.
"""

from __future__ import annotations

import sys

from sensor_msgs.msg import JointState

from tsm_controller.base import Feedback
from tsm_controller.config import ControllerConfig, make_controller
from tsm_controller.reference import Reference
from tsm_estimator.velocity_estimator import Estimate
from tsm_msgs_py import contract as c
from tsm_msgs_py.node_support import ParameterGroup, ReadyGate, TsmNode, declare_peers, main_for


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
        self.sub = self.create_subscription(JointState, c.ESTIMATE, self.on_estimate, qos)
        self.gate = ReadyGate(self, c.CONTROLLER, peers)
        self.gate.publishers.update(self.pubs)
        self.gate.subscriptions[c.ESTIMATE] = self.sub
        self.rejected = 0

    def reconfigure(self, config: ControllerConfig) -> None:
        """New gains take effect on the next sample; adaptive states are kept."""
        if config.kind != self.config.kind:
            self.controller = make_controller(config)
        else:
            self.controller.params = getattr(config, config.kind)
        self.reference = Reference(config.reference)
        self.config = config

    def on_estimate(self, msg: JointState) -> None:
        try:
            pos = c.fields(msg, c.ESTIMATE_NAMES, 'position')
            vel = c.fields(msg, c.ESTIMATE_NAMES, 'velocity')
            acc = c.fields(msg, c.ESTIMATE_NAMES, 'effort')
        except c.ContractError as exc:
            self.rejected += 1
            self.get_logger().warning(f'estimate rejected: {exc}', once=True)
            return
        ns = c.stamp_to_ns(msg.header.stamp)
        ref = self.reference.sample(ns / 1e9)
        fb = Feedback(actuator=Estimate(pos[0], vel[0], acc[0]), joint=Estimate(pos[1], vel[1], acc[1]))
        u = self.controller.update(ref, fb)
        self.pubs[c.COMMAND].publish(c.joint_state(ns, c.COMMAND_NAMES, effort=(u,)))
        self.pubs[c.REFERENCE].publish(c.joint_state(
            ns, c.REFERENCE_NAMES, position=(ref.position,), velocity=(ref.velocity,),
            effort=(ref.acceleration,)))
        diag = self.controller.diagnostics()
        self.pubs[c.CONTROLLER_STATE].publish(c.joint_state(ns, list(diag), position=list(diag.values())))


def main(args: list[str] | None = None) -> int:
    return main_for('tsm_controller', ControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
