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
PATIENCE = 5.0                # [s], for a patient driver (drive)
RESOLUTION = 2 * math.pi / (4 * 3600)         # the encoders' quadrature counts
M, DAMPING, K_E, COULOMB = 0.0349, 0.0105, 0.4185, 0.004


def main() -> int:
    namespace, samples = sys.argv[1], int(sys.argv[2])
    state = {'y': 0.0, 'yd': 0.0}
    torque = {'u': 0.0}

    def measure() -> tuple[tuple[float, float], tuple[float, float]]:
        reading = round(state['y'] / RESOLUTION) * RESOLUTION
        tension = 10.0 + torque['u'] / 0.025 / 2
        return (reading, reading), (20.0 - tension, tension)

    def step(u: float) -> None:
        h = PERIOD / 10
        for _ in range(10):
            yd = state['yd']
            friction = COULOMB * math.copysign(1.0, yd) if yd else 0.0
            ydd = (u - K_E * state['y'] - DAMPING * yd - friction) / M
            state['y'] += h * yd
            state['yd'] += h * ydd
        torque['u'] = u

    return drive(namespace, samples, measure, step)


def drive(namespace: str, samples: int, measure, step, joint_encoder: str = c.CONTROL,
          patient: bool = False) -> int:
    """The driver: the README's handshake, then each period sample k's ``measure()``
    ((actuator, joint) readings [rad], (T_1, T_2) [N]) published, the commands taken in
    until the next tick, and ``step(u)`` with the newest one held. ``joint_encoder``
    ``evaluation``: the joint's reading on tsm/joint_tracker, tsm/encoders the actuator's.
    ``patient``: past the tick, wait (up to PATIENCE) for the command answering sample k
    before stepping, and count the next period from then: a simulated rig may pause, so
    that what it records does not depend on how loaded the machine is (a real rig cannot)."""
    evaluation = joint_encoder == c.EVALUATION
    key = trust.load_key()
    rclpy.init()
    node = rclpy.create_node('rig_driver', namespace=namespace)
    qos = c.qos_profile()
    enc_pub = node.create_publisher(JointState, c.endpoint(c.ENCODERS), qos)
    load_pub = node.create_publisher(JointState, c.endpoint(c.LOADCELLS), qos)
    tracker_pub = node.create_publisher(JointState, c.endpoint(c.TRACKER), qos) if evaluation else None
    diag = node.create_publisher(c.message_class(c.DIAGNOSTIC_TYPE), c.endpoint(c.DIAGNOSTICS), qos)
    guard = InputGuard(node, 'command', c.COMMAND, EventLog(node, diag), key)
    hold = CommandHold(c.sample_ns(1, PERIOD), max_age=5, u_max=1.0)
    state = {'k': 0}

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
    # With the joint encoder for evaluation: its tracker read by the recorder, and the
    # loadcells by the estimator (an observer may read them) and the recorder.
    wanted = {enc_pub.topic_name: {c.NODE_NAMES[r] for r in (c.ESTIMATOR, c.CONTROLLER, c.RECORDER)}}
    if tracker_pub is not None:
        wanted[tracker_pub.topic_name] = {c.NODE_NAMES[c.RECORDER]}
        wanted[load_pub.topic_name] = {c.NODE_NAMES[r] for r in (c.ESTIMATOR, c.RECORDER)}

    def wired() -> bool:
        return all({i.node_name for i in node.get_subscriptions_info_by_topic(topic)} >= names
                   for topic, names in wanted.items())

    while not (heard >= {c.ESTIMATOR, c.CONTROLLER, c.RECORDER} and wired()
               and cmd_sub.get_publisher_count() >= 1):
        if time.monotonic() > deadline:
            print('rig: the loop never announced itself', file=sys.stderr)
            return 1
        rclpy.spin_once(node, timeout_sec=0.05)
    tick = time.monotonic()
    while state['k'] < samples:
        k = state['k']
        ns = c.sample_ns(k, PERIOD)
        readings, tensions = measure()
        hold.published(ns)
        if tracker_pub is not None:
            enc_pub.publish(encode(c.ENCODERS, ns, c.PROXIMAL_ENCODER_NAMES, position=readings[:1]))
            tracker_pub.publish(encode(c.TRACKER, ns, c.TRACKER_NAMES, position=readings[1:]))
        else:
            enc_pub.publish(encode(c.ENCODERS, ns, c.ENCODER_NAMES, position=readings))
        load_pub.publish(encode(c.LOADCELLS, ns, c.LOADCELL_NAMES, effort=tensions))
        state['k'] = k + 1
        tick += PERIOD
        while time.monotonic() < tick:    # commands come in meanwhile
            rclpy.spin_once(node, timeout_sec=max(0.0, tick - time.monotonic()))
        if patient and hold.ns != ns:
            until = time.monotonic() + PATIENCE
            while hold.ns != ns and time.monotonic() < until:
                rclpy.spin_once(node, timeout_sec=0.01)
            tick = max(tick, time.monotonic())
        step(hold.torque().torque)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
