"""The package's ROS interfaces: every topic name and the QoS of each stream, in one place.

``docs/interfaces.md`` has the table of who publishes and who subscribes. Nodes, tools and tests
take names and profiles from here; a topic that is a parameter (the command topics) has its
default here. The profiles are data (:class:`QosSpec`), so that this module needs no ROS;
:mod:`handover_node.ros.qos` turns them into rclpy profiles.

QoS by kind of stream:

- perception (``/human/*``): best effort, keep last 10 (sensor data: a late pose is useless);
- state and outputs at the control rate (``/psm/*``, ``/joint_states``, ``/robot/tcp_pose``,
  ``/diagnostics``, ``/clock``): reliable, keep last 10;
- commands (arm, gripper): reliable, keep last 100 (400 ms at 250 Hz), so that a subscriber that
  stalls for a moment (a recorder under load) still gets every command;
- structure and events (``/psm/graph``, ``/handover/release_refused``, ``/handover/events``,
  ``/robot_description``): reliable, transient local, so that a late subscriber gets the last;
- the scene for viewers (``/scene/markers``): reliable, keep last 10;
- the transforms, as tf2_ros offers them: ``/tf`` reliable, keep last 100, ``/tf_static``
  reliable, transient local, depth 1.
"""

from typing import NamedTuple

__all__ = [
    'TORSO', 'LEFT_HAND', 'RIGHT_HAND', 'HUMAN_TOPICS', 'TCP_POSE', 'RELEASE_REFUSED', 'TEMPO',
    'ACTIVATIONS', 'PHASES', 'NAMED', 'CUES', 'STATE', 'GRAPH', 'DIAGNOSTICS',
    'ARM_COMMANDS', 'GRIPPER_COMMANDS', 'DESIRED_JOINT_STATES', 'JOINT_STATES', 'CLOCK',
    'OBJECT_POSE', 'EVENTS', 'EVENT_GRASPED', 'EVENT_HANDED_OVER', 'EVENT_DROPPED',
    'EVENT_RESET', 'ROBOT_DESCRIPTION', 'SCENE_MARKERS', 'TF', 'TF_STATIC',
    'QosSpec', 'SENSOR_QOS', 'RELIABLE_QOS', 'CONTROL_QOS', 'LATCHED_QOS', 'EVENTS_QOS', 'TF_QOS',
    'Stream', 'STREAMS', 'LOCKSTEP_TIMEOUT',
]

# --- the person (human_sim, a body tracker adapter, or a bag) -----------------------------------
TORSO = '/human/torso'
LEFT_HAND = '/human/left_hand'
RIGHT_HAND = '/human/right_hand'
#: body part -> topic, in the order torso, left hand, right hand
HUMAN_TOPICS = {'torso': TORSO, 'left_hand': LEFT_HAND, 'right_hand': RIGHT_HAND}

# --- psm_node ------------------------------------------------------------------------------------
ACTIVATIONS = '/psm/activations'
PHASES = '/psm/phases'
NAMED = '/psm/named'
CUES = '/psm/cues'
STATE = '/psm/state'
GRAPH = '/psm/graph'

# --- handover_controller -------------------------------------------------------------------------
ARM_COMMANDS = '/arm_controller/commands'
GRIPPER_COMMANDS = '/gripper_controller/commands'
TCP_POSE = '/robot/tcp_pose'
RELEASE_REFUSED = '/handover/release_refused'
#: The tempo in (0, 1] the controller asks of psm_node's dynamics (a time scaling of the phases).
TEMPO = '/handover_controller/tempo'
#: The commanded joint state of every tick, stamped (what the arm and gripper commands carry
#: without a stamp): for recordings, plots and the analysis of what a robot was sent.
DESIRED_JOINT_STATES = '/handover_controller/desired_joint_states'

# --- sim_bridge ----------------------------------------------------------------------------------
JOINT_STATES = '/joint_states'
CLOCK = '/clock'
OBJECT_POSE = '/object/pose'
EVENTS = '/handover/events'
#: The words of /handover/events (std_msgs/String): the object was grasped, handed to a hand
#: (``handed_over:left``), dropped; the simulation was reset.
EVENT_GRASPED = 'grasped'
EVENT_HANDED_OVER = 'handed_over:'
EVENT_DROPPED = 'dropped'
EVENT_RESET = 'reset'

# --- scene_publisher (what a viewer shows) -------------------------------------------------------
#: The URDF, as robot_state_publisher publishes it (std_msgs/String, transient local).
ROBOT_DESCRIPTION = '/robot_description'
#: The whole scene in ``panda_link0`` (visualization_msgs/MarkerArray).
SCENE_MARKERS = '/scene/markers'
#: Each moving link's transform from its parent (tf2_msgs/TFMessage), as robot_state_publisher.
TF = '/tf'
#: The fixed joints' transforms (tf2_msgs/TFMessage, transient local), once.
TF_STATIC = '/tf_static'

DIAGNOSTICS = '/diagnostics'


class QosSpec(NamedTuple):
    """A QoS profile as data: ``reliable`` or best effort, ``latched`` (transient local), depth."""

    reliable: bool
    latched: bool
    depth: int


#: Perception streams: best effort, volatile, keep last 10.
SENSOR_QOS = QosSpec(reliable=False, latched=False, depth=10)
#: State and outputs, as the nodes subscribe to them: reliable, volatile, keep last 10 (a node
#: that falls behind takes the newest, it does not work through a backlog).
RELIABLE_QOS = QosSpec(reliable=True, latched=False, depth=10)
#: Streams at the control rate as their publishers offer them (commands, joint states,
#: ``/clock``, the PSM's outputs): reliable, volatile, keep last 100, so that a subscriber that
#: stalls for up to 0.4 s at 250 Hz (a recorder on a loaded machine) loses none of them.
CONTROL_QOS = QosSpec(reliable=True, latched=False, depth=100)
#: Static structure and on-change state: reliable, transient local, depth 1.
LATCHED_QOS = QosSpec(reliable=True, latched=True, depth=1)
#: Handover events: reliable, transient local, keep last 50 (a late subscriber gets them all).
EVENTS_QOS = QosSpec(reliable=True, latched=True, depth=50)
#: ``/tf`` as tf2_ros's broadcaster offers it: reliable, volatile, keep last 100.
TF_QOS = QosSpec(reliable=True, latched=False, depth=100)


class Stream(NamedTuple):
    """A topic of the package: its message type (``pkg/msg/Type``) and its offered QoS."""

    type: str
    qos: QosSpec


#: Every topic the package's nodes publish, with the type and QoS (recorders subscribe to these
#: before any publisher exists, so that a bag holds a run from its first message).
STREAMS = {
    TORSO: Stream('geometry_msgs/msg/PoseStamped', SENSOR_QOS),
    LEFT_HAND: Stream('geometry_msgs/msg/PoseStamped', SENSOR_QOS),
    RIGHT_HAND: Stream('geometry_msgs/msg/PoseStamped', SENSOR_QOS),
    ACTIVATIONS: Stream('std_msgs/msg/Float64MultiArray', CONTROL_QOS),
    PHASES: Stream('std_msgs/msg/Float64MultiArray', CONTROL_QOS),
    NAMED: Stream('sensor_msgs/msg/JointState', CONTROL_QOS),
    CUES: Stream('sensor_msgs/msg/JointState', CONTROL_QOS),
    STATE: Stream('std_msgs/msg/String', RELIABLE_QOS),
    GRAPH: Stream('std_msgs/msg/String', LATCHED_QOS),
    ARM_COMMANDS: Stream('std_msgs/msg/Float64MultiArray', CONTROL_QOS),
    GRIPPER_COMMANDS: Stream('std_msgs/msg/Float64MultiArray', CONTROL_QOS),
    DESIRED_JOINT_STATES: Stream('sensor_msgs/msg/JointState', CONTROL_QOS),
    TCP_POSE: Stream('geometry_msgs/msg/PoseStamped', RELIABLE_QOS),
    RELEASE_REFUSED: Stream('std_msgs/msg/Bool', LATCHED_QOS),
    TEMPO: Stream('std_msgs/msg/Float64', RELIABLE_QOS),
    JOINT_STATES: Stream('sensor_msgs/msg/JointState', CONTROL_QOS),
    CLOCK: Stream('rosgraph_msgs/msg/Clock', CONTROL_QOS),
    OBJECT_POSE: Stream('geometry_msgs/msg/PoseStamped', RELIABLE_QOS),
    EVENTS: Stream('std_msgs/msg/String', EVENTS_QOS),
    ROBOT_DESCRIPTION: Stream('std_msgs/msg/String', LATCHED_QOS),
    SCENE_MARKERS: Stream('visualization_msgs/msg/MarkerArray', RELIABLE_QOS),
    TF: Stream('tf2_msgs/msg/TFMessage', TF_QOS),
    TF_STATIC: Stream('tf2_msgs/msg/TFMessage', LATCHED_QOS),
    DIAGNOSTICS: Stream('diagnostic_msgs/msg/DiagnosticArray', RELIABLE_QOS),
}

#: Wall seconds a clock source in lockstep (sim_bridge's ``lockstep_timeout``, ``psm-bag-play
#: --lockstep-timeout``) waits for the arm command that answers a clock step before it steps
#: anyway: longer than a loaded machine stalls a process, short enough that a node that is gone
#: does not hold the run for good.
LOCKSTEP_TIMEOUT = 5.0
