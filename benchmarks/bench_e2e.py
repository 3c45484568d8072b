#!/usr/bin/env python3
"""End-to-end reaction of the running system over real DDS, and its CPU.

From a pose message that changes a cue to the first arm command that moves differently because of
it.

`sim_bridge` (MuJoCo, real time), `psm_node` and `handover_controller` run as processes on
simulated time; this script plays the person itself (30 Hz, like a skeleton tracker) and listens
to `/arm_controller/commands`. Each trial starts from rest, so "moves differently" is exact: the
first command that differs from the held one.

- `hand out`: the robot holds the object still in `holding` (the person is turned away); one
  message turns the person to face the robot with the left hand out.
- `turn away`: the robot rests at the end of an offer (the hand is out of reach, so it waits
  there without releasing); one message turns the person away.

Latency = receive time of that command − publish time of the pose message (wall clock, same
host). The target is two control periods plus DDS latency, under 15 ms at 250 Hz. The baseline
row is the bare DDS round trip measured in the same run: a pose echoed back by a relay node.

    .venv/bin/python benchmarks/bench_e2e.py [--trials 8]
"""

from __future__ import annotations

import argparse
import math
import os
import pathlib
import sys
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import psutil  # noqa: E402
import rclpy  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from psm_tools.bringup import config_dir, unpause_sim  # noqa: E402
from psm_tools.procs import NodeProcess, python_module_cmd, stop_all  # noqa: E402
from sim_bridge.human import hand_position, yaw_to_quat_xyzw  # noqa: E402

#: rad: a command deviating from the extrapolated resting stream by more counts as a reaction
THRESHOLD = 1e-4
SENSOR = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                    reliability=ReliabilityPolicy.BEST_EFFORT)
RELIABLE = QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=10,
                      reliability=ReliabilityPolicy.RELIABLE)


class Person:
    """Publishes the person's three poses and listens to the arm commands."""

    def __init__(self, node) -> None:
        """Create the publishers and the command subscription."""
        self.node = node
        self.pubs = {p: node.create_publisher(PoseStamped, f'/human/{p}', SENSOR)
                     for p in ('torso', 'left_hand', 'right_hand')}
        self.commands: list[tuple[float, np.ndarray]] = []
        node.create_subscription(Float64MultiArray, '/arm_controller/commands',
                                 self._on_command, RELIABLE)
        self.x, self.yaw, self.left = 1.1, 0.0, 0.0

    def _on_command(self, msg: Float64MultiArray) -> None:
        self.commands.append((time.perf_counter(), np.array(msg.data)))

    def publish(self) -> float:
        """Publish the current poses; return the wall time just before the first publish."""
        stamp = self.node.get_clock().now().to_msg()
        quat = yaw_to_quat_xyzw(self.yaw)
        parts = {'torso': np.array([self.x, 0.0, 0.45]),
                 'left_hand': hand_position(self.x, 0.0, self.yaw, self.left, 'left'),
                 'right_hand': hand_position(self.x, 0.0, self.yaw, 0.0, 'right')}
        t = time.perf_counter()
        for name in ('left_hand', 'right_hand', 'torso'):
            msg = PoseStamped()
            msg.header.stamp = stamp
            msg.header.frame_id = 'panda_link0'
            msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = \
                (float(v) for v in parts[name])
            (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
             msg.pose.orientation.w) = (float(v) for v in quat)
            self.pubs[name].publish(msg)
        return t


def _spin_for(executor, person: Person, seconds: float, period: float = 1 / 30) -> None:
    end = time.perf_counter() + seconds
    next_pub = time.perf_counter()
    while time.perf_counter() < end:
        if time.perf_counter() >= next_pub:
            person.publish()
            next_pub += period
        executor.spin_once(timeout_sec=0.002)


def _still(person: Person, window: float = 0.5) -> bool:
    """Return True when the commands moved less than 1 mrad over the last `window` s."""
    now = time.perf_counter()
    recent = [q for t, q in person.commands if now - t < window]
    return len(recent) > 20 and np.max(np.ptp(np.array(recent), axis=0)) < 1e-3


def _wait_still(executor, person: Person, timeout: float) -> bool:
    end = time.perf_counter() + timeout
    while time.perf_counter() < end:
        _spin_for(executor, person, 0.2)
        if _still(person):
            return True
    return False


def _reaction(executor, person: Person, change, timeout: float = 2.0):
    """Apply `change`, publish it, return the latency to the first command that deviates.

    Near rest the commands still drift smoothly (the PSM settles exponentially); a command
    deviates when it leaves the quadratic extrapolation of the three before the cue by more than
    `THRESHOLD`; the control trials (no change at all) show how often that happens by itself.
    """
    (_, q0), (_, q1), (_, q2) = person.commands[-3:]
    vel, acc = q2 - q1, (q2 - q1) - (q1 - q0)
    n_before = len(person.commands)
    change(person)
    t_pub = person.publish()
    end = t_pub + timeout
    next_pub = t_pub + 1 / 30
    while time.perf_counter() < end:
        executor.spin_once(timeout_sec=0.0005)
        for k, (t, q) in enumerate(person.commands[n_before:], 1):
            if t > t_pub and np.max(np.abs(q - (q2 + k * vel + 0.5 * k * k * acc))) > THRESHOLD:
                return t - t_pub
        if time.perf_counter() >= next_pub:
            person.publish()
            next_pub += 1 / 30
    return None


def _relay_baseline(node, executor, n: int = 200) -> np.ndarray:
    """Return DDS round-trip times (s) of a pose echoed by a relay process."""
    relay = NodeProcess([sys.executable, '-c', (
        'import rclpy\n'
        'from rclpy.qos import QoSProfile, ReliabilityPolicy\n'
        'from geometry_msgs.msg import PoseStamped\n'
        'from std_msgs.msg import Float64MultiArray\n'
        'rclpy.init(); n = rclpy.create_node("bench_relay")\n'
        'q = QoSProfile(depth=10, reliability=ReliabilityPolicy.BEST_EFFORT)\n'
        'p = n.create_publisher(Float64MultiArray, "/bench/echo", 10)\n'
        'n.create_subscription(PoseStamped, "/bench/ping", '
        'lambda m: p.publish(Float64MultiArray(data=[m.pose.position.x])), q)\n'
        'print("relay ready", flush=True)\n'
        'try:\n    rclpy.spin(n)\nexcept BaseException:\n    pass\n')], name='relay')
    got = {}
    node.create_subscription(Float64MultiArray, '/bench/echo',
                             lambda m: got.__setitem__(int(m.data[0]), time.perf_counter()), 10)
    pub = node.create_publisher(PoseStamped, '/bench/ping', SENSOR)
    relay.wait_for_output('relay ready', 20.0)
    end = time.perf_counter() + 10.0
    while pub.get_subscription_count() == 0 and time.perf_counter() < end:
        executor.spin_once(timeout_sec=0.05)
    time.sleep(0.5)
    sent = {}
    for k in range(n):
        msg = PoseStamped()
        msg.pose.position.x = float(k)
        sent[k] = time.perf_counter()
        pub.publish(msg)
        deadline = time.perf_counter() + 0.2
        while k not in got and time.perf_counter() < deadline:
            executor.spin_once(timeout_sec=0.001)
    relay.stop()
    return np.array([got[k] - sent[k] for k in sent if k in got])


def main(argv=None) -> int:
    """Run the benchmark and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--trials', type=int, default=8, help='trials per cue kind')
    args = parser.parse_args(argv)
    os.environ.setdefault('ROS_DOMAIN_ID', '41')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    cfg = config_dir()
    procs = [
        NodeProcess(python_module_cmd('sim_bridge.bridge_node', '--ros-args', '--params-file',
                                      str(cfg / 'sim_bridge.yaml'), '-p', 'start_paused:=true'),
                    name='sim_bridge'),
        NodeProcess(python_module_cmd('handover_node.psm_node', '--ros-args', '--params-file',
                                      str(cfg / 'psm_node.yaml'), '-p', 'use_sim_time:=true'),
                    name='psm_node'),
        NodeProcess(python_module_cmd('handover_node.controller_node', '--ros-args',
                                      '--params-file', str(cfg / 'handover_controller.yaml'),
                                      '-p', 'use_sim_time:=true'), name='handover_controller'),
    ]
    rclpy.init()
    node = rclpy.create_node('bench_e2e_person')
    executor = SingleThreadedExecutor()
    executor.add_node(node)
    person = Person(node)
    results = {'hand out': [], 'turn away': [], 'no change (control)': []}
    cpu = {}
    try:
        for p in procs:
            if not p.wait_for_output('ready|waiting for|250 Hz|states', 60.0):
                raise RuntimeError(f'{p.name} did not start:\n{p.output}')
        _spin_for(executor, person, 2.0)
        unpause_sim()
        print('picking the object up (person turned away) ...', file=sys.stderr, flush=True)
        if not _wait_still(executor, person, 40.0):
            raise RuntimeError('the arm never came to rest in holding')
        handles = [psutil.Process(p.pid) for p in procs]
        for h in handles:
            h.cpu_percent(None)
        t_cpu = time.perf_counter()
        for k in range(args.trials):
            # hand out, from rest in holding; the hand is out of reach (x = 1.7): no release
            person.x = 1.7
            results['no change (control)'].append(_reaction(executor, person, lambda p: None,
                                                            timeout=0.1))

            def face(p):
                p.yaw, p.left = math.pi, 1.0
            results['hand out'].append(_reaction(executor, person, face))
            if _wait_still(executor, person, 30.0):
                def turn(p):
                    p.yaw = 0.0
                results['turn away'].append(_reaction(executor, person, turn))
            else:
                print('the arm did not come to rest at the offer: turn-away trial skipped',
                      file=sys.stderr, flush=True)
                person.yaw = 0.0
            person.left = 0.0
            if not _wait_still(executor, person, 40.0):
                raise RuntimeError('the arm never came back to rest in holding')
            print(f'trial {k + 1}/{args.trials}: ' + ', '.join(
                f'{n} {v[-1]}' for n, v in results.items() if v), file=sys.stderr, flush=True)
        wall = time.perf_counter() - t_cpu
        for p, h in zip(procs, handles):
            cpu[p.name] = h.cpu_percent(None)
        baseline = _relay_baseline(node, executor)
    finally:
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
        stop_all(procs, timeout=10.0)
    print('\n| cue | trials | p50 (ms) | p99 (ms) | max (ms) | vs DDS round trip p50 |')
    print('|---|---|---|---|---|---|')
    base50 = float(np.percentile(baseline, 50)) * 1e3 if baseline.size else math.nan
    for kind, values in results.items():
        v = np.array([x for x in values if x is not None]) * 1e3
        missed = sum(x is None for x in values)
        if kind.startswith('no change'):
            print(f'| {kind}: false detections within 100 ms | {len(values)} | '
                  f'{v.size} of {len(values)} | | | |')
        elif v.size:
            print(f'| {kind} | {len(values)} (missed {missed}) | {np.percentile(v, 50):.1f} | '
                  f'{np.percentile(v, 99):.1f} | {v.max():.1f} | '
                  f'{np.percentile(v, 50) / base50:.1f}x |')
    if baseline.size:
        print(f'| baseline: DDS round trip (relay) | {baseline.size} | {base50:.2f} | '
              f'{np.percentile(baseline, 99) * 1e3:.2f} | {baseline.max() * 1e3:.2f} | 1.0x |')
    total = sum(cpu.values())
    print(f'\nCPU over {wall:.0f} s (% of one core): '
          + ', '.join(f'{k} {v:.0f}' for k, v in cpu.items())
          + f'; whole system {total:.0f} % of one core ({total / (100 * psutil.cpu_count()):.0%}'
            f' of the {psutil.cpu_count()}-core machine)')
    return 0


if __name__ == '__main__':
    sys.exit(main())
