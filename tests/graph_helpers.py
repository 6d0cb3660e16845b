"""Helpers for tests that start ROS nodes: each run on its own domain, every process reaped."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Callable

BIN = Path(sys.executable).parent


def tsm(cmd: str, *args: str, timeout: float = 600, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([str(BIN / cmd), *args], capture_output=True, text=True, timeout=timeout,
                          cwd=kw.pop('cwd', Path(__file__).parent), **kw)


def children(pid: int) -> dict[int, str]:
    """Direct children of ``pid``: {pid: command line}."""
    out = {}
    for entry in Path('/proc').iterdir():
        if not entry.name.isdigit():
            continue
        try:
            stat = (entry / 'stat').read_text()
            ppid = int(stat.rsplit(')', 1)[1].split()[1])
            if ppid == pid:
                out[int(entry.name)] = (entry / 'cmdline').read_bytes().replace(b'\0', b' ').decode()
        except (OSError, ValueError, IndexError):
            continue
    return out


def wait_for(predicate, timeout: float, what: str) -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        time.sleep(0.05)
    raise AssertionError(f'timed out waiting for {what}')


def reap(proc: subprocess.Popen) -> None:
    """Stop a launcher and whatever it started, whatever state the test left them in."""
    for pid in children(proc.pid):
        try:
            os.killpg(pid, signal.SIGKILL)
        except (ProcessLookupError, PermissionError):
            pass
    if proc.poll() is None:
        proc.kill()
    proc.wait(timeout=30)


def start_launch(bag: Path, cwd: Path, *args: str) -> subprocess.Popen:
    """tsm-launch of a long `experiment` run recording into ``bag``."""
    return subprocess.Popen([str(BIN / 'tsm-launch'), '--scenario', 'experiment', '--duration', '600',
                             '--bag', str(bag), '--no-progress', *args],
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, cwd=cwd)


def wait_recording(proc: subprocess.Popen, bag: Path, size: int, timeout: float = 180) -> None:
    """Until the bag's .mcap holds ``size`` bytes; fails at once if the launcher quits."""
    grown = lambda: sum(f.stat().st_size for f in bag.glob('*.mcap')) > size  # noqa: E731
    wait_for(lambda: proc.poll() is not None or grown(), timeout, 'recording')
    assert proc.poll() is None, proc.communicate()


def kill_node(proc: subprocess.Popen, module: str) -> None:
    """SIGKILL the launcher's child whose command line names ``module``."""
    pids = [pid for pid, cmd in children(proc.pid).items() if module in cmd]
    assert pids, f'no {module} under the launcher'
    os.kill(pids[0], signal.SIGKILL)


def run_until(bag: Path, cwd: Path, *args: str, size: int,
              then: Callable[[subprocess.Popen], None]) -> tuple[subprocess.Popen, str]:
    """Start a long run, and once ``bag`` holds ``size`` bytes do ``then`` to the launcher.

    Returns the launcher, finished and reaped, and its stderr.
    """
    proc = start_launch(bag, cwd, *args)
    try:
        wait_recording(proc, bag, size)
        then(proc)
        _, err = proc.communicate(timeout=120)
    finally:
        reap(proc)
    return proc, err
