"""The ``human_sim`` node: a scripted person published like a skeleton tracker.

Publishes ``/human/torso``, ``/human/left_hand``, ``/human/right_hand`` (geometry_msgs/PoseStamped,
best effort, keep last 10) from a scenario file, see `sim_bridge.human`.
"""

from __future__ import annotations

import os
import pathlib
import sys
from typing import Optional, Sequence

import numpy as np
import rclpy
from rclpy._rclpy_pybind11 import RCLError
from geometry_msgs.msg import PoseStamped
from rcl_interfaces.msg import FloatingPointRange, IntegerRange, ParameterDescriptor
from rclpy.executors import ExternalShutdownException
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy

from sim_bridge.human import load_scenario, PersonPlayer, Scenario

__all__ = ['HumanSimNode', 'resolve_scenario', 'scenario_dirs', 'main', 'SENSOR_QOS']

PACKAGE = 'psm_handover'
TOPICS = ('/human/torso', '/human/left_hand', '/human/right_hand')
SENSOR_QOS = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                        reliability=ReliabilityPolicy.BEST_EFFORT)
REPO_SCENARIOS = pathlib.Path(__file__).resolve().parents[1] / 'config' / 'scenarios'


def scenario_dirs() -> list[pathlib.Path]:
    """Return the directories searched for scenario names: the package share dir, the repo."""
    dirs = []
    if os.environ.get('AMENT_PREFIX_PATH'):
        try:
            from ament_index_python.packages import get_package_share_directory
            dirs.append(pathlib.Path(get_package_share_directory(PACKAGE)) / 'config'
                        / 'scenarios')
        except (ImportError, LookupError, ValueError):
            pass
    dirs.append(REPO_SCENARIOS)
    return dirs


def resolve_scenario(value: str) -> pathlib.Path:
    """Return the scenario file named by value: an existing path, or a name in `scenario_dirs`.

    Raises
    ------
    ValueError
        If no such file exists (the message lists where it looked).

    """
    if not value:
        raise ValueError("scenario: expected a file path or a scenario name, got ''")
    path = pathlib.Path(value).expanduser()
    if path.is_file():
        return path
    name = path.name if path.suffix in ('.yaml', '.yml') else path.name + '.yaml'
    searched = scenario_dirs()
    for directory in searched:
        candidate = directory / name
        if candidate.is_file():
            return candidate
    raise ValueError(f'scenario: no file {value!r} and no scenario {name!r} in '
                     f'{[str(d) for d in searched]}')


def _pose(stamp, frame_id: str, pos: np.ndarray, quat_xyzw: np.ndarray) -> PoseStamped:
    """Build a PoseStamped."""
    msg = PoseStamped()
    msg.header.stamp = stamp
    msg.header.frame_id = frame_id
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in pos)
    (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
     msg.pose.orientation.w) = (float(v) for v in quat_xyzw)
    return msg


class HumanSimNode(Node):
    """Publishes the scripted person's torso and hand poses.

    Parameters (ROS)
    ----------------
    scenario : str
        Scenario file path or name (``config/scenarios/<name>.yaml``); read only.
    rate : float
        Publication rate (Hz); 0 uses the scenario's ``perception.rate``; read only.
    frame_id : str
        Frame of the poses (``panda_link0``).
    seed : int
        Noise seed; -1 uses the scenario's seed; read only.
    exit_at_end : bool
        Finish (and let ``main`` exit) once the scenario duration has elapsed.
    use_sim_time : bool
        With sim time nothing is published before the first ``/clock`` message.

    Publications
    ------------
    /human/torso, /human/left_hand, /human/right_hand : geometry_msgs/PoseStamped
        Best effort, keep last 10, stamped with the node clock; silent during dropouts.

    """

    def __init__(self, **kwargs) -> None:
        """Declare the parameters, load the scenario, create the publishers and the timer."""
        super().__init__('human_sim', **kwargs)
        ro = {'read_only': True}
        self.declare_parameter('scenario', 'left_hand', ParameterDescriptor(
            description='scenario file path, or a name in config/scenarios', **ro))
        self.declare_parameter('rate', 0.0, ParameterDescriptor(
            description="publication rate (Hz); 0 = the scenario's perception.rate",
            floating_point_range=[FloatingPointRange(from_value=0.0, to_value=1000.0)], **ro))
        self.declare_parameter('frame_id', 'panda_link0', ParameterDescriptor(
            description='frame_id of the published poses'))
        self.declare_parameter('seed', -1, ParameterDescriptor(
            description="perception noise seed; -1 = the scenario's seed",
            integer_range=[IntegerRange(from_value=-1, to_value=2**31 - 1)], **ro))
        self.declare_parameter('exit_at_end', False, ParameterDescriptor(
            description='exit once the scenario duration has elapsed'))
        path = resolve_scenario(self.get_parameter('scenario').value)
        self.scenario: Scenario = load_scenario(path)
        seed = self.get_parameter('seed').value
        self.player = PersonPlayer(self.scenario, None if seed < 0 else seed)
        rate = self.get_parameter('rate').value or self.scenario.perception.rate
        self.rate = float(rate)
        self.finished = False
        self.published = 0
        self._pubs = [self.create_publisher(PoseStamped, topic, SENSOR_QOS) for topic in TOPICS]
        self._timer = self.create_timer(1.0 / self.rate, self._tick)
        self.get_logger().info(
            f'human_sim ready: scenario {self.scenario.name!r} ({path}), {self.rate:g} Hz, '
            f'duration {self.scenario.duration:g} s')

    def _tick(self) -> None:
        """Publish the perceived poses at the current timeline time."""
        now = self.get_clock().now()
        if now.nanoseconds == 0:
            return  # sim time without /clock yet
        if self.player.finished(now.nanoseconds):
            if not self.finished:
                self.finished = True
                self.get_logger().info(f'scenario {self.scenario.name!r} finished')
            if self.get_parameter('exit_at_end').value:
                return
        _, poses = self.player.sample(now.nanoseconds)
        if poses is None:
            return
        torso, quat, left, right = poses
        stamp = now.to_msg()
        frame = self.get_parameter('frame_id').value
        for pub, pos in zip(self._pubs, (torso, left, right)):
            pub.publish(_pose(stamp, frame, pos, quat))
        self.published += 1

    def done(self) -> bool:
        """Return True when the node should exit (finished and ``exit_at_end``)."""
        return self.finished and bool(self.get_parameter('exit_at_end').value)


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run the human_sim node until interrupted (or the scenario ends with ``exit_at_end``)."""
    rclpy.init(args=args)
    try:
        node = HumanSimNode()
    except ValueError as exc:
        print(f'human_sim: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    try:
        while rclpy.ok() and not node.done():
            rclpy.spin_once(node, timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except RCLError:
        if rclpy.ok():
            raise  # a real error; otherwise a signal shut the context down mid-spin
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
