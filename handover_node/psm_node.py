"""ROS 2 node ``psm_node``: human poses in, PSM activations and phases out (a thin adapter).

Run ``ros2 run psm_handover psm_node`` or ``python -m handover_node.psm_node --ros-args
--params-file config/psm_node.yaml``. The node runs the decision stage,
:class:`handover_node.decision.handover_psm.HandoverPSM`, built from its parameters by
:func:`handover_node.decision.parameters.build_decision`; it only converts messages, ticks the
stage on its clock and publishes.
"""

from __future__ import annotations

import math
import sys
import time
from typing import Any, Dict, Optional

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.executors import SingleThreadedExecutor
from rclpy.node import Node
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64, Float64MultiArray, String

from handover_node import interfaces as topics
from handover_node.decision.cues import CUE_NAMES, REJECT_REASONS
from handover_node.decision.parameters import (build_decision, cue_changes, gain_specs,
                                               RESUME_HISTORY_WAIT, SPECS)
from handover_node.errors import ConfigError
from handover_node.parameters import check_changes
from handover_node.ros import messages, psm_messages
from handover_node.ros.params import Parameters
from handover_node.ros.qos import CONTROL_QOS, EVENTS_QOS, LATCHED_QOS, RELIABLE_QOS, SENSOR_QOS
from handover_node.ros.spinning import run_node
from handover_node.ros.ticking import Ticker
from handover_node.ros.timing import DiagnosticsTimer, PoseLatency

__all__ = ['PSMNode', 'main']

#: Input name of the stage -> topic.
_INPUT_TOPICS = {**topics.HUMAN_TOPICS, 'tcp': topics.TCP_POSE}
#: Wall seconds without a new event, once the history of /handover/events has begun to come in,
#: after which it is taken as read.
_RESUME_SETTLE = 0.2


class PSMNode(Node):
    """The phase-state-machine node of the handover.

    Parameters (ROS): ``rate`` (Hz), ``handover_file`` (graph + mapping YAML, '' = the
    package's ``config/handover.yaml``), ``behaviour`` ('psm' | 'fsm'), ``frame_id`` /
    ``tcp_frame_ids`` (accepted frames), ``stamp_source`` ('arrival' | 'header': the time a pose
    counts from), ``max_dt`` (s), ``diagnostics_period`` (s), ``state_rate`` (Hz), ``executor``
    ('events' | 'single'), ``resume_timeout`` (s): read-only. ``cues.<threshold>`` and
    ``gains.<name>``: changeable at run time.

    Subscriptions: ``/human/torso``, ``/human/left_hand``, ``/human/right_hand`` (PoseStamped,
    best effort), ``/robot/tcp_pose`` (PoseStamped, reliable), ``/handover/release_refused``
    (Bool, transient local: the controller's release interlock holds the gripper closed; a begun
    release it blocks is reversed to its offer); ``/handover/events`` (String, transient local:
    a restarted node takes the task up where the events left it,
    :mod:`handover_node.decision.resume`; a ``reset`` of the world starts the task again).

    Publications (every tick): ``/psm/activations``, ``/psm/phases`` (Float64MultiArray n x n,
    dims successor x predecessor), ``/psm/named`` (JointState), ``/psm/cues`` (JointState);
    ``/psm/state`` (String: when the dominant state or transition changes, and at most
    ``state_rate`` while it stays); ``/psm/graph`` (String JSON, transient local, once);
    ``/diagnostics`` (DiagnosticArray, every ``diagnostics_period`` s of wall time).
    """

    def __init__(self, **kwargs) -> None:
        """Declare parameters, build the stage, create the endpoints; ConfigError on bad config."""
        super().__init__('psm_node', **kwargs)
        self.params = Parameters(self, self._validate, self._apply)
        values = self.params.declare_specs(SPECS)
        self.core = build_decision(values)
        gains = gain_specs(self.core)
        for name, value in self.params.declare_specs(gains).items():
            self.core.set_gain(name[len('gains.'):], value)
        self._specs = SPECS + gains
        self.rate = values['rate']
        self.executor_kind = values['executor']
        self._events: list = []  # the run's /handover/events, oldest first
        self._event_wall = 0.0  # time.monotonic() of the latest event
        self._live_events = False  # the history has been read; new events come in now
        self.resumed = self._resume(values['resume_timeout'])

        n_edges = len(self.core.edge_names)
        # the per-tick messages stay serialized: a tick writes numbers into them
        self._msgs = psm_messages.TickMessages(self.core.states, self.core.transitions, CUE_NAMES)
        pub = self.create_publisher
        self.pub_act = pub(Float64MultiArray, topics.ACTIVATIONS, CONTROL_QOS)
        self.pub_phase = pub(Float64MultiArray, topics.PHASES, CONTROL_QOS)
        self.pub_named = pub(JointState, topics.NAMED, CONTROL_QOS)
        self.pub_cues = pub(JointState, topics.CUES, CONTROL_QOS)
        self.pub_state = pub(String, topics.STATE, RELIABLE_QOS)
        self.pub_graph = pub(String, topics.GRAPH, LATCHED_QOS)
        self.pub_diag = pub(DiagnosticArray, topics.DIAGNOSTICS, RELIABLE_QOS)
        self.pub_graph.publish(psm_messages.graph_msg(self.core.states, self.core.transitions))

        self._state_every = max(1, int(round(self.rate / values['state_rate'])))
        self._state_last = (None, -self._state_every)  # (dominant name, tick) last published
        self._diag_counts = {k: 0 for k in _INPUT_TOPICS}
        self._pose_subs = {
            which: self.create_subscription(PoseStamped, topic,
                                            lambda m, w=which: self._on_pose(w, m),
                                            RELIABLE_QOS if which == 'tcp' else SENSOR_QOS)
            for which, topic in _INPUT_TOPICS.items()}
        self.subs = list(self._pose_subs.values())
        self.subs.append(self.create_subscription(Bool, topics.RELEASE_REFUSED,
                                                  self._on_release_refused, LATCHED_QOS))
        self.subs.append(self.create_subscription(Float64, topics.TEMPO, self._on_tempo,
                                                  RELIABLE_QOS))
        #: tempo messages rejected (not a number in (0, 1])
        self.tempo_rejected = 0
        self.ticks = 0
        self.overruns = 0
        # latency from each body pose to the Λ/Φ publication of the tick that used it
        self.pose_latency = PoseLatency()
        self._tick_max = 0.0
        self._tick_sum = 0.0
        self._diag_ticks = 0
        self.period = 1.0 / self.rate
        # a timer on wall time; on /clock a jump callback, so the EventsExecutor works there too
        self.ticker = Ticker(self, self.period, self._on_tick)
        self.diag = DiagnosticsTimer(self, values['diagnostics_period'], self._on_diagnostics)
        self.get_logger().info(
            f'psm_node: {values["behaviour"]} on {values["handover_file"] or "handover.yaml"}, '
            f'{len(self.core.states)} states, {n_edges} transitions, {self.rate:g} Hz')

    def _resume(self, timeout: float):
        """Read the run's events and resume the task where they left it.

        Before the publishers exist, so that nothing waiting for psm_node (the bridge's start)
        starts before it knows its state. It waits up to ``timeout`` s for a publisher of the
        events (a new participant may only be discovered at the others' next announcement,
        3 s apart in Fast DDS), then up to ``RESUME_HISTORY_WAIT`` s (at most ``timeout``) for
        their history: a reliable writer that has not matched this reader yet when the reader
        matched it sends the history only at its next heartbeat, so the first events may come
        well after the match. The history is read once :data:`_RESUME_SETTLE` passes without a
        new event. Returns the ResumePoint, or None without events.
        """
        if timeout <= 0.0:
            return None
        events = self._events
        sub = self.create_subscription(String, topics.EVENTS, self._on_event, EVENTS_QOS)
        self.subs_events = sub  # kept: a later reset of the world starts the task again
        executor = SingleThreadedExecutor(context=self.context)
        executor.add_node(self)
        history_wait = min(timeout, RESUME_HISTORY_WAIT)
        start = time.monotonic()
        matched = None
        try:
            while True:
                now = time.monotonic()
                if matched is None and now - start >= timeout:
                    break  # no publisher
                if matched is not None and (
                        now - matched >= history_wait or events
                        and now - max(matched, self._event_wall) >= _RESUME_SETTLE):
                    break  # the history never came, or it has come
                executor.spin_once(timeout_sec=0.02)
                if matched is None and sub.get_publisher_count() > 0:
                    matched = time.monotonic()
        finally:
            executor.remove_node(self)
            executor.shutdown()
        self._live_events = True
        if not events:
            why = (f'no publisher of {topics.EVENTS} within {timeout:g} s' if matched is None
                   else f'its publisher sent no {topics.EVENTS} within {history_wait:g} s')
            self.get_logger().info(f'psm_node: starting at home ({why})')
            return None
        point = self.core.resume(events)
        self.get_logger().info(f'psm_node: resuming at {point.state} ({point.reason}) after '
                               f'{len(events)} events of {topics.EVENTS}')
        return point

    def _on_event(self, msg: String) -> None:
        """Keep the run's events; a reset of the world (a new simulator) restarts the task."""
        self._events.append(msg.data)
        self._event_wall = time.monotonic()
        # a reset that opens the history (a late-discovered publisher's first event) is no news
        if self._live_events and msg.data == topics.EVENT_RESET and len(self._events) > 1:
            point = self.core.resume(self._events)
            self.get_logger().info(f'psm_node: {topics.EVENTS} says reset: the task starts '
                                   f'again at {point.state}')

    # --- parameters -----------------------------------------------------------------------------
    def _validate(self, changes: Dict[str, Any]) -> str:
        """Check a run-time change of cues.* and gains.* as a whole ('' to accept)."""
        reason = check_changes(self._specs, changes)
        if reason:
            return reason
        try:
            cue_changes(self.core, changes)
        except ConfigError as exc:
            return str(exc)
        return ''

    def _apply(self, changes: Dict[str, Any]) -> None:
        """Apply an accepted change of cues.* and gains.*."""
        if any(k.startswith('cues.') for k in changes):
            self.core.set_cue_config(cue_changes(self.core, changes))
        for name, value in changes.items():
            if name.startswith('gains.'):
                self.core.set_gain(name[len('gains.'):], float(value))

    # --- callbacks ------------------------------------------------------------------------------
    def _now(self) -> float:
        """Return the node clock's now (s)."""
        return self.ticker.now_ns() * 1e-9

    def _on_release_refused(self, msg: Bool) -> None:
        """Take the controller's release interlock state (since its arrival, node clock)."""
        self.core.receive_release_refused(bool(msg.data), self._now())

    def _on_tempo(self, msg: Float64) -> None:
        """Take the controller's tempo (rejected and counted unless a number in (0, 1])."""
        value = msg.data
        if not (math.isfinite(value) and 0.0 < value <= 1.0):
            self.tempo_rejected += 1
            return
        self.core.receive_tempo(float(value), self._now())

    def _on_pose(self, which: str, msg: PoseStamped) -> None:
        """Convert a pose and hand it to the stage (rejections are counted by the stage)."""
        if which != 'tcp':
            self.pose_latency.arrived()
        self._diag_counts[which] += 1
        if which != 'tcp' and messages.conflicting(self._pose_subs[which]):
            self.core.cue_estimator.reject(which, 'conflict')
            return
        pos, quat, stamp, frame_id = messages.pose_to_tuple(msg)
        if which == 'tcp':
            self.core.receive_tcp(pos, stamp, frame_id, quat, self._now())
        else:
            self.core.receive_pose(which, pos, quat, stamp, frame_id, self._now())

    def _on_tick(self) -> None:
        """Tick the stage at the node clock's now and publish all outputs."""
        start = time.perf_counter()
        stamp_ns = self.ticker.tick_ns
        out = self.core.tick(stamp_ns * 1e-9)
        msgs = self._msgs
        msgs.fill(out.edge_activations, out.edge_phases, out.edge_phase_velocities,
                  out.state_activations, out.cues, stamp_ns)
        self.pub_act.publish(msgs.act.payload())
        self.pub_phase.publish(msgs.phase.payload())
        self.pub_cues.publish(msgs.cues.payload())
        self.pub_named.publish(msgs.named.payload())
        self.pose_latency.published()
        kind, name, act, phase = out.dominant
        if name != self._state_last[0] or self.ticks - self._state_last[1] >= self._state_every:
            self._state_last = (name, self.ticks)
            text = f'{kind} {name} activation={act:.3f}'
            if phase is not None:
                text += f' phase={phase:.3f}'
            self.pub_state.publish(msgs.state.payload(text))
        self.ticks += 1
        self._diag_ticks += 1
        elapsed = time.perf_counter() - start
        self._tick_sum += elapsed
        self._tick_max = max(self._tick_max, elapsed)
        if elapsed > self.period:
            self.overruns += 1

    def _on_diagnostics(self) -> None:
        """Publish input ages, rates, rejections and tick timing on /diagnostics."""
        window = self.diag.window()
        now = self.get_clock().now().nanoseconds * 1e-9
        est = self.core.cue_estimator
        values: Dict[str, object] = {}
        stale = []
        rejected_total = 0
        for which in _INPUT_TOPICS:
            age = est.age(which, now)
            values[f'{which}.age'] = f'{age:.3f}' if math.isfinite(age) else 'inf'
            values[f'{which}.rate'] = f'{self._diag_counts[which] / window:.1f}'
            values[f'{which}.accepted'] = est.accepted[which]
            self._diag_counts[which] = 0
            for reason in REJECT_REASONS:
                count = est.rejected[which][reason]
                values[f'{which}.rejected.{reason}'] = count
                rejected_total += count
            if which != 'tcp' and age > est.config.stale_timeout:
                stale.append(which)
        values['rejected.total'] = rejected_total
        values['ticks'] = self.ticks
        values['tick.rate'] = f'{self._diag_ticks / window:.1f}'
        values['tick.mean_ms'] = f'{1e3 * self._tick_sum / max(self._diag_ticks, 1):.3f}'
        values['tick.max_ms'] = f'{1e3 * self._tick_max:.3f}'
        values['tick.overruns'] = self.overruns
        values.update(self.ticker.period_values())
        values.update(self.pose_latency.diagnostic_values())
        values['handovers'] = self.core.handovers
        values['release.refused'] = self.core.release_refused
        values['release.blocked'] = self.core.blocked_releases
        values['tempo'] = f'{self.core.tempo(now):.3f}'
        values['tempo.rejected'] = self.tempo_rejected
        values['behaviour'] = self.core.behaviour
        self._diag_ticks = 0
        self._tick_sum = 0.0
        self._tick_max = 0.0
        if stale:
            level, message = DiagnosticStatus.WARN, 'stale: ' + ', '.join(stale)
        else:
            level, message = DiagnosticStatus.OK, 'ok'
        self.pub_diag.publish(messages.diagnostics_msg(
            self.get_clock().now().to_msg(), 'psm_node: inputs and timing', self.get_name(),
            level, message, values))


def main(args: Optional[list] = None) -> int:
    """Run the node until SIGINT/SIGTERM; 1 (one line naming the field) on a bad config."""
    return run_node('psm_node', PSMNode, args)


if __name__ == '__main__':
    sys.exit(main())
