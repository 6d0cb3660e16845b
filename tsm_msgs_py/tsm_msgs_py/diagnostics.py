"""What a node reports on /diagnostics."""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from tsm_msgs_py import contract

if TYPE_CHECKING:
    from rclpy.node import Node


class EventLog:
    """A node's /diagnostics events, stamped in order (never before the previous one)."""

    def __init__(self, node: Node, publisher: Any) -> None:
        self.node, self._pub = node, publisher
        self.last_ns = 0

    def report(self, stamp_ns: int, level: int, message: str, values: dict) -> None:
        self.last_ns = max(int(stamp_ns), self.last_ns)
        self._pub.publish(contract.diagnostic(self.last_ns, self.node.get_name(), level, message, values))

