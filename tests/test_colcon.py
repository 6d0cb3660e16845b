"""ros2_ws is a colcon workspace: it builds, and a built node starts after sourcing setup.bash."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from tsm_tools.launch import Domain

ROOT = Path(__file__).resolve().parents[1]
COLCON = Path(sys.executable).parent / 'colcon'
PACKAGES = ('tsm_controller', 'tsm_estimator', 'tsm_model', 'tsm_msgs_py', 'tsm_plant', 'tsm_tools')
NODES = {'tsm_plant': 'plant_node', 'tsm_estimator': 'estimator_node',
         'tsm_controller': 'controller_node', 'tsm_tools': 'recorder_node'}


@pytest.fixture(scope='module')
def workspace(tmp_path_factory):
    out = tmp_path_factory.mktemp('ws')
    build = subprocess.run(
        [str(COLCON), '--log-base', str(out / 'log'), 'build', '--base-paths', str(ROOT / 'ros2_ws' / 'src'),
         '--build-base', str(out / 'build'), '--install-base', str(out / 'install')],
        cwd=out, capture_output=True, text=True, timeout=600)
    assert build.returncode == 0, build.stdout + build.stderr
    return out


def test_colcon_lists_the_packages_as_ament_python(tmp_path):
    out = subprocess.run([str(COLCON), '--log-base', str(tmp_path / 'log'), 'list',
                          '--base-paths', str(ROOT / 'ros2_ws' / 'src')],
                         capture_output=True, text=True, timeout=120)
    lines = sorted(out.stdout.splitlines())
    assert [line.split()[0] for line in lines] == list(PACKAGES)
    assert all(line.endswith('(ros.ament_python)') for line in lines)


def test_every_node_executable_lands_in_lib_pkg(workspace):
    for pkg, exe in NODES.items():
        path = workspace / 'install' / pkg / 'lib' / pkg / exe
        assert path.is_file() and os.access(path, os.X_OK), path


def test_a_built_node_starts_after_sourcing_setup_bash(workspace):
    domain = Domain()
    exe = workspace / 'install' / 'tsm_estimator' / 'lib' / 'tsm_estimator' / 'estimator_node'
    script = (f'source {workspace}/install/setup.bash && '
              f'exec {exe} --ros-args -p tilli.K:=25.0')
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain.id), ROS_AUTOMATIC_DISCOVERY_RANGE='LOCALHOST',
               ROS_LOG_DIR=str(workspace / 'ros-log'))
    proc = subprocess.Popen(['bash', '-c', script], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.STDOUT, text=True, start_new_session=True)
    try:
        time.sleep(3.0)
        assert proc.poll() is None, proc.stdout.read()
        os.killpg(proc.pid, signal.SIGINT)
        out, _ = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait()
        domain.release()
    assert proc.returncode == 0, out


def test_a_built_node_refuses_a_bad_parameter(workspace):
    exe = workspace / 'install' / 'tsm_plant' / 'lib' / 'tsm_plant' / 'plant_node'
    out = subprocess.run(['bash', '-c', f'source {workspace}/install/setup.bash && {exe} '
                          '--ros-args -p friction.n:=0.5'], capture_output=True, text=True,
                         timeout=60, env=dict(os.environ, ROS_LOG_DIR=str(workspace / 'ros-log')))
    assert out.returncode == 2
    assert 'friction.n = 0.5' in out.stderr and '>= 1' in out.stderr
