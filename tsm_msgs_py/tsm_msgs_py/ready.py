"""The start-up handshake on tsm/ready and the end-of-run word. Needs rclpy."""

from __future__ import annotations

import time
from typing import Any, Callable

from rclpy.node import Node
from std_msgs.msg import String

from tsm_msgs_py import contract, trust
from tsm_msgs_py.guard import run_key
from tsm_msgs_py.node_params import Peers

_EVENTS = frozenset(t.name for t in contract.EVENT_TOPICS)


class ReadyGate:
    """Announce this node on /tsm/ready once its own publishers and subscriptions are wired.

    Polls on a steady wall-clock timer (a sim-time timer would wait for /clock, which
    only starts once everyone is ready). ``on_all_ready`` runs once every peer announced.

    In a signed run each word carries the run's tag (trust.tagged_text): only a peer of
    this run can announce itself or end the run. Nothing else heard is kept (a count of
    refused words). A node stops listening once it has started, so a flood of words
    costs it nothing while the run goes on: for good if it needs no more words (no
    ``on_run_end``); until :meth:`sample_seen` reports a sample within STAMP_LEAD
    periods of the run's last (``final_stamp_ns``, :class:`RunEndParams`) if it waits
    for the plant's end-of-run word. Without a final stamp (a node started by hand) it
    listens throughout.
    """

    def __init__(self, node: Node, role: str, peers: Peers,
                 on_all_ready: Callable[[], None] | None = None,
                 on_run_end: Callable[[], None] | None = None, *,
                 final_stamp_ns: int = 0, period_ns: int = 0) -> None:
        self.node, self.role, self.peers = node, role, peers
        qos = self._qos = contract.ready_qos()
        self._pub = node.create_publisher(String, contract.endpoint(contract.READY), qos)
        self.heard: set[str] = set()      # peer roles, never more
        self.refused = 0                  # words that are no peer's announcement of this run
        # Listen again from this stamp on (the end-of-run word is transient local: heard
        # even when it was sent before); None: listen throughout.
        self._resume_ns = (max(0, final_stamp_ns - contract.STAMP_LEAD * period_ns)
                           if final_stamp_ns and on_run_end is not None else None)
        self._sub = self._subscribe()
        self._on_run_end = on_run_end
        key = run_key()
        self._finished_word = trust.tagged_text(key, contract.READY, contract.RUN_FINISHED)
        self._words = {trust.tagged_text(key, contract.READY, r): r for r in peers.roles}
        self._own_word = trust.tagged_text(key, contract.READY, role)
        from rclpy.serialization import serialize_message
        self._raw = {serialize_message(String(data=w)): w for w in (*self._words, self._finished_word)}
        self._sizes = {len(r) + pad for r in self._raw for pad in range(4)}   # another writer may pad
        self.announced = False
        self.publishers: dict[str, Any] = {}
        self.subscriptions: dict[str, Any] = {}
        self._on_all_ready = on_all_ready
        self._last_log = time.monotonic()
        from rclpy.clock import Clock, ClockType
        self._timer = node.create_timer(0.02, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    WAIT_LOG_EVERY = 5.0     # seconds between "waiting for" lines

    def _subscribe(self):
        # Raw: a word is compared as the bytes it arrives in (no message built per word).
        return self.node.create_subscription(String, contract.endpoint(contract.READY), self._heard_raw,
                                             self._qos, raw=True)

    def sample_seen(self, stamp_ns: int) -> None:
        """A sample of the run came (stamp): near the run's end, listen for its end-of-run word."""
        if self._resume_ns is not None and stamp_ns >= self._resume_ns:
            self._resume_ns = None       # from here on listen, whatever came first
            if self._sub is None:
                self._sub = self._subscribe()

    def _heard_raw(self, raw: bytes) -> None:
        word = self._raw.get(raw)
        if word is not None:
            self._take(word)
        elif len(raw) in self._sizes:      # the bytes of another serializer: read them
            from rclpy.serialization import deserialize_message
            try:
                word = deserialize_message(raw, String).data
            except Exception:
                self._refuse()
                return
            self._take(word)
        else:
            self._refuse()

    def _refuse(self) -> None:
        self.refused += 1
        if self.refused == 1:
            self.node.get_logger().warning(f'refused a word on {contract.READY} that is no peer of '
                                           "this run's; further ones are counted")

    def _take(self, word: str) -> None:
        """Act on one word heard: a peer's announcement, the plant's end of the run, or nothing."""
        role = self._words.get(word)
        if role is not None:
            self.heard.add(role)
        # In a signed run only the run's plant can end it (the word carries its tag).
        elif word == self._finished_word:
            if self._on_run_end is not None:
                self.node.get_logger().info('the plant finished the run: exiting')
                self._on_run_end()
        else:
            self._refuse()

    def _stop_listening(self) -> None:
        if (self._on_run_end is None or self._resume_ns is not None) and self._sub is not None:
            self.node.destroy_subscription(self._sub)
            self._sub = None

    def run_finished(self) -> None:
        """Tell the graph the run is over (the plant, after its last sample)."""
        self._pub.publish(String(data=self._finished_word))

    def _tick(self) -> None:
        if self.poll():
            self._timer.cancel()
            self._stop_listening()
            if self._on_all_ready is not None:
                self._on_all_ready()
            return
        now = time.monotonic()
        if now - self._last_log >= self.WAIT_LOG_EVERY:
            self._last_log = now
            self.node.get_logger().info(f'waiting for {self.missing()}')
        if self.announced and self._on_all_ready is None:
            self._timer.cancel()
            self._stop_listening()

    def missing(self) -> str:
        """Whom this node still waits for, in words."""
        short = None if self.announced else self.shortfall()
        if short is not None:
            return short
        absent = [r for r in self.peers.roles if r not in self.heard]
        return 'peers ' + ', '.join(absent) + ' to announce themselves on ' + contract.READY

    def shortfall(self) -> str | None:
        """The first endpoint not yet wired to its peers, in words; None when all are."""
        roles = self.peers.roles
        # An event topic's subscriber (the recorder) waits for every publisher, so a safety
        # event in the first sample is recorded; its publishers do not wait for the
        # subscriber, which may be recording other topics only.
        for topic, pub in self.publishers.items():
            want = contract.subscribers_of(topic, roles)
            if topic not in _EVENTS and pub.get_subscription_count() < want:
                readers = ', '.join(r for r in roles if topic in contract.SUBSCRIBES[r])
                return f'{readers} to read {pub.topic_name} ({pub.get_subscription_count()} of {want} there)'
        for topic, sub in self.subscriptions.items():
            if sub.get_publisher_count() < contract.publishers_of(topic, roles):
                writers = ', '.join(r for r in roles if topic in contract.PUBLISHES[r])
                return f'{writers} to publish {sub.topic_name}'
        return None

    def wired(self) -> bool:
        return self.shortfall() is None

    def poll(self) -> bool:
        """Announce when wired; True once every peer has announced too."""
        if not self.announced and self.wired():
            self._pub.publish(String(data=self._own_word))
            self.announced = True
        return self.announced and self.heard >= set(self.peers.roles)

