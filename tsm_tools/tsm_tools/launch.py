"""tsm-launch: run the node graph (plant, estimator, controller, recorder) and report the MSE.

Each node is its own process on a ROS domain of its own (a free ROS_DOMAIN_ID, localhost
discovery), so two runs on one machine never cross-talk. Parameters come from the
scenario file, then ``--params``, then the command line (seed, duration, mode).
"""

from __future__ import annotations

import argparse
import fcntl
import hashlib
import json
import math
import os
import random
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from dataclasses import dataclass
from pathlib import Path
from typing import IO

import yaml

from tsm_msgs_py import contract as c
from tsm_msgs_py import trust
from tsm_msgs_py.contract import PARENT_ENV
from tsm_msgs_py.params import ParameterError
from tsm_tools.analysis import mse
from tsm_tools.bag import BagError, tracking
from tsm_tools.cli import CliError, fail
from tsm_tools.scenarios import Scenario, ScenarioError, available, load, merge

PROG = 'tsm-launch'
MODULES = {c.PLANT: 'tsm_plant.plant_node', c.ESTIMATOR: 'tsm_estimator.estimator_node',
           c.CONTROLLER: 'tsm_controller.controller_node', c.RECORDER: 'tsm_tools.recorder_node'}
START_ORDER = (c.RECORDER, c.ESTIMATOR, c.CONTROLLER, c.PLANT)
# The recorder yields the CPU to the control loop (it lags safely: lockstep backpressure,
# a 10 s QoS history in realtime).
NICE = {c.RECORDER: 10}
DOMAIN_RANGE = range(1, 102)      # ROS 2 advises 0-101 (higher ids clash with ephemeral ports)
# Fast DDS maps a domain to UDP ports 7400 + 250·id + ...: 232 is the last that fits.
DOMAIN_ID_MAX = 232
# An external driver that sends nothing new for this long has stopped [s].
EXTERNAL_STALL = 10.0
# Longest run tsm-launch accepts [s sim]: 10 days, 8.64e7 samples at 100 Hz.
MAX_DURATION = 864000.0
SEED_MAX = 2**31 - 1
LOCK_DIR = Path(tempfile.gettempdir()) / 'tsm-launch-domains'


class _NoAliases(yaml.SafeDumper):
    """rcl's parameter-file parser refuses YAML aliases."""

    def ignore_aliases(self, data) -> bool:
        return True


class Domain:
    """A ROS_DOMAIN_ID held for this run through an advisory lock file."""

    def __init__(self, requested: int | None = None, namespace: str = '/') -> None:
        LOCK_DIR.mkdir(exist_ok=True)
        ids = [requested] if requested is not None else random.sample(DOMAIN_RANGE, len(DOMAIN_RANGE))
        # Two graphs share a domain when their namespaces differ (their topics, /clock
        # included, do not meet): the lock is per domain and namespace.
        suffix = '' if namespace == '/' else '-' + namespace.strip('/').replace('/', '.')
        for i in ids:
            fh = open(LOCK_DIR / f'{i}{suffix}.lock', 'w')
            try:
                fcntl.flock(fh, fcntl.LOCK_EX | fcntl.LOCK_NB)
            except OSError:
                fh.close()
                continue
            self.id, self._fh = i, fh
            return
        if requested is not None:
            raise CliError(f'ROS domain {requested} (namespace {namespace}) is held by another tsm-launch '
                           'run (or by nodes of one that are still exiting); choose another --domain-id '
                           'or --namespace')
        raise CliError('no free ROS domain id (every one is held by another tsm-launch run)')

    @property
    def fd(self) -> int:
        """The locked file: each node inherits it, so the lock lasts until the last node exits."""
        return self._fh.fileno()

    def release(self) -> None:
        self._fh.close()


@dataclass
class NodeProcess:
    role: str
    proc: subprocess.Popen
    log: Path

    @property
    def name(self) -> str:
        return c.NODE_NAMES[self.role]

    def tail(self, n: int = 12) -> str:
        try:
            text = self.log.read_text(errors='replace').splitlines()
        except OSError:
            return ''
        return '\n'.join(f'    {line}' for line in text[-n:])


@dataclass
class RunResult:
    bag: Path
    scenario: str
    seed: int
    mode: str
    duration_s: float
    wall_s: float
    mse_encoder: float
    mse_truth: float
    samples: int
    plant_report: str

    def summary(self) -> dict:
        return {'bag': str(self.bag), 'scenario': self.scenario, 'seed': self.seed, 'mode': self.mode,
                'duration_s': self.duration_s, 'samples': self.samples, 'wall_s': self.wall_s,
                'real_time_factor': self.duration_s / self.wall_s if self.wall_s else None,
                'mse_encoder': self.mse_encoder, 'mse_truth': self.mse_truth,
                'plant_report': self.plant_report}


class RunFailed(Exception):
    """A node died or the run could not complete; the message names the node."""


class Interrupted(Exception):
    """SIGINT or SIGTERM stopped the run; the bag holds every sample up to the stop."""


def node_parameters(scenario: Scenario, *, mode: str, duration: float, bag: Path,
                    extra: dict, namespace: str = '/', roles: tuple[str, ...] = c.ROLES) -> dict:
    """The ROS 2 parameter file of the run, one section per node of ``roles``, keyed by
    the node's fully qualified name (rcl matches a section to a node by it). Without the
    plant (a rig's driver elsewhere) the recorder records what the loop and a driver
    publish, not the simulator's truth."""
    lockstep = mode == 'lockstep'
    samples = int(round(duration / scenario.plant.period))
    peers = [r for r in c.ROLES if r in roles]
    sections = {
        'tsm_plant': merge(scenario.node_parameters.get('tsm_plant', {}),
                           {'seed': scenario.plant.seed, 'mode': mode, 'duration': duration,
                            'peers': peers, 'progress_every': 10}),
        'tsm_estimator': merge(scenario.node_parameters.get('tsm_estimator', {}),
                               {'peers': peers, 'use_sim_time': lockstep}),
        'tsm_controller': merge(scenario.node_parameters.get('tsm_controller', {}),
                                {'peers': peers, 'use_sim_time': lockstep}),
        'tsm_recorder': {'bag': str(bag), 'final_stamp_ns': c.sample_ns(samples - 1, scenario.plant.period),
                         'peers': peers,
                         'expect_clock': lockstep,
                         'metadata': json.dumps(extra)},
    }
    if c.PLANT not in roles:    # what a driver and the loop publish; a driver's loadcells are optional
        awaited = [c.ENCODERS, c.ESTIMATE, c.REFERENCE, c.COMMAND, c.CONTROLLER_STATE]
        sections['tsm_recorder']['topics'] = awaited + [c.LOADCELLS, c.DIAGNOSTICS]
        sections['tsm_recorder']['final_topics'] = awaited
    prefix = '' if namespace == '/' else namespace + '/'
    return {prefix + c.NODE_NAMES[role]: {'ros__parameters': sections[c.NODE_NAMES[role]]}
            for role in c.ROLES if role in roles}


def child_env(domain: int, log_dir: Path) -> dict[str, str]:
    env = dict(os.environ)
    env.update(ROS_DOMAIN_ID=str(domain), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_LOG_DIR=str(log_dir), PYTHONUNBUFFERED='1',
               RCUTILS_CONSOLE_OUTPUT_FORMAT='[{severity}] [{name}]: {message}')
    env.pop('ROS_LOCALHOST_ONLY', None)
    return env


def _pump(stream: IO[str], sink: IO[str], on_line) -> None:
    for line in stream:
        sink.write(line)
        sink.flush()
        on_line(line)


class Graph:
    """The node processes of one run."""

    def __init__(self, params_file: Path, work: Path, env: dict[str, str],
                 keep_fds: tuple[int, ...] = (), namespace: str = '/', roles: tuple[str, ...] = c.ROLES) -> None:
        self.nodes: dict[str, NodeProcess] = {}
        # Each node dies with this process (node_support.die_with_parent reads this).
        env = {**env, PARENT_ENV: str(os.getpid())}
        self.progress = (0, 0, 0.0)
        self.recorded_ns = -1
        self.report = ''
        for role in (r for r in START_ORDER if r in roles):
            log = work / f'{c.NODE_NAMES[role]}.log'
            proc = subprocess.Popen(
                [sys.executable, '-m', MODULES[role], '--ros-args', '--params-file', str(params_file),
                 *([] if namespace == '/' else ['-r', f'__ns:={namespace}']), *c.clock_remap(namespace)],
                cwd=work, env=env, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True,
                start_new_session=True, pass_fds=keep_fds)
            if role in NICE:
                try:   # set before rclpy starts its threads, which inherit it
                    os.setpriority(os.PRIO_PROCESS, proc.pid, NICE[role])
                except OSError:
                    pass
            node = NodeProcess(role, proc, log)
            sink = log.open('w')
            threading.Thread(target=_pump, args=(proc.stdout, sink, self._line_handler(node)),
                             daemon=True).start()
            self.nodes[role] = node

    def _line_handler(self, node: NodeProcess):
        def on_line(line: str) -> None:
            if node.role == c.PLANT and line.startswith('progress '):
                k, n, wall = line.split()[1:4]
                self.progress = (int(k), int(n), float(wall))
            elif node.role == c.PLANT and line.startswith('run finished'):
                self.report = line.strip()
            elif node.role == c.RECORDER and line.startswith('recorded '):
                self.recorded_ns = int(line.split()[1])
        return on_line

    def stop(self, roles=None, *, grace: float = 10.0) -> None:
        """SIGINT, then SIGTERM, then SIGKILL, to every still-running node of ``roles``."""
        todo = [self.nodes[r] for r in (roles or self.nodes) if r in self.nodes and self.nodes[r].proc.poll() is None]
        for sig, wait in ((signal.SIGINT, grace), (signal.SIGTERM, 5.0), (signal.SIGKILL, 5.0)):
            for n in todo:
                if n.proc.poll() is None:
                    try:
                        os.killpg(n.proc.pid, sig)
                    except ProcessLookupError:
                        pass
            deadline = time.monotonic() + wait
            while time.monotonic() < deadline and any(n.proc.poll() is None for n in todo):
                time.sleep(0.02)
            todo = [n for n in todo if n.proc.poll() is None]
            if not todo:
                return

    def dead(self) -> NodeProcess | None:
        """The first node that exited with an error, if any."""
        for n in self.nodes.values():
            code = n.proc.poll()
            if code is not None and code != 0:
                return n
        return None


def bag_state(bag: Path) -> str:
    """What the bag is after the run, as found on disk (never assumed)."""
    if (bag / 'metadata.yaml').is_file():
        return f'bag {bag} finalized'
    if not any(bag.glob('*.mcap')):
        return f'no bag was written at {bag}'
    return (f'bag {bag} was left without metadata.yaml (the recorder did not close it); '
            f'tsm-bag-recover {bag} rebuilds a readable bag')


class _Stop:
    """SIGINT/SIGTERM: the first one interrupts the run; later ones are noted while it stops."""

    def __init__(self) -> None:
        self.received: list[int] = []
        self.stopping = False

    def __call__(self, signum, _frame) -> None:
        self.received.append(signum)
        if self.stopping or len(self.received) > 1:
            print(f'{PROG}: still stopping the nodes and closing the bag; they are stopped with '
                  'SIGTERM, then SIGKILL, if they do not exit in time', file=sys.stderr, flush=True)
            return
        raise KeyboardInterrupt


STOP = _Stop()


def run_graph(scenario: Scenario, *, duration: float, mode: str, bag: Path,
              domain_id: int | None = None, progress: bool = True, start_timeout: float = 60.0,
              grace: float = 3.0, signed: bool = True, namespace: str = '/',
              external: bool = False) -> RunResult:
    """Run the node graph once; raises :class:`RunFailed` naming the node that failed.
    ``external``: no simulated plant; estimator, controller and recorder run against a
    plant or rig driver started elsewhere (realtime), and the run ends when the recorder
    holds the last sample."""
    roles = tuple(r for r in c.ROLES if r != c.PLANT) if external else c.ROLES
    if external and mode != 'realtime':
        raise CliError('--plant external runs in realtime (lockstep needs the simulated plant\'s /clock)')
    namespace = c.check_namespace(namespace)
    bag = bag.resolve()
    if bag.exists():
        raise CliError(f'bag {bag} exists already; choose another --bag')
    bag.parent.mkdir(parents=True, exist_ok=True)
    extra = {'scenario': scenario.name, 'seed': str(scenario.plant.seed), 'mode': mode,
             'controller': scenario.controller.kind, 'estimator': scenario.estimator.kind,
             'duration_s': repr(duration), 'parameters': json.dumps(scenario.node_parameters, sort_keys=True),
             'namespace': namespace}
    extra['parameter_digest'] = hashlib.sha256(extra['parameters'].encode()).hexdigest()[:16]
    domain = Domain(domain_id, namespace)
    work = Path(tempfile.mkdtemp(prefix='tsm-run-'))
    params_file = work / 'params.yaml'
    params_file.write_text(yaml.dump(node_parameters(
        scenario, mode=mode, duration=duration, bag=bag, extra=extra, namespace=namespace, roles=roles),
        Dumper=_NoAliases,
        sort_keys=False))
    STOP.stopping = True      # a signal while the processes start is acted on once they have
    env = child_env(domain.id, work / 'ros-logs')
    # The run's key: its nodes act only on each other's messages (tsm_msgs_py.trust).
    # One given in the environment is used (a signing rig driver shares it); else a new one.
    env.pop(trust.KEY_ENV, None)
    if signed:
        env[trust.KEY_ENV] = os.environ.get(trust.KEY_ENV) or trust.new_key()
    graph = Graph(params_file, work, env, keep_fds=(domain.fd,), namespace=namespace, roles=roles)
    bar = None
    t_start = time.monotonic()
    failed: NodeProcess | None = None
    stalled = ''
    interrupted = None
    try:
        STOP.stopping = False    # inside the try: from here a signal always reaches the finally
        if STOP.received:
            raise KeyboardInterrupt
        bar = _Progress(enabled=progress, duration=duration)
        if external:
            failed, stalled = _watch_external(graph, bar, duration, start_timeout, grace, t_start, namespace)
        else:
            failed = _watch_simulated(graph, bar, bag, scenario.plant.period, start_timeout, grace, t_start)
    except KeyboardInterrupt:
        interrupted = True
    finally:
        STOP.stopping = True     # from here on a signal is noted, never raised
        if bar is not None:
            bar.close()
        # The plant first (no new sample), then estimator and controller once they have
        # answered the last sample, then the recorder, which finalizes the bag last.
        graph.stop([c.PLANT])
        if any(graph.nodes[r].proc.poll() is None for r in (c.ESTIMATOR, c.CONTROLLER)):
            time.sleep(0.3)
        graph.stop([c.ESTIMATOR, c.CONTROLLER])
        graph.stop([c.RECORDER])
        domain.release()
        if STOP.received:
            interrupted = True   # a signal while a finished run was stopping still stops
        STOP.stopping = False
    wall = time.monotonic() - t_start
    reached = graph.progress[0] * scenario.plant.period if not external else max(graph.recorded_ns, 0) / 1e9
    if failed is not None:
        code = failed.proc.returncode
        how = f'exited with code {code}' if code >= 0 else f'was killed by signal {-code}'
        held = (f'the recorder held every sample up to t = {graph.recorded_ns / 1e9:.2f} s'
                if graph.recorded_ns >= 0 else 'the recorder held no complete sample')
        where = '' if external else f'the plant had reached t = {reached:.2f} s, '
        raise RunFailed(f'node {failed.name} {how} ({where}{held}); '
                        f'the other nodes were stopped; {bag_state(bag)}'
                        f'\n  node logs: {work}\n  last lines of {failed.name}:\n{failed.tail()}')
    if stalled:
        refused = [line.strip() for line in graph.nodes[c.RECORDER].tail(50).splitlines() if 'refused' in line]
        said = refused[-1][refused[-1].index('refused'):] if refused else ''
        hint = (f'; the recorder {said}: sign the driver\'s messages with {trust.KEY_ENV}, '
                'or run --unsigned') if said else ''
        raise RunFailed(f'{stalled}{hint}; {bag_state(bag)}\n  node logs: {work}')
    shutil.rmtree(work, ignore_errors=True)
    if interrupted:
        raise Interrupted(f'interrupted at t = {reached:.2f} s: nodes stopped, {bag_state(bag)}')
    data = tracking(bag)
    return RunResult(bag=bag, scenario=scenario.name, seed=scenario.plant.seed, mode=mode,
                     duration_s=duration, wall_s=wall, mse_encoder=mse(data['y_enc'], data['y_r']),
                     mse_truth=mse(data['y'], data['y_r']), samples=int(data['t'].size),
                     plant_report=graph.report)


def _watch_simulated(graph: 'Graph', bar, bag: Path, period: float, start_timeout: float, grace: float,
                     t_start: float) -> 'NodeProcess | None':
    """Watch a run with the simulated plant until it and the recorder are done: the node
    that failed, if one did."""
    failed: NodeProcess | None = None
    plant, recorder = graph.nodes[c.PLANT], graph.nodes[c.RECORDER]
    died_at = None
    while True:
        bad = graph.dead()
        if bad is not None and failed is None:
            # Let the others react (watchdog, command time-out) for a moment, so the bag
            # shows what the safety layer did, then stop everything.
            failed, died_at = bad, time.monotonic()
        if failed is not None:
            if time.monotonic() - died_at >= grace or plant.proc.poll() is not None:
                return failed
            time.sleep(0.05)
            continue
        if plant.proc.poll() == 0 and recorder.proc.poll() == 0:
            return failed
        if plant.proc.poll() == 0 and recorder.proc.poll() is None:
            # The plant is done; the recorder finalizes once it holds every sample. Wait
            # as long as it is still writing (a loaded machine), and 10 s past that.
            last_size, last_change = -1, time.monotonic()
            while recorder.proc.poll() is None and time.monotonic() - last_change < 10.0:
                size = sum(f.stat().st_size for f in bag.glob('*.mcap'))
                if size != last_size:
                    last_size, last_change = size, time.monotonic()
                time.sleep(0.05)
            if recorder.proc.poll() is None:
                graph.stop([c.RECORDER])
                raise RunFailed('tsm_recorder did not receive every sample (nothing new for 10 s '
                                f'after the end); {bag_state(bag)}\n{recorder.tail()}')
            continue
        if recorder.proc.poll() == 0 and plant.proc.poll() is None:
            # The recorder holds the final sample of every topic: the plant is closing,
            # waiting at most ACK_TIMEOUT_FINISHED for its last acknowledgements.
            try:
                plant.proc.wait(timeout=c.ACK_TIMEOUT_FINISHED + 5.0)
            except subprocess.TimeoutExpired:
                failed, died_at = plant, time.monotonic()
            continue
        # The estimator and controller exit when the plant announces the end of the run
        # (contract.RUN_FINISHED, after its "run finished" line); before it, they quit early.
        quit_early = [graph.nodes[r] for r in (c.ESTIMATOR, c.CONTROLLER)
                      if graph.nodes[r].proc.poll() == 0 and plant.proc.poll() is None
                      and not graph.report]
        if quit_early:      # the plant's line may still be in the pipe: a moment for it
            until = time.monotonic() + 3.0
            while not graph.report and time.monotonic() < until:
                time.sleep(0.02)
        if quit_early and not graph.report:
            failed, died_at = quit_early[0], time.monotonic()
            continue
        k, n, wall = graph.progress
        if k == 0 and time.monotonic() - t_start > start_timeout:
            raise RunFailed(f'the graph did not start within {start_timeout:g} s '
                            f'(nodes never all ready)\n{plant.tail()}')
        bar.update(k * period, wall)
        time.sleep(0.05)


def _watch_external(graph: 'Graph', bar, duration: float, start_timeout: float, grace: float,
                    t_start: float, namespace: str) -> 'tuple[NodeProcess | None, str]':
    """Watch a run against an external plant until the recorder holds the last sample:
    the node that failed, or why the run did not complete ('' if it did)."""
    recorder = graph.nodes[c.RECORDER]
    encoders = c.resolved(c.ENCODERS, namespace)
    last_ns, last_change = -1, time.monotonic()
    while True:
        bad = graph.dead()
        if bad is not None:
            until = time.monotonic() + grace      # the others react, the bag shows it
            while time.monotonic() < until and recorder.proc.poll() is None:
                time.sleep(0.05)
            return bad, ''
        if recorder.proc.poll() == 0:
            return None, ''
        quit_early = [graph.nodes[r] for r in (c.ESTIMATOR, c.CONTROLLER) if graph.nodes[r].proc.poll() == 0]
        if quit_early:
            return quit_early[0], ''
        now = time.monotonic()
        if graph.recorded_ns != last_ns:
            last_ns, last_change = graph.recorded_ns, now
        if graph.recorded_ns < 0 and now - t_start > start_timeout:
            return None, (f'nothing recorded within {start_timeout:g} s: no plant or rig driver published '
                          f'{encoders}, or the loop did not answer it')
        if graph.recorded_ns >= 0 and now - last_change > EXTERNAL_STALL:
            return None, (f'nothing new recorded for {EXTERNAL_STALL:g} s: the driver stopped at '
                          f't = {graph.recorded_ns / 1e9:.2f} s of {duration:g} s')
        bar.update(max(graph.recorded_ns, 0) / 1e9, now - t_start)
        time.sleep(0.05)


class _Progress:
    """Sim time and real-time factor while the graph runs (tqdm on a terminal)."""

    def __init__(self, *, enabled: bool, duration: float) -> None:
        self.bar = None
        if enabled and sys.stderr.isatty():
            from tqdm import tqdm
            self.bar = tqdm(total=round(duration, 2), unit='s sim', file=sys.stderr,
                            bar_format='{l_bar}{bar}| {n:.2f}/{total:.2f} s sim{postfix}')

    def update(self, sim_t: float, wall: float) -> None:
        if self.bar is not None:
            self.bar.n = round(sim_t, 2)
            self.bar.set_postfix_str(f'{sim_t / wall:.1f}x real time' if wall > 0 else '')

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()


def default_bag(scenario: str, seed: int) -> Path:
    return Path('bags') / f"{scenario}-s{seed}-{time.strftime('%Y%m%d-%H%M%S')}"


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog=PROG, description=__doc__.splitlines()[0])
    p.add_argument('--scenario', required=True, help=f"scenario ({', '.join(available())}) or a YAML file")
    p.add_argument('--duration', type=float, help="sim time [s] (default: the scenario's)")
    p.add_argument('--mode', choices=('lockstep', 'realtime'),
                   help='lockstep (default) or realtime (the only mode with --plant external)')
    p.add_argument('--plant', choices=('simulated', 'external'), default='simulated',
                   help='external: start estimator, controller and recorder only, against a plant or rig '
                        'driver started elsewhere on the same topics (README "A rig in place of the plant")')
    p.add_argument('--seed', type=int, help='seed (default: the scenario file\'s, else 0)')
    p.add_argument('--trials', type=int, default=1, help='run seeds SEED..SEED+N-1 (default 1)')
    p.add_argument('--params', type=Path, help='ROS 2 parameter file overriding any node parameter')
    p.add_argument('--bag', type=Path, help='bag directory (default: bags/<scenario>-s<seed>-<time>)')
    p.add_argument('--domain-id', type=int, help='ROS_DOMAIN_ID (default: a free one)')
    p.add_argument('--namespace', default='/', help='ROS 2 namespace of the graph (default /): two graphs '
                   'in two namespaces can share a domain')
    p.add_argument('--json', action='store_true', help='print one JSON object per run')
    p.add_argument('--no-progress', action='store_true', help='no progress bar')
    p.add_argument('--unsigned', action='store_true',
                   help='no run key: the nodes act on any well-formed message in their stamp '
                        'window (for a rig driver that does not sign; README "Trust model")')
    p.add_argument('--start-timeout', type=float, default=60.0,
                   help='seconds to wait for the graph to start (with --plant external: for the first '
                        'recorded sample) (default 60)')
    p.add_argument('--grace', type=float, default=3.0,
                   help='seconds the graph keeps running after a node dies, so the bag records '
                        'how the others reacted (default 3)')
    return p


def check_arguments(args: argparse.Namespace) -> tuple[Scenario, float, list[Path]]:
    """Every argument checked before a process starts: the scenario, duration and each bag."""
    if args.duration is not None and not (math.isfinite(args.duration) and 0 < args.duration <= MAX_DURATION):
        raise CliError(f'--duration must be a finite number of seconds > 0 and <= {MAX_DURATION:g} '
                       f'(got {args.duration})')
    if args.trials < 1:
        raise CliError(f'--trials must be >= 1 (got {args.trials})')
    if args.seed is not None and not 0 <= args.seed <= SEED_MAX:
        raise CliError(f'--seed must be between 0 and {SEED_MAX} (got {args.seed})')
    if args.domain_id is not None and not 0 <= args.domain_id <= DOMAIN_ID_MAX:
        raise CliError(f'--domain-id must be between 0 and {DOMAIN_ID_MAX} (got {args.domain_id})')
    if args.plant == 'external' and args.mode == 'lockstep':
        raise CliError('--plant external runs in realtime (lockstep needs the simulated plant\'s /clock)')
    args.mode = args.mode or ('realtime' if args.plant == 'external' else 'lockstep')
    try:
        args.namespace = c.check_namespace(args.namespace)
    except ValueError as exc:
        raise CliError(f'--namespace: {exc}') from None
    if not (math.isfinite(args.start_timeout) and args.start_timeout > 0):
        raise CliError(f'--start-timeout must be a finite number of seconds > 0 (got {args.start_timeout})')
    if not math.isfinite(args.grace) or args.grace < 0:
        raise CliError(f'--grace must be a finite number of seconds >= 0 (got {args.grace})')
    try:
        trust.load_key()
    except trust.RunKeyError as exc:
        raise CliError(str(exc)) from None
    base = load(args.scenario, overrides=args.params, namespace=args.namespace)
    first = base.plant.seed if args.seed is None else args.seed
    if first + args.trials - 1 > SEED_MAX:
        raise CliError(f'--seed {first} with --trials {args.trials} runs past the largest seed {SEED_MAX}')
    duration = base.sim.duration if args.duration is None else args.duration
    period = base.plant.period
    if duration < period * (1 - 1e-9):
        raise CliError(f'--duration {duration:g} s is shorter than one control period ({period:g} s)')
    bags = []
    for trial in range(args.trials):
        seed, name = first + trial, base.name
        if args.bag is None:
            bag = default_bag(name, seed)
        else:
            bag = args.bag if args.trials == 1 else args.bag / f'{name}-s{seed}'
        check_bag_path(bag)
        bags.append(bag)
    return base, duration, bags


def check_bag_path(bag: Path) -> None:
    """Refuse, in one line, a bag directory that exists or could not be created."""
    bag = Path(bag)
    if bag.exists() or bag.is_symlink():
        raise CliError(f'bag {bag} exists already; choose another --bag')
    parent = bag.resolve().parent
    while not parent.exists():
        parent = parent.parent
    if not parent.is_dir():
        raise CliError(f'bag {bag} cannot be created: {parent} is not a directory')
    try:   # the only sure test of a place (read-only mounts, /proc, permissions)
        probe = Path(tempfile.mkdtemp(prefix='.tsm-probe-', dir=parent))
        probe.rmdir()
    except OSError as exc:
        raise CliError(f'bag {bag} cannot be created in {parent}: {exc.strerror}') from None


def main(argv: list[str] | None = None) -> int:
    args = _parser().parse_args(argv)
    received = STOP.received
    signal.signal(signal.SIGTERM, STOP)
    signal.signal(signal.SIGINT, STOP)
    try:
        base, duration, bags = check_arguments(args)
        first = base.plant.seed if args.seed is None else args.seed
        for trial, bag in enumerate(bags):
            scenario = base.with_seed(first + trial)
            result = run_graph(scenario, duration=duration, mode=args.mode, bag=bag,
                               domain_id=args.domain_id, progress=not args.no_progress,
                               grace=args.grace, signed=not args.unsigned, namespace=args.namespace,
                               start_timeout=args.start_timeout,
                               external=args.plant == 'external')
            print_result(result, scenario, as_json=args.json)
        return 0
    except (CliError, ScenarioError, ParameterError, BagError) as exc:
        fail(PROG, str(exc))
    except RunFailed as exc:
        fail(PROG, str(exc), 1)
    except Interrupted as exc:
        fail(PROG, str(exc), 128 + (received[0] if received else signal.SIGINT))
    except KeyboardInterrupt:
        fail(PROG, 'interrupted', 128 + (received[0] if received else signal.SIGINT))


def print_result(r: RunResult, scenario: Scenario, *, as_json: bool) -> None:
    if as_json:
        print(json.dumps({**r.summary(), 'paper_mse': scenario.sim.paper_mse or None}), flush=True)
        return
    print(f'{r.scenario} (seed {r.seed}, {r.mode}): {r.samples} samples, {r.duration_s:g} s sim in '
          f'{r.wall_s:.1f} s wall ({r.duration_s / r.wall_s:.1f}x real time)')
    if r.plant_report:
        print(f'  plant: {r.plant_report}')
    print(f'  bag: {r.bag}')
    print(f'  MSE joint encoder vs reference (from the bag): {r.mse_encoder:.4e} rad²')
    if math.isnan(r.mse_truth):
        print('  MSE true joint vs reference:                  - (no /tsm/truth: a rig run; encoder MSE only)')
    else:
        print(f'  MSE true joint vs reference (from the bag):    {r.mse_truth:.4e} rad²')
    if scenario.sim.paper_mse:
        print(f'  paper:                                        {scenario.sim.paper_mse:.4e} rad²')
    sys.stdout.flush()


if __name__ == '__main__':
    sys.exit(main())
