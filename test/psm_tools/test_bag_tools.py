"""psm-bag-play and psm-bag-record over real DDS: round trip, /clock, clean stops, bad input."""

import pathlib
import signal
import time

import numpy as np
import pytest
import yaml

from bag_fixtures import DURATION_S, make_bag, QOS, START_NS, TOPICS
from psm_tools.bagio import bag_info, messages_equal, read_messages, read_recorded, \
    typestore, write_bag
from psm_tools.procs import NodeProcess, python_module_cmd
from psm_tools.waiting import wait_for

pytestmark = [pytest.mark.ros, pytest.mark.integration]


def _recorder(out: pathlib.Path, *topics: str, extra=()) -> NodeProcess:
    """Start psm-bag-record and wait until it runs."""
    proc = NodeProcess(python_module_cmd('psm_tools.bag_record', '--out', str(out), *extra,
                                         *topics), name='record')
    assert proc.wait_for_output('recording to', timeout=20.0), proc.output
    return proc


def _player(bag: pathlib.Path, *extra: str) -> NodeProcess:
    """Start psm-bag-play, waiting for the recorder's subscriptions before playing."""
    return NodeProcess(python_module_cmd('psm_tools.bag_play', str(bag), '--wait-subscribers',
                                         '20', '--delay', '0.3', *extra), name='play')


def _by_topic(messages):
    """Group [(topic, t, msg)] into {topic: [(t, msg)]}."""
    out = {}
    for topic, t_ns, msg in messages:
        out.setdefault(topic, []).append((t_ns, msg))
    return out


def test_read_recorded_keeps_the_order_written_when_the_clock_went_back(tmp_path):
    """A clock that starts again: time order interleaves the two streams, write order not."""
    string = typestore().types['std_msgs/msg/String']
    times = [1.0, 2.0, 3.0, 0.5, 1.5]  # a restarted simulator's clock from 0.5 s on
    write_bag(tmp_path / 'bag', [('/events', 'std_msgs/msg/String', int(t * 1e9),
                                  string(data=f'{k}')) for k, t in enumerate(times)])
    assert [m.data for _, _, m in read_recorded(tmp_path / 'bag')] == ['0', '1', '2', '3', '4']
    assert [m.data for _, _, m in read_messages(tmp_path / 'bag')] == ['3', '0', '4', '1', '2']


@pytest.mark.parametrize('storage', ['mcap', 'sqlite3'])
def test_play_record_round_trip(tmp_path, storage):
    """Every message played comes back identical, with the recorded timing, in a sane bag."""
    src = make_bag(tmp_path / 'src', storage=storage)
    out = tmp_path / 'rec'
    rec = _recorder(out, *TOPICS)
    try:
        play = _player(src)
        assert play.wait(timeout=60.0) == 0, play.output
        time.sleep(0.5)
    finally:
        rc = rec.stop()
    assert rc == 0, rec.output
    assert '4 topics, 174 messages' in rec.output

    original = _by_topic(read_messages(src))
    recorded = _by_topic(read_messages(out))
    assert set(recorded) == set(TOPICS)
    for topic in TOPICS:
        orig, got = original[topic], recorded[topic]
        assert len(got) == len(orig), topic
        for (_, a), (_, b) in zip(orig, got):
            assert messages_equal(a, b), (topic, a, b)
        if len(orig) > 10:
            lag = (np.array([t for t, _ in got], dtype=float)
                   - np.array([t for t, _ in orig], dtype=float)) * 1e-9
            err = np.abs(lag - np.median(lag))  # receive-time jitter around the constant offset
            assert np.median(err) < 0.01, (topic, np.median(err))
            assert err.max() < 0.3, (topic, err.max())
    # a field-by-field spot check, independent of messages_equal
    pose = recorded['/human/left_hand'][10][1]
    assert pose.header.frame_id == 'panda_link0'
    assert pose.pose.position.x == pytest.approx(1.0 - 0.1 * 0.2)
    assert pose.header.stamp.sec * 10**9 + pose.header.stamp.nanosec == START_NS + 200_000_000
    js = recorded['/joint_states'][3][1]
    assert list(js.name)[-1] == 'panda_finger_joint2'
    np.testing.assert_allclose(js.position, [0.1 * j + 0.06 for j in range(9)])
    arr = recorded['/psm/activations'][2][1]
    assert [d.label for d in arr.layout.dim] == ['successor', 'predecessor']
    assert [m.data for _, m in recorded['/psm/state']][0] == 'holding (0.93)'

    info = bag_info(out)
    assert info['storage'] == 'mcap' and info['version'] == 9
    assert info['message_count'] == 174
    assert info['duration_s'] == pytest.approx(DURATION_S, abs=0.3)
    meta = yaml.safe_load((out / 'metadata.yaml').read_text())['rosbag2_bagfile_information']
    assert meta['relative_file_paths'] == ['rec.mcap']
    assert (out / 'rec.mcap').is_file()
    counts = {e['topic_metadata']['name']: e['message_count']
              for e in meta['topics_with_message_count']}
    assert counts == {t: len(v) for t, v in original.items()}
    offered = {e['topic_metadata']['name']: e['topic_metadata']['offered_qos_profiles']
               for e in meta['topics_with_message_count']}
    assert offered['/human/left_hand'][0]['reliability'] == 'best_effort'
    assert offered['/psm/state'][0]['durability'] == 'transient_local'
    assert info['topics']['/joint_states']['qos'][0].reliability == QOS['/joint_states'][0] \
        .reliability


def test_clock_is_monotonic_and_follows_bag_time(tmp_path):
    """--clock publishes /clock at about HZ following bag time, monotonic across --loop passes."""
    src = make_bag(tmp_path / 'src')
    out = tmp_path / 'clock'
    rec = _recorder(out, '/clock', '/human/left_hand')
    try:
        play = _player(src, '--clock', '100', '--rate', '2', '--loop', '--topics',
                       '/human/left_hand')
        assert rec.wait_for_output('subscribed /clock', timeout=20.0), rec.output
        t0 = time.monotonic()
        time.sleep(2.6)  # 2 s of bag at rate 2: more than two passes
        assert play.stop() in (0, 130), play.output
        wall = time.monotonic() - t0
        time.sleep(0.3)
    finally:
        rec.stop()
    clocks = np.array([m.clock.sec * 10**9 + m.clock.nanosec
                       for _, _, m in read_messages(out, ['/clock'])], dtype=np.int64)
    assert len(clocks) > 50
    assert np.all(np.diff(clocks) >= 0), 'clock went back'
    assert clocks[0] >= START_NS
    span = (clocks[-1] - clocks[0]) * 1e-9
    assert span > 1.2 * DURATION_S, span  # looped: beyond one pass of bag time
    assert span < 2.0 * wall + 0.5  # rate 2: bag time runs about twice the wall time
    rate = len(clocks) / wall
    assert rate > 60.0, rate  # 100 Hz plus one per message, minus start-up


@pytest.mark.parametrize('sig', [signal.SIGINT, signal.SIGTERM])
def test_signal_during_recording_leaves_readable_bag(tmp_path, sig):
    """Stopping the recorder mid-stream with SIGINT or SIGTERM writes a complete bag."""
    src = make_bag(tmp_path / 'src')
    out = tmp_path / 'rec'
    rec = _recorder(out, '/human/left_hand', '/joint_states')
    play = _player(src, '--loop', '--quiet', '--topics', '/human/left_hand', '/joint_states')
    try:
        assert rec.wait_for_output('all 2 requested topics subscribed', timeout=20.0)
        time.sleep(1.5)
        rec._signal(sig, group=False)
        assert rec.wait(timeout=10.0) == 0, rec.output
    finally:
        play.stop()
        rec.stop()
    info = bag_info(out)
    counts = {t: e['count'] for t, e in info['topics'].items()}
    assert counts['/human/left_hand'] > 10 and counts['/joint_states'] > 5
    assert sum(counts.values()) == len(read_messages(out)) == info['message_count']


def test_bad_arguments(tmp_path):
    """A missing bag, an existing output dir and a bad rate exit with code 2 and a message."""
    play = NodeProcess(python_module_cmd('psm_tools.bag_play', str(tmp_path / 'nope')))
    assert play.wait(timeout=30.0) == 2
    assert 'not a rosbag2 bag' in play.output
    src = make_bag(tmp_path / 'src')
    play = NodeProcess(python_module_cmd('psm_tools.bag_play', str(src), '--rate', '0'))
    assert play.wait(timeout=30.0) == 2
    assert '--rate' in play.output
    rec = NodeProcess(python_module_cmd('psm_tools.bag_record', '--out', str(src), '/x'))
    assert rec.wait(timeout=30.0) == 2
    assert 'exists' in rec.output
    assert wait_for(lambda: not rec.running(), timeout=1.0)
