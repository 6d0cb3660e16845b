"""A stand-in for a real rig's driver: publishes only encoders and loadcells from a
private model (a rigid joint with Coulomb friction, nothing of tsm_plant), takes
/tsm/command, in real time at 100 Hz. Used by tests/test_rig.py.

    python tests/rig_standin.py NAMESPACE SAMPLES

It speaks the topic contract as any driver would: relative names under its namespace,
JointStates stamped t_k = k·T, signed with the run's key from TSM_RUN_KEY when given, and
it starts once the loop's nodes have announced themselves on tsm/ready. Commands go
through the actuator side's shared pieces: tsm_msgs_py.guard.InputGuard (tag, layout,
finite values, stamp window) and tsm_msgs_py.actuator.CommandHold (hold the newest, zero
torque once it is 5 periods old, clamp to 1 N·m).
"""

from __future__ import annotations

import math
import sys
import time

import rclpy
from sensor_msgs.msg import JointState
from std_msgs.msg import String

from tsm_msgs_py import contract as c
from tsm_msgs_py import trust
from tsm_msgs_py.actuator import CommandHold
from tsm_msgs_py.diagnostics import EventLog
from tsm_msgs_py.guard import InputGuard, Signer

PERIOD = 0.01
RESOLUTION = 2 * math.pi / (4 * 3600)         # the encoders' quadrature counts
M, DAMPING, K_E, COULOMB = 0.0349, 0.0105, 0.4185, 0.004


def main() -> int:
    namespace, samples = sys.argv[1], int(sys.argv[2])
    key = trust.load_key()
    rclpy.init()
    node = rclpy.create_node('rig_driver', namespace=namespace)
    qos = c.qos_profile()
    enc_pub = node.create_publisher(JointState, c.endpoint(c.ENCODERS), qos)
    load_pub = node.create_publisher(JointState, c.endpoint(c.LOADCELLS), qos)
    diag = node.create_publisher(c.message_class(c.DIAGNOSTIC_TYPE), c.endpoint(c.DIAGNOSTICS), qos)
    guard = InputGuard(node, 'command', c.COMMAND, EventLog(node, diag), key)
    hold = CommandHold(c.sample_ns(1, PERIOD), max_age=5, u_max=1.0)
    state = {'y': 0.0, 'yd': 0.0, 'k': 0}

    def on_command(raw: bytes) -> None:
        after, until = hold.window()
        got = guard.read(raw, c.COMMAND_NAMES, ('effort',), report_ns=max(until, 0), after_ns=after, until_ns=until)
        if got is not None:
            ns, ((u,),) = got
            hold.take(ns, u)

    cmd_sub = node.create_subscription(JointState, c.endpoint(c.COMMAND), on_command, qos, raw=True)
    heard: set[str] = set()
    node.create_subscription(String, c.endpoint(c.READY), lambda m: heard.add(c.ready_role(m.data)), c.ready_qos())
    encode = Signer(key).joint_state

    deadline = time.monotonic() + 120
    # The README's handshake: the loop's three announcements, then the encoders read by
    # each of the loop's nodes by name (any other reader does not count) and the
    # controller's commands seen.
    loop = {c.NODE_NAMES[r] for r in (c.ESTIMATOR, c.CONTROLLER, c.RECORDER)}
    topic = enc_pub.topic_name

    def readers() -> set[str]:
        return {i.node_name for i in node.get_subscriptions_info_by_topic(topic)}

    while not (heard >= {c.ESTIMATOR, c.CONTROLLER, c.RECORDER} and readers() >= loop
               and cmd_sub.get_publisher_count() >= 1):
        if time.monotonic() > deadline:
            print('rig: the loop never announced itself', file=sys.stderr)
            return 1
        rclpy.spin_once(node, timeout_sec=0.05)
    start = time.monotonic()
    while state['k'] < samples:
        k = state['k']
        ns = c.sample_ns(k, PERIOD)
        y = state['y']
        reading = round(y / RESOLUTION) * RESOLUTION
        hold.published(ns)
        enc_pub.publish(encode(c.ENCODERS, ns, c.ENCODER_NAMES, position=(reading, reading)))
        tension = 10.0 + hold.u / 0.025 / 2
        load_pub.publish(encode(c.LOADCELLS, ns, c.LOADCELL_NAMES, effort=(20.0 - tension, tension)))
        state['k'] = k + 1
        while time.monotonic() < start + (k + 1) * PERIOD:    # commands come in meanwhile
            rclpy.spin_once(node, timeout_sec=max(0.0, start + (k + 1) * PERIOD - time.monotonic()))
        u = hold.torque().torque
        h = PERIOD / 10
        for _ in range(10):
            yd = state['yd']
            friction = COULOMB * math.copysign(1.0, yd) if yd else 0.0
            ydd = (u - K_E * state['y'] - DAMPING * yd - friction) / M
            state['y'] += h * yd
            state['yd'] += h * ydd
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
