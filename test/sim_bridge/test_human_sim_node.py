"""The human_sim node over real DDS: rate, poses equal to the model, dropouts, sim time, exit.

And a reactive person watching the robot over DDS as the model does in process.
"""

import math
import time

import numpy as np
import pytest
import yaml
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import PoseStamped
from rosgraph_msgs.msg import Clock
from std_msgs.msg import String

from psm_tools.procs import NodeProcess, python_module_cmd
from psm_tools.waiting import wait_for
from sim_bridge.scenario import load_scenario
from sim_bridge.person import person_poses
from sim_bridge.reactive_person import ReactivePerson
from handover_node.config_files import resolve_scenario
from handover_node.interfaces import DIAGNOSTICS, HUMAN_TOPICS, STATE, TCP_POSE
from handover_node.ros.messages import ns_to_stamp, pose_stamped_msg
from handover_node.ros.qos import RELIABLE_QOS, SENSOR_QOS
from conftest import REPO
from ros_rig import Rig

pytestmark = [pytest.mark.ros, pytest.mark.integration]


class Listener(Rig):
    """An rclpy context with a node recording the three pose topics."""

    def __init__(self) -> None:
        """Create the context, node, subscriptions and executor."""
        super().__init__('human_sim_test_listener')
        for topic in HUMAN_TOPICS.values():
            self.record(PoseStamped, topic, SENSOR_QOS)


def _ns(msg: PoseStamped) -> int:
    """Return the header stamp in ns."""
    return msg.header.stamp.sec * 10**9 + msg.header.stamp.nanosec


def _xyz(msg: PoseStamped) -> np.ndarray:
    """Return the position."""
    p = msg.pose.position
    return np.array([p.x, p.y, p.z])


def _quat(msg: PoseStamped) -> np.ndarray:
    """Return the orientation (x, y, z, w)."""
    q = msg.pose.orientation
    return np.array([q.x, q.y, q.z, q.w])


@pytest.fixture
def listener():
    """Yield a Listener, closed afterwards."""
    lis = Listener()
    yield lis
    lis.close()


def test_publishes_model_poses_at_rate_with_dropout_and_exits(tmp_path, listener):
    """Poses equal person_poses at the stamp's timeline time, ~30 Hz, silent in the dropout."""
    # 8 s with the dropout at 5 s: the listener may discover the node seconds late on a busy
    # machine (with 4 s and a dropout at 2 s, a run under load saw its first pose at 3.2 s)
    scenario = {'name': 'ramp', 'duration': 8.0, 'seed': 0,
                'person': {'start': {'x': 1.1, 'y': 0.0, 'yaw': math.pi}},
                'timeline': [{'t': 0.0, 'left': 0.0, 'right': 0.0},
                             {'t': 8.0, 'left': 1.0, 'right': 0.5, 'x': 1.5, 'yaw': 2.5}],
                'perception': {'rate': 30.0, 'noise': 0.0, 'dropouts': [[5.0, 5.5]]}}
    path = tmp_path / 'ramp.yaml'
    path.write_text(yaml.safe_dump(scenario))
    s = load_scenario(path)
    proc = NodeProcess(python_module_cmd('sim_bridge.human_sim_node', '--ros-args', '-p',
                                         f'scenario:={path}', '-p', 'exit_at_end:=true'),
                       name='human_sim')
    try:
        assert wait_for(lambda: listener.msgs['/human/torso'] or not proc.running(), 20.0,
                        on_poll=lambda: listener.spin(0.05))
        listener.spin(0.1)
        assert wait_for(lambda: not proc.running(), 15.0, on_poll=lambda: listener.spin(0.05))
        listener.spin(0.2)
    finally:
        rc = proc.stop()
    assert rc == 0, proc.output
    assert "scenario 'ramp' finished" in proc.output
    torso = listener.msgs['/human/torso']
    assert len(torso) > 60, len(torso)
    # timeline time of the first received message from its torso x (x = 1.1 + 0.05 t)
    t_first = (torso[0].pose.position.x - 1.1) / 0.05
    ns0 = _ns(torso[0])
    times = []
    for topic, index in zip(HUMAN_TOPICS.values(), (0, 2, 3)):
        for msg in listener.msgs[topic]:
            assert msg.header.frame_id == 'panda_link0'
            t = t_first + (_ns(msg) - ns0) * 1e-9
            expected = person_poses(s, t)
            np.testing.assert_allclose(_xyz(msg), expected[index], atol=1e-6)
            np.testing.assert_allclose(_quat(msg), expected[1], atol=1e-6)
            if topic == '/human/torso':
                times.append(t)
    times = np.array(times)
    assert not np.any((times >= 5.0) & (times < 5.5)), 'published during the dropout'
    assert np.any((times > 4.8) & (times < 5.0)) and np.any((times >= 5.5) & (times < 5.7))
    assert times.max() <= s.duration + 0.1
    periods = np.diff(times)
    periods = periods[periods < 0.4]  # leave out the dropout gap
    assert np.median(periods) == pytest.approx(1 / 30, rel=0.1)
    assert len(listener.msgs['/human/left_hand']) == len(torso)


def test_sim_time_waits_for_clock_and_resolves_scenario_name(listener):
    """With use_sim_time nothing is published before /clock; stamps then follow /clock.

    The clock starts at 100 s (a replayed bag's) and ``timeline_start`` is negative: the
    scenario starts at the first sample.
    """
    clock_pub = listener.node.create_publisher(Clock, '/clock', 10)
    proc = NodeProcess(python_module_cmd('sim_bridge.human_sim_node', '--ros-args', '-p',
                                         'scenario:=left_hand', '-p', 'use_sim_time:=true',
                                         '-p', 'rate:=50.0', '-p', 'timeline_start:=-1.0'),
                       name='human_sim')
    try:
        assert proc.wait_for_output('human_sim ready', timeout=20.0), proc.output
        listener.spin(1.5)
        assert all(not m for m in listener.msgs.values()), 'published before /clock'
        sim_ns = 100 * 10**9
        start = time.monotonic()
        # the clock runs until 2 s of it have passed and the node has published 25 poses (a
        # loaded machine's discovery can take a second of them), for at most 10 s of wall time
        while time.monotonic() - start < 10.0 and (
                sim_ns < 102 * 10**9 or len(listener.msgs['/human/torso']) <= 25):
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(sim_ns, 10**9)
            clock_pub.publish(msg)
            listener.spin(0.005)
            sim_ns += 5_000_000
        listener.spin(0.2)
    finally:
        rc = proc.stop()
    assert rc == 0, proc.output
    assert 'left_hand.yaml' in proc.output
    torso = listener.msgs['/human/torso']
    assert len(torso) > 20, proc.output
    stamps = np.array([_ns(m) for m in torso])
    assert stamps.min() >= 100 * 10**9 and stamps.max() <= sim_ns
    sim_periods = np.diff(stamps) * 1e-9
    assert np.median(sim_periods) == pytest.approx(1 / 50, rel=0.3)
    path = resolve_scenario('left_hand')
    assert path.name == 'left_hand.yaml'
    expected = person_poses(load_scenario(path), 0.0)  # the person is still for the first 7 s
    for msg in listener.msgs['/human/left_hand']:
        np.testing.assert_allclose(_xyz(msg), expected[2], atol=1e-9)


def test_bad_scenario_fails_with_message(tmp_path):
    """A scenario file with an invalid field: exit 1 and one line naming the field."""
    path = tmp_path / 'bad.yaml'
    path.write_text('name: bad\nduration: 5\ntimeline: [{t: 1.0}, {t: 0.5}]\n')
    proc = NodeProcess(python_module_cmd('sim_bridge.human_sim_node', '--ros-args', '-p',
                                         f'scenario:={path}'), name='human_sim')
    assert proc.wait(timeout=30.0) == 1
    lines = [line for line in proc.output.splitlines() if line.strip()]
    assert lines[-1].startswith('human_sim: configuration error: '), proc.output
    assert 'timeline[1].t: times must increase, got 0.5 after 1.0' in lines[-1]
    assert 'Traceback' not in proc.output


def test_a_reactive_person_watches_the_robot_over_dds(listener):
    """human_sim's reactive person reads /psm/state and /robot/tcp_pose as the model does.

    On sim time the robot is shown holding the object at 1 s and its TCP heading to the
    person's right hand from 1.5 s; the follower offers that hand, at the time the same
    person decides in process; a TCP pose in another frame is counted as rejected.
    """
    path = REPO / 'config' / 'scenarios' / 'reactive' / 'follower.yaml'
    listener.record(DiagnosticArray, DIAGNOSTICS, RELIABLE_QOS)
    clock_pub = listener.node.create_publisher(Clock, '/clock', 10)
    state_pub = listener.publisher(String, STATE, RELIABLE_QOS)
    tcp_pub = listener.publisher(PoseStamped, TCP_POSE, RELIABLE_QOS)
    model = ReactivePerson(load_scenario(path), start_ns=0)
    start, goal = np.array([0.45, 0.0, 0.35]), model.goals(0.0)['right']
    proc = NodeProcess(python_module_cmd('sim_bridge.human_sim_node', '--ros-args', '-p',
                                         f'scenario:={path}', '-p', 'use_sim_time:=true'),
                       name='human_sim')
    try:
        assert proc.wait_for_output('human_sim ready', timeout=20.0), proc.output
        listener.spin(1.0)
        sim_ns, step = 0, 5_000_000
        while sim_ns <= 4 * 10**9:
            msg = Clock()
            msg.clock.sec, msg.clock.nanosec = divmod(sim_ns, 10**9)
            clock_pub.publish(msg)
            s = min(max((sim_ns * 1e-9 - 1.5) / 1.5, 0.0), 1.0)
            tcp = start + s * (goal - start)
            tcp_pub.publish(pose_stamped_msg(tcp, (0.0, 0.0, 0.0, 1.0), ns_to_stamp(sim_ns)))
            model.see_tcp(tcp, sim_ns)
            if sim_ns >= 10**9 and sim_ns % 100_000_000 == 0:
                state_pub.publish(String(data='state holding activation=1.000'))
                model.see_state('holding', sim_ns)
            if sim_ns % 33_333_333 < step:
                model.sample(sim_ns)
            if sim_ns == 2 * 10**9:
                tcp_pub.publish(pose_stamped_msg(tcp, (0.0, 0.0, 0.0, 1.0),
                                                 ns_to_stamp(sim_ns), 'elsewhere'))
            listener.spin(0.004)
            sim_ns += step
        listener.spin(1.5)
    finally:
        rc = proc.stop()
    assert rc == 0, proc.output
    (decision,) = model.decisions
    assert decision.hand == 'right' and decision.reason == 'follow'
    values = {kv.key: kv.value for kv in listener.msgs[DIAGNOSTICS][-1].status[0].values}
    assert values['tcp.rejected.frame'] == '1', values
    (seen,) = values['decisions'].split()
    t, hand, reason = seen.split(':')
    assert (hand, reason) == ('right', 'follow')
    assert float(t) == pytest.approx(decision.t, abs=0.1)
    right = listener.msgs['/human/right_hand']
    assert _xyz(right[-1])[0] < _xyz(right[0])[0] - 0.2  # the right hand came out
    left = listener.msgs['/human/left_hand']
    np.testing.assert_allclose(_xyz(left[-1]), _xyz(left[0]), atol=1e-9)
