"""sim_bridge's and human_sim's parameters and how they build their stages (ROS-free)."""

from __future__ import annotations

import dataclasses
from typing import Any, List, Mapping

from handover_node import interfaces
from handover_node.config_files import resolve_scenario
from handover_node.errors import ConfigError
from handover_node.parameters import ParameterSpec, resolve
from handover_node.robot import BASE_FRAME
from sim_bridge.bridge_core import BridgeConfig
from sim_bridge.person import PersonPlayer
from sim_bridge.reactive_person import person_stage
from sim_bridge.physics import SimConfig
from sim_bridge.scenario import load_scenario

__all__ = ['BRIDGE_SPECS', 'HUMAN_SPECS', 'bridge_config', 'build_person', 'CLOCK_MODES']

_B = BridgeConfig()
_S = SimConfig()
#: 'internal': the bridge publishes /clock; 'follow': it steps its physics to an external /clock.
CLOCK_MODES = ('internal', 'follow')

BRIDGE_SPECS: List[ParameterSpec] = [
    ParameterSpec('physics_rate', int(round(1.0 / _S.timestep)),
                  'Physics steps per sim second (Hz)', range=(100, 10000)),
    ParameterSpec('control_rate', int(round(1.0 / _B.control_period)),
                  'Loop ticks and /clock messages per sim second (Hz); physics_rate must be a '
                  'whole multiple', range=(10, 10000)),
    ParameterSpec('joint_state_rate', 1.0 / _B.joint_state_period,
                  '/joint_states rate (Hz of sim time; rounded to whole control periods)',
                  range=(1.0, 10000.0)),
    ParameterSpec('object_pose_rate', 1.0 / _B.object_pose_period,
                  '/object/pose rate (Hz of sim time; rounded to whole control periods)',
                  range=(1.0, 10000.0)),
    ParameterSpec('real_time_factor', 1.0, 'Sim seconds per wall second; 0 = as fast as possible',
                  read_only=False, range=(0.0, 1000.0)),
    ParameterSpec('command_timeout', _B.command_timeout,
                  'Sim seconds without an arm command before the arm holds its pose; 0 = never',
                  range=(0.0, 3600.0)),
    ParameterSpec('command_jump_limit', _B.command_jump_limit,
                  'Discontinuity guard: an arm command this far (rad) from the measured joints '
                  'and faster than the velocity limit from the last command is rejected; 0 = off',
                  range=(0.0, 10.0)),
    ParameterSpec('velocity_feedforward', _B.velocity_feedforward,
                  'Feed the finite-difference velocity of the arm commands forward'),
    ParameterSpec('arm_command_topic', interfaces.ARM_COMMANDS,
                  'Float64MultiArray, 7 joint positions (rad)'),
    ParameterSpec('gripper_command_topic', interfaces.GRIPPER_COMMANDS,
                  'Float64MultiArray, 1 finger opening per finger (m)'),
    ParameterSpec('seed', _S.seed, 'Seed of the reset randomisation', range=(0, 2 ** 31 - 1)),
    ParameterSpec('object_position_noise', _S.object_position_noise,
                  'Std of the object x, y at reset (m)', range=(0.0, 0.05)),
    ParameterSpec('grasp_radius', _S.grasp_radius, 'TCP-object distance for a grasp (m)',
                  range=(0.001, 0.1)),
    ParameterSpec('handover_radius', _S.handover_radius,
                  'Object-hand distance for a handover (m)', range=(0.001, 0.3)),
    ParameterSpec('start_when_connected', _B.start_when_connected,
                  'Hold the physics and the clock at 0 until every topic of start_topics has a '
                  'publisher and every subscriber of /clock and /joint_states is matched, so '
                  'that every node starts at the same sim instant'),
    ParameterSpec('start_topics', (interfaces.ARM_COMMANDS, interfaces.GRIPPER_COMMANDS,
                                   interfaces.TORSO, interfaces.NAMED),
                  'Topics that must have publishers before the physics starts '
                  '(start_when_connected): the controller, the person and psm_node'),
    ParameterSpec('lockstep', _B.lockstep,
                  'Step the physics only once the arm command of the current period has arrived '
                  '(the simulation waits for slow nodes instead of them missing ticks); off: run '
                  'at real_time_factor whatever the nodes do, as a robot does'),
    ParameterSpec('lockstep_timeout', interfaces.LOCKSTEP_TIMEOUT,
                  'Wall seconds to wait for the command in lockstep before stepping anyway (a '
                  'node stalled longer, on a loaded machine, then misses ticks)',
                  range=(0.001, 60.0)),
    ParameterSpec('start_paused', _B.start_paused,
                  'Start with the physics paused (resume with ~/set_pause false)'),
    ParameterSpec('clock_mode', 'internal',
                  "'internal': publish /clock paced by real_time_factor; 'follow': step the "
                  'physics to follow an external /clock (bag replay)', choices=CLOCK_MODES),
    ParameterSpec('executor', 'events',
                  "'events' (rclpy EventsExecutor, cheaper per loop tick) or 'single' "
                  '(SingleThreadedExecutor)', choices=('events', 'single')),
]

HUMAN_SPECS: List[ParameterSpec] = [
    ParameterSpec('scenario', 'left_hand', 'Scenario file path, or a name in config/scenarios'),
    ParameterSpec('rate', 0.0, "Publication rate (Hz); 0 = the scenario's perception.rate",
                  range=(0.0, 1000.0)),
    ParameterSpec('frame_id', BASE_FRAME, 'frame_id of the published poses'),
    ParameterSpec('seed', -1, "Perception noise seed; -1 = the scenario's seed",
                  range=(-1, 2 ** 31 - 1)),
    ParameterSpec('timeline_start', 0.0,
                  'Clock time (s) at which the scenario starts on simulated time (0: the start of '
                  'the simulation, so a restarted node goes on where the person is); negative: at '
                  'the first sample. On wall time the scenario starts at the first sample',
                  range=(-1.0, 1e9)),
    ParameterSpec('exit_at_end', False, 'Exit once the scenario duration has elapsed',
                  read_only=False),
]


def _period_multiple(name: str, rate: float, control_period: float) -> float:
    """Return the publication period of ``rate`` Hz rounded to whole control periods (>= 1)."""
    n = max(1, int(round(1.0 / (rate * control_period))))
    return n * control_period


def bridge_config(values: Mapping[str, Any]) -> BridgeConfig:
    """Return the bridge's configuration from sim_bridge's parameter values (ConfigError)."""
    v = resolve(BRIDGE_SPECS, values)
    sim = dataclasses.replace(_S, timestep=1.0 / v['physics_rate'], seed=v['seed'],
                              object_position_noise=v['object_position_noise'],
                              grasp_radius=v['grasp_radius'],
                              handover_radius=v['handover_radius'])
    period = 1.0 / v['control_rate']
    try:
        return BridgeConfig(
            sim=sim, control_period=period,
            joint_state_period=_period_multiple('joint_state_rate', v['joint_state_rate'],
                                                period),
            object_pose_period=_period_multiple('object_pose_rate', v['object_pose_rate'],
                                                period),
            command_timeout=v['command_timeout'], velocity_feedforward=v['velocity_feedforward'],
            start_when_connected=v['start_when_connected'], start_paused=v['start_paused'],
            lockstep=v['lockstep'], command_jump_limit=v['command_jump_limit'])
    except ValueError as exc:
        raise ConfigError(str(exc)) from exc


def build_person(values: Mapping[str, Any], sim_time: bool = True) -> PersonPlayer:
    """Return the person stage of human_sim's parameter values (ConfigError).

    On simulated time the timeline starts at ``timeline_start`` of the clock (unless it is
    negative); on wall time, and with a negative ``timeline_start``, at the first sample.
    """
    v = resolve(HUMAN_SPECS, values)
    scenario = load_scenario(resolve_scenario(v['scenario']))
    seed = None if v['seed'] < 0 else v['seed']
    start = v['timeline_start']
    start_ns = int(round(start * 1e9)) if sim_time and start >= 0.0 else None
    return person_stage(scenario, seed, rate=v['rate'] or None, start_ns=start_ns)
