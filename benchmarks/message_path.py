"""What one message costs the loop's Python, per step of its path, warm and cold.

    .venv/bin/python benchmarks/message_path.py [--count N]

For an estimate (the largest loop JointState a node both reads and writes): encoding
the general way (``cdr.encode_joint_state``) and through its shape
(``cdr.JointStateShape``, what the nodes use), signing and checking its tag
(``trust.Tag``), and reading it the general way (``decode_joint_state`` +
``contract.fields``) and through the shape. Each is timed warm (``timeit``, the same
call over and over) and cold: with 8 MiB of memory walked before every call, as the
middleware does between two callbacks of a node, so the call finds neither its code nor
its data in the caches. Microseconds per call, medians of 5. A measurement, not a test.
"""

from __future__ import annotations

import argparse
import statistics
import time
import timeit

import numpy as np

from tsm_msgs_py import contract as c
from tsm_msgs_py.cdr import JointStateShape, decode_joint_state, encode_joint_state
from tsm_msgs_py.trust import TAG_LEN, Tag

FIELDS = ('position', 'velocity', 'effort')


def cases() -> dict[str, object]:
    names = c.ESTIMATE_NAMES
    values = ((0.1, 0.2), (0.3, 0.4), (0.5, 0.6))
    shape = JointStateShape(names, 2, 2, 2, frame_id_len=TAG_LEN)
    tag = Tag(bytes(range(32)), c.ESTIMATE)
    raw = shape.encode(123_456_789, *values)
    signed = tag.sign(raw)

    def general_read():
        msg = decode_joint_state(signed)
        return msg.stamp_ns, [c.fields(msg, names, f) for f in FIELDS]

    assert general_read() == shape.read(signed)
    return {
        'encode, general': lambda: encode_joint_state(123_456_789, names, position=values[0],
                                                      velocity=values[1], effort=values[2]),
        'encode, shape': lambda: shape.encode(123_456_789, *values),
        'sign': lambda: tag.sign(raw),
        'check the tag': lambda: tag.verify(signed),
        'read, general': general_read,
        'read, shape': lambda: shape.read(signed),
    }


def cold(fn, count: int, thrash: np.ndarray) -> float:
    """Mean microseconds of ``fn`` with ``thrash`` walked before each call."""
    spent = 0.0
    for _ in range(count):
        thrash += 1                         # every cache line written: caches hold this, not fn's
        t0 = time.perf_counter()
        fn()
        spent += time.perf_counter() - t0
    return spent / count * 1e6


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--count', type=int, default=2000)
    args = ap.parse_args()
    thrash = np.zeros(1 << 20)              # 8 MiB, past this machine's L2 and most of its L3
    print(f'{"us per call":18s} {"warm":>7s} {"cold":>7s}')
    for name, fn in cases().items():
        warm = statistics.median(timeit.repeat(fn, number=args.count * 10, repeat=5)) / (args.count * 10) * 1e6
        chill = statistics.median(cold(fn, args.count, thrash) for _ in range(5))
        print(f'{name:18s} {warm:7.2f} {chill:7.2f}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
