"""What a node reports on /diagnostics: events as they happen (EventLog), and a periodic
status in the diagnostic_updater style (StatusUpdater).

Both go through one EventLog, so a node's /diagnostics messages are stamped in order
(never before the previous one), with the node's own time.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

from tsm_msgs_py import contract

if TYPE_CHECKING:
    from rclpy.node import Node

# A task's status: level (contract.OK/WARN/ERROR), message, values.
Status = tuple[int, str, dict[str, Any]]
STATUS_PERIOD = 1.0      # seconds of wall time between status updates (diagnostic_updater's default)


class EventLog:
    """A node's /diagnostics events, stamped in order (never before the previous one)."""

    def __init__(self, node: Node, publisher: Any) -> None:
        self.node, self._pub = node, publisher
        self.last_ns = 0

    def report(self, stamp_ns: int, level: int, message: str, values: dict) -> None:
        self.last_ns = max(int(stamp_ns), self.last_ns)
        self._pub.publish(contract.diagnostic(self.last_ns, self.node.get_name(), level, message, values))

    def status(self, stamp_ns: int, statuses: list[tuple[str, int, str, dict]]) -> None:
        """Publish one DiagnosticArray of several named statuses."""
        self.last_ns = max(int(stamp_ns), self.last_ns)
        self._pub.publish(contract.diagnostic_array(self.last_ns, statuses))


class StatusUpdater:
    """The node's periodic status, as diagnostic_updater publishes it: every
    ``period`` seconds of wall time (whatever the time mode; a sim-time timer would stop
    with /clock) one DiagnosticArray with a status per task, named ``<node>: <task>``,
    stamped with ``now_ns()`` (the node's own time) and in order with its events."""

    def __init__(self, node: Node, events: EventLog, now_ns: Callable[[], int],
                 period: float = STATUS_PERIOD) -> None:
        from rclpy.clock import Clock, ClockType
        self.node, self.events, self.now_ns = node, events, now_ns
        self.tasks: list[tuple[str, Callable[[], Status]]] = []
        self.timer = node.create_timer(period, self.update, clock=Clock(clock_type=ClockType.STEADY_TIME))

    def add(self, task: str, check: Callable[[], Status]) -> None:
        self.tasks.append((task, check))

    def update(self) -> None:
        name = self.node.get_name()
        self.events.status(self.now_ns(), [(f'{name}: {task}', *check()) for task, check in self.tasks])
