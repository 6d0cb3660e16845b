"""The speed benchmarks' building blocks run and measure what they say (no timing asserted)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).parent.parent / 'benchmarks'
sys.path.insert(0, str(BENCH))

from essential_work import measure_work  # noqa: E402
from skeleton import run_skeleton  # noqa: E402


def test_essential_work_covers_every_role():
    work = measure_work(steps=50)
    assert set(work) == {'plant', 'estimator', 'controller', 'recorder'}
    assert all(us > 0 for us in work.values())


def test_skeleton_completes_its_steps_with_and_without_work():
    assert run_skeleton(50) > 0
    assert run_skeleton(50, {'plant': 10.0, 'recorder': 1.0}) > 0
    assert run_skeleton(50, signed=True) > 0      # a step that failed its check would never end


@pytest.mark.parametrize('arg', ['plant', 'pilot=5', 'plant=-1', 'plant=x'])
def test_skeleton_refuses_bad_work_in_one_line(arg):
    r = subprocess.run([sys.executable, str(BENCH / 'skeleton.py'), '--work-us', arg],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode == 2
    assert '--work-us' in r.stderr and 'Traceback' not in r.stderr


def test_sweep_speed_runs_and_reports_every_figure():
    r = subprocess.run([sys.executable, str(BENCH / 'sweep_speed.py'), '--trials', '4', '--large', '4',
                        '--batch', '2'], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stderr
    for what in ('serial (one process)', 'local cluster, 2 workers', 'scheduling overhead', '4 trials on 2 workers'):
        assert what in r.stdout


def test_versus_measures_two_trees_each_on_its_own_packages():
    """benchmarks/versus.py against HEAD: both trees run (the driver checks each imported
    its own tree's packages), and the medians name every figure with its direction."""
    r = subprocess.run([sys.executable, str(BENCH / 'versus.py'), '--base', 'HEAD', '--rounds', '1',
                        '--duration', '1', '--analysis', '1'], capture_output=True, text=True, timeout=600)
    assert r.returncode == 0, r.stdout + r.stderr
    assert 'medians of 1 rounds' in r.stdout
    for figure in ('tsm-sim x real time', 'lockstep steps/s', 'analyze_bag messages/s'):
        assert f'  {figure}' in r.stdout
    assert '(better)' in r.stdout or '(worse)' in r.stdout or '+0.0 %' in r.stdout


def test_versus_refuses_an_unknown_revision_in_one_line():
    r = subprocess.run([sys.executable, str(BENCH / 'versus.py'), '--base', 'no-such-rev'],
                       capture_output=True, text=True, timeout=60)
    assert r.returncode != 0
    assert "cannot export 'no-such-rev'" in r.stderr and 'Traceback' not in r.stderr


def test_message_path_times_every_step_warm_and_cold():
    r = subprocess.run([sys.executable, str(BENCH / 'message_path.py'), '--count', '20'],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    rows = [line.split() for line in r.stdout.splitlines()[1:]]
    assert [' '.join(row[:-2]) for row in rows] == ['encode, general', 'encode, shape', 'sign',
                                                   'check the tag', 'read, general', 'read, shape']
    assert all(float(x) > 0 for row in rows for x in row[-2:])
