"""Bags as rosbag2 Jazzy writes them: metadata fields, recorded QoS, type hashes in the
metadata and the MCAP channels, and an interrupted run marked as such."""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import yaml

from tsm_msgs_py import contract as c
from tsm_tools.analysis import analyze_bag
from tsm_tools.graph_runner import run_graph
from tsm_tools.scenarios import load

BIN = Path(sys.executable).parent
# What rosbag2 Jazzy (metadata version 9) writes for a publisher offering the contract's
# profile (reliable, volatile, keep-last 1000, the rest default): the policies by name,
# the unset durations as the rmw's "infinite" and the resolved liveliness.
JAZZY_QOS = [{'history': 'keep_last', 'depth': c.QOS_DEPTH, 'reliability': 'reliable', 'durability': 'volatile',
              'deadline': {'sec': 9223372036, 'nsec': 854775807},
              'lifespan': {'sec': 9223372036, 'nsec': 854775807},
              'liveliness': 'automatic',
              'liveliness_lease_duration': {'sec': 9223372036, 'nsec': 854775807},
              'avoid_ros_namespace_conventions': False}]


@pytest.fixture(scope='module')
def bag(tmp_path_factory) -> Path:
    path = tmp_path_factory.mktemp('fidelity') / 'bag'
    run_graph(load('experiment'), duration=1.0, mode='lockstep', bag=path, progress=False)
    return path


def test_metadata_fields_are_rosbag2_jazzys(bag):
    from rosbags.typesys import Stores, get_typestore
    store = get_typestore(Stores.ROS2_JAZZY)
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert (info['version'], info['storage_identifier'], info['ros_distro']) == (9, 'mcap', 'jazzy')
    assert set(info) >= {'relative_file_paths', 'duration', 'starting_time', 'message_count',
                         'topics_with_message_count', 'compression_format', 'compression_mode', 'files',
                         'custom_data'}
    topics = {t['topic_metadata']['name']: t['topic_metadata'] for t in info['topics_with_message_count']}
    assert set(topics) == {t.name for t in c.ALL_TOPICS}
    for name, meta in topics.items():
        assert meta['serialization_format'] == 'cdr'
        assert meta['offered_qos_profiles'] == JAZZY_QOS, name
        assert meta['type_description_hash'] == store.hash_rihs01(meta['type']), name
    assert info['custom_data']['run_complete'] == 'true'


def test_mcap_channels_carry_qos_and_type_hash(bag):
    from mcap.reader import make_reader
    info = yaml.safe_load((bag / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    hashes = {t['topic_metadata']['name']: t['topic_metadata']['type_description_hash']
              for t in info['topics_with_message_count']}
    with next(bag.glob('*.mcap')).open('rb') as fh:
        summary = make_reader(fh).get_summary()
    channels = list(summary.channels.values())
    assert {ch.topic for ch in channels} == set(hashes)
    for ch in channels:
        assert set(ch.metadata) == {'offered_qos_profiles', 'topic_type_hash'}
        assert ch.metadata['topic_type_hash'] == hashes[ch.topic]
        assert yaml.safe_load(ch.metadata['offered_qos_profiles']) == JAZZY_QOS


def test_an_interrupted_run_says_so(tmp_path):
    path = tmp_path / 'cut'
    p = subprocess.Popen([BIN / 'tsm-launch', '--scenario', 'experiment', '--duration', '600', '--bag', path,
                          '--no-progress'], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    deadline = time.monotonic() + 300
    while not any(path.glob('*.mcap')) or next(path.glob('*.mcap')).stat().st_size < 200_000:
        assert p.poll() is None and time.monotonic() < deadline, p.communicate()
        time.sleep(0.1)
    p.send_signal(signal.SIGINT)
    p.communicate(timeout=120)
    meta = yaml.safe_load((path / 'metadata.yaml').read_text())['rosbag2_bagfile_information']['custom_data']
    assert meta['run_complete'] == 'false' and meta['duration_s'] == '600.0'
    assert 0 < float(meta['recorded_until_s']) < 600
    report = analyze_bag(path)
    assert report.complete is False and report.samples < 60000
    r = subprocess.run([BIN / 'tsm-analyze', path, '--json'], capture_output=True, text=True, timeout=120)
    assert r.returncode == 0 and json.loads(r.stdout)['complete'] is False
    assert f'{path}: an interrupted run ({report.samples} samples' in r.stderr
    limits = Path(__file__).resolve().parents[1] / 'tsm_tools' / 'tsm_tools' / 'limits' / 'paper.yaml'
    r = subprocess.run([BIN / 'tsm-analyze', path, '--check', limits], capture_output=True, text=True, timeout=120)
    assert r.returncode == 1 and 'no limit can be checked on it' in r.stderr
