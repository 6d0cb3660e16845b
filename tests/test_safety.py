"""Faults and bad input: the joint is never driven blindly and the run's numbers hold."""

from __future__ import annotations

import functools
import json
import os
import re
import signal
import subprocess
import time
from pathlib import Path

import numpy as np
import pytest

from graph_helpers import (BIN, hold_node_then_stop, kill_node, node_pid, run_beside, run_until, shared_domain_env,
                           wait_for)
from tsm_msgs_py import contract as c, trust
from tsm_tools.bags.bag import read_series
from tsm_tools.graph.graph_runner import run_graph
from tsm_tools.scenarios import load

HERE = Path(__file__).parent
# Alone on the machine: it kills nodes and asserts that no Fast DDS segment is left in
# /dev/shm, which another test's graph would hold meanwhile.
pytestmark = pytest.mark.serial


def diagnostics(bag: Path) -> list[tuple[int, str, int, str, dict]]:
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore
    out = []
    with AnyReader([bag], default_typestore=get_typestore(Stores.ROS2_JAZZY)) as reader:
        conns = [x for x in reader.connections if x.topic == c.DIAGNOSTICS]
        for conn, _, raw in reader.messages(connections=conns):
            msg = reader.deserialize(raw, conn.msgtype)
            t = msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec     # the node's time
            for st in msg.status:
                out.append((t, st.name, int(st.level), st.message, {kv.key: kv.value for kv in st.values}))
    return out


def test_killed_estimator_trips_the_watchdog_within_n_plus_one_periods(tmp_path):
    n = 3
    params = tmp_path / 'fast-safety.yaml'
    params.write_text('tsm_plant:\n  ros__parameters:\n    command_timeout: 0.2\n'
                      f'tsm_controller:\n  ros__parameters:\n    watchdog:\n      periods: {n}\n')
    bag = tmp_path / 'run'
    proc, err = run_until(bag, tmp_path, '--params', str(params), '--grace', '4', size=1_000_000,
                          then=lambda p: kill_node(p, 'estimator_node'))
    assert proc.returncode == 1
    assert 'tsm_estimator' in err.splitlines()[0]
    s = read_series(bag, [c.ESTIMATE, c.REFERENCE, c.COMMAND])
    # SIGKILL can land between the estimator's sends to its readers, so its last estimate
    # may reach the controller and not the recorder, or the recorder and not the
    # controller. The controller publishes a reference for every estimate it acts on (and
    # none on a trip): that is the last estimate it had.
    last_estimate = int(s[c.REFERENCE].stamps[-1])
    assert abs(last_estimate - int(s[c.ESTIMATE].stamps[-1])) <= 10_000_000
    cmd = s[c.COMMAND]
    after = cmd.stamps > last_estimate
    assert after.any(), 'no command after the estimator died'
    first = int(cmd.stamps[after][0])
    assert first - last_estimate <= (n + 1) * 10_000_000
    assert np.all(cmd.effort[after, 0] == 0.0)
    # What the killed node left in /dev/shm is gone with the run.
    from tsm_tools.graph import shm
    assert shm.clean(min_age=0.0) == []
    events = diagnostics(bag)
    trips = [e for e in events if e[1] == 'tsm_controller' and 'watchdog tripped' in e[3]]
    assert len(trips) == 1 and trips[0][2] == 2 and trips[0][0] == first
    timeouts = [e for e in events if e[1] == 'tsm_plant' and 'no command within' in e[3]]
    assert 1 <= len(timeouts) <= n


def test_malformed_messages_are_rejected_and_change_nothing(tmp_path):
    clean = run_graph(load('experiment').with_seed(6), duration=40.0, mode='lockstep',
                      bag=tmp_path / 'clean', progress=False)
    domain_id, env = shared_domain_env(tmp_path)
    bag = tmp_path / 'dirty'
    # The injector signs with the run's key, so its messages pass the tag and meet the
    # checks behind it (test_trust covers unsigned ones).
    key = trust.new_key()
    env[trust.KEY_ENV] = env['TSM_INJECT_KEY'] = key
    inj, launch = run_beside(
        [str(HERE / 'injector.py'), '25'],
        ['--scenario', 'experiment', '--seed', '6', '--duration', '40', '--bag', str(bag),
         '--domain-id', str(domain_id), '--no-progress', '--json'],
        cwd=tmp_path, helper_env=env, launch_env=env)
    assert inj.returncode == 0, (inj.stderr, launch.stderr[-2000:])
    assert int(inj.stdout.strip()) == 200
    assert launch.returncode == 0, launch.stderr
    out = launch.stdout
    dirty = json.loads(out.strip().splitlines()[-1])
    # Bit for bit the same run: nothing injected reached an integrator or an adaptive law.
    assert dirty['mse_encoder'] == clean.mse_encoder and dirty['mse_truth'] == clean.mse_truth
    truth = read_series(bag, [c.TRUTH])[c.TRUTH]
    assert np.all(np.isfinite(truth.position)) and np.all(np.isfinite(truth.velocity))
    np.testing.assert_array_equal(read_series(clean.bag, [c.COMMAND])[c.COMMAND].effort,
                                  read_series(bag, [c.COMMAND])[c.COMMAND].effort[:4000])
    events = diagnostics(bag)
    last = {}
    for _, name, _, _, values in events:
        last[name] = values
    for node in ('tsm_plant', 'tsm_estimator'):
        counts = {k: int(v) for k, v in last[node].items()}
        for kind in ('non-finite', 'length', 'names'):
            assert counts.get(f'rejected_{kind}', 0) >= 1, (node, counts)
    # Every one of the 100 messages a node received was refused, none accepted.
    state = read_series(bag, [c.PLANT_STATE])[c.PLANT_STATE]
    assert int(state.column('position', 'rejected_commands')[-1]) <= 100


def test_frozen_estimator_backlog_never_reaches_the_control_law(tmp_path):
    """Realtime: the estimator held 2 s (SIGSTOP) answers the queued samples in a burst on
    SIGCONT; the controller acts on none of them, and its events are stamped in order."""
    bag = tmp_path / 'frozen'
    # Reliable delivery repairs what the stopped reader missed before it hands on
    # anything newer: the backlog can take a few seconds to arrive.
    freeze = functools.partial(hold_node_then_stop, module='estimator_node', held=2.0, after=6.0)
    proc, err = run_until(bag, tmp_path, '--mode', 'realtime', size=300_000, then=freeze)
    assert proc.returncode == 130, err
    s = read_series(bag, [c.ESTIMATE, c.REFERENCE, c.COMMAND, c.ENCODERS])
    acted = s[c.REFERENCE].stamps          # one reference per estimate the law acted on
    gaps = np.diff(acted)
    k = int(np.argmax(gaps))
    assert gaps[k] >= 1.8e9, 'the controller acted on estimates queued during the freeze'
    # The estimator did answer those samples (in the burst): they are in the bag.
    est = s[c.ESTIMATE].stamps
    assert np.sum((est > acted[k]) & (est < acted[k + 1])) >= 150
    # Control resumed, and no command was sent for a sample the plant never published.
    assert acted.size > k + 50
    assert s[c.COMMAND].stamps.max() <= s[c.ENCODERS].stamps.max()
    events = [e for e in diagnostics(bag) if e[1] == 'tsm_controller']
    stamps = [e[0] for e in events]
    assert stamps == sorted(stamps)
    kinds = [e[3] for e in events if 'watchdog' in e[3]]
    assert kinds[:2] == ['watchdog tripped: zero torque', 'watchdog cleared: control resumed'], kinds


def test_lockstep_run_resumes_after_an_estimator_stall_longer_than_the_stamp_lead(tmp_path):
    """The estimator held 3 s in lockstep: the controller trips and answers every sample
    with zero torque, so the plant runs on, past STAMP_LEAD; once the estimator runs
    again, the controller acts on none of the samples it missed and control resumes."""
    params = tmp_path / 'fast.yaml'
    params.write_text('tsm_plant:\n  ros__parameters:\n    command_timeout: 0.2\n')
    # After SIGCONT the estimator works through its backlog while the plant, answered by
    # the watchdog, runs free: control resumes once it has caught up, which takes longer
    # on a loaded machine (seen: 3 s after SIGCONT under the full suite).
    stall = functools.partial(hold_node_then_stop, module='estimator_node', held=3.0, after=8.0)
    bag = tmp_path / 'stalled'
    proc, err = run_until(bag, tmp_path, '--params', str(params), size=300_000, then=stall)
    assert proc.returncode == 130, err
    s = read_series(bag, [c.ENCODERS, c.REFERENCE])
    acted = s[c.REFERENCE].stamps
    gaps = np.diff(acted)
    k = int(np.argmax(gaps))
    assert gaps[k] > c.STAMP_LEAD * 10_000_000, 'the stall did not outrun the stamp lead'
    assert acted.size - (k + 1) >= 20, 'control did not resume after the stall'
    # The estimator did answer the missed samples (the backlog), the controller none.
    est = s[c.ESTIMATE].stamps if c.ESTIMATE in s else read_series(bag, [c.ESTIMATE])[c.ESTIMATE].stamps
    assert np.sum((est > acted[k]) & (est < acted[k + 1])) >= 50


def test_a_lockstep_run_with_steps_without_control_is_not_clean_and_says_why(tmp_path):
    """The estimator held mid-run: the plant times out on the command it waits for
    (zero torque for that step) and goes on, so the run ends as planned, but not clean:
    tsm-launch exits 3 naming the time-outs, the bag's problems say them, tsm-analyze agrees."""
    from tsm_tools.bags.bag import custom_data

    def hold(proc) -> None:
        # Held until the plant's log says it timed out: a fixed hold can fall wholly in a
        # spell where the plant waits on a slow recorder (backpressure), not on a command.
        pid = node_pid(proc, 'estimator_node')
        log = Path(os.readlink(f'/proc/{node_pid(proc, "plant_node")}/cwd')) / f'{c.NODE_NAMES[c.PLANT]}.log'
        os.kill(pid, signal.SIGSTOP)
        try:
            wait_for(lambda: 'no command within' in log.read_text(errors='replace'), 120, 'a command time-out')
        finally:
            os.kill(pid, signal.SIGCONT)

    bag = tmp_path / 'held'
    proc, err = run_until(bag, tmp_path, '--duration', '20', size=200_000, then=hold)
    assert proc.returncode == 3, err
    last = err.strip().splitlines()[-1]
    assert re.fullmatch(rf'tsm-launch: error: the run is not clean \({re.escape(str(bag))}\): '
                        r'\d+ command time-outs \(zero torque for those steps\)', last), last
    meta = custom_data(bag)
    assert meta['run_complete'] == 'true' and json.loads(meta['problems']) == [last.split('): ', 1)[1]]
    out = subprocess.run([str(BIN / 'tsm-analyze'), str(bag), '--json'], capture_output=True, text=True)
    report = json.loads(out.stdout)
    assert out.returncode == 0 and report['complete'] is False and report['faults'] >= 1, report
    assert report['problems'] == json.loads(meta['problems']) and report['samples'] == 2000
    assert f'{bag}: not complete: ' in out.stderr


def test_a_run_that_makes_no_progress_is_stopped_naming_what_stalled(tmp_path):
    """The recorder held (SIGSTOP) well past --stall-timeout: the plant waits at its
    backpressure bound, nothing moves, and tsm-launch stops the run after the stall
    timeout with one line naming the recorder, instead of hanging."""
    stall = 11.0    # the least it can be: 11 command time-outs of 1 s

    def hold(proc) -> None:
        pid = node_pid(proc, 'recorder_node')
        os.kill(pid, signal.SIGSTOP)
        time.sleep(stall + 6.0)
        os.kill(pid, signal.SIGCONT)

    bag = tmp_path / 'stalled'
    proc, err = run_until(bag, tmp_path, '--stall-timeout', str(stall), size=100_000, then=hold)
    assert proc.returncode == 1, err
    first = err.strip().splitlines()[0]
    assert first.startswith(f'tsm-launch: error: the run made no progress for {stall:g} s: stalled: '
                            'tsm_recorder (the plant waits for it to catch up)'), err


def test_a_run_of_a_half_period_length_is_clean(tmp_path):
    """0.295 s: the run makes round(0.295/0.01) = 29 samples (the float quotient is 29.4999…);
    the recorder, the analysis and tsm-launch count the same 29."""
    bag = tmp_path / 'short'
    out = subprocess.run([str(BIN / 'tsm-launch'), '--scenario', 'experiment', '--duration', '0.295', '--bag', str(bag),
                          '--no-progress', '--json'], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    result = json.loads(out.stdout.strip().splitlines()[-1])
    assert result['samples'] == 29 and result['problems'] == []
