"""psm_node's parameters and how they build the decision stage (ROS-free).

:data:`SPECS` are the node's static parameters; the mapping gains of the handover file add one
``gains.<name>`` parameter each (:func:`gain_specs`). :func:`build_decision` turns a set of
values into the :class:`~handover_node.decision.handover_psm.HandoverPSM` that psm_node and the
lock-step evaluation run.
"""

from __future__ import annotations

import dataclasses
from typing import Any, List, Mapping

from handover_node.decision.config import default_handover_file, load_handover_config
from handover_node.decision.cues import CueConfig
from handover_node.decision.handover_psm import BEHAVIOURS, HandoverPSM, STAMP_SOURCES
from handover_node.errors import ConfigError
from handover_node.parameters import ParameterSpec, resolve
from handover_node.robot import BASE_FRAME, TCP_FRAME

__all__ = ['SPECS', 'RESUME_HISTORY_WAIT', 'CUE_RANGES', 'GAIN_RANGE', 'GAIN_RANGES',
           'gain_specs', 'cue_config', 'build_decision', 'cue_changes']

#: Run-time changeable cue thresholds: ``cues.<field>`` -> (min, max, unit).
CUE_RANGES = {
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
#: Range of every ``gains.<name>`` parameter but those of :data:`GAIN_RANGES`.
GAIN_RANGE = (-20.0, 20.0)
#: Wall seconds the history of /handover/events may take after its publisher matched psm_node's
#: reader at start: a reliable writer that had not matched the reader yet sends it at its next
#: heartbeat (every 3 s in Fast DDS), and a loaded machine adds to that.
RESUME_HISTORY_WAIT = 4.0
#: Gains with a range of their own: name -> (min, max, what it means).
GAIN_RANGES = {
    'preference': (-1.0, 1.0, "the robot's preferred hand: 1 the person's right, -1 the left, "
                              '0 none'),
    'decisiveness': (0.0, 1.0, 'the propensity to lead when the person shows no hand: 0 '
                               'hesitant (creeps towards the preferred hand, follows the '
                               "person's), 1 decisive (a committed reach to the preferred hand)"),
}

_CUE_DEFAULTS = CueConfig()
SPECS: List[ParameterSpec] = [
    ParameterSpec('rate', 250.0, 'Tick and publish rate (Hz)', range=(1.0, 2000.0)),
    ParameterSpec('handover_file', '', "Graph + mapping YAML ('' = package config/handover.yaml)"),
    ParameterSpec('behaviour', 'psm', "'psm' (continuous PSM), 'fsm' (hybrid baseline) or "
                  "'fsm_timeout' (the baseline that commits to the preferred hand after a "
                  'timeout)',
                  choices=tuple(BEHAVIOURS)),
    ParameterSpec('frame_id', BASE_FRAME, 'Accepted frame of /human/*'),
    ParameterSpec('tcp_frame_ids', (BASE_FRAME, TCP_FRAME),
                  'Accepted frame_ids of /robot/tcp_pose'),
    ParameterSpec('stamp_source', 'arrival',
                  "Pose time for staleness: 'arrival' (node clock on receipt) or 'header'",
                  choices=STAMP_SOURCES),
    ParameterSpec('max_dt', 0.1, 'Longest PSM step per tick (s)', range=(1e-4, 10.0)),
    ParameterSpec('diagnostics_period', 1.0, '/diagnostics period (s, wall time)',
                  range=(0.05, 60.0)),
    ParameterSpec('state_rate', 10.0,
                  '/psm/state: on a change of the dominant state or transition, and at most '
                  'this often while it stays (Hz)', range=(0.1, 2000.0)),
    ParameterSpec('executor', 'events',
                  "'events' (rclpy EventsExecutor, about 3x less CPU) or 'single' "
                  '(SingleThreadedExecutor)', choices=('events', 'single')),
    ParameterSpec('resume_timeout', 6.0,
                  'At start, wait up to this long (s, wall time) for a publisher of '
                  f'/handover/events, then up to {RESUME_HISTORY_WAIT:g} s for its history, and '
                  'take the task up where the events left it (a restart); 0: always start at '
                  'home',
                  range=(0.0, 60.0)),
] + [
    ParameterSpec(f'cues.{name}', getattr(_CUE_DEFAULTS, name),
                  f'Cue threshold {name} ({unit})', read_only=False, range=(lo, hi))
    for name, (lo, hi, unit) in CUE_RANGES.items()
]


def gain_specs(core: HandoverPSM) -> List[ParameterSpec]:
    """Return a ``gains.<name>`` parameter per mapping gain, its default from the handover file."""
    return [_gain_spec(name, float(value)) for name, value in core.mapping.gains.items()]


def _gain_spec(name: str, value: float) -> ParameterSpec:
    """Return the ``gains.<name>`` parameter of one gain (its own range, if it has one)."""
    if name in GAIN_RANGES:
        lo, hi, meaning = GAIN_RANGES[name]
        return ParameterSpec(f'gains.{name}', value, f'Mapping gain {name}: {meaning}',
                             read_only=False, range=(lo, hi))
    return ParameterSpec(f'gains.{name}', value, f'Mapping gain {name} (handover.yaml)',
                         read_only=False, range=GAIN_RANGE)


def cue_config(values: Mapping[str, Any], base: CueConfig = _CUE_DEFAULTS) -> CueConfig:
    """Return ``base`` with the ``cues.*`` and frame parameters of ``values`` (ConfigError)."""
    changes = {k[len('cues.'):]: float(v) for k, v in values.items() if k.startswith('cues.')}
    if 'frame_id' in values:
        changes['frame_ids'] = (values['frame_id'],)
    if 'tcp_frame_ids' in values:
        changes['tcp_frame_ids'] = tuple(values['tcp_frame_ids'])
    try:
        return dataclasses.replace(base, **changes)
    except (TypeError, ValueError) as exc:
        raise ConfigError(f'parameters cues.*: {exc}') from exc


def build_decision(values: Mapping[str, Any]) -> HandoverPSM:
    """Build the decision stage from psm_node's parameter values (ConfigError naming the field).

    ``values`` holds the static parameters (missing ones take their defaults) and any
    ``gains.<name>`` overrides.
    """
    v = resolve(SPECS, values)
    config = load_handover_config(v['handover_file'] or default_handover_file())
    core = HandoverPSM(config, cue_config(v), behaviour=v['behaviour'], max_dt=v['max_dt'],
                       stamp_source=v['stamp_source'])
    for name, value in v.items():
        if name.startswith('gains.'):
            gain = name[len('gains.'):]
            try:
                core.set_gain(gain, float(value))
                lo, hi = GAIN_RANGES.get(gain, GAIN_RANGE)[:2]
                if not lo <= float(value) <= hi:
                    raise ValueError(f'must be in [{lo:g}, {hi:g}], got {value!r}')
            except (TypeError, ValueError) as exc:
                raise ConfigError(f'parameter {name}: {exc}') from exc
    return core


def cue_changes(core: HandoverPSM, changes: Mapping[str, Any]) -> CueConfig:
    """Return the cue config after a run-time change of ``cues.*`` (ConfigError if invalid)."""
    return cue_config({k: v for k, v in changes.items() if k.startswith('cues.')},
                      core.cue_estimator.config)
