"""Launch the simulated handover on a full ROS 2 install (`ros2 launch psm_handover ...`).

The same executables and parameter files as the plain-Python bringup (`make demo`): the MuJoCo
bridge (the clock source; its physics starts once the controller, the person and psm_node are
connected), the scripted person, the phase-state machine, the controller and the scene for
viewers (`/robot_description`, `/scene/markers`, `/tf`, `/tf_static`), all on simulated time.
Its launch arguments are
`scenario` (a file path or a name in config/scenarios), `behaviour` (`psm` or `fsm`),
`real_time_factor` (a number; `2` and `2.0` alike), `lockstep` (`true`: the physics waits for
every period's command, so no node misses a tick on a loaded machine), `dds_transport` (Fast
DDS's `FASTDDS_BUILTIN_TRANSPORTS` for the nodes: `UDPv4` by default, since a node stopped and
resumed can cut a shared-memory path for good, see docs/faults.md; `DEFAULT` for shared memory
and UDP).
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, SetEnvironmentVariable
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue

PACKAGE = 'psm_handover'


def generate_launch_description() -> LaunchDescription:
    """Describe the five nodes of the simulated handover."""
    config = os.path.join(get_package_share_directory(PACKAGE), 'config')
    sim_time = {'use_sim_time': True}
    # typed values: launch writes an argument `2` into the parameter file as an integer, which
    # a floating-point parameter would refuse
    rtf = ParameterValue(LaunchConfiguration('real_time_factor'), value_type=float)
    lockstep = ParameterValue(LaunchConfiguration('lockstep'), value_type=bool)
    return LaunchDescription([
        DeclareLaunchArgument('scenario', default_value='switch_left_to_right',
                              description='Scenario file or name in config/scenarios'),
        DeclareLaunchArgument('behaviour', default_value='psm',
                              description='psm (phase-state machine) or fsm (discrete baseline)'),
        DeclareLaunchArgument('real_time_factor', default_value='1.0',
                              description='Simulation speed relative to wall-clock time'),
        DeclareLaunchArgument('lockstep', default_value='false',
                              description='The physics waits for every period\'s command'),
        DeclareLaunchArgument('dds_transport', default_value='UDPv4',
                              description='FASTDDS_BUILTIN_TRANSPORTS of the nodes'),
        SetEnvironmentVariable('FASTDDS_BUILTIN_TRANSPORTS', LaunchConfiguration('dds_transport')),
        Node(package=PACKAGE, executable='sim_bridge', name='sim_bridge', output='screen',
             parameters=[os.path.join(config, 'sim_bridge.yaml'),
                         {'real_time_factor': rtf, 'lockstep': lockstep}]),
        Node(package=PACKAGE, executable='human_sim', name='human_sim', output='screen',
             parameters=[os.path.join(config, 'human_sim.yaml'), sim_time,
                         {'scenario': LaunchConfiguration('scenario')}]),
        Node(package=PACKAGE, executable='psm_node', name='psm_node', output='screen',
             parameters=[os.path.join(config, 'psm_node.yaml'), sim_time,
                         {'behaviour': LaunchConfiguration('behaviour')}]),
        Node(package=PACKAGE, executable='handover_controller', name='handover_controller',
             output='screen',
             parameters=[os.path.join(config, 'handover_controller.yaml'), sim_time]),
        Node(package=PACKAGE, executable='scene_publisher', name='scene_publisher',
             output='screen',
             parameters=[os.path.join(config, 'scene_publisher.yaml'), sim_time]),
    ])
