"""ROS 2 node ``handover_controller``: Λ/Φ, joint states and hands in, Panda commands out.

Run ``ros2 run psm_handover handover_controller`` or ``python -m handover_node.controller_node
--ros-args --params-file config/handover_controller.yaml``. A thin adapter over
:class:`handover_node.controller.HandoverController`: parameters → :class:`ControllerNodeConfig`
→ core (built when ``/psm/graph`` arrives, rebuilt when it changes) → endpoints. Every tick of the
``rate`` timer (node clock, ``use_sim_time`` honoured) converts the latest inputs, runs the core
(or its ``hold()`` when Λ/Φ or the joint states are stale) and publishes the commands.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from typing import Dict, List, Optional, Tuple

import numpy as np

from handover_node import controller_conversions as cc
from handover_node import conversions as conv
from handover_node.controller import ControllerOutput, HandoverController
from handover_node.kinematics import PandaKinematics
from handover_node.motion_config import default_config_path, MotionConfig
from handover_node.motion_library import MotionLibrary
from handover_node.qos import LATCHED_QOS, RELIABLE_QOS, SENSOR_QOS
from handover_node.spinning import EXECUTORS, init_without_signal_handlers, make_executor, run_node
from handover_node.ticking import Ticker
from handover_node.timing import TickTimes

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rcl_interfaces.msg import FloatingPointRange, ParameterDescriptor, SetParametersResult

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, String

#: Arm and gripper commands: reliable, keep last 100 (400 ms at 250 Hz).
COMMAND_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=100,
                         reliability=ReliabilityPolicy.RELIABLE)

__all__ = ['ControllerNodeConfig', 'HandoverControllerNode', 'TickTimes', 'main', 'INPUTS']

#: Input names (keys of ages and rejection counts in /diagnostics).
INPUTS = ('graph', 'activations', 'phases', 'named', 'joint_states', 'left_hand', 'right_hand',
          'cues')
_TIMEOUTS = ('psm_timeout', 'joint_state_timeout', 'hand_timeout')


@dataclasses.dataclass(frozen=True)
class ControllerNodeConfig:
    """Validated parameters of the node (see :class:`HandoverControllerNode`)."""

    rate: float = 250.0
    motion_config: str = ''
    arm_command_topic: str = '/arm_controller/commands'
    gripper_command_topic: str = '/gripper_controller/commands'
    tcp_pose_topic: str = '/robot/tcp_pose'
    frame_id: str = 'panda_link0'
    psm_timeout: float = 0.1
    joint_state_timeout: float = 0.1
    hand_timeout: float = 0.5
    use_named_velocity: bool = False
    tcp_pose_rate: float = 50.0
    diagnostics_period: float = 1.0
    executor: str = 'events'
    wait_for_psm: bool = True

    def __post_init__(self) -> None:
        """Validate rates, timeouts and names (errors name the parameter)."""
        if not (math.isfinite(self.rate) and 1.0 <= self.rate <= 2000.0):
            raise ValueError(f'parameter rate: expected 1..2000 Hz, got {self.rate!r}')
        if not (math.isfinite(self.tcp_pose_rate) and 0.0 < self.tcp_pose_rate <= self.rate):
            raise ValueError(f'parameter tcp_pose_rate: expected 0 < Hz <= rate ({self.rate}), '
                             f'got {self.tcp_pose_rate!r}')
        for name in _TIMEOUTS + ('diagnostics_period',):
            v = getattr(self, name)
            if not (math.isfinite(v) and v > 0.0):
                raise ValueError(f'parameter {name}: expected a finite number > 0 s, got {v!r}')
        if self.executor not in EXECUTORS:
            raise ValueError("parameter executor: expected 'events' or 'single', got "
                             f'{self.executor!r}')
        for name in ('arm_command_topic', 'gripper_command_topic', 'tcp_pose_topic', 'frame_id'):
            if not getattr(self, name):
                raise ValueError(f'parameter {name}: expected a non-empty string')

    def motion_path(self) -> str:
        """Return the motion config path ('' = the package's config/motion.yaml)."""
        return self.motion_config or str(default_config_path())


def _frange(lo: float, hi: float) -> List[FloatingPointRange]:
    """Return a one-element FloatingPointRange list (continuous)."""
    return [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]


def _fmt(v: float) -> str:
    """Format an age or time (s) for /diagnostics ('inf' when never)."""
    return f'{v:.3f}' if math.isfinite(v) else 'inf'


class HandoverControllerNode(Node):
    """The handover controller node.

    Parameters (ROS): ``rate`` (Hz), ``motion_config`` (path, '' = package config/motion.yaml),
    ``arm_command_topic``, ``gripper_command_topic``, ``tcp_pose_topic``, ``frame_id`` (accepted
    frame of the hands, frame of the TCP pose), ``use_named_velocity``, ``diagnostics_period``
    (s, wall time), ``executor`` ('events' | 'single'), ``wait_for_psm`` (on ``/clock``, a due
    tick waits for the Λ/Φ of that instant, at most until the next ``/clock``): read-only.
    ``psm_timeout``, ``joint_state_timeout``, ``hand_timeout`` (s): changeable at run time.

    Subscriptions: ``/psm/graph`` (String JSON, transient local), ``/psm/activations``,
    ``/psm/phases`` (Float64MultiArray n x n), ``/psm/named`` (JointState, dΦ/dt as velocity),
    ``/joint_states`` (JointState, by name), ``/human/left_hand``, ``/human/right_hand``
    (PoseStamped, best effort), ``/psm/cues`` (JointState: readiness and the hand extensions
    decide which hand goals follow their hands, ``hand.follow_min_*`` of the motion file).

    Publications (every tick once a joint state has arrived): the arm command
    (Float64MultiArray, 7 positions), the gripper command (Float64MultiArray, 1 opening per
    finger, m), ``/robot/tcp_pose`` (PoseStamped, FK of the measured joints);
    ``/handover/release_refused`` (Bool, transient local, on change: the release interlock holds
    the gripper closed); ``/diagnostics`` every ``diagnostics_period``.
    """

    def __init__(self, **kwargs) -> None:
        """Declare parameters, learn the motion library, create the endpoints."""
        super().__init__('handover_controller', **kwargs)
        d = ControllerNodeConfig()
        ro = True
        values = {
            'rate': self._declare('rate', d.rate, 'Command rate (Hz); sets the core tick',
                                  ro, _frange(1.0, 2000.0)),
            'motion_config': self._declare('motion_config', d.motion_config,
                                           "Motion YAML ('' = package config/motion.yaml)", ro),
            'arm_command_topic': self._declare('arm_command_topic', d.arm_command_topic,
                                               'Arm command topic (7 positions)', ro),
            'gripper_command_topic': self._declare(
                'gripper_command_topic', d.gripper_command_topic,
                'Gripper command topic (opening per finger, m)', ro),
            'tcp_pose_topic': self._declare('tcp_pose_topic', d.tcp_pose_topic,
                                            'FK of the measured joints', ro),
            'frame_id': self._declare('frame_id', d.frame_id, 'Robot base frame', ro),
            'use_named_velocity': self._declare(
                'use_named_velocity', d.use_named_velocity,
                'dPhi/dt from the velocities of /psm/named (true) or by differencing '
                'successive /psm/phases (false: one 250 Hz subscription less)', ro),
            'tcp_pose_rate': self._declare('tcp_pose_rate', d.tcp_pose_rate,
                                           '/robot/tcp_pose rate (Hz, at most rate)', ro,
                                           _frange(1.0, 2000.0)),
            'diagnostics_period': self._declare('diagnostics_period', d.diagnostics_period,
                                                '/diagnostics period (s, wall time)', ro,
                                                _frange(0.05, 60.0)),
            'wait_for_psm': self._declare(
                'wait_for_psm', d.wait_for_psm,
                'On /clock: a due tick waits for the /psm/activations and /psm/phases of that '
                'instant (at most until the next /clock), so it uses them one period sooner', ro),
            'executor': self._declare('executor', d.executor,
                                      "'events' (rclpy EventsExecutor, less CPU) or 'single' "
                                      '(SingleThreadedExecutor)', ro),
        }
        for name, text in (('psm_timeout', 'Lambda/Phi older than this: hold (s)'),
                           ('joint_state_timeout', 'Joint states older than this: hold (s)'),
                           ('hand_timeout', 'Hand pose older than this: dropped (s)')):
            values[name] = self._declare(name, getattr(d, name), text, False,
                                         _frange(1e-3, 60.0))
        self.cfg = ControllerNodeConfig(**values)
        self.add_on_set_parameters_callback(self._on_set_parameters)
        motion = MotionConfig.from_yaml(self.cfg.motion_path())
        self.motion = dataclasses.replace(motion, command_rate=self.cfg.rate)
        self.kin = PandaKinematics(self.motion.limits.position_margin)
        self.library = MotionLibrary.learn(self.motion, self.kin)
        self._fk = PandaKinematics(self.motion.limits.position_margin)

        self.core: Optional[HandoverController] = None
        self.graph: Optional[Tuple[List[str], List[Tuple[str, str]]]] = None
        self.graph_error = ''
        self._lam: Optional[np.ndarray] = None
        self._phi: Optional[np.ndarray] = None
        self._dphi: Optional[np.ndarray] = None
        self._q: Optional[np.ndarray] = None
        self._dq: Optional[np.ndarray] = None
        self._finger: Optional[float] = None
        self._hands: Dict[str, Optional[np.ndarray]] = {'left': None, 'right': None}
        self._cues: Optional[Dict[str, float]] = None
        self._arrival: Dict[str, float] = {k: -math.inf for k in INPUTS}
        self.received = {k: 0 for k in INPUTS}
        self.rejected = cc.count_table(INPUTS)
        self.last: Optional[ControllerOutput] = None
        self.hold_reason = 'waiting for /joint_states'
        self.ticks = 0
        self.held_ticks = 0
        self.overruns = 0
        self.core_times = TickTimes()
        self.core_cpu_times = TickTimes()
        self.tick_times = TickTimes()
        self.period = 1.0 / self.cfg.rate
        self._tcp_every = max(1, int(round(self.cfg.rate / self.cfg.tcp_pose_rate)))

        self._msg_arm = cc.make_command_msg(7, 'joints')
        self._msg_grip = cc.make_command_msg(1, 'fingers')
        self._msg_tcp = cc.make_tcp_pose(self.cfg.frame_id)
        # Commands: reliable with a deep history, so a subscriber that stalls for a moment (a
        # recorder under load) still gets every command; with depth 10 a 40 ms stall lost some,
        # and the recorded stream then showed jumps that never were commanded.
        self.pub_arm = self.create_publisher(Float64MultiArray, self.cfg.arm_command_topic,
                                             COMMAND_QOS)
        self.pub_grip = self.create_publisher(Float64MultiArray,
                                              self.cfg.gripper_command_topic, COMMAND_QOS)
        self.pub_tcp = self.create_publisher(PoseStamped, self.cfg.tcp_pose_topic, RELIABLE_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE_QOS)
        # the release interlock's state, on change (latched: a late subscriber gets the last)
        self.pub_refused = self.create_publisher(Bool, conv.RELEASE_REFUSED_TOPIC, LATCHED_QOS)
        self._refused: Optional[bool] = None
        sub = self.create_subscription
        self.subs = [
            sub(String, '/psm/graph', self._on_graph, LATCHED_QOS),
            sub(Float64MultiArray, '/psm/activations',
                lambda m: self._on_matrix('activations', m), RELIABLE_QOS),
            sub(Float64MultiArray, '/psm/phases', lambda m: self._on_matrix('phases', m),
                RELIABLE_QOS),
            *([sub(JointState, '/psm/named', self._on_named, RELIABLE_QOS)]
              if self.cfg.use_named_velocity else []),
            sub(JointState, '/joint_states', self._on_joint_state, RELIABLE_QOS),
            sub(PoseStamped, '/human/left_hand', lambda m: self._on_hand('left', m),
                SENSOR_QOS),
            sub(PoseStamped, '/human/right_hand', lambda m: self._on_hand('right', m),
                SENSOR_QOS),
            sub(JointState, '/psm/cues', self._on_cues, RELIABLE_QOS),
        ]
        # a timer on wall time; on /clock a jump callback, so the EventsExecutor works there too
        self._fresh: set = set()   # Λ/Φ topics received since the last tick
        self.ticker = Ticker(self, self.period, self._on_tick,
                             wait_for_inputs=self.cfg.wait_for_psm)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag_wall = time.monotonic()
        self._diag_ticks = 0
        self.diag_timer = self.create_timer(self.cfg.diagnostics_period, self._on_diagnostics,
                                            clock=self._steady)
        self.get_logger().info(
            f'handover_controller: {self.cfg.rate:g} Hz on {self.cfg.motion_path()}, '
            f'commands on {self.cfg.arm_command_topic}, waiting for /psm/graph')

    def _declare(self, name: str, default, description: str, read_only: bool,
                 floating_point_range: Optional[list] = None):
        """Declare one parameter with a descriptor and return its value."""
        desc = ParameterDescriptor(description=description, read_only=read_only)
        if floating_point_range is not None:
            desc.floating_point_range = floating_point_range
        return self.declare_parameter(name, default, desc).value

    def _now(self) -> float:
        """Return the node clock's now (s)."""
        return self.get_clock().now().nanoseconds * 1e-9

    def _age(self, which: str, now: float) -> float:
        """Return the age (s) of the latest accepted input (inf if never or if time went back)."""
        age = now - self._arrival[which]
        return age if age >= 0.0 else math.inf

    def _reject(self, which: str, exc: cc.InputRejected) -> None:
        """Count a rejected input (and log it, throttled)."""
        self.rejected[which][exc.reason] += 1
        self.get_logger().warning(f'rejected: {exc}', throttle_duration_sec=5.0)

    # --- callbacks ----------------------------------------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        """Validate run-time changes of the timeouts; apply them only if all are valid."""
        changes = {}
        for p in params:
            if p.name in _TIMEOUTS:
                changes[p.name] = p.value
        if not changes:
            return SetParametersResult(successful=True)
        try:
            self.cfg = dataclasses.replace(self.cfg, **changes)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        return SetParametersResult(successful=True)

    def _on_graph(self, msg: String) -> None:
        """Build (or rebuild on a change) the core for the graph; keep the old one on errors."""
        self.received['graph'] += 1
        try:
            graph = cc.parse_graph(msg)
        except cc.InputRejected as exc:
            self._reject('graph', exc)
            return
        if graph == self.graph:
            self.graph_error = ''
            return
        try:
            core = HandoverController(self.motion, graph[0], graph[1], library=self.library,
                                      kinematics=self.kin)
        except ValueError as exc:
            self.graph_error = str(exc)
            self._reject('graph', cc.InputRejected('graph', f'/psm/graph: {exc}'))
            return
        if self.last is not None:  # a rebuild continues from the last command (no jump)
            core.reset(self.last.q_cmd, self.last.dq_cmd, gripper=self.last.gripper)
        self.core, self.graph, self.graph_error = core, graph, ''
        self._lam = self._phi = self._dphi = None
        self._arrival['graph'] = self._now()
        self.get_logger().info(f'handover_controller: graph with {len(graph[0])} states, '
                               f'{len(graph[1])} transitions')

    def _on_matrix(self, which: str, msg: Float64MultiArray) -> None:
        """Accept a Λ or Φ matrix of the current graph's size."""
        self.received[which] += 1
        try:
            if self.graph is None:
                raise cc.InputRejected('no_graph', f'/psm/{which}: no /psm/graph yet')
            m = cc.matrix_from_msg(msg, len(self.graph[0]), f'/psm/{which}')
        except cc.InputRejected as exc:
            self._reject(which, exc)
            return
        now = self._now()
        if which == 'activations':
            self._lam = m
        else:
            if not self.cfg.use_named_velocity:
                self._difference_phases(m, now)
            self._phi = m
        self._arrival[which] = now
        fresh = self._fresh
        fresh.add(which)
        if len(fresh) == 2:
            self.ticker.inputs_ready()

    def _difference_phases(self, phi: np.ndarray, now: float) -> None:
        """Estimate dΦ/dt from the previous Φ message (sim time steps are exact)."""
        prev, t_prev = self._phi, self._arrival['phases']
        if prev is not None and prev.shape == phi.shape and 0.0 < now - t_prev <= 0.1:
            self._dphi = (phi - prev) / (now - t_prev)
            self._arrival['named'] = now
        elif prev is None or now - t_prev > 0.1:
            self._dphi = None

    def _on_named(self, msg: JointState) -> None:
        """Take dΦ/dt from the velocities of /psm/named."""
        self.received['named'] += 1
        if not self.cfg.use_named_velocity:
            return
        try:
            if self.graph is None:
                raise cc.InputRejected('no_graph', '/psm/named: no /psm/graph yet')
            dphi = cc.phase_velocities_from_named(msg, *self.graph)
        except cc.InputRejected as exc:
            self._reject('named', exc)
            return
        if dphi is not None:
            self._dphi = dphi
            self._arrival['named'] = self._now()

    def _on_joint_state(self, msg: JointState) -> None:
        """Store the measured arm joints (by name) and the finger opening."""
        self.received['joint_states'] += 1
        try:
            q, dq, finger = cc.arm_from_joint_state(msg)
        except cc.InputRejected as exc:
            self._reject('joint_states', exc)
            return
        self._q, self._dq = q, dq
        if finger is not None:
            self._finger = finger
        self._arrival['joint_states'] = self._now()

    def _on_cues(self, msg: JointState) -> None:
        """Take which hands the person offers from psm_node's cues (offer goals hold otherwise)."""
        self.received['cues'] += 1
        try:
            cues = cc.offer_cues_from_msg(msg)
        except cc.InputRejected as exc:
            self._reject('cues', exc)
            return
        self._cues = cues
        self._arrival['cues'] = self._now()

    def _on_hand(self, side: str, msg: PoseStamped) -> None:
        """Store a perceived hand position (frame and finiteness checked)."""
        which = f'{side}_hand'
        self.received[which] += 1
        try:
            pos = cc.hand_from_pose(msg, self.cfg.frame_id, f'/human/{which}')
        except cc.InputRejected as exc:
            self._reject(which, exc)
            return
        self._hands[side] = pos
        self._arrival[which] = self._now()

    def _stale_reason(self, now: float) -> str:
        """Return why the core must hold ('' when Λ/Φ and joint states are fresh)."""
        cfg = self.cfg
        if self._age('joint_states', now) > cfg.joint_state_timeout:
            return 'stale /joint_states'
        if self._lam is None or self._phi is None:
            return 'waiting for /psm/activations and /psm/phases'
        if max(self._age('activations', now), self._age('phases', now)) > cfg.psm_timeout:
            return 'stale /psm/activations or /psm/phases'
        return ''

    def _on_tick(self) -> None:
        """Run one core tick (or hold) and publish the arm, gripper and TCP outputs."""
        start = time.perf_counter()
        self._fresh.clear()
        if self._q is None or not self.context.ok():
            return
        stamp = self.get_clock().now()
        now = stamp.nanoseconds * 1e-9
        if self.ticks % self._tcp_every == 0:
            pos, rot = self._fk.fk(self._q)
            self.pub_tcp.publish(cc.set_tcp_pose(self._msg_tcp, stamp.to_msg(), pos, rot))
        core = self.core
        if core is None:
            self.hold_reason = 'waiting for /psm/graph'
            return
        if self.last is None:  # the first command starts at the measured joints
            core.reset(self._q, self._dq, gripper=self._finger)
        hands = {s: (p if self._age(f'{s}_hand', now) <= self.cfg.hand_timeout else None)
                 for s, p in self._hands.items()}
        core.set_hand_positions(hands['left'], hands['right'])
        if self._cues is not None:
            core.set_cues(self._cues)
        core.set_measured_gripper(self._finger)
        reason = self._stale_reason(now)
        t0, c0 = time.perf_counter(), time.thread_time()
        if reason:
            out = core.hold()
        else:
            dphi = self._dphi
            if dphi is not None and self._age('named', now) > self.cfg.psm_timeout:
                dphi = None
            out = core.tick(self._lam, self._phi, dphi)
            if out.held:
                reason = 'no positive activation'
        self.core_times.add(time.perf_counter() - t0)
        self.core_cpu_times.add(time.thread_time() - c0)
        self.hold_reason = reason
        self.last = out
        self.pub_arm.publish(cc.set_command(self._msg_arm, out.q_cmd))
        self.pub_grip.publish(cc.set_command(self._msg_grip, np.array([out.gripper])))
        if core.release_refused is not self._refused:
            self._refused = core.release_refused
            self.pub_refused.publish(Bool(data=self._refused))
        self.ticks += 1
        self._diag_ticks += 1
        self.held_ticks += int(out.held)
        elapsed = time.perf_counter() - start
        self.tick_times.add(elapsed)
        if elapsed > self.period:
            self.overruns += 1

    def _on_diagnostics(self) -> None:
        """Publish input ages, rejections, hold state, IK status and tick timing."""
        wall = time.monotonic()
        window = max(wall - self._diag_wall, 1e-9)
        self._diag_wall = wall
        now = self._now()
        values: Dict[str, object] = {}
        for which in INPUTS:
            values[f'{which}.age'] = _fmt(self._age(which, now))
            values[f'{which}.received'] = self.received[which]
            for reason in cc.REJECT_REASONS:
                values[f'{which}.rejected.{reason}'] = self.rejected[which][reason]
        values['rejected.total'] = sum(sum(r.values()) for r in self.rejected.values())
        core = self.core
        held = self.last is None or self.last.held
        values['graph.states'] = 0 if self.graph is None else len(self.graph[0])
        values['graph.error'] = self.graph_error
        values['held'] = held
        if core is not None:
            values['gripper.holding_object'] = core.holding_object
            values['gripper.release_blocked_ticks'] = core.release_blocked
        values['active'] = not held
        values['hold_reason'] = self.hold_reason
        values['held.ticks'] = self.held_ticks
        values['core.rejected'] = 0 if core is None else core.rejected
        if core is not None:
            for side, status in core.hand_status.items():
                values[f'ik.{side}'] = status
        if self.last is not None and self.last.components:
            name, w = max(self.last.components.items(), key=lambda kv: kv[1])
            values['dominant'] = f'{name} {w:.3f}'
        for key, times in (('tick.core', self.core_times), ('tick.core_cpu', self.core_cpu_times),
                           ('tick.callback', self.tick_times)):
            p50, p99 = times.percentiles_ms()
            values[f'{key}_p50_ms'] = f'{p50:.3f}'
            values[f'{key}_p99_ms'] = f'{p99:.3f}'
            times.clear()
        values['ticks'] = self.ticks
        values['tick.rate'] = f'{self._diag_ticks / window:.1f}'
        values['tick.overruns'] = self.overruns
        values['tick.mode'] = self.ticker.mode + (' (waits for Lambda/Phi)'
                                                  if self.ticker.wait_for_inputs else '')
        if self.ticker.wait_for_inputs:
            values['tick.on_inputs'] = self.ticker.on_inputs
            values['tick.late'] = self.ticker.late
        self._diag_ticks = 0
        if self.graph_error:
            level, message = DiagnosticStatus.ERROR, f'graph rejected: {self.graph_error}'
        elif held:
            level, message = DiagnosticStatus.WARN, f'holding: {self.hold_reason}'
        else:
            level, message = DiagnosticStatus.OK, 'active'
        level = level[0] if isinstance(level, bytes) else int(level)
        self.pub_diag.publish(conv.diagnostics_msg(
            self.get_clock().now().to_msg(), 'handover_controller: inputs and timing',
            self.get_name(), level, message, values))


def main(args: Optional[list] = None) -> int:
    """Run the node until SIGINT/SIGTERM; return 1 (with the field on stderr) on bad config."""
    init_without_signal_handlers(args)
    try:
        node = HandoverControllerNode()
    except (ValueError, OSError) as exc:
        print(f'handover_controller: configuration error: {exc}', file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 1
    return run_node(node, make_executor(node.cfg.executor))


if __name__ == '__main__':
    sys.exit(main())
