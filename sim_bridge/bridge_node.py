"""The ``sim_bridge`` node: the simulated Panda, object and person as a ROS 2 node.

A thin adapter around the physics stage :class:`sim_bridge.bridge_core.BridgeCore`. By default
(``clock_mode: internal``) the node is the clock source: it does not use sim time itself, it loops
on wall time paced by ``real_time_factor`` and publishes ``/clock`` every control period. With
``start_when_connected`` (the default) the physics and the clock stay at 0 until the arm and
gripper commands and ``/human/torso`` have publishers, so that every node of the handover starts
at the same instant, whether ``ros2 launch`` or ``make demo`` started them. With
``clock_mode: follow`` another process owns ``/clock`` (``psm-bag-play --clock`` of a recorded
bag): the node then steps the physics in whole control periods until it has caught up with the
last received clock time, publishes no ``/clock`` and stamps its messages with that clock.
"""

from __future__ import annotations

import sys
import time
from typing import Any, Callable, Dict, Optional, Sequence

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.executors import Executor, SingleThreadedExecutor
from rclpy.node import Node
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from handover_node import interfaces as topics
from handover_node.parameters import check_changes
from handover_node.ros import messages
from handover_node.ros.params import Parameters
from handover_node.ros.qos import CONTROL_QOS, EVENTS_QOS, RELIABLE_QOS, SENSOR_QOS
from handover_node.ros.spinning import make_executor, run_node
from sim_bridge.bridge_core import BridgeCore, Pacer
from sim_bridge.parameters import BRIDGE_SPECS, bridge_config

__all__ = ['SimBridgeNode', 'main']


class SimBridgeNode(Node):
    """MuJoCo physics of the handover scene behind ROS topics.

    Parameters (``config/sim_bridge.yaml``; :data:`sim_bridge.parameters.BRIDGE_SPECS`):
    ``physics_rate``, ``control_rate`` (Hz; ``/clock`` rate), ``joint_state_rate``,
    ``object_pose_rate`` (Hz), ``command_timeout`` (s), ``velocity_feedforward``, the command
    topics, ``seed``, ``object_position_noise``, ``grasp_radius``, ``handover_radius``,
    ``start_when_connected``, ``start_topics``, ``lockstep``, ``lockstep_timeout``,
    ``start_paused``, ``clock_mode`` ('internal' | 'follow'), ``executor``: read-only.
    ``real_time_factor`` (0 = as fast as possible): at run time.

    Subscriptions: arm command (Float64MultiArray, 7), gripper command (Float64MultiArray, 1),
    ``/human/torso``, ``/human/left_hand``, ``/human/right_hand`` (PoseStamped, best effort);
    ``/clock`` in follow mode.

    Publications: ``/joint_states``, ``/clock``, ``/object/pose``, ``/handover/events``
    (transient local, depth 50), ``/diagnostics`` (1 Hz wall). Services ``~/reset`` (Trigger),
    ``~/set_pause`` (SetBool).
    """

    def __init__(self, **kwargs) -> None:
        """Declare parameters, build the stage, create the ROS interfaces."""
        super().__init__('sim_bridge', **kwargs)
        self.params = Parameters(self, self._validate, self._apply)
        p = self.params.declare_specs(BRIDGE_SPECS)
        self.core = BridgeCore(bridge_config(p))
        period = self.core.config.control_period
        self.pacer = Pacer(period, p['real_time_factor'])
        self.executor_kind = p['executor']
        self.follow = p['clock_mode'] == 'follow'
        self._control_period = period
        self._clock_offset: Optional[float] = None   # external clock - physics time (follow)
        self._clock_target: Optional[float] = None   # physics time to catch up with (follow)
        self._names = self.core.sim.joint_names()
        # /joint_states stays serialized: a tick writes the numbers and the stamp into it
        self._joints = messages.SerializedMessage(
            messages.make_joint_state(self._names), ('position', 'velocity', 'effort'),
            stamped=True)
        self._wall_mark: Optional[tuple[float, float]] = None
        self._measured_rtf = 0.0
        self._start_topics = tuple(p['start_topics'])
        self._lockstep_timeout = p['lockstep_timeout']
        self.lockstep_timeouts = 0
        self._last_tick_wall = 0.0
        if self.follow:
            self.core.inputs_connected(True)  # the external clock says when time runs

        pub = self.create_publisher
        self.pub_joints = pub(JointState, topics.JOINT_STATES, CONTROL_QOS)
        self.pub_clock = pub(Clock, topics.CLOCK, CONTROL_QOS)
        self.pub_object = pub(PoseStamped, topics.OBJECT_POSE, RELIABLE_QOS)
        self.pub_events = pub(String, topics.EVENTS, EVENTS_QOS)
        self.pub_diag = pub(DiagnosticArray, topics.DIAGNOSTICS, RELIABLE_QOS)
        self.create_subscription(Float64MultiArray, p['arm_command_topic'], self._on_arm,
                                 CONTROL_QOS)
        self.create_subscription(Float64MultiArray, p['gripper_command_topic'],
                                 self._on_gripper, CONTROL_QOS)
        self._human_subs = {
            part: self.create_subscription(PoseStamped, topic,
                                           lambda msg, part=part: self._on_human(part, msg),
                                           SENSOR_QOS)
            for part, topic in topics.HUMAN_TOPICS.items()}
        if self.follow:
            self.create_subscription(Clock, topics.CLOCK, self._on_clock, SENSOR_QOS)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/set_pause', self._on_pause)
        self.create_timer(1.0, self._publish_diagnostics)
        waiting = ', waiting for the controller and the person' if self.core.waiting else ''
        self.get_logger().info(
            f'sim_bridge ready: physics {p["physics_rate"]} Hz, control {p["control_rate"]} Hz, '
            f'real_time_factor {p["real_time_factor"]}, paused {self.core.paused}{waiting}, '
            f'clock {p["clock_mode"]}')

    # -- parameters ------------------------------------------------------------------------------
    def _validate(self, changes: Dict[str, Any]) -> str:
        """Check a run-time change (only ``real_time_factor`` may change)."""
        return check_changes(BRIDGE_SPECS, changes)

    def _apply(self, changes: Dict[str, Any]) -> None:
        """Apply a new real_time_factor."""
        if 'real_time_factor' in changes:
            self.pacer.set_real_time_factor(float(changes['real_time_factor']))
            self._wall_mark = None

    # -- callbacks: convert -> core --------------------------------------------------------------
    def _on_arm(self, msg: Float64MultiArray) -> None:
        """Apply an arm command; warn (throttled) on rejects and clamps."""
        result = self.core.on_arm_command(msg.data)
        if result != 'ok':
            self.get_logger().warn(
                f'arm command {result} ({len(msg.data)} values; rejected '
                f'{self.core.stats.rejected_arm} ({self.core.stats.discontinuities} '
                f'discontinuities), clamped {self.core.stats.clamped_arm})',
                throttle_duration_sec=2.0)

    def _on_gripper(self, msg: Float64MultiArray) -> None:
        """Apply a gripper command; warn (throttled) on rejects and clamps."""
        result = self.core.on_gripper_command(msg.data)
        if result != 'ok':
            self.get_logger().warn(f'gripper command {result} ({len(msg.data)} values)',
                                   throttle_duration_sec=2.0)

    def _on_human(self, part: str, msg: PoseStamped) -> None:
        """Move a part of the person (not while its topic has a second publisher).

        The simulated person is one body: a second publisher of a part (a second tracker, a
        bag played beside the person) is a perception fault, not a second body, so the part
        stays where its poses had it until one source is left (counted in rejected_human).
        """
        if messages.conflicting(self._human_subs[part]):
            self.core.stats.rejected_human += 1
            self.get_logger().warn(f'/human/{part}: two publishers, the person stays',
                                   throttle_duration_sec=2.0)
            return
        pos, quat, stamp, frame_id = messages.pose_to_tuple(msg)
        stamp -= self._clock_offset or 0.0  # to physics time (follow mode: an external clock)
        if not self.core.receive_human(part, pos, quat if part == 'torso' else None, stamp,
                                       frame_id):
            self.get_logger().warn(f'/human/{part} rejected', throttle_duration_sec=2.0)

    def _on_clock(self, msg: Clock) -> None:
        """Follow mode: remember the external clock time to catch up with."""
        t = messages.stamp_to_sec(msg.clock)
        first = self._clock_offset is None
        if first or t - self._clock_offset < self.core.sim.time - 1e-9:
            # first message, or the clock jumped back (a looping bag): restart the mapping
            self._clock_offset = t - self.core.sim.time
        self._clock_target = t - self._clock_offset
        if first:
            self._publish_state(force=True)  # the robot's state at the start of the clock

    def _on_reset(self, request: Trigger.Request, response: Trigger.Response
                  ) -> Trigger.Response:
        """Reset to ``home`` with the object on the table."""
        self.core.reset()
        self._publish_events(self.core.sim.pop_events())
        self._publish_state(force=True)
        response.success = True
        response.message = f'reset at sim time {self.core.sim.time:.3f} s'
        return response

    def _on_pause(self, request: SetBool.Request, response: SetBool.Response
                  ) -> SetBool.Response:
        """Pause (true) or resume (false) the physics."""
        self.core.set_paused(bool(request.data))
        self.pacer.restart()
        self._wall_mark = None
        response.success = True
        response.message = 'paused' if self.core.paused else 'running'
        return response

    # -- loop ------------------------------------------------------------------------------------
    def make_executor(self) -> Executor:
        """Return a new executor of the kind the ``executor`` parameter names."""
        # Follow mode needs spin_once(0) to return at once while the physics catches up; the
        # EventsExecutor's spin_once(0) waited for the next event there (one tick per /clock).
        if self.follow:
            return SingleThreadedExecutor(context=self.context)
        return make_executor(self.executor_kind, context=self.context)

    def spin(self, executor: Executor, stopped: Callable[[], bool] = lambda: False,
             until: Optional[float] = None) -> None:
        """Loop until shutdown, ``stopped()`` or wall time ``until`` (monotonic)."""
        while rclpy.ok(context=self.context) and not stopped() and \
                (until is None or time.monotonic() < until):
            if self.follow:
                self._follow_step(executor)
                continue
            if self.core.waiting:
                self.core.inputs_connected(self._inputs_connected())
            if self.core.paused:
                executor.spin_once(timeout_sec=0.05)
                self.pacer.restart()
                continue
            now = time.monotonic()
            wait = self.pacer.wait_time(now)
            if wait > 0:
                executor.spin_once(timeout_sec=wait)
                continue
            executor.spin_once(timeout_sec=0.0)
            if self.core.paused:
                continue
            if not self.core.ready_to_step():  # lockstep: wait for this period's command
                if now - self._last_tick_wall < self._lockstep_timeout:
                    executor.spin_once(timeout_sec=0.001)
                    continue
                self.lockstep_timeouts += 1
            self.tick()

    def _inputs_connected(self) -> bool:
        """Return whether the start topics have publishers and our subscribers are matched."""
        if not all(self.count_publishers(t) > 0 for t in self._start_topics):
            return False
        return all(pub.get_subscription_count() >= self.count_subscribers(pub.topic_name)
                   for pub in (self.pub_clock, self.pub_joints))

    def _follow_step(self, executor: Executor, max_ticks: int = 20) -> None:
        """Follow mode: tick while the physics is a whole control period behind the clock."""
        executor.spin_once(timeout_sec=0.0 if self._behind() else 0.01)
        for _ in range(max_ticks):
            if self.core.paused or not self._behind():
                break
            self.tick()
            executor.spin_once(timeout_sec=0.0)

    def _behind(self) -> bool:
        """Return True if the physics lags the external clock by a control period or more."""
        return self._clock_target is not None and \
            self.core.sim.time + self._control_period <= self._clock_target + 1e-9

    def _stamp_time(self) -> float:
        """Return the time to stamp messages with: physics time, plus the external offset."""
        return self.core.sim.time + (self._clock_offset or 0.0)

    def tick(self) -> None:
        """Advance one control period and publish what is due."""
        now = time.monotonic()
        self._last_tick_wall = now
        self.pacer.mark_tick(now)
        events = self.core.tick()
        self._publish_state()
        self._publish_events(events)
        self._update_rtf(now)

    def _update_rtf(self, now: float) -> None:
        """Measure the real-time factor over windows of about a second."""
        sim_t = self.core.sim.time
        if self._wall_mark is None:
            self._wall_mark = (now, sim_t)
        elif now - self._wall_mark[0] >= 1.0:
            self._measured_rtf = (sim_t - self._wall_mark[1]) / (now - self._wall_mark[0])
            self._wall_mark = (now, sim_t)

    def _publish_state(self, force: bool = False) -> None:
        """Publish /clock and, when due, /joint_states and /object/pose."""
        sim = self.core.sim
        ns = int(round(self._stamp_time() * 1e9))
        if not self.follow:
            self.pub_clock.publish(messages.clock_payload(ns))
        if force or self.core.publish_joint_states_now():
            arrays = self._joints.arrays
            arrays['position'][:] = sim.joint_positions()
            arrays['velocity'][:] = sim.joint_velocities()
            arrays['effort'][:] = sim.joint_efforts()
            self._joints.set_stamp(*divmod(ns, 1_000_000_000))
            self.pub_joints.publish(self._joints.payload())
        if force or self.core.publish_object_pose_now():
            pos, quat = sim.object_pose()
            self.pub_object.publish(messages.pose_stamped_msg(pos, quat,
                                                              messages.ns_to_stamp(ns)))

    def _publish_events(self, events: Sequence[tuple[float, str]]) -> None:
        """Publish each event name on /handover/events and log it."""
        for t, name in events:
            self.pub_events.publish(String(data=name))
            self.get_logger().info(f'event {name} at sim time {t:.3f} s')

    def _publish_diagnostics(self) -> None:
        """Publish the counters, the real-time factor and the command age (1 Hz wall)."""
        stats, core = self.core.stats, self.core
        periods = self.pacer.loop_periods()[-2000:]
        p50, p99 = (np.percentile(periods, [50, 99]) * 1e3) if periods.size else (0.0, 0.0)
        values = {
            'rejected_arm': stats.rejected_arm,
            'rejected_arm.discontinuity': stats.discontinuities,
            'rejected_gripper': stats.rejected_gripper,
            'rejected_human': stats.rejected_human, 'clamped_arm': stats.clamped_arm,
            'clamped_gripper': stats.clamped_gripper, 'timeouts': stats.timeouts,
            'arm_commands': stats.arm_commands,
            'stream_starts': stats.stream_starts,
            'stream_start_step': round(stats.stream_start_step, 4),
            'stream_start_step_max': round(stats.stream_start_step_max, 4),
            'real_time_factor': round(self._measured_rtf, 3),
            'target_real_time_factor': self.pacer.real_time_factor,
            'command_age': round(core.command_age(), 4), 'sim_time': round(core.sim.time, 4),
            'paused': core.paused, 'waiting': core.waiting, 'holder': core.sim.holder,
            'overruns': self.pacer.overruns, 'lockstep': self.core.config.lockstep,
            'lockstep_timeouts': self.lockstep_timeouts,
            'loop_period_p50_ms': round(float(p50), 4),
            'loop_period_p99_ms': round(float(p99), 4),
        }
        level, message = DiagnosticStatus.OK, 'paused' if core.paused else 'running'
        if stats.rejected_arm or stats.rejected_gripper or stats.rejected_human:
            level, message = DiagnosticStatus.WARN, message + ', rejected commands'
        self.pub_diag.publish(messages.diagnostics_msg(
            messages.sec_to_stamp(self._stamp_time()), 'sim_bridge', 'mujoco', level, message,
            values))


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run the node until SIGINT/SIGTERM; 1 (one line naming the field) on a bad config."""
    return run_node('sim_bridge', SimBridgeNode, args)


if __name__ == '__main__':
    sys.exit(main())
