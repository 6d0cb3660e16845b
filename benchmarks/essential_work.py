"""What each role must compute per message, in microseconds, measured in this process.

    .venv/bin/python benchmarks/essential_work.py [--steps N]

The numerical core and the message coding the graph cannot do without, per handled
message: the plant's sensors, truth, the four sensor encodings and one integration
period (per command); the estimator's decode and two velocity estimators (per encoder
message); the controller's decode, reference, adaptive backstepping update and the
three encodings (per estimate); the recorder's stamp read and bag write (per message).
benchmarks/skeleton.py ``--work-us`` takes these to show the graph's limit with its
essential computation and no node overhead.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from pathlib import Path

from rosbags.typesys import Stores, get_typestore

from tsm_controller.base import Feedback
from tsm_controller.config import make_controller
from tsm_controller.reference import Reference
from tsm_estimator.config import make_estimator
from tsm_msgs_py import contract as c
from tsm_msgs_py.cdr import decode_joint_state, encode_clock, encode_joint_state, stamp_ns
from tsm_plant.plant import TsmPlant
from tsm_tools.bag_writer import BagWriter
from tsm_tools.scenarios import load


def measure_work(*, steps: int = 3000, scenario: str = 'experiment') -> dict[str, float]:
    """Mean microseconds of essential work per handled message, for each role."""
    sc = load(scenario)
    plant = TsmPlant(sc.plant)
    controller, reference = make_controller(sc.controller), Reference(sc.controller.reference)
    joint_est, actuator_est = make_estimator(sc.estimator), make_estimator(sc.estimator)
    spent = dict.fromkeys(('plant', 'estimator', 'controller', 'recorder'), 0.0)
    clock = time.perf_counter
    sent: list[bytes] = []
    for k in range(steps):
        ns = c.sample_ns(k, sc.plant.period)
        t0 = clock()
        m, tr = plant.measure(), plant.truth()
        msgs = [encode_clock(ns),
                encode_joint_state(ns, c.ENCODER_NAMES, position=(m.actuator, m.joint)),
                encode_joint_state(ns, c.LOADCELL_NAMES, effort=(m.tension_1, m.tension_2)),
                encode_joint_state(ns, c.TRUTH_NAMES, position=(tr.y, tr.x), velocity=(tr.yd, tr.xd),
                                   effort=(tr.distal_torque, tr.applied_torque)),
                encode_joint_state(ns, c.PLANT_STATE_NAMES, position=(
                    tr.zeta, tr.friction, tr.environment_torque, tr.disturbance_torque, tr.scale,
                    0.0, 0.0, 0.0, 0.0, 0.0))]
        t1 = clock()
        enc = decode_joint_state(msgs[1])
        a, j = actuator_est.update(enc.position[0]), joint_est.update(enc.position[1])
        estimate = encode_joint_state(ns, c.ESTIMATE_NAMES, position=(a.position, j.position),
                                      velocity=(a.velocity, j.velocity),
                                      effort=(a.acceleration, j.acceleration))
        t2 = clock()
        est = decode_joint_state(estimate)
        ref = reference.sample(ns / 1e9)
        u = controller.update(ref, Feedback(actuator=a, joint=j))
        diag = controller.diagnostics()
        msgs += [estimate,
                 encode_joint_state(est.stamp_ns, c.COMMAND_NAMES, effort=(u,)),
                 encode_joint_state(ns, c.REFERENCE_NAMES, position=(ref.position,),
                                    velocity=(ref.velocity,), effort=(ref.acceleration,)),
                 encode_joint_state(ns, tuple(diag), position=tuple(diag.values()))]
        t3 = clock()
        plant.step(decode_joint_state(msgs[6]).effort[0])
        t4 = clock()
        spent['plant'] += (t1 - t0) + (t4 - t3)
        spent['estimator'] += t2 - t1
        spent['controller'] += t3 - t2
        sent.extend(msgs)
    order = [c.CLOCK, c.ENCODERS, c.LOADCELLS, c.TRUTH, c.PLANT_STATE, c.ESTIMATE, c.COMMAND,
             c.REFERENCE, c.CONTROLLER_STATE]
    with tempfile.TemporaryDirectory() as tmp:
        writer = BagWriter(Path(tmp) / 'bag')
        writer.open()
        typestore = get_typestore(Stores.ROS2_JAZZY)
        conns = {t.name: writer.add_connection(t.name, t.type, typestore=typestore) for t in c.TOPICS}
        t0 = clock()
        for i, raw in enumerate(sent):
            writer.write(conns[order[i % len(order)]], stamp_ns(raw), raw)
        spent['recorder'] = (clock() - t0) / len(sent) * steps
        writer.close()
    return {role: s / steps * 1e6 for role, s in spent.items()}


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--steps', type=int, default=3000)
    args = ap.parse_args()
    for role, us in measure_work(steps=args.steps).items():
        per = 'per message' if role == 'recorder' else 'per step'
        print(f'{role:10s} {us:6.1f} us {per}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
