"""Offline simulator speed: 20 s of the `experiment` scenario, as a real-time factor.

    .venv/bin/python benchmarks/sim_speed.py [--repeats N]

Goal: at least 100x real time. Prints one line per scenario and exits 0; this is a
measurement, not a test.
"""

from __future__ import annotations

import argparse
import statistics
import time

from tsm_tools.scenarios import load
from tsm_tools.simulator import simulate


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument('--repeats', type=int, default=5)
    ap.add_argument('--duration', type=float, default=20.0)
    args = ap.parse_args()
    for name in ('experiment', 'experiment-varied', 'no-compensation', 'sim-1'):
        scenario = load(name)
        times = []
        for _ in range(args.repeats):
            t0 = time.perf_counter()
            simulate(scenario, duration=args.duration)
            times.append(time.perf_counter() - t0)
        best, med = min(times), statistics.median(times)
        goal = '  (goal >= 100x)' if name == 'experiment' else ''
        print(f'{name:18s} {args.duration:g} s simulated: best {best * 1e3:7.1f} ms, median {med * 1e3:7.1f} ms'
              f' -> {args.duration / med:6.0f}x real time (median){goal}')
    return 0


if __name__ == '__main__':
    raise SystemExit(main())
