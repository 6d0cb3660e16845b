"""The estimator node: /tsm/encoders → one velocity estimator per channel → /tsm/estimate.

Reacts to each encoder message; the estimate carries the encoder message's stamp.
"""

from __future__ import annotations

import sys

from sensor_msgs.msg import JointState

from tsm_estimator.config import EstimatorConfig, make_estimator
from tsm_msgs_py import contract as c
from tsm_msgs_py.node_support import ParameterGroup, ReadyGate, TsmNode, declare_peers, main_for


class EstimatorNode(TsmNode):
    def __init__(self) -> None:
        super().__init__(c.NODE_NAMES[c.ESTIMATOR])
        self.config = ParameterGroup(self, EstimatorConfig, on_change=self.reconfigure).value
        peers = declare_peers(self, [c.PLANT, c.ESTIMATOR, c.CONTROLLER])
        self.actuator, self.joint = make_estimator(self.config), make_estimator(self.config)
        qos = c.qos_profile()
        self.pub = self.create_publisher(JointState, c.ESTIMATE, qos)
        self.sub = self.create_subscription(JointState, c.ENCODERS, self.on_encoders, qos)
        self.gate = ReadyGate(self, c.ESTIMATOR, peers)
        self.gate.publishers[c.ESTIMATE] = self.pub
        self.gate.subscriptions[c.ENCODERS] = self.sub
        self.rejected = 0

    def reconfigure(self, config: EstimatorConfig) -> None:
        """New estimator parameters take effect on the next sample, state kept."""
        for est in (self.actuator, self.joint):
            est.params = getattr(config, config.kind)
        self.config = config

    def on_encoders(self, msg: JointState) -> None:
        try:
            x_a, x_j = c.fields(msg, c.ENCODER_NAMES, 'position')
        except c.ContractError as exc:
            self.rejected += 1
            self.get_logger().warning(f'encoder message rejected: {exc}', once=True)
            return
        a, j = self.actuator.update(x_a), self.joint.update(x_j)
        ns = c.stamp_to_ns(msg.header.stamp)
        self.pub.publish(c.joint_state(
            ns, c.ESTIMATE_NAMES, position=(a.position, j.position),
            velocity=(a.velocity, j.velocity), effort=(a.acceleration, j.acceleration)))


def main(args: list[str] | None = None) -> int:
    return main_for('tsm_estimator', EstimatorNode, args)


if __name__ == '__main__':
    sys.exit(main())
