"""scheduling.realtime: memory locked and every thread at SCHED_FIFO, or one line saying
what was refused (tsm_msgs_py.scheduling)."""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tsm_msgs_py import scheduling
from tsm_msgs_py.params import ParameterError, build
from tsm_tools.graph.domains import Domain
from tsm_tools.scenarios import ScenarioError, load

BIN = Path(sys.executable).parent
# Alone on the machine: its nodes run SCHED_FIFO, above every other test's processes.
pytestmark = pytest.mark.serial
# Root without the two capabilities: mlockall meets RLIMIT_MEMLOCK, SCHED_FIFO is refused.
UNPRIVILEGED = ['setpriv', '--bounding-set=-sys_nice,-ipc_lock']
needs_setpriv = pytest.mark.skipif(shutil.which('setpriv') is None or os.geteuid() != 0,
                                   reason='needs setpriv, run as root')


def test_off_by_default_and_applies_nothing():
    params = scheduling.SchedulingParams()
    assert params.realtime is False and scheduling.apply(params) == []


def test_priority_is_range_checked():
    with pytest.raises(ParameterError, match='priority'):
        build(scheduling.SchedulingParams, {'priority': 100})


def test_scenarios_know_the_parameters_and_check_them(tmp_path):
    good = tmp_path / 'rt.yaml'
    good.write_text('tsm_plant:\n  ros__parameters:\n    scheduling: {realtime: true, priority: 90}\n')
    load('experiment', overrides=good)
    bad = tmp_path / 'bad.yaml'
    bad.write_text('tsm_controller:\n  ros__parameters:\n    scheduling: {priority: 0}\n')
    with pytest.raises(ScenarioError, match='scheduling.priority'):
        load('experiment', overrides=bad)


def _in_child(prefix: list[str]) -> str:
    code = ('from tsm_msgs_py import scheduling as s\n'
            'p = s.SchedulingParams(realtime=True, priority=42)\n'
            'r = s.apply(p)\n'
            'print(r, s.describe(), "|", s.outcome(p, r))')
    r = subprocess.run([*prefix, sys.executable, '-c', code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 0, r.stderr
    return r.stdout.strip()


@needs_setpriv
def test_refused_says_what_and_why():
    out = _in_child(UNPRIVILEGED)
    assert out.startswith("['mlockall refused (Cannot allocate memory)', "
                          "'SCHED_FIFO 42 refused (Operation not permitted)']"), out
    assert 'SCHED_OTHER 0' in out


@needs_setpriv
def test_applied_where_permitted():
    out = _in_child([])
    assert out.startswith('[] SCHED_FIFO 42, locked ') and '| scheduling.realtime: SCHED_FIFO 42, locked' in out, out
    assert 'locked 0 kB' not in out


@needs_setpriv
@pytest.mark.parametrize('dropped, line', [
    ('ipc_lock', 'mlockall refused (Cannot allocate memory): running with SCHED_FIFO 42 only'),
    ('sys_nice', 'SCHED_FIFO 42 refused (Operation not permitted): running with memory locked only')])
def test_half_granted_says_which_half(dropped, line):
    out = _in_child(['setpriv', f'--bounding-set=-{dropped}'])
    assert out.endswith(f'| scheduling.realtime: {line}'), out


def _plant(env: dict, *prefix: str) -> subprocess.Popen:
    return subprocess.Popen([*prefix, str(BIN / 'tsm-plant'), '--ros-args', '-p', 'scheduling.realtime:=true',
                             '-p', 'mode:=realtime'], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def _line(proc: subprocess.Popen, needle: str, timeout: float = 120) -> str:
    """The first output line holding ``needle`` (the node keeps running)."""
    deadline = time.monotonic() + timeout
    assert proc.stdout is not None
    for line in proc.stdout:
        if needle in line:
            return line
        assert time.monotonic() < deadline, f'no {needle!r} line'
    raise AssertionError(f'the node ended without a {needle!r} line')


@needs_setpriv
@pytest.mark.parametrize('privileged', [True, False])
def test_a_plant_node_started_by_hand_schedules_every_thread_or_says_why_not(tmp_path, privileged):
    domain = Domain()
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_LOG_DIR=str(tmp_path / 'log'), PYTHONUNBUFFERED='1')
    proc = _plant(env, *([] if privileged else UNPRIVILEGED))
    try:
        line = _line(proc, 'scheduling.realtime:')
        tasks = [int(t) for t in os.listdir(f'/proc/{proc.pid}/task')]
        policies = {os.sched_getscheduler(t) for t in tasks}
        if privileged:
            assert 'SCHED_FIFO 80, locked' in line, line
            assert policies == {os.SCHED_FIFO} and len(tasks) > 1
        else:
            assert line.rstrip().endswith('scheduling.realtime: mlockall refused (Cannot allocate memory); '
                                          'SCHED_FIFO 80 refused (Operation not permitted): running without it'), line
            assert policies == {os.SCHED_OTHER}
    finally:
        proc.terminate()
        try:
            proc.communicate(timeout=30)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.communicate()
        domain.release()


@needs_setpriv
def test_tsm_launch_repeats_a_refusal_and_reports_every_outcome(tmp_path):
    """The nodes' own lines are in a work folder a clean run removes: tsm-launch says it."""
    import json
    params = tmp_path / 'rt.yaml'
    params.write_text(''.join(f'{node}:\n  ros__parameters:\n    scheduling: {{realtime: true}}\n'
                              for node in ('tsm_plant', 'tsm_estimator', 'tsm_controller')))
    r = subprocess.run([*UNPRIVILEGED, str(BIN / 'tsm-launch'), '--scenario', 'experiment', '--duration', '1',
                        '--params', str(params), '--bag', str(tmp_path / 'bag'), '--no-progress', '--json'],
                       capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    refused = ('scheduling.realtime: mlockall refused (Cannot allocate memory); SCHED_FIFO 80 refused '
               '(Operation not permitted): running without it')
    nodes = ('tsm_controller', 'tsm_estimator', 'tsm_plant')
    assert r.stderr.splitlines()[-3:] == [f'tsm-launch: warning: {n}: {refused}' for n in nodes], r.stderr
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    assert summary['scheduling'] == {n: {'granted': False, 'message': refused} for n in nodes}
