"""The ``sim_bridge`` node: the simulated Panda, object and person as a ROS 2 node.

A thin adapter around :class:`sim_bridge.bridge_core.BridgeCore`. By default
(``clock_mode: internal``) the node is the clock source: it does not use sim time itself, it loops
on wall time paced by ``real_time_factor`` and publishes ``/clock`` every control period. With
``clock_mode: follow`` another process owns ``/clock`` (``psm-bag-play --clock`` of a recorded
bag): the node then steps the physics in whole control periods until it has caught up with the
last received clock time, publishes no ``/clock`` and stamps its messages with that clock.
"""

from __future__ import annotations

import json
import time
from typing import Callable, Optional, Sequence

import numpy as np
import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                SetParametersResult)
from rclpy.executors import Executor, ExternalShutdownException, SingleThreadedExecutor
from rclpy.experimental import EventsExecutor
from rclpy.node import Node
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import SetBool, Trigger

from handover_node.spinning import init_without_signal_handlers, stop_on_signal
from sim_bridge.bridge_core import BridgeConfig, BridgeCore, Pacer
from sim_bridge.conversions import (joint_state_msg, pose_stamped_msg,
                                    pose_to_arrays, seconds_to_stamp)
from sim_bridge.physics import SimConfig

__all__ = ['SimBridgeNode', 'main']

RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE)
SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.BEST_EFFORT)
EVENTS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=50,
                    reliability=ReliabilityPolicy.RELIABLE,
                    durability=DurabilityPolicy.TRANSIENT_LOCAL)


def _float(description: str, lo: float, hi: float, read_only: bool = False
           ) -> ParameterDescriptor:
    """Return a descriptor of a floating-point parameter in [lo, hi]."""
    return ParameterDescriptor(description=description, read_only=read_only,
                               floating_point_range=[FloatingPointRange(from_value=lo,
                                                                        to_value=hi)])


class SimBridgeNode(Node):
    """MuJoCo physics of the handover scene behind ROS topics.

    Parameters (``config/sim_bridge.yaml``)
    ---------------------------------------
    physics_rate : int, Hz (read only)
        Physics steps per sim second (1000).
    control_rate : int, Hz (read only)
        Loop ticks per sim second; ``/clock`` rate; physics_rate must be a multiple (500).
    joint_state_rate, object_pose_rate : float, Hz (read only)
        Publication rates; divisors of control_rate (250, 50).
    real_time_factor : float
        Sim seconds per wall second, 0 = as fast as possible (1.0; settable at run time).
    command_timeout : float, s
        Sim time without an arm command after which the arm holds its pose (0.5; 0 = never).
    velocity_feedforward : bool
        Feed the finite-difference velocity of the arm commands forward (true).
    arm_command_topic, gripper_command_topic : str (read only)
    seed, object_position_noise, grasp_radius, handover_radius : physics (read only)
    start_paused : bool (read only)

    Subscriptions
    -------------
    arm command (Float64MultiArray, 7), gripper command (Float64MultiArray, 1),
    /human/torso, /human/left_hand, /human/right_hand (PoseStamped, best effort).

    Publications
    ------------
    /joint_states, /clock, /object/pose, /handover/events (transient local, depth 50),
    /diagnostics (1 Hz wall). Services ``~/reset`` (Trigger), ``~/set_pause`` (SetBool).

    """

    def __init__(self, **kwargs) -> None:
        """Declare parameters, build the core, create the ROS interfaces."""
        super().__init__('sim_bridge', **kwargs)
        p = self._declare_parameters()
        sim = SimConfig(timestep=1.0 / p['physics_rate'], seed=p['seed'],
                        object_position_noise=p['object_position_noise'],
                        grasp_radius=p['grasp_radius'], handover_radius=p['handover_radius'])
        control_period = 1.0 / p['control_rate']
        self.core = BridgeCore(BridgeConfig(
            sim=sim, control_period=control_period,
            joint_state_period=_period_multiple(p['joint_state_rate'], control_period),
            object_pose_period=_period_multiple(p['object_pose_rate'], control_period),
            command_timeout=p['command_timeout'],
            velocity_feedforward=p['velocity_feedforward']))
        self.pacer = Pacer(control_period, p['real_time_factor'])
        self.paused = bool(p['start_paused'])
        if p['executor'] not in ('events', 'single'):
            raise ValueError(f"executor: expected 'events' or 'single', got {p['executor']!r}")
        self.executor_kind = p['executor']
        if p['clock_mode'] not in ('internal', 'follow'):
            raise ValueError(f"clock_mode: expected 'internal' or 'follow', got "
                             f"{p['clock_mode']!r}")
        self.follow = p['clock_mode'] == 'follow'
        self._control_period = control_period
        self._clock_offset: Optional[float] = None   # external clock - physics time (follow)
        self._clock_target: Optional[float] = None   # physics time to catch up with (follow)
        self._clock_msg = Clock()
        self._names = self.core.sim.joint_names()
        self._wall_mark: Optional[tuple[float, float]] = None
        self._measured_rtf = 0.0
        self.add_on_set_parameters_callback(self._on_parameters)

        self.pub_joints = self.create_publisher(JointState, '/joint_states', RELIABLE)
        self.pub_clock = self.create_publisher(Clock, '/clock', RELIABLE)
        self.pub_object = self.create_publisher(PoseStamped, '/object/pose', RELIABLE)
        self.pub_events = self.create_publisher(String, '/handover/events', EVENTS)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE)
        self.create_subscription(Float64MultiArray, p['arm_command_topic'], self._on_arm,
                                 RELIABLE)
        self.create_subscription(Float64MultiArray, p['gripper_command_topic'],
                                 self._on_gripper, RELIABLE)
        for part in ('torso', 'left_hand', 'right_hand'):
            self.create_subscription(PoseStamped, f'/human/{part}',
                                     lambda msg, part=part: self._on_human(part, msg), SENSOR)
        if self.follow:
            self.create_subscription(Clock, '/clock', self._on_clock, SENSOR)
        self.create_service(Trigger, '~/reset', self._on_reset)
        self.create_service(SetBool, '~/set_pause', self._on_pause)
        self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(
            f'sim_bridge ready: physics {p["physics_rate"]} Hz, control {p["control_rate"]} Hz, '
            f'real_time_factor {p["real_time_factor"]}, paused {self.paused}, '
            f'clock {p["clock_mode"]}')

    def _declare_parameters(self) -> dict:
        """Declare every parameter with a descriptor; return their values."""
        ro = True
        specs = {
            'physics_rate': (1000, ParameterDescriptor(
                description='physics steps per sim second (Hz)', read_only=ro,
                integer_range=[IntegerRange(from_value=100, to_value=10000)])),
            'control_rate': (500, ParameterDescriptor(
                description='loop ticks and /clock messages per sim second (Hz); '
                            'physics_rate must be a whole multiple', read_only=ro,
                integer_range=[IntegerRange(from_value=10, to_value=10000)])),
            'joint_state_rate': (250.0, _float('/joint_states rate (Hz of sim time)', 1.0,
                                               10000.0, ro)),
            'object_pose_rate': (50.0, _float('/object/pose rate (Hz of sim time)', 1.0,
                                              10000.0, ro)),
            'real_time_factor': (1.0, _float('sim seconds per wall second; 0 = as fast as '
                                             'possible', 0.0, 1000.0)),
            'command_timeout': (0.5, _float('sim seconds without an arm command before the '
                                            'arm holds its current pose; 0 = never', 0.0,
                                            3600.0, ro)),
            'velocity_feedforward': (True, ParameterDescriptor(
                description='feed the finite-difference velocity of the arm commands forward',
                read_only=ro)),
            'arm_command_topic': ('/arm_controller/commands', ParameterDescriptor(
                description='Float64MultiArray, 7 joint positions (rad)', read_only=ro)),
            'gripper_command_topic': ('/gripper_controller/commands', ParameterDescriptor(
                description='Float64MultiArray, 1 finger opening per finger (m, 0..0.04)',
                read_only=ro)),
            'seed': (0, ParameterDescriptor(
                description='seed of the reset randomisation', read_only=ro,
                integer_range=[IntegerRange(from_value=0, to_value=2**31 - 1)])),
            'object_position_noise': (0.0, _float('std of the object x, y at reset (m)', 0.0,
                                                  0.05, ro)),
            'grasp_radius': (0.025, _float('TCP-object distance for a grasp (m)', 0.001, 0.1,
                                           ro)),
            'handover_radius': (0.08, _float('object-hand distance for a handover (m)', 0.001,
                                             0.3, ro)),
            'start_paused': (False, ParameterDescriptor(
                description='start with the physics paused', read_only=ro)),
            'clock_mode': ('internal', ParameterDescriptor(
                description="'internal': publish /clock paced by real_time_factor; 'follow': "
                            "step the physics to follow an external /clock (bag replay)",
                read_only=ro, additional_constraints='one of: internal, follow')),
            'executor': ('events', ParameterDescriptor(
                description="'events' (rclpy.experimental.EventsExecutor, about 7x cheaper per "
                            "loop tick) or 'single' (SingleThreadedExecutor)", read_only=ro,
                additional_constraints="one of: events, single")),
        }
        values = {}
        for name, (default, descriptor) in specs.items():
            values[name] = self.declare_parameter(name, default, descriptor).value
        return values

    def _on_parameters(self, params: Sequence[rclpy.parameter.Parameter]) -> SetParametersResult:
        """Apply a new real_time_factor (the only parameter settable at run time)."""
        for param in params:
            if param.name == 'real_time_factor':
                try:
                    self.pacer.set_real_time_factor(float(param.value))
                except (TypeError, ValueError) as exc:
                    return SetParametersResult(successful=False, reason=str(exc))
                self._wall_mark = None
        return SetParametersResult(successful=True)

    # -- callbacks: convert -> core ------------------------------------------------------------
    def _on_arm(self, msg: Float64MultiArray) -> None:
        """Apply an arm command; warn (throttled) on rejects and clamps."""
        result = self.core.on_arm_command(msg.data)
        if result != 'ok':
            self.get_logger().warn(
                f'arm command {result} ({len(msg.data)} values; rejected '
                f'{self.core.stats.rejected_arm}, clamped {self.core.stats.clamped_arm})',
                throttle_duration_sec=2.0)

    def _on_gripper(self, msg: Float64MultiArray) -> None:
        """Apply a gripper command; warn (throttled) on rejects and clamps."""
        result = self.core.on_gripper_command(msg.data)
        if result != 'ok':
            self.get_logger().warn(f'gripper command {result} ({len(msg.data)} values)',
                                   throttle_duration_sec=2.0)

    def _on_human(self, part: str, msg: PoseStamped) -> None:
        """Move a part of the person."""
        pos, quat = pose_to_arrays(msg.pose)
        if not self.core.on_human(part, pos, quat if part == 'torso' else None):
            self.get_logger().warn(f'/human/{part} rejected', throttle_duration_sec=2.0)

    def _on_clock(self, msg: Clock) -> None:
        """Follow mode: remember the external clock time to catch up with."""
        t = msg.clock.sec + 1e-9 * msg.clock.nanosec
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
        self.paused = bool(request.data)
        self.pacer.restart()
        self._wall_mark = None
        response.success = True
        response.message = 'paused' if self.paused else 'running'
        return response

    # -- loop ------------------------------------------------------------------------------------
    def make_executor(self) -> Executor:
        """Return a new executor of the kind the ``executor`` parameter names."""
        # Follow mode needs spin_once(0) to return at once while the physics catches up; the
        # EventsExecutor's spin_once(0) waited for the next event there (one tick per /clock).
        events = self.executor_kind == 'events' and not self.follow
        kind = EventsExecutor if events else SingleThreadedExecutor
        return kind(context=self.context)

    def run(self, executor: Executor, until: Optional[float] = None,
            stopped: Callable[[], bool] = lambda: False) -> None:
        """Loop until shutdown, ``stopped()`` or wall time ``until`` (monotonic)."""
        while rclpy.ok(context=self.context) and not stopped() and \
                (until is None or time.monotonic() < until):
            if self.follow:
                self._follow_step(executor)
                continue
            if self.paused:
                executor.spin_once(timeout_sec=0.05)
                continue
            wait = self.pacer.wait_time(time.monotonic())
            if wait > 0:
                executor.spin_once(timeout_sec=wait)
                continue
            executor.spin_once(timeout_sec=0.0)
            if self.paused:
                continue
            self.tick()

    def _follow_step(self, executor: Executor, max_ticks: int = 20) -> None:
        """Follow mode: tick while the physics is a whole control period behind the clock."""
        executor.spin_once(timeout_sec=0.0 if self._behind() else 0.01)
        for _ in range(max_ticks):
            if self.paused or not self._behind():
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
        sim, t = self.core.sim, self._stamp_time()
        if not self.follow:
            self._clock_msg.clock = seconds_to_stamp(t)
            self.pub_clock.publish(self._clock_msg)
        if force or self.core.publish_joint_states_now():
            self.pub_joints.publish(joint_state_msg(
                self._names, sim.joint_positions(), sim.joint_velocities(), sim.joint_efforts(),
                t))
        if force or self.core.publish_object_pose_now():
            pos, quat = sim.object_pose()
            self.pub_object.publish(pose_stamped_msg(pos, quat, t))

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
            'rejected_arm': stats.rejected_arm, 'rejected_gripper': stats.rejected_gripper,
            'rejected_human': stats.rejected_human, 'clamped_arm': stats.clamped_arm,
            'clamped_gripper': stats.clamped_gripper, 'timeouts': stats.timeouts,
            'arm_commands': stats.arm_commands,
            'real_time_factor': round(self._measured_rtf, 3),
            'target_real_time_factor': self.pacer.real_time_factor,
            'command_age': round(core.command_age(), 4), 'sim_time': round(core.sim.time, 4),
            'paused': self.paused, 'holder': core.sim.holder, 'overruns': self.pacer.overruns,
            'loop_period_p50_ms': round(float(p50), 4),
            'loop_period_p99_ms': round(float(p99), 4),
        }
        status = DiagnosticStatus(name='sim_bridge', hardware_id='mujoco')
        status.level = DiagnosticStatus.OK
        status.message = 'paused' if self.paused else 'running'
        if stats.rejected_arm or stats.rejected_gripper or stats.rejected_human:
            status.level = DiagnosticStatus.WARN
            status.message += ', rejected commands'
        status.values = [KeyValue(key=k, value=json.dumps(v)) for k, v in values.items()]
        msg = DiagnosticArray(status=[status])
        msg.header.stamp = seconds_to_stamp(core.sim.time)
        self.pub_diag.publish(msg)


def _period_multiple(rate: float, control_period: float) -> float:
    """Return the publication period of ``rate`` Hz rounded to whole control periods (>= 1)."""
    n = max(1, int(round(1.0 / (rate * control_period))))
    return n * control_period


def main(args: Optional[Sequence[str]] = None) -> None:
    """Run the node (Jazzy demo idiom; exits cleanly on SIGINT / SIGTERM)."""
    init_without_signal_handlers(args)  # a signal sets a flag; the loop ends cleanly
    node = SimBridgeNode()
    executor = node.make_executor()
    executor.add_node(node)
    try:
        with stop_on_signal() as stopped:
            node.run(executor, stopped=stopped)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()


if __name__ == '__main__':
    main()
