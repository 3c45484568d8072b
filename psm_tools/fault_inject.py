"""Fault injectors that are ROS processes of their own: a second publisher, a clock jump, fuzz.

Run by :mod:`psm_tools.fault_suite` beside a running system, each for a given wall time:

- ``conflict``: a second publisher on ``/human/left_hand`` (30 Hz) that puts the left hand
  somewhere else (beside the person, lowered), as a second tracker or a stale bag would;
- ``clock_back`` / ``clock_forward``: one ``/clock`` message 2 s behind or ahead of the running
  clock, as a looping bag or a restarted simulator publishes;
- ``fuzz``: seeded malformed messages on every topic a node of the package subscribes to, at
  50 Hz: NaN, ±inf, 1e300, wrong array sizes and layouts, wrong ``frame_id``, non-unit and zero
  quaternions, empty messages, stamps far in the future and the past, invalid JSON;
- ``storm``: every perception message and every ``/psm/activations`` message published nine
  more times, so that the subscribers receive ten times the normal rate;
- ``params``: for every run-time (not read-only) parameter of psm_node and
  handover_controller, set requests as ``ros2 param set`` sends them with a wrong type, NaN and
  values beyond the descriptor's range; prints ``params: <sent> sent, <accepted> accepted``.

    python -m psm_tools.fault_inject KIND --seconds S [--seed N] [--armed]

With ``--armed`` the injector starts, joins the ROS graph, prints :data:`ARMED` and waits for
SIGUSR1 before it injects: the suite starts it early, so that the fault begins at the moment
chosen rather than after a process start (seconds on a loaded machine).
"""

from __future__ import annotations

import argparse
import collections
import math
import signal
import sys
import time
from typing import Callable, Dict, List

import numpy as np

KINDS = ('conflict', 'clock_back', 'clock_forward', 'fuzz', 'storm', 'params')

__all__ = ['KINDS', 'ARMED', 'main']

#: The line an ``--armed`` injector prints once it waits for SIGUSR1.
ARMED = 'armed: waiting for SIGUSR1'

_BAD_FLOATS = (math.nan, math.inf, -math.inf, 1e300, -1e300)


def _pose_variants(rng: np.random.Generator, stamp_now) -> List[Callable]:
    """Return makers of malformed PoseStamped messages."""
    from geometry_msgs.msg import PoseStamped

    def make(pos=(0.8, 0.2, 0.9), quat=(0.0, 0.0, 1.0, 0.0), frame='panda_link0', shift=0.0):
        msg = PoseStamped()
        msg.header.frame_id = frame
        sec = stamp_now() + shift
        msg.header.stamp.sec = max(0, min(int(sec), 2**31 - 1))
        msg.header.stamp.nanosec = int((sec % 1.0) * 1e9) if sec >= 0 else 0
        p = msg.pose.position
        p.x, p.y, p.z = (float(v) for v in pos)
        o = msg.pose.orientation
        o.x, o.y, o.z, o.w = (float(v) for v in quat)
        return msg

    def bad_position():
        pos = [0.8, 0.2, 0.9]
        pos[int(rng.integers(3))] = _BAD_FLOATS[int(rng.integers(len(_BAD_FLOATS)))]
        return make(pos=pos)

    def bad_quaternion():
        return make(quat=[(0.0, 0.0, 0.0, 0.0), (1.0, 1.0, 1.0, 1.0),
                          (math.nan, 0.0, 0.0, 1.0)][int(rng.integers(3))])

    return [bad_position, bad_quaternion, lambda: make(frame='world'), lambda: PoseStamped(),
            lambda: make(shift=1e6), lambda: make(shift=-1e6)]


def _joint_state_variants(rng: np.random.Generator, names: List[str]) -> List[Callable]:
    """Return makers of malformed JointState messages for a stream of ``names``."""
    from sensor_msgs.msg import JointState

    def make(names_=names, n=None, value=0.1):
        msg = JointState()
        msg.name = list(names_)
        size = len(names_) if n is None else n
        msg.position = [float(value)] * size
        msg.velocity = [0.0] * size
        msg.effort = [0.0] * size
        return msg

    def bad_value():
        return make(value=_BAD_FLOATS[int(rng.integers(len(_BAD_FLOATS)))])

    return [bad_value, lambda: make(n=max(0, len(names) - 1)), lambda: make(n=len(names) + 3),
            lambda: make(names_=[f'x{k}' for k in range(len(names))]), lambda: JointState()]


def _array_variants(rng: np.random.Generator, size: int) -> List[Callable]:
    """Return makers of malformed Float64MultiArray messages of a stream of ``size`` values."""
    from std_msgs.msg import Float64MultiArray, MultiArrayDimension

    def make(n=size, value=0.1, dims=None):
        msg = Float64MultiArray()
        msg.data = [float(value)] * n
        if dims:
            msg.layout.dim = [MultiArrayDimension(label=lab, size=s, stride=st)
                              for lab, s, st in dims]
        return msg

    def bad_value():
        return make(value=_BAD_FLOATS[int(rng.integers(len(_BAD_FLOATS)))])

    return [bad_value, lambda: make(n=max(0, size - 1)), lambda: make(n=size + 5),
            lambda: make(dims=[('rows', 3, 9), ('cols', 7, 3)]), lambda: Float64MultiArray()]


def _fuzzers(node, rng: np.random.Generator, stamp_now) -> List[Callable[[], None]]:
    """Return one publish-a-malformed-message function per subscribed topic."""
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Float64MultiArray, String

    from handover_node import interfaces as topics
    from handover_node.decision.cues import CUE_NAMES
    from handover_node.robot import JOINT_NAMES
    from handover_node.ros.qos import profile

    def qos(topic):
        return profile(topics.STREAMS[topic].qos)

    plans = []
    for topic in (*topics.HUMAN_TOPICS.values(), topics.TCP_POSE, topics.OBJECT_POSE):
        plans.append((node.create_publisher(PoseStamped, topic, qos(topic)),
                      _pose_variants(rng, stamp_now)))
    named = ['holding->offer_left', 'holding', 'offer_left']
    for topic, names in ((topics.JOINT_STATES, JOINT_NAMES), (topics.NAMED, named),
                         (topics.CUES, list(CUE_NAMES))):
        plans.append((node.create_publisher(JointState, topic, qos(topic)),
                      _joint_state_variants(rng, list(names))))
    for topic, size in ((topics.ACTIVATIONS, 25), (topics.PHASES, 25),
                        (topics.ARM_COMMANDS, 7), (topics.GRIPPER_COMMANDS, 1)):
        plans.append((node.create_publisher(Float64MultiArray, topic, qos(topic)),
                      _array_variants(rng, size)))
    graph_pub = node.create_publisher(String, topics.GRAPH, qos(topics.GRAPH))
    plans.append((graph_pub, [lambda: String(data='{"states": [1, 2'),
                              lambda: String(data='{"states": [], "transitions": [[0, 7]]}')]))

    def publisher(pub, variants):
        return lambda: pub.publish(variants[int(rng.integers(len(variants)))]())
    return [publisher(pub, variants) for pub, variants in plans]


def _storm(node) -> None:
    """Republish every perception and /psm/activations message nine times (10x the rate)."""
    from geometry_msgs.msg import PoseStamped
    from std_msgs.msg import Float64MultiArray

    from handover_node import interfaces as topics
    from handover_node.ros.qos import profile

    seen = collections.deque(maxlen=1000)  # the messages stormed (our copies come back too)

    def key(msg):
        if isinstance(msg, PoseStamped):
            p = msg.pose.position
            return (msg.header.stamp.sec, msg.header.stamp.nanosec, p.x, p.y, p.z)
        return tuple(msg.data)

    node.storm = []
    for topic, cls in [(t, PoseStamped) for t in topics.HUMAN_TOPICS.values()] + [
            (topics.ACTIVATIONS, Float64MultiArray)]:
        qos = profile(topics.STREAMS[topic].qos)
        pub = node.create_publisher(cls, topic, qos)

        def again(msg, pub=pub, topic=topic):
            k = (topic, key(msg))
            if k in seen:
                return
            seen.append(k)
            for _ in range(9):
                pub.publish(msg)
        node.storm.append(node.create_subscription(cls, topic, again, qos))


def _bad_values(descriptor) -> list:
    """Return ``(value, type)`` pairs the descriptor must refuse: wrong type, NaN, out of range."""
    from rclpy.parameter import Parameter
    values = [('x', Parameter.Type.STRING), (True, Parameter.Type.BOOL)]
    for r in descriptor.floating_point_range:
        values += [(math.nan, Parameter.Type.DOUBLE),
                   (r.to_value + abs(r.to_value) + 1.0, Parameter.Type.DOUBLE),
                   (r.from_value - abs(r.from_value) - 1.0, Parameter.Type.DOUBLE)]
    for r in descriptor.integer_range:
        values += [(r.to_value + 1, Parameter.Type.INTEGER),
                   (r.from_value - 1, Parameter.Type.INTEGER)]
    return values


def _params(node, executor) -> int:
    """Send bad set requests for every run-time parameter of the two nodes; print the counts."""
    from rclpy.parameter import Parameter
    from rclpy.parameter_client import AsyncParameterClient

    def wait(future):
        while not future.done():
            executor.spin_once(timeout_sec=0.05)
        return future.result()

    sent = accepted = 0
    for target in ('psm_node', 'handover_controller'):
        client = AsyncParameterClient(node, target)
        if not client.wait_for_services(timeout_sec=10.0):
            print(f'params: {target} has no parameter services', flush=True)
            return 1
        names = wait(client.list_parameters()).result.names
        descriptors = wait(client.describe_parameters(names)).descriptors
        for name, descriptor in zip(names, descriptors):
            if descriptor.read_only or name == 'use_sim_time':
                continue
            for value, kind in _bad_values(descriptor):
                results = wait(client.set_parameters([Parameter(name, kind, value)])).results
                sent += 1
                accepted += sum(1 for r in results if r.successful)
                if any(r.successful for r in results):
                    print(f'params: {target} accepted {name} = {value!r}', flush=True)
    print(f'params: {sent} sent, {accepted} accepted', flush=True)
    return 0


def main(argv=None) -> int:
    """Run one injector for ``--seconds`` of wall time."""
    parser = argparse.ArgumentParser(prog='psm_tools.fault_inject',
                                     description=__doc__.split('\n')[0])
    parser.add_argument('kind', choices=KINDS)
    parser.add_argument('--seconds', type=float, default=2.0)
    parser.add_argument('--seed', type=int, default=0)
    parser.add_argument('--armed', action='store_true',
                        help=f'print "{ARMED}" and inject on SIGUSR1')
    args = parser.parse_args(argv)
    fired = {'go': not args.armed}
    signal.signal(signal.SIGUSR1, lambda *_: fired.__setitem__('go', True))
    import rclpy
    from rclpy.executors import SingleThreadedExecutor
    from geometry_msgs.msg import PoseStamped
    from rosgraph_msgs.msg import Clock

    from handover_node import interfaces as topics
    from handover_node.ros.qos import profile

    rclpy.init()
    node = rclpy.create_node(f'fault_{args.kind}')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    clock: Dict[str, float] = {'t': -1.0}
    node.create_subscription(Clock, topics.CLOCK, lambda m: clock.__setitem__(
        't', m.clock.sec + 1e-9 * m.clock.nanosec), profile(topics.STREAMS[topics.CLOCK].qos))
    if args.armed:
        print(ARMED, flush=True)
        while not fired['go']:
            executor.spin_once(timeout_sec=0.01)
    rng = np.random.default_rng(args.seed)
    period = 1.0
    if args.kind == 'conflict':
        pub = node.create_publisher(PoseStamped, topics.LEFT_HAND,
                                    profile(topics.STREAMS[topics.LEFT_HAND].qos))

        def action():
            msg = PoseStamped()
            msg.header.frame_id = 'panda_link0'
            t = max(clock['t'], 0.0)
            msg.header.stamp.sec, msg.header.stamp.nanosec = int(t), int((t % 1.0) * 1e9)
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 1.05, -0.55, 0.75
            msg.pose.orientation.z, msg.pose.orientation.w = 1.0, 0.0
            pub.publish(msg)
        period = 1.0 / 30.0
    elif args.kind in ('clock_back', 'clock_forward'):
        pub = node.create_publisher(Clock, topics.CLOCK,
                                    profile(topics.STREAMS[topics.CLOCK].qos))
        shift = -2.0 if args.kind == 'clock_back' else 2.0
        sent = {'done': False}

        def action():
            if clock['t'] > 0.0 and not sent['done']:
                t = max(clock['t'] + shift, 0.0)
                msg = Clock()
                msg.clock.sec, msg.clock.nanosec = int(t), int((t % 1.0) * 1e9)
                pub.publish(msg)
                sent['done'] = True
        period = 0.01
    elif args.kind == 'fuzz':
        fuzzers = _fuzzers(node, rng, lambda: max(clock['t'], 0.0))

        def action():
            fuzzers[int(rng.integers(len(fuzzers)))]()
        period = 1.0 / 50.0
    elif args.kind == 'params':
        try:
            return _params(node, executor)
        finally:
            executor.shutdown()
            node.destroy_node()
            rclpy.try_shutdown()
    else:
        _storm(node)

        def action():
            pass
    end = time.monotonic() + args.seconds
    next_action = time.monotonic()
    try:
        while time.monotonic() < end:
            executor.spin_once(timeout_sec=0.002)
            if time.monotonic() >= next_action:
                action()
                next_action += period
    except KeyboardInterrupt:
        pass
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


if __name__ == '__main__':
    sys.exit(main())
