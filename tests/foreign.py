"""A foreign publisher on a run's loop topics (a test helper): well-formed messages that
would drive the joint if a node believed them.

    python foreign.py MODE SECONDS   (ROS_DOMAIN_ID etc. from the environment)

MODE ``echo``: for every encoder sample it hears, a command of 0.777 N·m, an estimate
and an encoder reading with that sample's stamp (the stamps a node expects).
MODE ``future``: every 10 ms, one message stamped 900 s and up on /tsm/command,
/tsm/encoders, /tsm/estimate, /tsm/reference and /tsm/truth, and /clock and
/tsm/recorder/progress at that time (Clocks are never signed).
MODE ``near-clock``: for every encoder sample it hears, a /clock six periods ahead of it.
MODE ``clock``: that, and a /clock stream from 900 s up at 20 Hz beside it.
MODE ``flood-encoders``: bytes that are no JointState on /tsm/encoders, as fast as it can.
MODE ``flood-ready``: words never heard before on /tsm/ready, as fast as it can.
With TSM_FOREIGN_KEY set, messages are signed with it (an own node gone wrong);
without, unsigned (any other process). Runs SECONDS after the run starts, then prints
the number of messages sent.
"""

import os
import sys
import time

import rclpy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState

from tsm_msgs_py import contract as c, trust
from tsm_msgs_py.cdr import encode_joint_state

TOPICS = (c.COMMAND, c.ENCODERS, c.ESTIMATE, c.REFERENCE, c.TRUTH)


def main() -> int:
    mode, seconds = sys.argv[1], float(sys.argv[2])
    key = bytes.fromhex(os.environ['TSM_FOREIGN_KEY']) if os.environ.get('TSM_FOREIGN_KEY') else None
    rclpy.init()
    node = rclpy.create_node('tsm_foreign')
    qos = c.qos_profile()
    pubs = {t: node.create_publisher(JointState, t, qos) for t in TOPICS}
    clocks = {t: node.create_publisher(Clock, t, qos) for t in (c.CLOCK, c.RECORDER_PROGRESS)}
    from std_msgs.msg import String
    ready = node.create_publisher(String, c.READY, c.ready_qos())
    sent = 0

    def send(topic: str, ns: int, **fields) -> None:
        nonlocal sent
        raw = encode_joint_state(ns, c.NAMES[topic], **fields)
        pubs[topic].publish(raw if key is None else trust.sign(key, topic, raw))
        sent += 1

    def values(topic: str, v: float) -> dict:
        n = len(c.NAMES[topic])
        return {'position': [v] * n, 'velocity': [v] * n, 'effort': [v] * n}

    echoed = [-1]

    def on_encoders(raw: bytes) -> None:
        from tsm_msgs_py.cdr import stamp_ns
        nonlocal sent
        ns = stamp_ns(raw)
        if ns <= echoed[0]:
            return        # our own echo comes back too: one answer a sample, not a flood
        echoed[0] = ns
        if mode.endswith('clock'):
            if started_at and time.monotonic() < end_at[0]:
                clocks[c.CLOCK].publish(c.clock(ns + 6 * 10_000_000))
                sent += 1
            return
        send(c.COMMAND, ns, effort=[0.777])
        send(c.ESTIMATE, ns, **values(c.ESTIMATE, 0.3))
        send(c.ENCODERS, ns, position=[0.5, 0.5])

    started_at: list[float] = []
    end_at = [0.0]
    if mode in ('echo', 'clock', 'near-clock'):
        node.create_subscription(JointState, c.ENCODERS, on_encoders, qos, raw=True)
    started = []
    node.create_subscription(Clock, c.CLOCK, started.append, qos)
    deadline = time.monotonic() + 120
    # Start once the loop runs: lockstep has /clock, realtime only samples.
    node.create_subscription(JointState, c.LOADCELLS, lambda m: started.append(m), qos, raw=True)
    # Every node that reads a topic (and the recorder) must hear us, or the test says nothing.
    readers = {t: c.subscribers_of(t, c.ROLES) for t in TOPICS}
    if mode in ('echo', 'clock', 'near-clock'):
        readers[c.ENCODERS] += 1      # our own subscription matches our publisher too
    while not started or any(pubs[t].get_subscription_count() < n for t, n in readers.items()):
        if time.monotonic() > deadline:
            counts = {t: p.get_subscription_count() for t, p in pubs.items()}
            print(f'the run never started, or not every reader matched: {counts}', file=sys.stderr)
            return 3
        rclpy.spin_once(node, timeout_sec=0.05)
    end = end_at[0] = time.monotonic() + seconds
    started_at.append(time.monotonic())
    k, next_far = 0, time.monotonic()
    while time.monotonic() < end:
        if mode == 'flood-encoders':
            for _ in range(100):
                pubs[c.ENCODERS].publish(b'\x00\x01\x00\x00' + os.urandom(60))
            sent += 100
            rclpy.spin_once(node, timeout_sec=0)
        elif mode == 'flood-ready':
            for _ in range(100):
                ready.publish(String(data=f'estimator-{sent}'))
                sent += 1
            rclpy.spin_once(node, timeout_sec=0)
        elif mode == 'clock':     # the far stream every 50 ms; the near clocks as samples come
            now = time.monotonic()
            if now >= next_far:
                clocks[c.CLOCK].publish(c.clock(900 * 10**9 + k * 50_000_000))
                sent += 1
                k += 1
                next_far += 0.05
            rclpy.spin_once(node, timeout_sec=max(0.0, min(0.005, next_far - now)))
        elif mode == 'future':
            ns = 900 * 10**9 + k * 10_000_000
            send(c.COMMAND, ns, effort=[0.5])
            for topic in TOPICS[1:]:
                send(topic, ns, **values(topic, 0.5))
            for pub in clocks.values():
                pub.publish(c.clock(ns))
                sent += 1
            k += 1
            time.sleep(0.01)     # about the sample rate: a node gone wrong, not a flood
            rclpy.spin_once(node, timeout_sec=0)
        else:
            rclpy.spin_once(node, timeout_sec=0.05)
    print(sent, flush=True)
    node.destroy_node()
    rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
