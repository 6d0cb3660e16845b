"""What every TSM node shares: parameters declared from the specs, the ready handshake, main().

Needs rclpy (the cores never import this module).
"""

from __future__ import annotations

import dataclasses
import math
import os
import signal
import sys
import time
from typing import Any, Callable, Sequence, TypeVar

import rclpy
from rcl_interfaces.msg import (
    FloatingPointRange, IntegerRange, ParameterDescriptor, SetParametersResult)
from rclpy.duration import Duration
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, QoSProfile, ReliabilityPolicy
from rclpy.signals import SignalHandlerOptions
from std_msgs.msg import String

from tsm_msgs_py import contract, trust
from tsm_msgs_py.cdr import CdrError, decode_joint_state, encode_joint_state
from tsm_msgs_py.params import (
    ParameterError, build, check_value, describe_field, iter_specs, to_flat)

G = TypeVar('G')


def _descriptor(name: str, f: dataclasses.Field, read_only: bool = False) -> ParameterDescriptor:
    fixed = '; read-only once the node runs' if read_only else ''
    d = ParameterDescriptor(name=name, description=f"{f.metadata['doc']} (valid: {describe_field(f)}{fixed})",
                            dynamic_typing=True, read_only=read_only)
    rng = f.metadata['range']
    if isinstance(f.default, bool) or isinstance(f.default, str):
        return d
    lo = -math.inf if rng.low is None else rng.low
    hi = math.inf if rng.high is None else rng.high
    if isinstance(f.default, int):
        big = 2**62
        d.integer_range = [IntegerRange(from_value=int(max(lo, -big)), to_value=int(min(hi, big)), step=1)]
    else:
        d.floating_point_range = [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]
    return d


class ParameterGroup:
    """A spec'd parameter group declared on a node, validated at start and on every change.

    A change through ``set_parameters`` is checked by the same ranges as start-up; a
    rejected change leaves the node on its old values. Accepted changes are handed to
    ``on_change`` as the rebuilt group. Without ``on_change``, or where the spec says
    ``read_only``, parameters are read-only once the node runs.
    """

    def __init__(self, node: Node, cls: type[G], *, prefix: str = '',
                 on_change: Callable[[G], None] | None = None) -> None:
        self.node, self.cls, self.prefix = node, cls, prefix
        self.specs = {prefix + name: (name, f) for name, f in iter_specs(cls)}
        defaults = to_flat(cls())
        values: dict[str, Any] = {}
        overrides = getattr(node, '_parameter_overrides', {})
        for full, (name, f) in self.specs.items():
            try:
                ro = on_change is None or f.metadata['read_only']
                param = node.declare_parameter(full, defaults[name], _descriptor(full, f, ro))
                values[name] = param.value
            except Exception:  # rclpy refuses an override outside the descriptor's range
                raw = overrides[full].value if full in overrides else None
                check_value(full, f, raw)
                raise ParameterError(f'parameter {full} = {raw!r} is invalid: must be {describe_field(f)}')
        self.value: G = build(cls, values, prefix=prefix)
        self._on_change = on_change
        registry = node.__dict__.setdefault('tsm_parameter_specs', {})
        registry.update({full: f for full, (_, f) in self.specs.items()})
        node.add_on_set_parameters_callback(self._validate)
        node.add_post_set_parameters_callback(self._applied)

    def _merged(self, params: Sequence[Any]) -> G | None:
        mine = [p for p in params if p.name in self.specs]
        if not mine:
            return None
        values = to_flat(self.value)
        for p in mine:
            name, f = self.specs[p.name]
            if self._on_change is None or f.metadata['read_only']:
                raise ParameterError(f'parameter {p.name} is read-only once the node runs')
            values[name] = check_value(p.name, f, p.value)
        return build(self.cls, values, prefix=self.prefix)

    def _validate(self, params: Sequence[Any]) -> SetParametersResult:
        try:
            self._merged(params)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _applied(self, params: Sequence[Any]) -> None:
        new = self._merged(params)
        if new is not None:
            self.value = new
            if self._on_change is not None:
                self._on_change(new)


@dataclasses.dataclass(frozen=True)
class Peers:
    roles: tuple[str, ...]

    @classmethod
    def parse(cls, names: Sequence[str], *, name: str = 'peers') -> 'Peers':
        bad = [r for r in names if r not in contract.ROLES]
        if bad:
            raise ParameterError(f"parameter {name} = {list(names)!r} is invalid: "
                                 f"must list roles among {', '.join(contract.ROLES)}")
        return cls(tuple(names))


def declare_string_list(node: Node, name: str, default: Sequence[str], description: str) -> list[str]:
    """A read-only string-array parameter, refused in one line if it is anything else."""
    d = ParameterDescriptor(name=name, description=description, read_only=True)
    try:
        value = node.declare_parameter(name, list(default), d).value
    except Exception:
        value = None
    if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
        raise ParameterError(f'parameter {name} is invalid: must be a list of strings')
    return list(value)


def declare_peers(node: Node, default: Sequence[str]) -> Peers:
    names = declare_string_list(node, 'peers', default,
                                'roles taking part in this run: ' + ', '.join(contract.ROLES))
    return Peers.parse(names)


_EVENTS = frozenset(t.name for t in contract.EVENT_TOPICS)


class ReadyGate:
    """Announce this node on /tsm/ready once its own publishers and subscriptions are wired.

    Polls on a steady wall-clock timer (a sim-time timer would wait for /clock, which
    only starts once everyone is ready). ``on_all_ready`` runs once every peer announced.
    """

    def __init__(self, node: Node, role: str, peers: Peers,
                 on_all_ready: Callable[[], None] | None = None,
                 on_run_end: Callable[[], None] | None = None) -> None:
        self.node, self.role, self.peers = node, role, peers
        qos = QoSProfile(depth=len(contract.ROLES), reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL)
        self._pub = node.create_publisher(String, contract.endpoint(contract.READY), qos)
        self.heard: set[str] = set()
        node.create_subscription(String, contract.endpoint(contract.READY), self._heard, qos)
        self._on_run_end = on_run_end
        self._finished_word = trust.tagged_text(run_key(), contract.READY, contract.RUN_FINISHED)
        self.announced = False
        self.publishers: dict[str, Any] = {}
        self.subscriptions: dict[str, Any] = {}
        self._on_all_ready = on_all_ready
        self._last_log = time.monotonic()
        from rclpy.clock import Clock, ClockType
        self._timer = node.create_timer(0.02, self._tick, clock=Clock(clock_type=ClockType.STEADY_TIME))

    WAIT_LOG_EVERY = 5.0     # seconds between "waiting for" lines

    def _heard(self, msg: String) -> None:
        self.heard.add(msg.data)
        # In a signed run only the run's plant can end it (the word carries its tag).
        if msg.data == self._finished_word and self._on_run_end is not None:
            self.node.get_logger().info('the plant finished the run: exiting')
            self._on_run_end()

    def run_finished(self) -> None:
        """Tell the graph the run is over (the plant, after its last sample)."""
        self._pub.publish(String(data=self._finished_word))

    def _tick(self) -> None:
        if self.poll():
            self._timer.cancel()
            if self._on_all_ready is not None:
                self._on_all_ready()
            return
        now = time.monotonic()
        if now - self._last_log >= self.WAIT_LOG_EVERY:
            self._last_log = now
            self.node.get_logger().info(f'waiting for {self.missing()}')
        if self.announced and self._on_all_ready is None:
            self._timer.cancel()

    def missing(self) -> str:
        """Whom this node still waits for, in words."""
        roles = self.peers.roles
        if not self.announced:
            for topic, pub in self.publishers.items():
                want = contract.subscribers_of(topic, roles)
                if topic not in _EVENTS and pub.get_subscription_count() < want:
                    readers = ', '.join(r for r in roles if topic in contract.SUBSCRIBES[r])
                    return f'{readers} to read {pub.topic_name} ({pub.get_subscription_count()} of {want} there)'
            for topic, sub in self.subscriptions.items():
                if sub.get_publisher_count() < contract.publishers_of(topic, roles):
                    writers = ', '.join(r for r in roles if topic in contract.PUBLISHES[r])
                    return f'{writers} to publish {sub.topic_name}'
        absent = [r for r in roles if r not in self.heard]
        return 'peers ' + ', '.join(absent) + ' to announce themselves on ' + contract.READY

    def wired(self) -> bool:
        roles = self.peers.roles
        # An event topic's subscriber (the recorder) waits for every publisher, so a safety
        # event in the first sample is recorded; its publishers do not wait for the
        # subscriber, which may be recording other topics only.
        for topic, pub in self.publishers.items():
            if topic in _EVENTS:
                continue
            if pub.get_subscription_count() < contract.subscribers_of(topic, roles):
                return False
        for topic, sub in self.subscriptions.items():
            if sub.get_publisher_count() < contract.publishers_of(topic, roles):
                return False
        return True

    def poll(self) -> bool:
        """Announce when wired; True once every peer has announced too."""
        if not self.announced and self.wired():
            self._pub.publish(String(data=self.role))
            self.announced = True
        return self.announced and self.heard >= set(self.peers.roles)


def make_executor(kind: str | None = None):
    """rclpy's events executor (the default of the loop's nodes) or the SingleThreadedExecutor.

    The events executor dispatches from C++ and is about twice as fast on the lockstep
    loop (benchmarks/ring.py measures both); TSM_EXECUTOR=single selects the other one.
    ``draining`` is the recorder's :class:`DrainingExecutor` (under heavy load the
    events executor was seen to stop serving some of its nine subscriptions; a wait set
    takes whatever is there).
    """
    kind = kind or os.environ.get('TSM_EXECUTOR', 'events')
    if kind == 'single':
        return SingleThreadedExecutor()
    if kind == 'draining':
        return DrainingExecutor()
    from rclpy.experimental import EventsExecutor
    return EventsExecutor()


class DrainingExecutor:
    """An executor for a node made of many busy subscriptions that may lag (the recorder).

    rclpy's SingleThreadedExecutor spends 60-80 us of Python on every message (it
    rebuilds its wait set and wraps each callback in a task), and any executor that wakes
    once per message pays the wake-up nine times a sample. This one waits at most once
    every ``interval`` seconds, on one wait set of the node's subscriptions, timers and
    services, and takes every pending message of each ready subscription straight into
    its callback: a few messages per wake-up in lockstep, at a few microseconds each.
    Timers and services (the ready handshake, parameter services) are handed to an
    inner SingleThreadedExecutor. Messages wait in the QoS history meanwhile, so
    ``interval`` must stay far below QOS_DEPTH samples.
    """

    def __init__(self, *, interval: float = 0.005) -> None:
        self._inner: SingleThreadedExecutor | None = None
        self._node: Node | None = None
        self._interval = interval
        self._last_wait = 0.0
        self._entities: tuple = ()
        self._wait_set = None

    def add_node(self, node: Node) -> None:
        if self._node is not None:
            raise ValueError('a DrainingExecutor serves one node')
        self._inner = SingleThreadedExecutor(context=node.context)
        self._inner.add_node(node)
        self._node = node

    def _refresh(self) -> None:
        from rclpy.impl.implementation_singleton import rclpy_implementation as _rclpy
        from rclpy.subscription import Subscription
        node = self._node
        subs = tuple(node.subscriptions)
        timers = tuple(t for t in node.timers if not t.is_canceled())
        services = tuple(node.services)
        entities = (subs, timers, services)
        if entities == self._entities:
            return
        self._entities = entities
        self._wait_set = _rclpy.WaitSet(len(subs), 0, len(timers), 0, len(services), 0,
                                        node.context.handle)
        self._takers = [(s.handle.pointer, s.handle.take_message, s.msg_type, s.raw, s.callback,
                         s._callback_type is Subscription.CallbackType.WithMessageInfo) for s in subs]

    def spin_once(self, timeout_sec: float | None = None) -> None:
        pause = self._last_wait + self._interval - time.monotonic()
        if pause > 0:
            time.sleep(pause)
        self._refresh()
        subs, timers, services = self._entities
        ws = self._wait_set
        ws.clear_entities()
        for s in subs:
            ws.add_subscription(s.handle)
        for t in timers:
            ws.add_timer(t.handle)
        for v in services:
            ws.add_service(v.handle)
        ws.wait(-1 if timeout_sec is None else int(timeout_sec * 1e9))
        self._last_wait = time.monotonic()
        ready = ws.get_ready_entities('subscription')
        others = ws.get_ready_entities('timer') or ws.get_ready_entities('service')
        for pointer, take, msg_type, raw, callback, with_info in self._takers:
            if pointer not in ready:
                continue
            while (got := take(msg_type, raw)) is not None:
                callback(*got) if with_info else callback(got[0])
        if others:
            self._inner.spin_once(timeout_sec=0)


def flush_publishers(node: Node, *, timeout: float) -> bool:
    """Wait until every reliable reader acknowledged every sample of ``node``'s publishers.

    One deadline for all publishers, so a reader that died unseen costs ``timeout`` once.
    Returns whether everything was acknowledged in time.
    """
    deadline = time.monotonic() + timeout
    acked = True
    for pub in list(node.publishers):
        left = deadline - time.monotonic()
        if left <= 0:
            return False
        try:
            acked = pub.wait_for_all_acked(Duration(nanoseconds=int(left * 1e9))) and acked
        except Exception:   # a publisher already destroyed
            acked = False
    return acked


class _OrphanSafeStream:
    """stdout/stderr piped to a launcher: once the launcher is gone (the pipe broken), the
    node's lines go nowhere instead of raising in the middle of its stop."""

    def __init__(self, stream: Any) -> None:
        self._stream = stream

    def write(self, text: str) -> int:
        try:
            return self._stream.write(text)
        except (BrokenPipeError, OSError, ValueError):
            self._stream = open(os.devnull, 'w')
            return len(text)

    def flush(self) -> None:
        try:
            self._stream.flush()
        except (BrokenPipeError, OSError, ValueError):
            self._stream = open(os.devnull, 'w')

    def __getattr__(self, name: str) -> Any:
        return getattr(self._stream, name)


def die_with_parent() -> bool:
    """SIGTERM this process when its launcher dies (Linux); False if it has died already.

    Only for processes started with contract.PARENT_ENV set (tsm-launch does); a node
    started by hand is left alone.
    """
    parent = os.environ.get(contract.PARENT_ENV)
    if not parent:
        return True
    sys.stdout, sys.stderr = _OrphanSafeStream(sys.stdout), _OrphanSafeStream(sys.stderr)
    if not sys.platform.startswith('linux'):
        return True
    import ctypes
    PR_SET_PDEATHSIG = 1
    try:
        ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGTERM, 0, 0, 0)
    except (OSError, AttributeError):
        pass
    return os.getppid() == int(parent)   # the launcher may have died before prctl


def check_overrides(node: Node) -> None:
    """Refuse a parameter given on the command line or in a matching parameter file that
    the node does not have (rcl would keep it unused, and the run go on without it)."""
    given = getattr(node, '_parameter_overrides', {})
    unknown = sorted(set(given) - set(node._parameters))
    if unknown:
        raise ParameterError(f'unknown parameter {unknown[0]!r} for node {node.get_fully_qualified_name()} '
                             f'(from -p or a parameter file section for it)')


def usage(prog: str, summary: str, groups: Sequence[tuple[type, str]], extra: Sequence[tuple[str, str]] = ()) -> str:
    """The node's --help: how to run it and every parameter with its type, default and range."""
    lines = [f'usage: {prog} [--ros-args [-p NAME:=VALUE]... [--params-file FILE] [-r __ns:=/NAMESPACE]]',
             '', summary, '', 'parameters (ros2 param describe gives the same):']
    for cls, prefix in groups:
        for name, f in iter_specs(cls, prefix):
            default = f.default if f.default is not dataclasses.MISSING else '?'
            lines.append(f'  {name} = {default!r}: {f.metadata["doc"]} (valid: {describe_field(f)})')
    for name, doc in (('peers', 'roles taking part in the run (default: all four)'), *extra):
        lines.append(f'  {name}: {doc}')
    return '\n'.join(lines)


def main_for(prog: str, make_node: Callable[[], Any], args: Sequence[str] | None = None,
             *, drain: float = 0.0, executor: str | None = None, help_text: str | None = None) -> int:
    """Run a TSM node: one-line errors for bad parameters, clean shutdown on SIGINT/SIGTERM.

    On SIGINT/SIGTERM the node finishes the callback it is in and stops; with ``drain`` > 0
    it first keeps taking messages until none has come for ``drain`` seconds (at most ten
    times that). The recorder drains, so that what its peers sent before they stopped is
    in the bag.
    """
    node = spinner = None
    stop: list[float] = []
    argv = list(sys.argv[1:] if args is None else args)
    own = argv[:argv.index('--ros-args')] if '--ros-args' in argv else argv
    if help_text is not None and ('-h' in own or '--help' in own):
        print(help_text)
        return 0
    try:
        # Our own SIGINT/SIGTERM handling: a callback is never cut in half (a sample is
        # published whole or not at all), and the spin loop ends between callbacks.
        rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
        for sig in (signal.SIGINT, signal.SIGTERM):
            signal.signal(sig, lambda *_: stop.append(time.monotonic()))
        if not die_with_parent():
            stop.append(time.monotonic())
    except Exception as exc:  # rcl refuses the command line or the parameter file
        first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f'{prog}: error: {first}', file=sys.stderr)
        return 2
    try:
        node = make_node()
        check_overrides(node)
        spinner = make_executor(executor)
        spinner.add_node(node)
        profile_dir = os.environ.get('TSM_PROFILE_DIR')
        profiler = None
        if profile_dir:  # developer aid: cProfile of the spin loop, one file per node
            import cProfile
            profiler = cProfile.Profile()
            profiler.enable()
        try:
            while rclpy.ok() and not node.done:
                spinner.spin_once(timeout_sec=0.05 if stop else 0.1)
                if stop:
                    now = time.monotonic()
                    quiet = now - max(stop[0], getattr(node, 'last_message', 0.0))
                    if quiet >= drain or now - stop[0] > 10 * drain:
                        break
        finally:
            if profiler is not None:
                profiler.disable()
                profiler.dump_stats(os.path.join(profile_dir, f'{prog}.prof'))
        return node.exit_code
    except ParameterError as exc:
        print(f'{prog}: error: {exc}', file=sys.stderr)
        return 2
    except (KeyboardInterrupt, ExternalShutdownException):
        return 0
    finally:
        if node is not None:
            # Nothing is taken in any more: say so to the graph at once, so that peers
            # stop sending (the controller's watchdog sends no command to a plant gone).
            # The events executor holds the handles (measured: the subscription stays in
            # the graph until the process exits) until it is shut down and dropped.
            if spinner is not None and hasattr(spinner, 'shutdown'):
                try:
                    spinner.shutdown()
                except Exception:
                    pass
            spinner = None
            for sub in list(node.subscriptions):
                node.destroy_subscription(sub)
            if rclpy.ok():
                # Finished or stopped by a signal alike: reliable delivery may still be
                # repairing samples a starved reader (the recorder on a loaded machine) has
                # not taken in; leaving now would lose them for good.
                clean = node.done and node.exit_code == 0 and not stop
                flush_publishers(node, timeout=contract.ACK_TIMEOUT_FINISHED if clean
                                 else contract.ACK_TIMEOUT_STOPPED)
            node.close()
            node.destroy_node()
        rclpy.try_shutdown()


class EventLog:
    """A node's /diagnostics events, stamped in order (never before the previous one)."""

    def __init__(self, node: Node, publisher: Any) -> None:
        self.node, self._pub = node, publisher
        self.last_ns = 0

    def report(self, stamp_ns: int, level: int, message: str, values: dict) -> None:
        self.last_ns = max(int(stamp_ns), self.last_ns)
        self._pub.publish(contract.diagnostic(self.last_ns, self.node.get_name(), level, message, values))


class Signer:
    """Encodes the JointStates a node publishes, signed with the run's key if there is one."""

    def __init__(self, key: bytes | None) -> None:
        self.key = key

    def joint_state(self, topic: str, stamp_ns: int, names: Sequence[str], **fields: Sequence[float]) -> bytes:
        raw = encode_joint_state(stamp_ns, names, **fields)
        return raw if self.key is None else trust.sign(self.key, topic, raw)


def run_key() -> bytes | None:
    """The run's key (trust.KEY_ENV), or None; a malformed one is a one-line start-up error."""
    try:
        return trust.load_key()
    except trust.RunKeyError as exc:
        raise ParameterError(str(exc)) from None


class InputGuard:
    """Checks a control-path input; counts rejections by kind, logs the first of each kind
    once and reports on /diagnostics.

    A report goes out on the first rejection of each kind and then every 100th, so a
    flood of bad messages cannot flood the log or the bag. Reports are stamped with the
    node's own time, never with the refused message's stamp.
    """

    def __init__(self, node: Node, what: str, topic: str, events: EventLog,
                 key: bytes | None = None, *, resync_period_ns: int | None = None) -> None:
        self.node, self.what, self.topic, self.events, self.key = node, what, topic, events, key
        self.counts: dict[str, int] = {}
        # Following a real jump past the stamp window (contract.STAMP_RESYNC); None: never.
        self.follow = None if resync_period_ns is None else JumpFollower(resync_period_ns)

    @property
    def total(self) -> int:
        return sum(self.counts.values())

    def read(self, raw: bytes, names: Sequence[str], fields: Sequence[str], *, report_ns: int,
             after_ns: int | None = None, until_ns: int | None = None
             ) -> tuple[int, list[tuple[float, ...]]] | None:
        """The stamp and ``fields`` (each in contract order) of a received JointState.

        None after counting why it was refused: not signed with the run's key (when the
        node has one), bytes that do not decode, wrong names or lengths, non-finite
        values, a stamp not after ``after_ns`` or after ``until_ns``. ``report_ns`` is the
        node's time, for the report.
        """
        if self.key is not None and not trust.verify(self.key, self.topic, raw):
            self.reject('unauthenticated', 'not signed with this run\'s key', report_ns)
            return None
        try:
            msg = decode_joint_state(raw)
        except CdrError as exc:
            self.reject('malformed', str(exc), report_ns)
            return None
        ns = msg.stamp_ns
        try:
            values = [contract.fields(msg, names, f) for f in fields]
        except contract.ContractError as exc:
            self.reject(exc.kind, str(exc), report_ns)
            return None
        if after_ns is not None and ns <= after_ns:
            self.reject('stamp', f'stamp {ns} ns is not after {after_ns} ns', report_ns)
            return None
        if until_ns is not None and ns > until_ns:
            if self.follow is None or not self.follow.beyond(ns):
                self.reject('future', f'stamp {ns} ns is past {until_ns} ns, the latest this node '
                            'can expect', report_ns)
                return None
            self.events.report(report_ns, 1, f'{self.what}: stamps jumped to {ns} ns, followed',
                               {'from_ns': report_ns, 'to_ns': ns})
        if self.follow is not None:
            self.follow.accepted()
        return ns, values

    def reject(self, kind: str, detail: str, report_ns: int) -> None:
        n = self.counts.get(kind, 0) + 1
        self.counts[kind] = n
        if n == 1:
            self.node.get_logger().warning(f'{self.what} rejected ({kind}): {detail}; '
                                           'further ones are counted, not logged')
        if n == 1 or n % 100 == 0:
            self.events.report(report_ns, 1, f'{self.what} rejected: {kind}',
                               {f'rejected_{k}': v for k, v in self.counts.items()})


class JumpFollower:
    """Whether a run of times past a window is a real jump to follow (contract.STAMP_RESYNC)."""

    def __init__(self, period_ns: int) -> None:
        self._lead = contract.STAMP_LEAD * period_ns
        self._quiet = contract.STAMP_RESYNC * period_ns / 1e9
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


class TsmNode(Node):
    """Base of the TSM nodes: ``done`` ends the spin loop, ``exit_code`` is the process's."""

    def __init__(self, name: str) -> None:
        super().__init__(name)
        self.done = False
        self.exit_code = 0

    def finish(self, code: int = 0) -> None:
        self.done, self.exit_code = True, code

    def close(self) -> None:
        """Release what the node holds (files, devices); called once on every exit path."""
