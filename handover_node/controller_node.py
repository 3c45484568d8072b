"""ROS 2 node ``handover_controller``: Λ/Φ, joint states and hands in, Panda commands out.

Run ``ros2 run psm_handover handover_controller`` or ``python -m handover_node.controller_node
--ros-args --params-file config/handover_controller.yaml``. The node runs the motion stage,
:class:`handover_node.motion.stage.ControllerStage` (ages, staleness, the controller built when
``/psm/graph`` arrives, the TCP pose, the interlock's edge); it only converts messages, ticks
the stage on its clock and publishes what the stage returns.
"""

from __future__ import annotations

import sys
import time
from typing import Any, Dict, Optional

import numpy as np
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray, String

from handover_node import interfaces as topics
from handover_node.errors import ConfigError, InputRejected
from handover_node.motion.parameters import build_motion, SPECS, TIMEOUTS
from handover_node.motion.stage import INPUTS
from handover_node.parameters import check_changes
from handover_node.robot import ARM_JOINTS, FINGER_JOINTS
from handover_node.ros import messages, psm_messages
from handover_node.ros.params import Parameters
from handover_node.ros.qos import CONTROL_QOS, LATCHED_QOS, RELIABLE_QOS, SENSOR_QOS
from handover_node.ros.spinning import run_node
from handover_node.ros.ticking import Ticker
from handover_node.ros.timing import DiagnosticsTimer, TickTimes

__all__ = ['HandoverControllerNode', 'main']


def _fmt(v: float) -> str:
    """Format an age or time (s) for /diagnostics ('inf' when never)."""
    return f'{v:.3f}' if np.isfinite(v) else 'inf'


class HandoverControllerNode(Node):
    """The handover controller node.

    Parameters (ROS): ``rate`` (Hz), ``motion_config`` (path, '' = package config/motion.yaml),
    ``motion_library`` (a directory ``psm-learn`` wrote, '' = the synthetic demonstrations),
    ``arm_command_topic``, ``gripper_command_topic``, ``tcp_pose_topic``, ``frame_id`` (accepted
    frame of the hands, frame of the TCP pose), ``tcp_pose_rate`` (Hz), ``diagnostics_period``
    (s, wall time), ``executor`` ('events' | 'single'), ``wait_for_psm`` (on ``/clock``, a due
    tick waits for the ``/psm/named``, ``/psm/cues`` and ``/joint_states`` of that instant, at
    most until the next ``/clock``): read-only. ``psm_timeout``, ``joint_state_timeout``,
    ``hand_timeout`` (s): changeable at run time.

    Subscriptions: ``/psm/graph`` (String JSON, transient local), ``/psm/named`` (JointState:
    Λ, Φ and dΦ/dt of every state and transition, by name), ``/psm/cues`` (JointState: readiness
    and the hand extensions decide which hand goals follow their hands), ``/joint_states``
    (JointState, by name), ``/human/left_hand``, ``/human/right_hand`` (PoseStamped, best
    effort).

    Publications (every tick once a joint state has arrived): the arm command
    (Float64MultiArray, 7 positions), the gripper command (Float64MultiArray, 1 opening per
    finger, m), ``/handover_controller/desired_joint_states`` (JointState, stamped: the same
    command with its velocity), ``/robot/tcp_pose`` (PoseStamped, FK of the measured joints,
    ``tcp_pose_rate``);
    ``/handover/release_refused`` (Bool, transient local, on change: the release interlock holds
    the gripper closed); ``/diagnostics`` every ``diagnostics_period``.
    """

    def __init__(self, **kwargs) -> None:
        """Declare parameters, learn the motion library, create the endpoints."""
        super().__init__('handover_controller', **kwargs)
        self.params = Parameters(self, self._validate, self._apply)
        values = self.params.declare_specs(SPECS)
        self.stage = build_motion(values)
        self.frame_id = values['frame_id']
        self.executor_kind = values['executor']
        self.period = 1.0 / values['rate']
        self.received = {k: 0 for k in INPUTS}
        self.rejected = messages.count_table(INPUTS)
        self.graph_error = ''
        self.overruns = 0
        self.core_times = TickTimes()
        self.core_cpu_times = TickTimes()
        self.tick_times = TickTimes()
        self._psm_stamp: Optional[int] = None   # stamp (ns) of the last /psm/named
        self._cues_stamp: Optional[int] = None  # stamp (ns) of the last /psm/cues
        self._joints_stamp: Optional[int] = None  # stamp (ns) of the last /joint_states
        self._msg_arm = messages.make_command_msg(7, 'joints')
        self._msg_grip = messages.make_command_msg(1, 'fingers')
        self._msg_tcp = messages.make_tcp_pose(self.frame_id)
        # (effort stays zero: with an empty sequence last, the serialization gets trailing bytes
        # that bag readers reject)
        self._msg_desired = messages.SerializedMessage(
            messages.make_joint_state(ARM_JOINTS + FINGER_JOINTS[:1]), ('position', 'velocity'),
            stamped=True)
        self._desired_pos = self._msg_desired.arrays['position']
        self._desired_vel = self._msg_desired.arrays['velocity']
        pub = self.create_publisher
        self.pub_arm = pub(Float64MultiArray, values['arm_command_topic'], CONTROL_QOS)
        self.pub_grip = pub(Float64MultiArray, values['gripper_command_topic'], CONTROL_QOS)
        self.pub_tcp = pub(PoseStamped, values['tcp_pose_topic'], RELIABLE_QOS)
        self.pub_desired = pub(JointState, topics.DESIRED_JOINT_STATES, CONTROL_QOS)
        self.pub_diag = pub(DiagnosticArray, topics.DIAGNOSTICS, RELIABLE_QOS)
        self.pub_refused = pub(Bool, topics.RELEASE_REFUSED, LATCHED_QOS)
        self.pub_tempo = pub(Float64, topics.TEMPO, RELIABLE_QOS)
        sub = self.create_subscription
        self.subs = [
            sub(String, topics.GRAPH, self._on_graph, LATCHED_QOS),
            sub(JointState, topics.NAMED, self._on_named, RELIABLE_QOS),
            sub(JointState, topics.CUES, self._on_cues, RELIABLE_QOS),
            sub(JointState, topics.JOINT_STATES, self._on_joint_state, RELIABLE_QOS),
        ]
        self._hand_subs = {side: sub(PoseStamped, topics.HUMAN_TOPICS[f'{side}_hand'],
                                     lambda m, s=side: self._on_hand(s, m), SENSOR_QOS)
                           for side in ('left', 'right')}
        self.subs += list(self._hand_subs.values())
        # a timer on wall time; on /clock a jump callback, so the EventsExecutor works there too
        self.ticker = Ticker(self, self.period, self._on_tick,
                             wait_for_inputs=values['wait_for_psm'])
        self._diag_ticks = 0
        self.diag = DiagnosticsTimer(self, values['diagnostics_period'], self._on_diagnostics)
        self.get_logger().info(
            f'handover_controller: {values["rate"]:g} Hz, commands on '
            f'{values["arm_command_topic"]}, waiting for {topics.GRAPH}')

    # --- parameters -----------------------------------------------------------------------------
    def _validate(self, changes: Dict[str, Any]) -> str:
        """Check a run-time change of the timeouts ('' to accept)."""
        return check_changes(SPECS, changes)

    def _apply(self, changes: Dict[str, Any]) -> None:
        """Apply an accepted change of the timeouts."""
        self.stage.set_timeouts(**{k: float(v) for k, v in changes.items() if k in TIMEOUTS})

    # --- callbacks ------------------------------------------------------------------------------
    def _now(self) -> float:
        """Return the node clock's now (s)."""
        return self.ticker.now_ns() * 1e-9

    def _reject(self, which: str, exc: InputRejected) -> None:
        """Count a rejected input (and log it, throttled)."""
        self.rejected[which][exc.reason] += 1
        self.get_logger().warning(f'rejected: {exc}', throttle_duration_sec=5.0)

    def _on_graph(self, msg: String) -> None:
        """Build (or rebuild on a change) the controller for the graph; keep the old on errors."""
        self.received['graph'] += 1
        try:
            states, transitions = psm_messages.parse_graph(msg)
            changed = self.stage.set_graph(states, transitions, self._now())
        except InputRejected as exc:
            self._reject('graph', exc)
            return
        except ConfigError as exc:
            self.graph_error = str(exc)
            self._reject('graph', InputRejected('graph', f'{topics.GRAPH}: {exc}'))
            return
        self.graph_error = ''
        if changed:
            self.get_logger().info(f'handover_controller: graph with {len(states)} states, '
                                   f'{len(transitions)} transitions')

    def _on_named(self, msg: JointState) -> None:
        """Take one PSM tick (Λ, Φ, dΦ/dt by name)."""
        self.received['psm'] += 1
        graph = self.stage.graph
        try:
            if graph is None:
                raise InputRejected('no_graph', f'{topics.NAMED}: no {topics.GRAPH} yet')
            lam_s, lam_e, phi_e, dphi_e = psm_messages.psm_from_named(msg, *graph)
        except InputRejected as exc:
            self._reject('psm', exc)
            return
        self.stage.on_psm(lam_s, lam_e, phi_e, dphi_e, self._now())
        self._psm_stamp = _stamp_ns(msg)
        self._maybe_ready()

    def _on_cues(self, msg: JointState) -> None:
        """Take which hands the person offers from psm_node's cues."""
        self.received['cues'] += 1
        try:
            cues = psm_messages.offer_cues_from_msg(msg)
        except InputRejected as exc:
            self._reject('cues', exc)
            return
        self.stage.on_cues(cues, self._now())
        self._cues_stamp = _stamp_ns(msg)
        self._maybe_ready()

    def _maybe_ready(self) -> None:
        """Tell the ticker once the PSM's output, cues and joint states of an instant are in."""
        s = self._psm_stamp
        if s is not None and s == self._cues_stamp and self._joints_stamp is not None \
                and self._joints_stamp >= s:
            self._psm_stamp = self._cues_stamp = None
            self.ticker.inputs_ready()

    def _on_joint_state(self, msg: JointState) -> None:
        """Take the measured arm joints (by name) and the finger opening."""
        self.received['joint_states'] += 1
        try:
            q, dq, finger = messages.arm_from_joint_state(msg)
        except InputRejected as exc:
            self._reject('joint_states', exc)
            return
        self._joints_stamp = _stamp_ns(msg)
        # an unstamped joint state (stamp 0) counts as measured when it arrived
        stamp = self._joints_stamp * 1e-9 if self._joints_stamp else None
        self.stage.on_joint_state(q, dq, finger, self._now(), stamp=stamp)
        self._maybe_ready()

    def _on_hand(self, side: str, msg: PoseStamped) -> None:
        """Take a perceived hand position (frame and finiteness checked)."""
        which = f'{side}_hand'
        self.received[which] += 1
        if messages.conflicting(self._hand_subs[side]):
            self._reject(which, InputRejected('conflict', f'/human/{which}: two publishers'))
            return
        try:
            pos = messages.hand_from_pose(msg, self.frame_id, f'/human/{which}')
        except InputRejected as exc:
            self._reject(which, exc)
            return
        self.stage.receive_hand(side, pos, self._now())

    def _on_tick(self) -> None:
        """Tick the stage and publish the arm, gripper, TCP and interlock outputs."""
        start = time.perf_counter()
        if not self.context.ok():
            return
        now_ns = self.ticker.tick_ns
        t0, c0 = time.perf_counter(), time.thread_time()
        step = self.stage.tick(now_ns * 1e-9)
        if step is None:
            return
        self.core_times.add(time.perf_counter() - t0)
        self.core_cpu_times.add(time.thread_time() - c0)
        if step.tcp is not None:
            pos, rot = step.tcp
            self.pub_tcp.publish(messages.set_tcp_pose(self._msg_tcp, messages.ns_to_stamp(now_ns),
                                                       pos, rot))
        out = step.output
        if out is not None:
            self.pub_arm.publish(messages.set_command(self._msg_arm, out.q_cmd))
            if step.gripper is not None:
                self.pub_grip.publish(messages.set_command(self._msg_grip,
                                                           np.array([step.gripper])))
            self._desired_pos[:7] = out.q_cmd
            self._desired_pos[7] = out.gripper
            self._desired_vel[:7] = out.dq_cmd
            self._msg_desired.set_stamp(*divmod(now_ns, 1_000_000_000))
            self.pub_desired.publish(self._msg_desired.payload())
        if step.release_refused is not None:
            self.pub_refused.publish(Bool(data=step.release_refused))
        if step.tempo is not None:
            self.pub_tempo.publish(Float64(data=step.tempo))
        self._diag_ticks += 1
        elapsed = time.perf_counter() - start
        self.tick_times.add(elapsed)
        if elapsed > self.period:
            self.overruns += 1

    def _on_diagnostics(self) -> None:
        """Publish input ages, rejections, hold state, IK status and tick timing."""
        window = self.diag.window()
        now = self._now()
        stage = self.stage
        values: Dict[str, object] = {}
        for which in INPUTS:
            values[f'{which}.age'] = _fmt(stage.age(which, now))
            values[f'{which}.received'] = self.received[which]
            for reason in messages.REJECT_REASONS:
                values[f'{which}.rejected.{reason}'] = self.rejected[which][reason]
        values['rejected.total'] = sum(sum(r.values()) for r in self.rejected.values())
        core = stage.core
        held = stage.last is None or stage.last.held
        values['graph.states'] = 0 if stage.graph is None else len(stage.graph[0])
        values['graph.error'] = self.graph_error
        values['held'] = held
        if core is not None:
            values['gripper.holding_object'] = core.holding_object
            values['gripper.release_blocked_ticks'] = core.release_blocked
            values['limits.clipped_ticks'] = core.filter.clipped_ticks
            values['tempo'] = f'{core.tempo.tempo:.3f}'
            values['tempo.slowed_ticks'] = core.tempo.slowed_ticks
        values['active'] = not held
        values['hold_reason'] = stage.hold_reason
        values['held.ticks'] = stage.held_ticks
        values['resyncs'] = stage.resyncs
        values['core.rejected'] = 0 if core is None else core.rejected
        if core is not None:
            for side, status in core.hand_status.items():
                values[f'ik.{side}'] = status
        if stage.last is not None and stage.last.components:
            name, w = max(stage.last.components.items(), key=lambda kv: kv[1])
            values['dominant'] = f'{name} {w:.3f}'
        for key, times in (('tick.core', self.core_times), ('tick.core_cpu', self.core_cpu_times),
                           ('tick.callback', self.tick_times)):
            p50, p99 = times.percentiles_ms()
            values[f'{key}_p50_ms'] = f'{p50:.3f}'
            values[f'{key}_p99_ms'] = f'{p99:.3f}'
            times.clear()
        values['ticks'] = stage.ticks
        values['tick.rate'] = f'{self._diag_ticks / window:.1f}'
        values['tick.overruns'] = self.overruns
        values.update(self.ticker.period_values())
        values['tick.mode'] = self.ticker.mode + (' (waits for Lambda/Phi)'
                                                  if self.ticker.wait_for_inputs else '')
        if self.ticker.wait_for_inputs:
            values['tick.on_inputs'] = self.ticker.on_inputs
            values['tick.late'] = self.ticker.late
        self._diag_ticks = 0
        if self.graph_error:
            level, message = DiagnosticStatus.ERROR, f'graph rejected: {self.graph_error}'
        elif held:
            level, message = DiagnosticStatus.WARN, f'holding: {stage.hold_reason}'
        else:
            level, message = DiagnosticStatus.OK, 'active'
        self.pub_diag.publish(messages.diagnostics_msg(
            self.get_clock().now().to_msg(), 'handover_controller: inputs and timing',
            self.get_name(), level, message, values))


def _stamp_ns(msg) -> int:
    """Return a message's header stamp in integer nanoseconds."""
    return msg.header.stamp.sec * 1_000_000_000 + msg.header.stamp.nanosec


def main(args: Optional[list] = None) -> int:
    """Run the node until SIGINT/SIGTERM; 1 (one line naming the field) on a bad config."""
    return run_node('handover_controller', HandoverControllerNode, args)


if __name__ == '__main__':
    sys.exit(main())
