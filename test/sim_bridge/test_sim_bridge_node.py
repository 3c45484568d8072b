"""The sim_bridge node over real DDS: commands in, joint states out, reset, pause, bad input."""

from __future__ import annotations

import math
import signal
import time

import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import (DurabilityPolicy, HistoryPolicy, QoSProfile,  # noqa: E402
                       ReliabilityPolicy)
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray, String  # noqa: E402
from std_srvs.srv import SetBool, Trigger  # noqa: E402

from diagnostics import status_values  # noqa: E402
from psm_tools.procs import NodeProcess, python_module_cmd  # noqa: E402
from psm_tools.waiting import wait_for  # noqa: E402
from handover_node.robot import Q_HOME  # noqa: E402
from handover_node.ros.qos import RELIABLE_QOS, SENSOR_QOS  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.sim, pytest.mark.integration]

EVENTS_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                        reliability=ReliabilityPolicy.RELIABLE,
                        durability=DurabilityPolicy.TRANSIENT_LOCAL)


class Probe:
    """A test-side node that records the bridge's outputs and sends commands."""

    def __init__(self) -> None:
        """Create the node, subscriptions, publishers and service clients."""
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = rclpy.create_node('sim_bridge_probe', context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        self.joints: list[JointState] = []
        self.clock: list[float] = []
        self.events: list[str] = []
        self.diag: list[dict] = []
        self.node.create_subscription(JointState, '/joint_states', self.joints.append, 10)
        self.node.create_subscription(
            Clock, '/clock', lambda m: self.clock.append(m.clock.sec + m.clock.nanosec * 1e-9),
            10)
        self.node.create_subscription(String, '/handover/events',
                                      lambda m: self.events.append(m.data), EVENTS_QOS)
        self.node.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, 10)
        self.arm = self.node.create_publisher(Float64MultiArray, '/arm_controller/commands', 10)
        self.grip = self.node.create_publisher(Float64MultiArray,
                                               '/gripper_controller/commands', 10)
        self.reset = self.node.create_client(Trigger, '/sim_bridge/reset')
        self.pause = self.node.create_client(SetBool, '/sim_bridge/set_pause')

    def _on_diag(self, msg: DiagnosticArray) -> None:
        """Keep the sim_bridge status values, decoded."""
        for status in msg.status:
            if status.name == 'sim_bridge':
                self.diag.append(status_values(status))

    def spin(self, duration: float = 0.01) -> None:
        """Process at most one callback, waiting up to ``duration`` seconds for it."""
        self.executor.spin_once(timeout_sec=duration)

    def spin_for(self, seconds: float) -> None:
        """Process every callback that arrives during a window of ``seconds`` of wall time."""
        end = time.monotonic() + seconds
        while (left := end - time.monotonic()) > 0.0:
            self.executor.spin_once(timeout_sec=min(left, 0.01))

    def wait(self, predicate, timeout: float, what: str):
        """Spin until ``predicate()`` is truthy; fail the test on timeout."""
        return wait_for(predicate, timeout, period=0.005, on_poll=lambda: self.spin(0.01),
                        raise_on_timeout=True, what=what)

    def call(self, client, request, timeout: float = 10.0):
        """Call a service and return its response."""
        self.wait(client.service_is_ready, timeout, f'service {client.srv_name}')
        future = client.call_async(request)
        self.executor.spin_until_future_complete(future, timeout_sec=timeout)
        assert future.done(), f'{client.srv_name} did not answer'
        return future.result()

    def close(self) -> None:
        """Destroy the node and shut the context down."""
        self.executor.shutdown()
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)


@pytest.fixture()
def bridge():
    """Run the sim_bridge node at 2x real time as a subprocess, and a probe node; stop both."""
    proc = NodeProcess(python_module_cmd('sim_bridge.bridge_node', '--ros-args',
                                         '-p', 'real_time_factor:=2.0',
                                         '-p', 'command_timeout:=0.3',
                                         '-p', 'command_jump_limit:=0.0',
                                         '-p', 'start_when_connected:=false'), name='sim_bridge')
    probe = Probe()
    try:
        assert proc.wait_for_output('sim_bridge ready', 30.0), proc.output
        probe.wait(lambda: len(probe.joints) > 5, 15.0, 'joint states')
        yield proc, probe
    finally:
        probe.close()
        code = proc.stop(timeout=10.0)
        assert code in (0, -signal.SIGINT), f'exit code {code}\n{proc.output}'


def _q(msg: JointState) -> list[float]:
    """Return the 9 positions of a joint state in the bridge's name order."""
    return list(msg.position)


def test_commands_move_arm_reset_pause_and_rejects(bridge) -> None:
    """Commands move the arm; bad ones are counted; pause freezes /clock; reset goes home."""
    proc, probe = bridge
    names = list(probe.joints[-1].name)
    assert names == [f'panda_joint{i}' for i in range(1, 8)] + [
        'panda_finger_joint1', 'panda_finger_joint2']
    assert max(abs(a - b) for a, b in zip(_q(probe.joints[-1])[:7], Q_HOME)) < 0.01

    # commands in -> joint states out, the arm moves (joint 1 to 0.4 rad, gripper closed)
    target = list(Q_HOME)
    target[0] = 0.4

    def moved() -> bool:
        probe.arm.publish(Float64MultiArray(data=target))
        probe.grip.publish(Float64MultiArray(data=[0.0]))
        q = _q(probe.joints[-1])
        return abs(q[0] - 0.4) < 0.01 and q[7] < 0.002
    probe.wait(moved, 20.0, 'the arm at joint1 = 0.4 and the gripper closed')
    stamps = [m.header.stamp.sec + m.header.stamp.nanosec * 1e-9 for m in probe.joints[-20:]]
    assert all(b > a for a, b in zip(stamps, stamps[1:])), 'joint state stamps not increasing'

    # bad input: wrong length, non-finite, beyond the limits
    probe.arm.publish(Float64MultiArray(data=[0.1, 0.2, 0.3]))
    probe.arm.publish(Float64MultiArray(data=target[:6] + [math.nan]))
    probe.grip.publish(Float64MultiArray(data=[0.01, 0.02]))
    beyond = list(target)
    beyond[3] = 0.5  # joint 4 upper limit is -0.0698
    probe.arm.publish(Float64MultiArray(data=beyond))
    diag = probe.wait(lambda: probe.diag and probe.diag[-1]['rejected_arm'] >= 2
                      and probe.diag[-1]['rejected_gripper'] >= 1
                      and probe.diag[-1]['clamped_arm'] >= 1 and probe.diag[-1],
                      10.0, 'diagnostics counting the bad commands')
    assert diag['rejected_arm'] == 2 and diag['rejected_gripper'] == 1

    def at_limit() -> bool:
        probe.arm.publish(Float64MultiArray(data=beyond))
        return _q(probe.joints[-1])[3] > -0.08
    probe.wait(at_limit, 10.0, 'joint 4 at its clamped limit')
    assert _q(probe.joints[-1])[3] < -0.06

    # no command for longer than the timeout -> the arm holds its pose
    probe.wait(lambda: probe.diag[-1]['timeouts'] >= 1, 10.0, 'a command timeout')
    start = probe.clock[-1]
    probe.wait(lambda: probe.clock[-1] > start + 0.5, 10.0, 'the hold settling')
    held, start = _q(probe.joints[-1]), probe.clock[-1]
    probe.wait(lambda: probe.clock[-1] > start + 1.0, 10.0, 'time passing')
    drift = [a - b for a, b in zip(_q(probe.joints[-1])[:7], held[:7])]
    assert max(map(abs, drift)) < 1e-3, (drift, held)

    # pause freezes sim time; resume continues it
    assert probe.call(probe.pause, SetBool.Request(data=True)).success
    probe.wait(lambda: probe.diag[-1]['paused'], 5.0, 'paused diagnostics')
    probe.spin_for(0.2)  # messages published before the pause may still be in flight
    frozen = probe.clock[-1]
    probe.spin_for(0.5)
    assert probe.clock[-1] == frozen
    assert probe.call(probe.pause, SetBool.Request(data=False)).success
    probe.wait(lambda: probe.clock[-1] > frozen + 0.2, 10.0, 'the clock running again')

    # reset: home pose, object event
    probe.events.clear()
    response = probe.call(probe.reset, Trigger.Request())
    assert response.success
    probe.wait(lambda: 'reset' in probe.events, 10.0, 'the reset event')
    probe.wait(lambda: max(abs(a - b) for a, b in zip(_q(probe.joints[-1])[:7], Q_HOME)) < 0.01
               and _q(probe.joints[-1])[7] > 0.035, 10.0, 'the home pose after reset')
    assert proc.running()


def test_a_part_of_the_person_with_two_publishers_stays_where_it_was(bridge) -> None:
    """One publisher of /human/left_hand moves the hand; with a second one its poses are refused.

    A second tracker is a perception fault, not a second person: the simulated hand must not
    jump between the two publishers' poses (it carried a released object away from the robot).
    """
    proc, probe = bridge
    msg = PoseStamped()
    msg.header.frame_id = 'panda_link0'
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 0.6, 0.2, 0.9
    msg.pose.orientation.w = 1.0
    first = probe.node.create_publisher(PoseStamped, '/human/left_hand', SENSOR_QOS)

    def counted(publishers, n):
        for pub in publishers:
            pub.publish(msg)
        return probe.diag and probe.diag[-1]['rejected_human'] >= n and probe.diag[-1]
    probe.wait(lambda: counted([first], 0) and probe.diag[-1]['sim_time'] > 1.0, 15.0,
               'diagnostics while one publisher moves the hand')
    assert probe.diag[-1]['rejected_human'] == 0
    second = probe.node.create_publisher(PoseStamped, '/human/left_hand', SENSOR_QOS)
    probe.wait(lambda: counted([first, second], 5), 15.0, 'poses of two publishers refused')
    assert proc.wait_for_output('/human/left_hand: two publishers, the person stays', 5.0)
    probe.node.destroy_publisher(second)


def test_physics_starts_once_the_controller_and_the_person_are_there() -> None:
    """By default the clock stays at 0 until the start topics all have publishers.

    The probe publishes the arm and gripper commands (as handover_controller does) but neither
    the person nor psm_node: for 2 s of wall time there is no /clock. Once /human/torso and
    /psm/named have publishers the physics starts, and the first /clock messages count from 0.
    """
    proc = NodeProcess(python_module_cmd('sim_bridge.bridge_node'), name='sim_bridge')
    probe = Probe()
    try:
        assert proc.wait_for_output('waiting for the controller and the person', 30.0), \
            proc.output
        probe.spin_for(2.0)
        assert not probe.clock, f'/clock before the person: {probe.clock[:3]}'
        assert not probe.joints
        torso = probe.node.create_publisher(PoseStamped, '/human/torso', SENSOR_QOS)
        probe.spin_for(1.0)
        assert not probe.clock, 'started without psm_node'
        probe.node.create_publisher(JointState, '/psm/named', RELIABLE_QOS)
        probe.wait(lambda: len(probe.clock) > 50, 15.0, '/clock after the person appeared')
        assert torso.get_subscription_count() >= 1
        assert 0.0 < probe.clock[0] < 0.1, probe.clock[:3]
        assert all(b > a for a, b in zip(probe.clock, probe.clock[1:]))
    finally:
        probe.close()
        code = proc.stop(timeout=10.0)
        assert code == 0, f'exit code {code}\n{proc.output}'
