"""handover_controller's parameters and how they build the motion stage (ROS-free)."""

from __future__ import annotations

from typing import Any, List, Mapping, Optional

from handover_node import interfaces
from handover_node.errors import ConfigError
from handover_node.motion.config import MotionConfig
from handover_node.motion.library import MotionLibrary
from handover_node.motion.stage import ControllerStage, StageConfig
from handover_node.parameters import ParameterSpec, resolve
from handover_node.robot import BASE_FRAME

__all__ = ['SPECS', 'TIMEOUTS', 'stage_config', 'build_motion']

_D = StageConfig()
#: The timeouts, changeable at run time.
TIMEOUTS = ('psm_timeout', 'joint_state_timeout', 'hand_timeout', 'command_timeout')
SPECS: List[ParameterSpec] = [
    ParameterSpec('rate', _D.rate, 'Command rate (Hz); sets the limit filter tick (at most '
                  '0.1 s)', range=(10.0, 2000.0)),
    ParameterSpec('motion_config', '', "Motion YAML ('' = package config/motion.yaml)"),
    ParameterSpec('motion_library', '',
                  "Directory of a motion library learned from demonstrations (psm-learn); '' = "
                  'learn from the synthetic demonstrations of motion_config'),
    ParameterSpec('arm_command_topic', interfaces.ARM_COMMANDS, 'Arm command topic (7 positions)'),
    ParameterSpec('gripper_command_topic', interfaces.GRIPPER_COMMANDS,
                  'Gripper command topic (opening per finger, m)'),
    ParameterSpec('tcp_pose_topic', interfaces.TCP_POSE, 'FK of the measured joints'),
    ParameterSpec('frame_id', BASE_FRAME, 'Robot base frame (accepted frame of the hands)'),
    ParameterSpec('tcp_pose_rate', _D.tcp_pose_rate, '/robot/tcp_pose rate (Hz, at most rate)',
                  range=(1.0, 2000.0)),
    ParameterSpec('gripper_refresh', _D.gripper_refresh,
                  'The gripper command goes out on change and at least this often (s)',
                  range=(0.001, 10.0)),
    ParameterSpec('diagnostics_period', 1.0, '/diagnostics period (s, wall time)',
                  range=(0.05, 60.0)),
    ParameterSpec('wait_for_psm', True,
                  'On /clock: a due tick waits for the /psm/named, /psm/cues and /joint_states of '
                  'that instant (at most until the next /clock), so it uses them one period '
                  'sooner'),
    ParameterSpec('executor', 'events',
                  "'events' (rclpy EventsExecutor, less CPU) or 'single' "
                  '(SingleThreadedExecutor)', choices=('events', 'single')),
    ParameterSpec('psm_timeout', _D.psm_timeout, 'Λ/Φ older than this: hold (s)',
                  read_only=False, range=(1e-3, 60.0)),
    ParameterSpec('joint_state_timeout', _D.joint_state_timeout,
                  'Joint states older than this: hold (s)', read_only=False, range=(1e-3, 60.0)),
    ParameterSpec('hand_timeout', _D.hand_timeout, 'Hand pose older than this: dropped (s)',
                  read_only=False, range=(1e-3, 60.0)),
    ParameterSpec('command_timeout', _D.command_timeout,
                  "The robot's command timeout (s): after a longer gap in the ticks the robot "
                  'has held the arm, and the commands start again at the measured joints',
                  read_only=False, range=(1e-3, 60.0)),
]


def stage_config(values: Mapping[str, Any]) -> StageConfig:
    """Return the stage's timing from the parameter values (missing ones: defaults)."""
    v = resolve(SPECS, values)
    return StageConfig(rate=float(v['rate']), psm_timeout=float(v['psm_timeout']),
                       joint_state_timeout=float(v['joint_state_timeout']),
                       hand_timeout=float(v['hand_timeout']),
                       command_timeout=float(v['command_timeout']),
                       tcp_pose_rate=float(v['tcp_pose_rate']),
                       gripper_refresh=float(v['gripper_refresh']))


def build_motion(values: Mapping[str, Any],
                 library: Optional[MotionLibrary] = None) -> ControllerStage:
    """Build the motion stage from handover_controller's parameter values (ConfigError).

    The primitives are ``library`` if given, else those of the ``motion_library`` directory,
    else learned from the synthetic demonstrations of the motion config.
    """
    path = values.get('motion_config') or None
    motion = MotionConfig.from_yaml(path)
    directory = values.get('motion_library') or None
    if library is None and directory is not None:
        try:
            library = MotionLibrary.load(motion, directory)
        except (OSError, ValueError, KeyError) as exc:
            raise ConfigError(f'parameter motion_library: {directory}: {exc}') from exc
    return ControllerStage(motion, stage_config(values), library=library)
