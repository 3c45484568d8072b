"""psm_node as a subprocess over DDS: outputs, layout, cues -> decisions, bad input, config."""

from __future__ import annotations

import math
import subprocess
import time

import numpy as np
import pytest
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from geometry_msgs.msg import PoseStamped
from handover_node.interfaces import LEFT_HAND, RELEASE_REFUSED as RELEASE_REFUSED_TOPIC
from handover_node.ros.psm_messages import matrix_from_msg
from handover_node.ros.qos import LATCHED_QOS, SENSOR_QOS
from std_msgs.msg import Bool
from psm_tools.procs import NodeProcess
from psm_tools.waiting import wait_for

from psm_node_fixtures import Harness, Person, pose_msg, psm_node_cmd, start_psm_node  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.integration]

STATES = ['home', 'at_object', 'holding', 'offer_left', 'offer_right']
EDGES = ['home->at_object', 'at_object->holding', 'holding->offer_left', 'holding->offer_right',
         'offer_left->home', 'offer_right->home', 'offer_left->holding', 'offer_right->holding']


@pytest.fixture
def node_and_harness():
    """Start psm_node (fast pick-up) and a harness publishing a ready person at 30 Hz."""
    proc = start_psm_node('gains.b_start:=0.1', 'gains.b_grasp:=0.01')
    harness = Harness(Person())
    yield proc, harness
    harness.close()
    proc.stop()


def state_is(h: Harness, prefix: str):
    """Return a predicate: the latest /psm/state starts with prefix."""
    return lambda: (h.last_state() or '').startswith(prefix)


def named_value(h: Harness, name: str, field: str) -> float:
    """Return position/effort of one named entry of the latest /psm/named."""
    with h.lock:
        msg = h.named[-1]
    return getattr(msg, field)[list(msg.name).index(name)]


def test_outputs_layout_and_decisions(node_and_harness):
    """Layout, ranges, sums, the named view, the latched graph; the decision follows the hand."""
    proc, h = node_and_harness
    assert wait_for(lambda: h.graph, 10.0), proc.output
    assert h.graph[0] == {'states': STATES, 'transitions': [e.split('->') for e in EDGES]}
    assert wait_for(state_is(h, 'state holding'), 20.0), (h.last_state(), proc.output)
    with h.lock:
        acts, phases, named = list(h.activations), list(h.phases), list(h.named)
    assert len(acts) > 200
    for msg in acts[-200:] + phases[-200:]:
        assert [d.label for d in msg.layout.dim] == ['successor', 'predecessor']
        assert [d.size for d in msg.layout.dim] == [5, 5] and len(msg.data) == 25
    for msg in acts:
        lam = matrix_from_msg(msg)
        assert np.all((lam >= 0.0) & (lam <= 1.0))
        edge = np.sort(lam[~np.eye(5, dtype=bool)])
        if edge[-2] < 1e-6:  # at most one transition active
            assert lam.sum() == pytest.approx(1.0, abs=1e-5)
        assert lam[0, 2] == 0.0  # holding -> home is no edge
    for msg in phases:
        assert np.all((matrix_from_msg(msg) >= 0.0) & (matrix_from_msg(msg) <= 1.0))
    msg = named[-1]
    assert list(msg.name) == EDGES + STATES
    assert len(msg.position) == len(msg.velocity) == len(msg.effort) == 13
    assert list(msg.position[8:]) == [0.0] * 5
    assert msg.header.stamp.sec > 0
    # /psm/state names holding as soon as it dominates, which can be at Λ = 0.49
    assert wait_for(lambda: named_value(h, 'holding', 'effort') > 0.5, 2.0)

    h.person.left = 1.0  # left hand out: reach to the left
    t0 = time.monotonic()
    assert wait_for(state_is(h, 'transition holding->offer_left'), 3.0), h.last_state()
    assert time.monotonic() - t0 < 2.0
    assert wait_for(state_is(h, 'state offer_left'), 5.0), h.last_state()
    with h.lock:
        assert not any(s.startswith('transition holding->offer_right') for s in h.state)
    cues = h.last_cues()
    assert cues['readiness'] == pytest.approx(1.0) and cues['extension_left'] > 0.95

    with h.lock:
        n_before = len(h.state)
    h.person.left, h.person.right = 0.0, 1.0  # the person switches hands
    assert wait_for(state_is(h, 'state offer_right'), 10.0), h.last_state()
    with h.lock:  # it withdrew to holding (never released on the old side)
        since = [s.split(' activation')[0] for s in h.state[n_before:]]
    seen = list(dict.fromkeys(since))
    # either retreat: the retract edge, or the reach run backwards (g_wrong reverses it)
    assert {'transition offer_left->holding', 'transition holding->offer_left'} & set(seen), seen
    assert 'transition holding->offer_right' in seen, seen
    assert not any(s.startswith('transition offer_left->home') for s in seen), seen

    assert wait_for(lambda: h.diagnostics, 3.0)
    diag = h.diagnostics[-1]
    assert 20.0 < float(diag['torso.rate']) < 40.0
    assert float(diag['tick.rate']) > 150.0
    assert diag['torso.rejected.nonfinite'] == '0'
    # the in-node latency of the poses to the Λ/Φ that used them (benchmarks report its size)
    assert int(diag['latency.samples']) > 0
    keys = [f'latency.pose_to_output_{k}_ms' for k in ('p50', 'p99', 'max')]
    p50, p99, worst = (float(diag[k]) for k in keys)
    assert 0.0 < p50 <= p99 <= worst


def test_bad_input_is_counted_and_stale_input_aborts(node_and_harness):
    """Check that bad poses are counted and ignored, and that silence mid-reach aborts."""
    proc, h = node_and_harness
    assert wait_for(state_is(h, 'state holding'), 20.0), (h.last_state(), proc.output)
    stamp = h.node.get_clock().now().to_msg()
    for _ in range(40):
        h.pubs['torso'].publish(pose_msg((math.nan, 0.0, 0.45), (0, 0, 1, 0), stamp,
                                         'panda_link0'))
        h.pubs['left_hand'].publish(pose_msg((0.6, 0.2, 0.4), (0, 0, 1, 0), stamp, 'world'))
        h.pubs['right_hand'].publish(pose_msg((0.6, -0.2, 0.4), (0, 0, 0.3, 0.3), stamp,
                                              'panda_link0'))
        time.sleep(0.005)

    def counted():
        d = h.diagnostics[-1] if h.diagnostics else {}
        return (int(d.get('torso.rejected.nonfinite', 0)) >= 35
                and int(d.get('left_hand.rejected.wrong_frame', 0)) >= 35
                and int(d.get('right_hand.rejected.bad_quaternion', 0)) >= 35)
    assert wait_for(counted, 4.0), h.diagnostics[-1:]
    d = h.diagnostics[-1]
    assert int(d['torso.rejected.nonfinite']) <= 40 and int(d['rejected.total']) <= 120
    assert h.last_cues()['readiness'] == pytest.approx(1.0)  # the good stream still counts
    with h.lock:
        assert all(np.all(np.isfinite(m.data)) for m in h.activations)

    h.person.left = 1.0
    assert wait_for(lambda: named_value(h, 'holding->offer_left', 'position') > 0.3
                    and named_value(h, 'holding->offer_left', 'effort') > 0.3, 5.0)
    h.publishing = False  # perception goes silent mid-reach
    with h.lock:
        k0 = len(h.named)
    assert wait_for(state_is(h, 'state holding'), 6.0), h.last_state()
    assert h.last_cues()['readiness'] == 0.0
    with h.lock:
        later = h.named[k0:]
    assert max(m.effort[8 + 3] for m in later) < 0.6  # offer_left never completed
    assert wait_for(lambda: float(h.diagnostics[-1]['torso.age']) > 0.5, 3.0)


def test_a_second_publisher_of_a_hand_is_a_conflict_not_a_hand(node_and_harness):
    """Two sources of /human/left_hand: every pose is rejected, the fake hand starts no reach."""
    proc, h = node_and_harness
    assert wait_for(state_is(h, 'state holding'), 20.0), (h.last_state(), proc.output)
    second = h.node.create_publisher(PoseStamped, LEFT_HAND, SENSOR_QOS)
    try:
        start = time.monotonic()
        while time.monotonic() - start < 2.0:  # a left hand held out, from another tracker
            stamp = h.node.get_clock().now().to_msg()
            second.publish(pose_msg((0.65, -0.2, 0.95), (0, 0, 1, 0), stamp, 'panda_link0'))
            time.sleep(1 / 30)
            assert named_value(h, 'holding->offer_left', 'effort') < 0.05
        assert wait_for(lambda: int(h.diagnostics[-1].get('left_hand.rejected.conflict', 0))
                        >= 40, 3.0), h.diagnostics[-1:]
    finally:
        h.node.destroy_publisher(second)
    assert h.last_cues()['extension_left'] == 0.0


def test_release_refused_reaches_the_core(node_and_harness):
    """The controller's latched interlock state arrives over DDS and shows in /diagnostics."""
    proc, h = node_and_harness
    pub = h.node.create_publisher(Bool, RELEASE_REFUSED_TOPIC, LATCHED_QOS)
    try:
        for value in (True, False):
            pub.publish(Bool(data=value))
            assert wait_for(lambda: h.diagnostics and h.diagnostics[-1].get('release.refused')
                            == str(value), 5.0), (h.diagnostics[-1:], proc.output)
        assert h.diagnostics[-1]['release.blocked'] == '0'  # no release had begun
    finally:
        h.node.destroy_publisher(pub)


def test_runtime_parameters(node_and_harness):
    """Gains and thresholds change at run time, invalid values and read-only ones are refused."""
    proc, h = node_and_harness
    assert wait_for(lambda: h.cues, 10.0)
    client = AsyncParameterClient(h.node, 'psm_node')
    assert client.wait_for_services(timeout_sec=10.0)

    def set_params(*params):
        future = client.set_parameters(list(params))
        assert wait_for(future.done, 10.0)
        return [r.successful for r in future.result().results]

    assert set_params(Parameter('gains.g_decisive', value=7.0)) == [True]
    assert set_params(Parameter('cues.ready_distance_near', value=5.0)) == [False]
    assert set_params(Parameter('rate', value=100.0)) == [False]
    assert set_params(Parameter('gains.g_decisive', value=float('nan'))) == [False]
    assert h.last_cues()['proximity'] == pytest.approx(1.0)
    assert set_params(Parameter('cues.ready_distance_near', value=0.5),
                      Parameter('cues.ready_distance_far', value=0.9)) == [True, True]
    assert wait_for(lambda: h.last_cues()['proximity'] == 0.0, 3.0), h.last_cues()
    assert h.last_cues()['readiness'] == 0.0


@pytest.mark.parametrize('edit, field', [
    (lambda d: d['mapping']['bias'].__setitem__('holding->offer_left', 'b_reach * extention_left'),
     "mapping.bias['holding->offer_left']: unknown name 'extention_left'"),
    (lambda d: d['graph']['transitions'].append(['holding', 'nowhere']), 'graph: '),
    (lambda d: d['mapping']['greediness'].__setitem__('offer_up', 1.0),
     "mapping.greediness['offer_up']: unknown state"),
])
def test_malformed_config_fails_at_start(tmp_path, repo_root, edit, field):
    """A bad handover file: non-zero exit, the field named on stderr."""
    import yaml
    data = yaml.safe_load((repo_root / 'config' / 'handover.yaml').read_text())
    edit(data)
    path = tmp_path / 'bad.yaml'
    path.write_text(yaml.safe_dump(data))
    res = subprocess.run(psm_node_cmd(f'handover_file:={path}'), capture_output=True,
                         text=True, timeout=30)
    assert res.returncode != 0
    assert field in res.stderr, res.stderr


def test_bad_parameters_fail_at_start(repo_root):
    """Inverted thresholds or an unknown behaviour: non-zero exit naming the field."""
    res = subprocess.run(psm_node_cmd('cues.ready_distance_near:=3.0', 'behaviour:=psm'),
                         capture_output=True, text=True, timeout=30)
    assert res.returncode == 1 and 'ready_distance_near' in res.stderr, res.stderr
    res = subprocess.run(psm_node_cmd('behaviour:=magic'), capture_output=True, text=True,
                         timeout=30)
    assert res.returncode == 1 and 'behaviour' in res.stderr, res.stderr


def test_a_node_that_fails_to_start_shows_its_log_and_is_stopped():
    """start_psm_node raises with the node's own log when the node exits before its log line."""
    with pytest.raises(RuntimeError, match=r'(?s)psm_node did not start:.*behaviour'):
        start_psm_node('behaviour:=magic')


def test_params_file_is_loaded(repo_root):
    """``--ros-args --params-file config/psm_node.yaml`` starts the node with those values."""
    cmd = psm_node_cmd() + ['--params-file', str(repo_root / 'config' / 'psm_node.yaml'),
                            '-p', 'rate:=300.0']
    proc = NodeProcess(cmd, name='psm_node_params')
    try:
        assert proc.wait_for_output('300 Hz', timeout=20.0), proc.output
    finally:
        proc.stop()


@pytest.mark.parametrize('late', [None, 1.0])
def test_a_started_node_reads_an_event_history_that_comes_after_the_match(late):
    """History 1 s after the match (a writer's next heartbeat) is read; no history: home.

    A reliable writer that has not matched the new reader when the reader matched it sends its
    transient-local history only later; psm_node must wait for it, not start at ``home``.
    """
    import rclpy
    from rclpy.node import Node
    from std_msgs.msg import String
    from handover_node.decision.parameters import RESUME_HISTORY_WAIT
    from handover_node.interfaces import EVENTS
    from handover_node.ros.qos import EVENTS_QOS
    context = rclpy.Context()
    rclpy.init(context=context)
    node = Node('psm_test_events', context=context)
    pub = node.create_publisher(String, EVENTS, EVENTS_QOS)
    proc = NodeProcess(psm_node_cmd(), name='psm_node_late_events')
    try:
        assert wait_for(lambda: pub.get_subscription_count() > 0, 20.0), proc.output
        if late is not None:
            time.sleep(late)
            for event in ('reset', 'grasped'):
                pub.publish(String(data=event))
        expected = ('resuming at holding ' if late is not None
                    else 'its publisher sent no /handover/events within '
                    f'{RESUME_HISTORY_WAIT:g} s')
        assert proc.wait_for_output(expected, timeout=RESUME_HISTORY_WAIT + 20.0), proc.output
    finally:
        proc.stop()
        node.destroy_node()
        rclpy.shutdown(context=context)
