#!/usr/bin/env python3
"""Benchmark the whole system at real time: missed ticks, CPU per process, tick period.

The four nodes and the recorder run as ``make demo`` runs them (``psm_tools.bringup``) at
``--rtf 1.0`` without lockstep, so a node that falls behind misses ticks, as on a robot. For
each scenario the benchmark reports:

- the ticks psm_node and the controller published against the ticks the scenario has (from the
  header stamps of ``/psm/named`` and ``/handover_controller/desired_joint_states`` in the
  bag: every 4 ms of simulated time should have one);
- the CPU of every process (psutil, user + system, over the run) and their sum, in % of a core;
- the largest 1 s window's p99 of the wall-clock period between two ticks of psm_node and of
  the controller (their ``/diagnostics``), against the nominal 4 ms.

Baseline in the same run: the same topology of processes with no work in them ("bare"): a
bridge publishing ``/clock`` and ``/joint_states`` at 250 Hz, a psm_node publishing its five
messages and a controller its commands on every tick, a person at 30 Hz, and the same recorder.
Its CPU is the floor that rclpy and the middleware cost for these streams on this machine.
Both run on the same DDS transport (``--transport``, by default the nodes' own: UDP).

    .venv/bin/python benchmarks/bench_realtime.py [--scenarios switch_left_to_right turn_away]
        [--rtf 1.0] [--no-bare] [--transport UDPv4]
"""

from __future__ import annotations

import argparse
import os
import pathlib
import sys
import tempfile
import time

import numpy as np

REPO = pathlib.Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

import psutil  # noqa: E402

from handover_node import interfaces as topics  # noqa: E402
from psm_tools.bagio import read_messages  # noqa: E402
from psm_tools.bringup import DEFAULT_TRANSPORT, transport_env, TRANSPORTS  # noqa: E402
from psm_tools.procs import NodeProcess, python_module_cmd, stop_all  # noqa: E402

PERIOD = 0.004


def _cpu(procs) -> dict:
    """Return {name: cpu seconds (user + system, with children)} of running processes."""
    out = {}
    for p in procs:
        try:
            t = psutil.Process(p.pid).cpu_times()
            out[p.name] = t.user + t.system + t.children_user + t.children_system
        except psutil.NoSuchProcess:
            out[p.name] = float('nan')
    return out


def _ticks(bag: pathlib.Path, duration: float) -> dict:
    """Return per node: ticks published with stamps in the run, expected, worst period p99."""
    msgs = read_messages(bag)
    out = {}
    for node, topic in (('psm_node', topics.NAMED),
                        ('handover_controller', topics.DESIRED_JOINT_STATES)):
        stamps = sorted({m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
                         for top, _, m in msgs if top == topic})
        stamps = [s for s in stamps if s <= duration * 1e9 + 1]
        expected = int(round((stamps[-1] - stamps[0]) * 1e-9 / PERIOD)) + 1 if stamps else 0
        p99 = [float(kv.value) for top, _, m in msgs if top == topics.DIAGNOSTICS
               for st in m.status if st.name.startswith(node)
               for kv in st.values if kv.key == 'tick.period_p99_ms' and kv.value != 'nan']
        out[node] = {'published': len(stamps), 'expected': expected,
                     'period_p99_ms': max(p99) if p99 else float('nan')}
    return out


def run_system(scenario: str, rtf: float, work: pathlib.Path, lockstep: bool = False,
               transport: str = DEFAULT_TRANSPORT) -> dict:
    """Run one scenario with the recorder; return CPU (% of a core of wall time) and ticks.

    With ``lockstep`` (and ``rtf`` 0: as fast as the processes allow) no tick is missed, and
    ``cost`` is each process's CPU seconds per simulated second: the cores the system needs to
    keep up with real time.
    """
    from psm_tools.bringup import Bringup
    from handover_node.config_files import resolve_scenario
    from sim_bridge.scenario import load_scenario
    duration = load_scenario(resolve_scenario(scenario)).duration
    run_dir = work / f'system_{scenario}{"_lockstep" if lockstep else ""}'
    with Bringup(run_dir, scenario, real_time_factor=rtf, lockstep=lockstep,
                 transport=transport) as system:
        system.start()
        c0, w0 = _cpu(system.procs), time.monotonic()
        system.run(duration)
        c1, wall = _cpu(system.procs), time.monotonic() - w0
        system.stop()
    cpu = {k: 100.0 * (c1[k] - c0[k]) / wall for k in c0}
    cost = {k: 100.0 * (c1[k] - c0[k]) / duration for k in c0}
    return {'cpu': cpu, 'cost': cost, 'wall': wall, 'duration': duration,
            'ticks': _ticks(system.bag_dir, duration)}


# --- the bare topology (baseline) -----------------------------------------------------------
def bare_role(role: str, seconds: float) -> int:
    """Run one bare process of the baseline topology until killed (see the module docstring)."""
    import rclpy
    from rclpy.parameter import Parameter
    from geometry_msgs.msg import PoseStamped
    from sensor_msgs.msg import JointState
    from std_msgs.msg import Bool, Float64MultiArray, String
    from handover_node.decision.cues import CUE_NAMES
    from handover_node.robot import JOINT_NAMES
    from handover_node.ros import messages, psm_messages
    from handover_node.ros.qos import (CONTROL_QOS, LATCHED_QOS, RELIABLE_QOS, SENSOR_QOS)
    from handover_node.ros.spinning import make_executor, stop_on_signal
    from handover_node.ros.ticking import Ticker
    from rosgraph_msgs.msg import Clock
    states = ['home', 'at_object', 'holding', 'offer_left', 'offer_right']
    edges = [('home', 'at_object'), ('at_object', 'holding'), ('holding', 'offer_left'),
             ('holding', 'offer_right'), ('offer_left', 'home'), ('offer_right', 'home'),
             ('offer_left', 'holding'), ('offer_right', 'holding')]
    with stop_on_signal() as stopped:
        rclpy.init()
        sim = role != 'bridge'
        node = rclpy.create_node(f'bare_{role}', parameter_overrides=[
            Parameter('use_sim_time', value=sim)])
        noop = (lambda _m: None)
        pub = node.create_publisher
        sub = node.create_subscription
        if role == 'bridge':
            clock = pub(Clock, topics.CLOCK, RELIABLE_QOS)
            js = messages.SerializedMessage(messages.make_joint_state(JOINT_NAMES),
                                            ('position', 'velocity', 'effort'), stamped=True)
            jp = pub(JointState, topics.JOINT_STATES, RELIABLE_QOS)
            obj = pub(PoseStamped, topics.OBJECT_POSE, RELIABLE_QOS)
            for t in (topics.ARM_COMMANDS, topics.GRIPPER_COMMANDS):
                sub(Float64MultiArray, t, noop, CONTROL_QOS)
            for t in topics.HUMAN_TOPICS.values():
                sub(PoseStamped, t, noop, SENSOR_QOS)
        elif role == 'psm':
            msgs = psm_messages.TickMessages(states, edges, CUE_NAMES)
            outs = [pub(Float64MultiArray, topics.ACTIVATIONS, RELIABLE_QOS),
                    pub(Float64MultiArray, topics.PHASES, RELIABLE_QOS),
                    pub(JointState, topics.NAMED, RELIABLE_QOS),
                    pub(JointState, topics.CUES, RELIABLE_QOS)]
            state = pub(String, topics.STATE, RELIABLE_QOS)
            pub(String, topics.GRAPH, LATCHED_QOS).publish(psm_messages.graph_msg(states, edges))
            for t in (*topics.HUMAN_TOPICS.values(), topics.TCP_POSE):
                sub(PoseStamped, t, noop, SENSOR_QOS)
            sub(Bool, topics.RELEASE_REFUSED, noop, LATCHED_QOS)
            count = [0]

            def tick() -> None:
                ns = ticker.now_ns()
                msgs.named.set_stamp(*divmod(ns, 10**9))
                msgs.cues.set_stamp(*divmod(ns, 10**9))
                for p, m in zip(outs, (msgs.act, msgs.phase, msgs.named, msgs.cues)):
                    p.publish(m.payload())
                count[0] += 1
                if count[0] % 25 == 0:
                    state.publish(msgs.state.payload('state home activation=1.000'))
            ticker = Ticker(node, PERIOD, tick)
        elif role == 'controller':
            arm = pub(Float64MultiArray, topics.ARM_COMMANDS, CONTROL_QOS)
            grip = pub(Float64MultiArray, topics.GRIPPER_COMMANDS, CONTROL_QOS)
            desired = messages.SerializedMessage(messages.make_joint_state(JOINT_NAMES[:8]),
                                                 ('position', 'velocity'), stamped=True)
            dp = pub(JointState, topics.DESIRED_JOINT_STATES, CONTROL_QOS)
            tcp = pub(PoseStamped, topics.TCP_POSE, RELIABLE_QOS)
            ready = {'named': None, 'cues': None}
            for name, topic in (('named', topics.NAMED), ('cues', topics.CUES)):
                sub(JointState, topic,
                    lambda m, n=name: (ready.__setitem__(n, m.header.stamp.nanosec),
                                       ticker.inputs_ready() if ready['named'] == ready['cues']
                                       else None), RELIABLE_QOS)
            sub(JointState, topics.JOINT_STATES, noop, RELIABLE_QOS)
            for t in (topics.LEFT_HAND, topics.RIGHT_HAND):
                sub(PoseStamped, t, noop, SENSOR_QOS)
            a = messages.make_command_msg(7, 'joints')
            g = messages.make_command_msg(1, 'fingers')
            tcp_msg = messages.make_tcp_pose('panda_link0')
            count = [0]

            def tick() -> None:
                ns = ticker.now_ns()
                arm.publish(a)
                desired.set_stamp(*divmod(ns, 10**9))
                dp.publish(desired.payload())
                count[0] += 1
                if count[0] % 25 == 0:
                    grip.publish(g)
                if count[0] % 5 == 0:
                    tcp.publish(messages.set_tcp_pose(tcp_msg, messages.ns_to_stamp(ns),
                                                      np.zeros(3), np.eye(3)))
            ticker = Ticker(node, PERIOD, tick, wait_for_inputs=True)
        elif role == 'human':
            pubs = [pub(PoseStamped, t, SENSOR_QOS) for t in topics.HUMAN_TOPICS.values()]

            def tick() -> None:
                stamp = messages.ns_to_stamp(ticker.now_ns())
                for p in pubs:
                    p.publish(messages.pose_stamped_msg((1.0, 0.0, 0.4), (0, 0, 0, 1), stamp))
            ticker = Ticker(node, 1.0 / 30.0, tick)
        executor = make_executor('events', context=node.context)
        executor.add_node(node)
        end = time.monotonic() + seconds
        next_tick, k = time.monotonic(), 0
        while not stopped() and time.monotonic() < end:
            if role != 'bridge':
                executor.spin_once(timeout_sec=0.1)
                continue
            wait = next_tick - time.monotonic()
            if wait > 0:
                executor.spin_once(timeout_sec=wait)
                continue
            next_tick += PERIOD
            k += 1
            ns = int(k * PERIOD * 1e9)
            clock.publish(messages.clock_payload(ns))
            js.set_stamp(*divmod(ns, 10**9))
            jp.publish(js.payload())
            if k % 5 == 0:
                obj.publish(messages.pose_stamped_msg((0.5, 0, 0), (0, 0, 0, 1),
                                                      messages.ns_to_stamp(ns)))
        executor.shutdown()
        node.destroy_node()
        rclpy.try_shutdown()
    return 0


def run_bare(seconds: float, work: pathlib.Path, transport: str = DEFAULT_TRANSPORT) -> dict:
    """Run the bare topology with the recorder for ``seconds``; return CPU per process."""
    bag = work / 'bare_bag'
    env = transport_env(transport)
    rec = NodeProcess(python_module_cmd('psm_tools.bag_record', '--out', str(bag), '--all',
                                        '--package', '--quiet', '--ros-args', '-p',
                                        'use_sim_time:=true'), name='recorder', env=env)
    time.sleep(2.0)
    roles = [NodeProcess([sys.executable, __file__, '--bare-role', r, '--seconds',
                          str(seconds + 10)], name=r, env=env)
             for r in ('psm', 'controller', 'human', 'bridge')]
    procs = [rec] + roles
    time.sleep(3.0)
    c0, w0 = _cpu(procs), time.monotonic()
    time.sleep(seconds)
    c1, wall = _cpu(procs), time.monotonic() - w0
    stop_all(roles, timeout=10.0)
    stop_all([rec], timeout=20.0)
    return {k: 100.0 * (c1[k] - c0[k]) / wall for k in c0}


def main(argv=None) -> int:
    """Run the benchmark and print the tables."""
    parser = argparse.ArgumentParser(description=__doc__.split('\n')[0])
    parser.add_argument('--scenarios', nargs='+', default=['switch_left_to_right', 'turn_away'])
    parser.add_argument('--rtf', type=float, default=1.0)
    parser.add_argument('--no-bare', action='store_true', help='skip the baseline')
    parser.add_argument('--no-cost', action='store_true',
                        help='skip the lockstep runs that measure CPU per simulated second')
    parser.add_argument('--transport', default=DEFAULT_TRANSPORT, choices=TRANSPORTS,
                        help="the processes' DDS transport (default %(default)s, the nodes')")
    parser.add_argument('--bare-role', help=argparse.SUPPRESS)
    parser.add_argument('--seconds', type=float, default=20.0, help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    if args.bare_role:
        return bare_role(args.bare_role, args.seconds)
    os.environ.setdefault('ROS_DOMAIN_ID', '49')
    os.environ.setdefault('ROS_AUTOMATIC_DISCOVERY_RANGE', 'LOCALHOST')
    work = pathlib.Path(tempfile.mkdtemp(prefix='bench_realtime_'))
    rows = []
    for scenario in args.scenarios:
        print(f'running {scenario} at rtf {args.rtf:g} ...', file=sys.stderr, flush=True)
        rows.append((scenario, run_system(scenario, args.rtf, work,
                                          transport=args.transport)))
    costs = []
    for scenario in ([] if args.no_cost else args.scenarios):
        print(f'running {scenario} in lockstep as fast as possible ...', file=sys.stderr,
              flush=True)
        costs.append((scenario, run_system(scenario, 0.0, work, lockstep=True,
                                           transport=args.transport)))
    bare = None if args.no_bare else run_bare(20.0, work, args.transport)
    names = ['sim_bridge', 'human_sim', 'psm_node', 'handover_controller', 'scene_publisher',
             'recorder']
    bare_names = {'sim_bridge': 'bridge', 'human_sim': 'human', 'psm_node': 'psm',
                  'handover_controller': 'controller', 'recorder': 'recorder'}
    print(f'\n### The whole system at rtf {args.rtf:g} with the recorder, on {args.transport} '
          f'(this machine: {psutil.cpu_count()} cores)\n')
    print('| scenario | psm_node ticks published / expected | controller ticks published / '
          'expected | tick period p99, psm_node / controller (ms; nominal 4) | '
          'sim s per wall s |')
    print('|---|---|---|---|---|')
    for scenario, r in rows:
        t = r['ticks']
        p, c = t['psm_node'], t['handover_controller']
        print(f'| {scenario} | {p["published"]} / {p["expected"]} | {c["published"]} / '
              f'{c["expected"]} | {p["period_p99_ms"]:.1f} / {c["period_p99_ms"]:.1f} | '
              f'{r["duration"] / r["wall"]:.2f} |')
    print('\n| process | ' + ' | '.join(s for s, _ in rows)
          + (' | bare topology (baseline) |' if bare else ' |'))
    print('|---|' + '---|' * (len(rows) + (1 if bare else 0)))
    for name in names:
        cells = [f'{r["cpu"].get(name, float("nan")):.1f} %' for _, r in rows]
        if bare:
            cells.append(f'{bare.get(bare_names.get(name, name), float("nan")):.1f} %')
        print(f'| {name} | ' + ' | '.join(cells) + ' |')
    totals = [f'**{sum(r["cpu"].values()):.1f} %**' for _, r in rows]
    if bare:
        totals.append(f'**{sum(bare.values()):.1f} %**')
    print('| total | ' + ' | '.join(totals) + ' |')
    if costs:
        print('\n### CPU per simulated second, in lockstep (no tick missed; % of one core '
              'that real time needs)\n')
        print('| process | ' + ' | '.join(s for s, _ in costs) + ' |')
        print('|---|' + '---|' * len(costs))
        for name in names:
            cells = [f'{r["cost"].get(name, float("nan")):.1f} %' for _, r in costs]
            print(f'| {name} | ' + ' | '.join(cells) + ' |')
        totals = [f'**{sum(r["cost"].values()):.1f} %**' for _, r in costs]
        print('| total | ' + ' | '.join(totals) + ' |')
        speeds = [f'{r["duration"] / r["wall"]:.2f}' for _, r in costs]
        print('| sim s per wall s | ' + ' | '.join(speeds) + ' |')
    print(f'\nCPU in % of one core (user + system); target: <= 100 % at rtf 1.0 with no missed '
          f'tick and a tick period p99 <= 6 ms. Bags in {work}.')
    return 0


if __name__ == '__main__':
    sys.exit(main())
