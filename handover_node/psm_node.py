"""ROS 2 node ``psm_node``: human poses in, PSM activations and phases out (a thin adapter).

Run ``ros2 run psm_handover psm_node`` or ``python -m handover_node.psm_node --ros-args
--params-file config/psm_node.yaml``. The decision core is :class:`handover_node.psm_runner.
HandoverPSM`; this module only converts messages, declares parameters and times the ticks.
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from typing import Dict, List, Optional

from handover_node import conversions as conv
from handover_node.cues import CUE_NAMES, CueConfig, REJECT_REASONS
from handover_node.mapping import MappingError
from handover_node.psm_runner import (BEHAVIOURS, ConfigError, HandoverPSM,
                                      default_handover_file, load_handover_config)
from handover_node.qos import LATCHED_QOS, RELIABLE_QOS, SENSOR_QOS
from handover_node.spinning import EXECUTORS, init_without_signal_handlers, make_executor, run_node
from handover_node.ticking import Ticker
from handover_node.timing import PoseLatency

import rclpy
from rclpy.clock import Clock, ClockType
from rclpy.node import Node
from rcl_interfaces.msg import (FloatingPointRange, ParameterDescriptor, ParameterType,
                                SetParametersResult)

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from sensor_msgs.msg import JointState
from std_msgs.msg import Bool, Float64MultiArray, String

__all__ = ['PSMNode', 'main', 'CUE_PARAMETER_RANGES']

#: Run-time changeable cue thresholds: parameter ``cues.<field>`` -> (min, max, unit).
CUE_PARAMETER_RANGES = {
    'ready_distance_near': (0.0, 10.0, 'm'),
    'ready_distance_far': (0.0, 10.0, 'm'),
    'facing_angle_full': (0.0, 180.0, 'deg'),
    'facing_angle_zero': (0.0, 180.0, 'deg'),
    'extension_min': (-1.0, 2.0, 'm'),
    'extension_max': (-1.0, 2.0, 'm'),
    'contact_near': (0.0, 1.0, 'm'),
    'contact_far': (0.0, 1.0, 'm'),
    'stale_timeout': (0.001, 60.0, 's'),
    'stale_fade': (0.001, 60.0, 's'),
    'disengage_after': (0.0, 60.0, 's'),
    'disengage_fade': (0.001, 60.0, 's'),
}
GAIN_RANGE = (-20.0, 20.0)
_INPUT_TOPICS = {'torso': '/human/torso', 'left_hand': '/human/left_hand',
                 'right_hand': '/human/right_hand', 'tcp': '/robot/tcp_pose'}


def _float_range(lo: float, hi: float) -> List[FloatingPointRange]:
    """Return a one-element FloatingPointRange list (step 0: continuous)."""
    return [FloatingPointRange(from_value=float(lo), to_value=float(hi), step=0.0)]


class PSMNode(Node):
    """The phase-state-machine node of the handover.

    Parameters (ROS): ``rate`` (Hz, read-only), ``handover_file`` (graph + mapping YAML, ''
    = the package's ``config/handover.yaml``, read-only), ``behaviour`` ('psm' | 'fsm',
    read-only), ``frame_id`` / ``tcp_frame_ids`` (accepted frames, read-only), ``stamp_source``
    ('arrival' | 'header': the time a pose counts from, read-only), ``max_dt`` (s, read-only),
    ``diagnostics_period`` (s, read-only), ``executor`` ('events' | 'single', read-only),
    ``cues.<threshold>`` and ``gains.<name>`` (run time).

    Subscriptions: ``/human/torso``, ``/human/left_hand``, ``/human/right_hand`` (PoseStamped,
    best effort), ``/robot/tcp_pose`` (PoseStamped, reliable), ``/handover/release_refused``
    (Bool, transient local: the controller's release interlock holds the gripper closed; a begun
    release it blocks is reversed to its offer).

    Publications (every tick): ``/psm/activations``, ``/psm/phases`` (Float64MultiArray n x n,
    dims successor x predecessor), ``/psm/named`` (JointState), ``/psm/cues`` (JointState),
    ``/psm/state`` (String); ``/psm/graph`` (String JSON, transient local, once);
    ``/diagnostics`` (DiagnosticArray, every ``diagnostics_period`` s of wall time).
    """

    def __init__(self, **kwargs) -> None:
        """Declare parameters, build the core, create the endpoints; ConfigError on bad config."""
        super().__init__('psm_node', **kwargs)
        ro = {'read_only': True}
        self.rate = self._declare('rate', 250.0, 'Tick and publish rate (Hz)',
                                  floating_point_range=_float_range(1.0, 2000.0), **ro)
        handover_file = self._declare(
            'handover_file', '', "Graph + mapping YAML ('' = package config/handover.yaml)",
            **ro) or str(default_handover_file())
        behaviour = self._declare('behaviour', 'psm',
                                  "'psm' (continuous PSM) or 'fsm' (hybrid baseline)", **ro)
        frame_id = self._declare('frame_id', 'panda_link0', 'Accepted frame of /human/*', **ro)
        tcp_frames = self._declare('tcp_frame_ids', ['panda_link0', 'panda_hand_tcp'],
                                   'Accepted frame_ids of /robot/tcp_pose', **ro)
        self.stamp_source = self._declare(
            'stamp_source', 'arrival',
            "Pose time for staleness: 'arrival' (node clock on receipt) or 'header'", **ro)
        max_dt = self._declare('max_dt', 0.1, 'Longest PSM step per tick (s)',
                               floating_point_range=_float_range(1e-4, 10.0), **ro)
        self.executor_kind = self._declare(
            'executor', 'events',
            "'events' (rclpy EventsExecutor, about 3x less CPU) or 'single' "
            '(SingleThreadedExecutor)', **ro)
        if self.executor_kind not in EXECUTORS:
            raise ConfigError("parameter executor: expected 'events' or 'single', got "
                              f'{self.executor_kind!r}')
        diag_period = self._declare('diagnostics_period', 1.0,
                                    '/diagnostics period (s, wall time)',
                                    floating_point_range=_float_range(0.05, 60.0), **ro)
        if behaviour not in BEHAVIOURS:
            raise ConfigError(f"parameter behaviour: expected 'psm' or 'fsm', got {behaviour!r}")
        if self.stamp_source not in ('arrival', 'header'):
            raise ConfigError("parameter stamp_source: expected 'arrival' or 'header', got "
                              f'{self.stamp_source!r}')
        defaults = CueConfig()
        cue_values = {}
        for name, (lo, hi, unit) in CUE_PARAMETER_RANGES.items():
            cue_values[name] = self._declare(
                'cues.' + name, getattr(defaults, name), f'Cue threshold {name} ({unit})',
                floating_point_range=_float_range(lo, hi))
        try:
            cue_config = CueConfig(frame_ids=(frame_id,), tcp_frame_ids=tuple(tcp_frames),
                                   **cue_values)
        except ValueError as exc:
            raise ConfigError(f'parameters cues.*: {exc}') from exc
        config = load_handover_config(handover_file)
        self.core = HandoverPSM(config, cue_config, behaviour=behaviour, max_dt=max_dt)
        for name, value in list(self.core.mapping.gains.items()):
            value = self._declare('gains.' + name, value, f'Mapping gain {name} (handover.yaml)',
                                  floating_point_range=_float_range(*GAIN_RANGE))
            try:
                self.core.set_gain(name, value)
            except MappingError as exc:
                raise ConfigError(f'parameter gains.{name}: {exc}') from exc
        self.add_on_set_parameters_callback(self._on_set_parameters)

        n = len(self.core.states)
        self._n_edges = len(self.core.edge_names)
        # the per-tick messages stay serialized: a tick writes numbers into them (same messages)
        self._msgs = conv.TickMessages(self.core.states, self.core.transitions, CUE_NAMES)
        self.pub_act = self.create_publisher(Float64MultiArray, '/psm/activations', RELIABLE_QOS)
        self.pub_phase = self.create_publisher(Float64MultiArray, '/psm/phases', RELIABLE_QOS)
        self.pub_named = self.create_publisher(JointState, '/psm/named', RELIABLE_QOS)
        self.pub_cues = self.create_publisher(JointState, '/psm/cues', RELIABLE_QOS)
        self.pub_state = self.create_publisher(String, '/psm/state', RELIABLE_QOS)
        self.pub_graph = self.create_publisher(String, '/psm/graph', LATCHED_QOS)
        self.pub_diag = self.create_publisher(DiagnosticArray, '/diagnostics', RELIABLE_QOS)
        self.pub_graph.publish(conv.graph_msg(self.core.states, self.core.transitions))

        self._node_clock = self.get_clock()
        self._last_arrival: Dict[str, float] = {}
        self._diag_counts = {k: 0 for k in _INPUT_TOPICS}
        self.subs = []
        for which, topic in _INPUT_TOPICS.items():
            qos = RELIABLE_QOS if which == 'tcp' else SENSOR_QOS
            self.subs.append(self.create_subscription(
                PoseStamped, topic, lambda msg, w=which: self._on_pose(w, msg), qos))
        self.subs.append(self.create_subscription(Bool, conv.RELEASE_REFUSED_TOPIC,
                                                  self._on_release_refused, LATCHED_QOS))

        self.ticks = 0
        self.overruns = 0
        # latency from each body pose to the Λ/Φ publication of the tick that used it
        self.pose_latency = PoseLatency()
        self._tick_max = 0.0
        self._tick_sum = 0.0
        self._diag_ticks = 0
        self._last_now: Optional[float] = None
        self.period = 1.0 / self.rate
        # a timer on wall time; on /clock a jump callback, so the EventsExecutor works there too
        self.ticker = Ticker(self, self.period, self._on_tick)
        self._steady = Clock(clock_type=ClockType.STEADY_TIME)
        self._diag_wall = time.monotonic()
        self.diag_timer = self.create_timer(diag_period, self._on_diagnostics,
                                            clock=self._steady)
        self.get_logger().info(
            f'psm_node: {behaviour} on {handover_file}, {n} states, '
            f'{self._n_edges} transitions, {self.rate:g} Hz')

    def _declare(self, name: str, default, description: str, read_only: bool = False,
                 floating_point_range: Optional[list] = None):
        """Declare one parameter with a descriptor and return its value."""
        desc = ParameterDescriptor(description=description, read_only=read_only)
        if floating_point_range is not None:
            desc.floating_point_range = floating_point_range
        if isinstance(default, list):
            desc.type = ParameterType.PARAMETER_STRING_ARRAY
        return self.declare_parameter(name, default, desc).value

    # --- callbacks ----------------------------------------------------------------------------
    def _on_set_parameters(self, params) -> SetParametersResult:
        """Validate run-time changes of cues.* and gains.*; apply them only if all are valid."""
        cue_changes = {}
        gain_changes = {}
        for p in params:
            if p.name.startswith('cues.'):
                field = p.name[len('cues.'):]
                if field not in CUE_PARAMETER_RANGES:
                    return SetParametersResult(successful=False,
                                               reason=f'{p.name}: unknown cue threshold')
                cue_changes[field] = p.value
            elif p.name.startswith('gains.'):
                name = p.name[len('gains.'):]
                value = p.value
                if (name not in self.core.mapping.gains or isinstance(value, bool)
                        or not isinstance(value, (int, float)) or not math.isfinite(value)):
                    return SetParametersResult(
                        successful=False, reason=f'{p.name}: expected a known gain and a '
                        f'finite number, got {value!r}')
                gain_changes[name] = float(value)
        try:
            cue_config = (dataclasses.replace(self.core.cue_estimator.config, **cue_changes)
                          if cue_changes else None)
        except (ValueError, TypeError) as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        if cue_config is not None:
            self.core.set_cue_config(cue_config)
        for name, value in gain_changes.items():
            self.core.set_gain(name, value)
        return SetParametersResult(successful=True)

    def _on_release_refused(self, msg: Bool) -> None:
        """Take the controller's release interlock state (since its arrival, node clock)."""
        self.core.set_release_refused(bool(msg.data),
                                      conv.clock_now_ns(self._node_clock) * 1e-9)

    def _on_pose(self, which: str, msg: PoseStamped) -> None:
        """Convert a pose and hand it to the core (rejections are counted by the core)."""
        if which != 'tcp':
            self.pose_latency.arrived()
        pos, quat, stamp, frame_id = conv.pose_to_tuple(msg)
        now = conv.clock_now_ns(self._node_clock) * 1e-9
        self._last_arrival[which] = now
        self._diag_counts[which] += 1
        if self.stamp_source == 'arrival':
            stamp = now if math.isfinite(stamp) else stamp
        if which == 'tcp':
            self.core.update_tcp(pos, stamp, frame_id, quat)
        else:
            self.core.update_pose(which, pos, quat, stamp, frame_id)

    def _on_tick(self) -> None:
        """Advance the core to the node clock's now and publish all outputs."""
        start = time.perf_counter()
        stamp_ns = conv.clock_now_ns(self._node_clock)
        now = stamp_ns * 1e-9
        dt = 0.0 if self._last_now is None else now - self._last_now
        self._last_now = now
        out = self.core.tick(now, max(dt, 0.0))
        msgs = self._msgs
        msgs.fill(out.edge_activations, out.edge_phases, out.edge_phase_velocities,
                  out.state_activations, out.cues, stamp_ns)
        self.pub_act.publish(msgs.act.payload())
        self.pub_phase.publish(msgs.phase.payload())
        self.pose_latency.published()
        self.pub_named.publish(msgs.named.payload())
        self.pub_cues.publish(msgs.cues.payload())
        kind, name, act, phase = out.dominant
        text = f'{kind} {name} activation={act:.3f}'
        if phase is not None:
            text += f' phase={phase:.3f}'
        self.pub_state.publish(msgs.state.payload(text))
        self.ticks += 1
        self._diag_ticks += 1
        elapsed = time.perf_counter() - start
        self._tick_sum += elapsed
        if elapsed > self._tick_max:
            self._tick_max = elapsed
        if elapsed > self.period:
            self.overruns += 1

    def _on_diagnostics(self) -> None:
        """Publish input ages, rates, rejections and tick timing on /diagnostics."""
        wall = time.monotonic()
        window = max(wall - self._diag_wall, 1e-9)
        self._diag_wall = wall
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
        values.update(self.pose_latency.diagnostic_values())
        values['handovers'] = self.core.handovers
        values['release.refused'] = self.core.release_refused
        values['release.blocked'] = self.core.blocked_releases
        values['behaviour'] = self.core.behaviour
        self._diag_ticks = 0
        self._tick_sum = 0.0
        self._tick_max = 0.0
        if stale:
            level, message = DiagnosticStatus.WARN, 'stale: ' + ', '.join(stale)
        else:
            level, message = DiagnosticStatus.OK, 'ok'
        level = level[0] if isinstance(level, bytes) else int(level)
        self.pub_diag.publish(conv.diagnostics_msg(
            self.get_clock().now().to_msg(), 'psm_node: inputs and timing', self.get_name(),
            level, message, values))


def main(args: Optional[list] = None) -> int:
    """Run the node until SIGINT/SIGTERM; return 1 (with the field on stderr) on bad config."""
    init_without_signal_handlers(args)
    try:
        node = PSMNode()
    except (ConfigError, ValueError) as exc:
        print(f'psm_node: configuration error: {exc}', file=sys.stderr, flush=True)
        rclpy.try_shutdown()
        return 1
    return run_node(node, make_executor(node.executor_kind))


if __name__ == '__main__':
    sys.exit(main())
