"""The ``human_sim`` node: a simulated person published like a skeleton tracker.

Publishes ``/human/torso``, ``/human/left_hand``, ``/human/right_hand`` (geometry_msgs/PoseStamped,
best effort, keep last 10) of the scenario's person stage
(:func:`sim_bridge.reactive_person.person_stage`: the scripted
:class:`~sim_bridge.person.PersonPlayer` or the
:class:`~sim_bridge.reactive_person.ReactivePerson`), at the scenario's perception rate on the
node clock. A reactive person also watches the robot, as its eyes would: it subscribes to
``/robot/tcp_pose`` and ``/psm/state``. On simulated time the scenario's timeline is the
simulated time (a restarted node goes on where the person is) and nothing is published before
the first ``/clock``.
"""

from __future__ import annotations

import sys
from typing import Any, Dict, Optional, Sequence

from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus
from geometry_msgs.msg import PoseStamped
from rclpy.node import Node
from std_msgs.msg import String

from handover_node import interfaces as topics
from handover_node.config_files import resolve_scenario
from handover_node.errors import InputRejected
from handover_node.parameters import check_changes
from handover_node.ros import messages
from handover_node.ros.params import Parameters
from handover_node.ros.qos import RELIABLE_QOS, SENSOR_QOS
from handover_node.ros.spinning import run_node
from handover_node.ros.ticking import Ticker
from sim_bridge.parameters import build_person, HUMAN_SPECS

__all__ = ['HumanSimNode', 'main']


class HumanSimNode(Node):
    """Publishes the scripted person's torso and hand poses.

    Parameters (ROS; :data:`sim_bridge.parameters.HUMAN_SPECS`): ``scenario`` (a file path or a
    name in ``config/scenarios``), ``rate`` (Hz, 0 = the scenario's), ``frame_id``, ``seed``
    (-1 = the scenario's), ``timeline_start`` (s of the clock): read-only. ``exit_at_end``
    (finish once the scenario is over).

    Publications: ``/human/torso``, ``/human/left_hand``, ``/human/right_hand``
    (geometry_msgs/PoseStamped, best effort, keep last 10, stamped with the node clock; silent
    during the scenario's dropouts).

    A reactive person subscribes to ``/robot/tcp_pose`` (the TCP at its header stamp, in
    ``frame_id``) and ``/psm/state`` (the dominant state at its arrival on the node clock), and
    publishes ``/diagnostics`` (1 Hz wall) with the messages it rejected, per input and reason.
    """

    def __init__(self, **kwargs) -> None:
        """Declare the parameters, load the scenario, create the publishers and the ticker."""
        super().__init__('human_sim', **kwargs)
        self.params = Parameters(self, lambda c: check_changes(HUMAN_SPECS, c), self._apply)
        values = self.params.declare_specs(HUMAN_SPECS)
        self.path = resolve_scenario(values['scenario'])
        self.player = build_person({**values, 'scenario': str(self.path)},
                                   sim_time=bool(self.get_parameter('use_sim_time').value))
        self.scenario = self.player.scenario
        self.frame_id = values['frame_id']
        self.exit_at_end = values['exit_at_end']
        self.rate = self.player.rate
        self.finished = False
        self.published = 0
        self._pubs = [self.create_publisher(PoseStamped, topic, SENSOR_QOS)
                      for topic in topics.HUMAN_TOPICS.values()]
        self.ticker = Ticker(self, self.player.period, self._tick)
        self.rejected = messages.count_table(('tcp', 'state'))
        if getattr(self.player, 'watches_robot', False):
            self.create_subscription(PoseStamped, topics.TCP_POSE, self._on_tcp, RELIABLE_QOS)
            self.create_subscription(String, topics.STATE, self._on_state, RELIABLE_QOS)
            self.pub_diag = self.create_publisher(DiagnosticArray, topics.DIAGNOSTICS,
                                                  RELIABLE_QOS)
            self.create_timer(1.0, self._publish_diagnostics)
        self.get_logger().info(
            f'human_sim ready: scenario {self.scenario.name!r} ({self.path}), '
            f'{self.rate:g} Hz, duration {self.scenario.duration:g} s')

    def _apply(self, changes: Dict[str, Any]) -> None:
        """Apply a change of ``exit_at_end``."""
        if 'exit_at_end' in changes:
            self.exit_at_end = bool(changes['exit_at_end'])

    def _on_tcp(self, msg: PoseStamped) -> None:
        """Show the person the robot's TCP at its header stamp (a bad message is counted)."""
        try:
            pos = messages.hand_from_pose(msg, self.frame_id, topics.TCP_POSE)
        except InputRejected as exc:
            self.rejected['tcp'][exc.reason] += 1
            return
        stamp = msg.header.stamp
        self.player.see_tcp(pos, stamp.sec * 1_000_000_000 + stamp.nanosec)

    def _on_state(self, msg: String) -> None:
        """Show the person the PSM's dominant state (``<kind> <name> ...``) as it arrives."""
        words = msg.data.split()
        if len(words) < 2 or words[0] not in ('state', 'transition'):
            self.rejected['state']['layout'] += 1
            return
        now = self.get_clock().now().nanoseconds
        if now:
            self.player.see_state(words[1], now)

    def _publish_diagnostics(self) -> None:
        """Publish the rejected messages per input and reason, and the person's decisions."""
        values = {f'{which}.rejected.{reason}': n
                  for which, reasons in self.rejected.items() for reason, n in reasons.items()}
        total = sum(values.values())
        values['decisions'] = ' '.join(f'{d.t:.2f}:{d.hand}:{d.reason}'
                                       for d in self.player.decisions)
        level = DiagnosticStatus.WARN if total else DiagnosticStatus.OK
        self.pub_diag.publish(messages.diagnostics_msg(
            self.get_clock().now().to_msg(), 'human_sim', 'reactive_person', level,
            'rejected input' if total else 'watching the robot', values))

    def _tick(self) -> None:
        """Publish the perceived poses at the current timeline time."""
        now = self.get_clock().now()
        if now.nanoseconds == 0:
            return  # sim time without /clock yet
        if self.player.finished(now.nanoseconds):
            if not self.finished:
                self.finished = True
                self.get_logger().info(f'scenario {self.scenario.name!r} finished')
            if self.exit_at_end:
                return
        _, poses = self.player.sample(now.nanoseconds)
        if poses is None:
            return
        torso, quat, left, right = poses
        stamp = now.to_msg()
        for pub, pos in zip(self._pubs, (torso, left, right)):
            pub.publish(messages.pose_stamped_msg(pos, quat, stamp, self.frame_id))
        self.published += 1

    def done(self) -> bool:
        """Return True when the node should exit (finished and ``exit_at_end``)."""
        return self.finished and self.exit_at_end


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run the node until interrupted (or the scenario ends with ``exit_at_end``)."""
    return run_node('human_sim', HumanSimNode, args)


if __name__ == '__main__':
    sys.exit(main())
