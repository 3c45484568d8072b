"""``psm-bag-play``: play a rosbag2 bag (MCAP or sqlite3) over rclpy with the recorded timing.

Messages are published as the raw CDR bytes read from the bag (``publish(bytes)``), on publishers
of the message classes imported from ``<package>.msg``, with the QoS offered when the bag was
recorded (or reliable, keep last 10).  ``--clock HZ`` also publishes ``/clock`` on a grid of
bag time (every 1/HZ s from the first message), each step first the clock and then the messages
recorded up to it, as the live nodes saw them. ``--lockstep TOPIC`` makes each clock step wait
(at most ``--lockstep-timeout`` s) until a message on TOPIC (the arm commands) has answered the
last one, so that slow nodes make the replay slower, never different.

Usage::

    psm-bag-play BAG [--rate R] [--loop] [--topics T ...] [--clock [HZ]]
                 [--lockstep TOPIC] [--start-offset S] [--delay D]
                 [--wait-subscribers [TIMEOUT]] [--quiet] [--ros-args ...]
"""

from __future__ import annotations

import argparse
import pathlib
import sys
import time
from typing import Optional, Sequence

import rclpy
from rclpy._rclpy_pybind11 import RCLError
from rclpy.executors import ExternalShutdownException
from rosbags.rosbag2 import Reader

from handover_node.interfaces import LOCKSTEP_TIMEOUT
from handover_node.ros.qos import CONTROL_QOS
from psm_tools.bagio import bag_qos_to_rclpy, ros_message_class

__all__ = ['main', 'build_parser', 'BagPlayer']


def build_parser() -> argparse.ArgumentParser:
    """Return the command-line parser."""
    p = argparse.ArgumentParser(prog='psm-bag-play', description=__doc__.split('\n\n')[0])
    p.add_argument('bag', type=pathlib.Path, help='bag directory (metadata.yaml inside)')
    p.add_argument('--rate', type=float, default=1.0, help='playback speed factor (default 1)')
    p.add_argument('--loop', action='store_true', help='play again and again')
    p.add_argument('--topics', nargs='+', default=None, metavar='T', help='only these topics')
    p.add_argument('--clock', type=float, nargs='?', const=100.0, default=None, metavar='HZ',
                   help='publish /clock following bag time at HZ (default 100) and at each '
                        'message')
    p.add_argument('--lockstep', default=None, metavar='TOPIC',
                   help='with --clock: each clock step waits for a message on TOPIC (once the '
                        'first has come)')
    p.add_argument('--lockstep-timeout', type=float, default=LOCKSTEP_TIMEOUT, metavar='S',
                   help='longest wait of a lockstep clock step (default %(default)g s)')
    p.add_argument('--start-offset', type=float, default=0.0, metavar='S',
                   help='skip the first S seconds of the bag')
    p.add_argument('--delay', type=float, default=0.5, metavar='D',
                   help='wait D s after creating the publishers (discovery) before playing; '
                        'with --clock, /clock holds the start time meanwhile (default 0.5)')
    p.add_argument('--wait-subscribers', type=float, nargs='?', const=10.0, default=None,
                   metavar='TIMEOUT',
                   help='before playing, wait (at most TIMEOUT s, default 10) until every played '
                        'topic has a matched subscriber')
    p.add_argument('--quiet', action='store_true', help='no progress output')
    return p


def _check_args(args: argparse.Namespace) -> None:
    """Validate the numeric arguments, raising ValueError naming the option."""
    if not args.rate > 0.0:
        raise ValueError(f'--rate: must be > 0, got {args.rate}')
    if args.clock is not None and not args.clock > 0.0:
        raise ValueError(f'--clock: must be > 0 Hz, got {args.clock}')
    if not args.start_offset >= 0.0:
        raise ValueError(f'--start-offset: must be >= 0, got {args.start_offset}')
    if args.wait_subscribers is not None and not args.wait_subscribers >= 0.0:
        raise ValueError(f'--wait-subscribers: must be >= 0, got {args.wait_subscribers}')
    if not args.delay >= 0.0:
        raise ValueError(f'--delay: must be >= 0, got {args.delay}')
    if not (args.bag / 'metadata.yaml').is_file():
        raise ValueError(f'BAG: {str(args.bag)!r} is not a rosbag2 bag (no metadata.yaml)')


class BagPlayer:
    """Plays one bag on a node; `play_once` paces messages by bag time / rate on the wall clock.

    The published ``/clock`` is monotonic: with ``--loop`` every pass adds the bag duration (plus
    one clock period) to the clock so simulated time never jumps back.
    """

    def __init__(self, node, args: argparse.Namespace) -> None:
        """Open the bag metadata and create one publisher per played topic."""
        self.node = node
        self.args = args
        self.pubs = {}
        self.count = 0
        with Reader(args.bag) as reader:
            self.conns = [c for c in reader.connections
                          if args.topics is None or c.topic in args.topics]
            self.start_ns = reader.start_time if reader.message_count else 0
            self.end_ns = reader.end_time if reader.message_count else 0
        missing = sorted(set(args.topics or ()) - {c.topic for c in self.conns})
        if missing:
            node.get_logger().warning(f'topics not in the bag: {missing}')
        for conn in self.conns:
            if conn.topic in self.pubs:
                continue
            profiles = getattr(conn.ext, 'offered_qos_profiles', None) or [None]
            self.pubs[conn.topic] = node.create_publisher(
                ros_message_class(conn.msgtype), conn.topic, bag_qos_to_rclpy(profiles[0]))
        self.clock_pub = None
        if args.clock is not None:
            from rosgraph_msgs.msg import Clock
            self._clock_cls = Clock
            self.clock_pub = node.create_publisher(Clock, '/clock', CONTROL_QOS)
        self.loop_offset_ns = 0
        self.last_clock_ns = -1
        self.answers = 0  # messages on the lockstep topic
        self.lockstep_timeouts = 0
        self._executor = None
        if args.lockstep is not None:
            from rclpy.executors import SingleThreadedExecutor
            self._executor = SingleThreadedExecutor(context=node.context)
            self._executor.add_node(node)
            self._lockstep_sub = None

    def _answered(self, _raw: bytes) -> None:
        """Count a message on the lockstep topic."""
        self.answers += 1

    def _subscribe_lockstep(self) -> None:
        """Subscribe (raw) to the lockstep topic once its type is known from the graph."""
        if self._lockstep_sub is not None:
            return
        for topic, types in self.node.get_topic_names_and_types():
            if topic == self.args.lockstep:
                self._lockstep_sub = self.node.create_subscription(
                    ros_message_class(types[0]), topic, self._answered, CONTROL_QOS, raw=True)
                return

    def _wait_answer(self, answers: int, wall_target: float) -> None:
        """Lockstep: spin until an answer after ``answers`` or the timeout (once answered)."""
        deadline = time.monotonic() + self.args.lockstep_timeout
        while rclpy.ok():
            self._executor.spin_once(timeout_sec=0.0005)
            now = time.monotonic()
            if self.answers == 0:  # before the first answer: the wall pace alone
                self._subscribe_lockstep()
                if now >= wall_target:
                    return
            elif self.answers > answers and now >= wall_target:
                return
            elif now >= deadline:
                self.lockstep_timeouts += 1
                return

    def publish_clock(self, bag_ns: int) -> None:
        """Publish /clock at bag time bag_ns (plus the loop offset), never going back."""
        if self.clock_pub is None:
            return
        ns = max(bag_ns + self.loop_offset_ns, self.last_clock_ns)
        self.last_clock_ns = ns
        msg = self._clock_cls()
        msg.clock.sec, msg.clock.nanosec = divmod(ns, 1_000_000_000)
        self.clock_pub.publish(msg)

    def _sleep_until(self, wall_target: float, bag_of_wall) -> None:
        """Sleep until wall_target, publishing /clock at the clock rate meanwhile."""
        period = 1.0 / self.args.clock if self.clock_pub is not None else 0.1
        while True:
            if not rclpy.ok():
                raise ExternalShutdownException()
            now = time.monotonic()
            if now >= wall_target:
                return
            time.sleep(min(period, wall_target - now))
            if self.clock_pub is not None and time.monotonic() < wall_target:
                self.publish_clock(bag_of_wall(time.monotonic()))

    def unmatched(self) -> list[str]:
        """Return the played topics without a matched subscriber."""
        return sorted(t for t, pub in self.pubs.items() if pub.get_subscription_count() == 0)

    def hold_clock(self, seconds: float, bag_ns: int) -> None:
        """Publish /clock = bag_ns for seconds of wall time (discovery delay)."""
        deadline = time.monotonic() + seconds
        self.publish_clock(bag_ns)
        self._sleep_until(deadline, lambda _now: bag_ns)

    def play_once(self) -> int:
        """Play the bag once with the recorded timing; return the number of messages played."""
        if self.clock_pub is None:
            return self._play_by_messages()
        return self._play_on_clock_grid()

    def _report(self, bag_ns: int, first_ns: int) -> None:
        """Print the progress about once per second of wall time."""
        now = time.monotonic()
        if not self.args.quiet and now - self._last_report >= 1.0:
            self._last_report = now
            total = max(0.0, (self.end_ns - first_ns) * 1e-9)
            print(f'[psm-bag-play] {(bag_ns - first_ns) * 1e-9:7.2f} / {total:.2f} s, '
                  f'{self.count} messages', file=sys.stderr, flush=True)

    def _play_by_messages(self) -> int:
        """Publish each message at its bag time / rate on the wall clock (no /clock)."""
        rate = self.args.rate
        first_ns = self.start_ns + int(self.args.start_offset * 1e9)
        wall0 = self._last_report = time.monotonic()
        played = 0
        with Reader(self.args.bag) as reader:
            for conn, t_ns, raw in reader.messages(connections=self.conns):
                if t_ns < first_ns:
                    continue
                self._sleep_until(wall0 + (t_ns - first_ns) * 1e-9 / rate, lambda _now: t_ns)
                self.pubs[conn.topic].publish(bytes(raw))
                played += 1
                self.count += 1
                self._report(t_ns, first_ns)
        return played

    def _play_on_clock_grid(self) -> int:
        """Step /clock on a grid of bag time; after each step, the messages recorded up to it."""
        rate = self.args.rate
        first_ns = self.start_ns + int(self.args.start_offset * 1e9)
        period_ns = int(round(1e9 / self.args.clock))
        wall0 = self._last_report = time.monotonic()
        played = 0
        with Reader(self.args.bag) as reader:
            messages = (m for m in reader.messages(connections=self.conns) if m[1] >= first_ns)
            pending = next(messages, None)
            t_ns = first_ns
            while rclpy.ok() and (pending is not None or t_ns <= self.end_ns + period_ns):
                self.publish_clock(t_ns)
                answers = self.answers
                while pending is not None and pending[1] <= t_ns:
                    conn, _, raw = pending
                    self.pubs[conn.topic].publish(bytes(raw))
                    played += 1
                    self.count += 1
                    pending = next(messages, None)
                t_ns += period_ns
                wall_target = wall0 + (t_ns - first_ns) * 1e-9 / rate
                if self._executor is not None:
                    self._wait_answer(answers, wall_target)
                else:
                    self._sleep_until(wall_target, lambda _now: t_ns - period_ns)
                self._report(t_ns, first_ns)
        return played


def main(args: Optional[Sequence[str]] = None) -> int:
    """Run psm-bag-play; return the exit code (0 done, 2 bad arguments, 130 interrupted)."""
    argv = list(sys.argv if args is None else ['psm-bag-play', *args])
    rclpy.init(args=argv)
    try:
        ns = build_parser().parse_args(rclpy.utilities.remove_ros_args(argv)[1:])
        _check_args(ns)
    except ValueError as exc:
        print(f'psm-bag-play: {exc}', file=sys.stderr)
        rclpy.try_shutdown()
        return 2
    except SystemExit as exc:  # argparse
        rclpy.try_shutdown()
        return int(exc.code or 0)
    node = rclpy.create_node('psm_bag_play')
    code = 0
    try:
        player = BagPlayer(node, ns)
        if not ns.quiet:
            print(f'[psm-bag-play] {ns.bag}: {len(player.pubs)} topics, '
                  f'{(player.end_ns - player.start_ns) * 1e-9:.2f} s, rate {ns.rate:g}',
                  file=sys.stderr, flush=True)
        start_ns = player.start_ns + int(ns.start_offset * 1e9)
        if ns.wait_subscribers is not None:
            deadline = time.monotonic() + ns.wait_subscribers
            while player.unmatched() and time.monotonic() < deadline:
                player.hold_clock(0.05, start_ns)
            if player.unmatched():
                print(f'[psm-bag-play] no subscriber for {player.unmatched()}, playing anyway',
                      file=sys.stderr, flush=True)
        player.hold_clock(ns.delay, start_ns)
        while rclpy.ok():
            player.play_once()
            if not ns.loop:
                break
            first_ns = player.start_ns + int(ns.start_offset * 1e9)
            player.loop_offset_ns = player.last_clock_ns - first_ns + 1_000_000
        if not ns.quiet:
            print(f'[psm-bag-play] done: {player.count} messages', file=sys.stderr, flush=True)
        time.sleep(0.2)  # let the last samples leave the writer queues
    except (KeyboardInterrupt, ExternalShutdownException):
        code = 130
    except ValueError as exc:
        print(f'psm-bag-play: {exc}', file=sys.stderr)
        code = 2
    except RCLError:
        if rclpy.ok():
            raise
        code = 130  # shut down by a signal between a check and a publish
    finally:
        node.destroy_node()
        rclpy.try_shutdown()
    return code


if __name__ == '__main__':
    sys.exit(main())
