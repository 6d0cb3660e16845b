"""Stamp windows: which sample times a node downstream of the plant can expect.

Pure Python (no rclpy): the loop's nodes and any driver use them.
"""

from __future__ import annotations

import math
import time

from tsm_msgs_py import contract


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


class PlausibleClock:
    """A node's /clock without the jumps no plant makes.

    /clock carries no tag (a Clock has no header), and the plant steps one period at a
    time: a value more than contract.STAMP_LEAD periods past the last plausible one is
    ignored, unless it is a real jump (:class:`JumpFollower`). Sim time starts at 0.
    """

    def __init__(self, period_ns: int) -> None:
        self.ns = 0
        self._lead = contract.STAMP_LEAD * period_ns
        self._follow = JumpFollower(period_ns)

    def update(self, now_ns: int) -> bool:
        """Take ``now_ns`` (the node clock's time) if plausible; whether it was."""
        if now_ns > self.ns + self._lead and not self._follow.beyond(now_ns):
            return False
        self._follow.accepted()
        self.ns = max(self.ns, now_ns)
        return True


def wall_extrapolated(last_ns: int | None, last_wall: float, now: float) -> int:
    """The sim time now, as a node without /clock can be sure of it: its last accepted
    stamp plus the wall time since (sim time runs no slower than that); 0 before any."""
    return 0 if last_ns is None else last_ns + int((now - last_wall) * 1e9)


def stamp_horizon(last_ns: int | None, clock_ns: int, period_ns: int) -> int:
    """The latest input stamp a node downstream of the plant can expect now.

    Samples are stamped k·T and come one a period: none can be more than
    contract.STAMP_LEAD periods past the newest sim time the node knows (its /clock in
    lockstep, its last accepted input). Realtime nodes have no /clock; for them the
    newest is the last accepted stamp advanced by the wall time since (``clock_ns``).
    """
    known = max(clock_ns, -1 if last_ns is None else last_ns)
    return max(known, 0) + contract.STAMP_LEAD * period_ns

