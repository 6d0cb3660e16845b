"""Stamp windows: which sample times a node downstream of the plant can expect.

Pure Python (no rclpy): the loop's nodes and any driver use them.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass

from tsm_msgs_py import contract
from tsm_msgs_py.params import ParamGroup, spec


class JumpFollower:
    """Whether a run of times past a window is a real jump to follow (contract.STAMP_RESYNC)."""

    def __init__(self, period_ns: int) -> None:
        self._lead = contract.STAMP_LEAD * period_ns
        # A real jump is a gap longer than the lead: as long in wall time with nothing
        # accepted (a lockstep loop held up on a loaded machine is not one).
        self._quiet = self._lead / 1e9
        self._last_wall = -math.inf      # nothing accepted yet: a late start is followed too
        self._run: tuple[int, int] | None = None    # newest time past the window, run length

    def accepted(self) -> None:
        self._last_wall, self._run = time.monotonic(), None

    def beyond(self, ns: int) -> bool:
        """Count ``ns``, past the window; True when the run is to be followed from here."""
        run = self._run
        if run is not None and ns == run[0]:
            return False        # the same time read again (a clock between updates): no news
        n = run[1] + 1 if run is not None and run[0] < ns <= run[0] + self._lead else 1
        self._run = (ns, n)
        return n >= contract.STAMP_RESYNC and time.monotonic() - self._last_wall >= self._quiet


def wall_extrapolated(last_ns: int | None, last_wall: float, now: float) -> int:
    """The sim time now, as a node can be sure of it without the plant's samples: its last accepted
    stamp plus the wall time since (sim time runs no slower than that); 0 before any."""
    return 0 if last_ns is None else last_ns + int((now - last_wall) * 1e9)


def stamp_horizon(last_ns: int | None, clock_ns: int, period_ns: int) -> int:
    """The latest input stamp a node downstream of the plant can expect now.

    Samples are stamped k·T and come one a period: none can be more than
    contract.STAMP_LEAD periods past the newest sim time the node knows (``clock_ns``:
    the plant's newest signed sample in lockstep, or the last accepted stamp advanced by
    the wall time since).
    """
    known = max(clock_ns, -1 if last_ns is None else last_ns)
    return max(known, 0) + contract.STAMP_LEAD * period_ns



@dataclass(frozen=True)
class RunEndParams(ParamGroup):
    """The run's last sample, for the nodes that end with the plant's end-of-run word
    (estimator, controller): they listen for it only near that stamp (ready.ReadyGate)."""

    final_stamp_ns: int = spec(0, low=0, high=2**62, read_only=True,
                               doc="the run's last sample stamp [ns]: /tsm/ready is heard from "
                                   'STAMP_LEAD periods before it on (0: not known, heard throughout)')
