"""The topic contract's own traffic, with no computation: the graph's limit on this machine.

    .venv/bin/python benchmarks/skeleton.py [--steps N] [--work-us ROLE=US ...] [--signed]

Four processes carry exactly the messages of a lockstep graph step, with the nodes'
topics, QoS, layouts, executors and message path (raw subscriptions, the nodes' writers),
and do nothing else: the plant role publishes /clock then encoders, loadcells, truth
and plant state, and waits for the command; the estimator role (on ``use_sim_time``)
answers each encoder message with an estimate; the controller role (on
``use_sim_time``) answers each estimate with a command, a reference and a controller
state; the recorder role takes every message of the nine sample topics at nice 10 on
the recorder's executor and drops it. No integration, estimation, control, checks or
bag writing. Prints steps per second; the distance between this and benchmarks/ring.py
is the contract's share of the graph's cost, the distance between this and the graph
is the nodes' share. ``--work-us plant=60`` adds that many microseconds of busy work
to each message a role handles (e.g. the measured cost of the plant's integration, or
of the recorder's bag write), to see what the essential computation costs on top.
``--signed``: every JointState signed and every one received checked, with a key, as in
a run of tsm-launch (tsm_msgs_py.trust): what the trust model costs the traffic alone.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent))

from ring import run_on_private_domain  # noqa: E402

ROLES = ('recorder', 'controller', 'estimator', 'plant')   # start order: the plant last
STATE_NAMES = ('theta_hat_1', 'theta_hat_2', 'theta_hat_3', 'm_hat', 'D_hat', 'z_1', 'z_2', 'alpha')


def busy(us: float):
    """A function that spins for ``us`` microseconds (no-op at 0)."""
    def work() -> None:
        end = time.perf_counter() + us * 1e-6
        while time.perf_counter() < end:
            pass
    return work if us > 0 else (lambda: None)


def role_main(role: str, steps: int, work_us: float = 0.0, signed: bool = False) -> None:
    import rclpy
    from rclpy.parameter import Parameter

    from tsm_msgs_py import contract as c
    from tsm_msgs_py.cdr import encode_clock, stamp_ns
    from tsm_msgs_py.executors import make_executor
    from tsm_msgs_py.guard import Signer
    from tsm_msgs_py.trust import Tag

    key = bytes(range(32)) if signed else None     # as a run's key: every JointState signed and checked
    writer = Signer(key).writer

    rclpy.init()
    sim_time = [Parameter('use_sim_time', value=True)] if role in ('estimator', 'controller') else []
    node = rclpy.create_node(f'skeleton_{role}', parameter_overrides=sim_time)
    qos = c.qos_profile()

    def pub(topic: str, type_name: str = c.JOINT_STATE):
        return node.create_publisher(c.message_class(type_name), topic, qos)

    def sub(topic: str, callback, type_name: str = c.JOINT_STATE):
        if key is not None and type_name == c.JOINT_STATE:
            inner, verify = callback, Tag(key, topic).verify

            def callback(raw: bytes) -> None:
                if verify(raw):
                    inner(raw)
        return node.create_subscription(c.message_class(type_name), topic, callback, qos, raw=True)

    state = {'k': 0, 't0': 0.0, 'done': False, 'taken': 0}
    work = busy(work_us)
    if role == 'estimator':
        estimate = pub(c.ESTIMATE)
        write_estimate = writer(c.ESTIMATE, c.ESTIMATE_NAMES, position=True, velocity=True, effort=True)

        def on_encoders(raw: bytes) -> None:
            work()
            estimate.publish(write_estimate(stamp_ns(raw), (0.1, 0.2), (0.3, 0.4), (0.5, 0.6)))
        sub(c.ENCODERS, on_encoders)
    elif role == 'controller':
        command, reference, ctrl = pub(c.COMMAND), pub(c.REFERENCE), pub(c.CONTROLLER_STATE)
        write_command = writer(c.COMMAND, c.COMMAND_NAMES, effort=True)
        write_reference = writer(c.REFERENCE, c.REFERENCE_NAMES, position=True, velocity=True, effort=True)
        write_state = writer(c.CONTROLLER_STATE, STATE_NAMES, position=True)

        def on_estimate(raw: bytes) -> None:
            ns = stamp_ns(raw)
            work()
            command.publish(write_command(ns, effort=(0.01,)))
            reference.publish(write_reference(ns, (0.1,), (0.2,), (0.3,)))
            ctrl.publish(write_state(ns, tuple(float(i) for i in range(8))))
        sub(c.ESTIMATE, on_estimate)
    elif role == 'recorder':
        def take(_raw: bytes) -> None:
            state['taken'] += 1
            work()
        for topic in c.TOPICS:
            sub(topic.name, take, topic.type)
    else:
        pubs = {c.CLOCK: pub(c.CLOCK, c.CLOCK_TYPE)}
        pubs.update((t, pub(t)) for t in (c.ENCODERS, c.LOADCELLS, c.TRUTH, c.PLANT_STATE))
        w_enc = writer(c.ENCODERS, c.ENCODER_NAMES, position=True)
        w_load = writer(c.LOADCELLS, c.LOADCELL_NAMES, effort=True)
        w_truth = writer(c.TRUTH, c.TRUTH_NAMES, position=True, velocity=True, effort=True)
        w_state = writer(c.PLANT_STATE, c.PLANT_STATE_NAMES, position=True)
        plant_state = tuple(float(i) for i in range(len(c.PLANT_STATE_NAMES)))

        def send(k: int) -> None:
            ns = k * 10_000_000
            pubs[c.CLOCK].publish(encode_clock(ns))
            pubs[c.ENCODERS].publish(w_enc(ns, position=(0.1, 0.2)))
            pubs[c.LOADCELLS].publish(w_load(ns, effort=(10.0, 11.0)))
            pubs[c.TRUTH].publish(w_truth(ns, (0.1, 0.2), (0.3, 0.4), (0.5, 0.6)))
            pubs[c.PLANT_STATE].publish(w_state(ns, plant_state))

        def on_command(raw: bytes) -> None:
            state['k'] += 1
            if state['k'] >= steps:
                state['done'] = True
                state['seconds'] = time.monotonic() - state['t0']
                return
            work()
            send(state['k'])
        command_sub = sub(c.COMMAND, on_command)
    ex = make_executor('draining' if role == 'recorder' else 'events')
    ex.add_node(node)
    if role != 'plant':
        if role == 'recorder':
            os.setpriority(os.PRIO_PROCESS, 0, 10)
        try:
            while rclpy.ok():
                ex.spin_once(timeout_sec=0.1)
        except Exception:
            pass
        return
    # Wait for every reader of every topic, as the nodes' ready handshake does.
    want = {c.CLOCK: 3, c.ENCODERS: 2, c.LOADCELLS: 1, c.TRUTH: 1, c.PLANT_STATE: 1}
    while not (all(pubs[t].get_subscription_count() >= n for t, n in want.items())
               and command_sub.get_publisher_count() >= 1
               and node.count_subscribers(c.COMMAND) >= 2 and node.count_subscribers(c.ESTIMATE) >= 2):
        ex.spin_once(timeout_sec=0.05)
    time.sleep(0.5)   # let the others finish matching among themselves
    state['t0'] = time.monotonic()
    send(0)
    while not state['done']:
        ex.spin_once(timeout_sec=0.1)
    print(json.dumps({'steps': steps, 'seconds': state['seconds']}), flush=True)
    node.destroy_node()
    rclpy.try_shutdown()


def run_skeleton(steps: int, work_us: dict[str, float] | None = None, signed: bool = False) -> float:
    """Steps per second of one skeleton run on a private ROS domain."""
    work_us = work_us or {}
    result = run_on_private_domain(
        [[sys.executable, __file__, '--role', role, '--steps', str(steps),
          '--work-us', f'{role}={work_us.get(role, 0.0)}', *(['--signed'] if signed else [])]
         for role in ROLES], prefix='skeleton-logs-')
    return result['steps'] / result['seconds']


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--role', choices=ROLES)
    ap.add_argument('--steps', type=int, default=2000)
    ap.add_argument('--work-us', action='append', default=[], metavar='ROLE=US',
                    help='busy microseconds per handled message for a role (repeatable)')
    ap.add_argument('--signed', action='store_true',
                    help='sign every JointState and check every one received, as a run with a key does')
    args = ap.parse_args()
    work = {}
    for item in args.work_us:
        role, sep, us = item.partition('=')
        try:
            if not sep or role not in ROLES or float(us) < 0:
                raise ValueError
            work[role] = float(us)
        except ValueError:
            ap.error(f'--work-us {item!r}: expected ROLE=US with ROLE one of {", ".join(ROLES)}, US >= 0')
    if args.role:
        role_main(args.role, args.steps, work.get(args.role, 0.0), args.signed)
        return 0
    what = ', '.join(f'{r} +{us:g} us' for r, us in work.items() if us) or 'no computation'
    what += ', signed' if args.signed else ''
    print(f'skeleton (the contract\'s traffic, {what}): {run_skeleton(args.steps, work, args.signed):.0f} steps/s')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
