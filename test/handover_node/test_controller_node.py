"""The handover_controller node over real DDS: Λ/Φ in → commands out, hands, holds, bad input.

The test process plays psm_node and the robot: it publishes the graph (latched), Λ/Φ from a
script of time, hand poses and joint states that echo the last command (ideal tracking), and
records every command. The node runs as a subprocess (``python -m handover_node.controller_node``).
"""

from __future__ import annotations

import math
import os
import signal
import threading
import time
from typing import Callable, Dict, List, Optional, Tuple

import numpy as np
import pytest

rclpy = pytest.importorskip('rclpy')

from diagnostic_msgs.msg import DiagnosticArray  # noqa: E402
from geometry_msgs.msg import PoseStamped  # noqa: E402
from rclpy.executors import SingleThreadedExecutor  # noqa: E402
from rclpy.node import Node  # noqa: E402
from rclpy.qos import QoSProfile, ReliabilityPolicy  # noqa: E402
from rosgraph_msgs.msg import Clock  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Float64MultiArray  # noqa: E402

from handover_node.ros import psm_messages as conv  # noqa: E402
from handover_node.motion.kinematics import PandaKinematics  # noqa: E402
from handover_node.robot import Q_HOME  # noqa: E402
from handover_node.motion.limits import JointLimits  # noqa: E402
from handover_node.motion.config import MotionConfig  # noqa: E402
from handover_node.ros.qos import LATCHED_QOS, RELIABLE_QOS, SENSOR_QOS  # noqa: E402
from psm_tools.waiting import wait_for  # noqa: E402
from conftest import REPO  # noqa: E402
from controller_node_fixtures import start_controller_node  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.integration, pytest.mark.timeout(120)]

STATES = ['home', 'at_object', 'holding', 'offer_left', 'offer_right']
TRANSITIONS = [('home', 'at_object'), ('at_object', 'holding'), ('holding', 'offer_left'),
               ('holding', 'offer_right'), ('offer_left', 'home'), ('offer_right', 'home'),
               ('offer_left', 'holding'), ('offer_right', 'holding')]
N = len(STATES)
IDX = {s: i for i, s in enumerate(STATES)}
DT = 1.0 / 250.0
ARM = [f'panda_joint{i}' for i in range(1, 8)]
PARAMS_FILE = REPO / 'config' / 'handover_controller.yaml'
#: Λ, Φ and dΦ/dt of one moment, or None (publish nothing: stale).
Frame = Optional[Tuple[np.ndarray, np.ndarray, Optional[np.ndarray]]]

_MOTION = MotionConfig.from_yaml()
LIMITS = JointLimits.franka(_MOTION.limits)
KIN = PandaKinematics()


def state_frame(state: str) -> Tuple[np.ndarray, np.ndarray, None]:
    """Return Λ one-hot on a state, Φ = 0."""
    lam = np.zeros((N, N))
    lam[IDX[state], IDX[state]] = 1.0
    return lam, np.zeros((N, N)), None


def edge_frame(src: str, dst: str, phase: float, rate: float) -> Tuple[np.ndarray, ...]:
    """Return Λ one-hot on the transition src->dst at phase, dΦ/dt = rate."""
    lam, phi, dphi = np.zeros((N, N)), np.zeros((N, N)), np.zeros((N, N))
    lam[IDX[dst], IDX[src]] = 1.0
    phi[IDX[dst], IDX[src]] = phase
    dphi[IDX[dst], IDX[src]] = rate
    return lam, phi, dphi


def named_msg(lam: np.ndarray, phi: np.ndarray, dphi: Optional[np.ndarray],
              stamp=None) -> JointState:
    """Return the /psm/named message of Λ, Φ, dΦ/dt matrices (edges, then states)."""
    dphi = np.zeros((N, N)) if dphi is None else dphi
    cells = [(IDX[b], IDX[a]) for a, b in TRANSITIONS]
    msg = JointState(name=[f'{a}->{b}' for a, b in TRANSITIONS] + STATES,
                     position=[float(phi[c]) for c in cells] + [0.0] * N,
                     velocity=[float(dphi[c]) for c in cells] + [0.0] * N,
                     effort=[float(lam[c]) for c in cells] + [float(lam[i, i]) for i in range(N)])
    if stamp is not None:
        msg.header.stamp = stamp
    return msg


def pose_msg(pos, frame: str = 'panda_link0') -> PoseStamped:
    """Return a hand PoseStamped."""
    msg = PoseStamped()
    msg.header.frame_id = frame
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in pos)
    msg.pose.orientation.w = 1.0
    return msg


class Rig:
    """The test-side node: scripted psm_node + ideal robot, recording the controller's outputs.

    ``script(t)`` (t since :meth:`start`) returns a :data:`Frame`; ``hands(t)`` returns
    ``{'left': pos or None, 'right': pos or None}``; joint states are published while
    ``joints_on``, at ``q_meas`` until the first command, then echoing the last command.
    """

    def __init__(self, q0: np.ndarray, rate: float = 100.0) -> None:
        """Create the context, node, endpoints and the spinning thread."""
        self.context = rclpy.Context()
        rclpy.init(context=self.context)
        self.node = Node('controller_test_rig', context=self.context)
        self.lock = threading.Lock()
        self.q_meas = np.array(q0, dtype=float)
        self.script: Callable[[float], Frame] = lambda t: None
        self.hands: Callable[[float], Dict[str, object]] = lambda t: {}
        self.joints_on = False
        self.echo = True
        self.sim_time: Optional[float] = None  # publish /clock (s) while not None
        self.t0: Optional[float] = None
        self.commands: List[Tuple[float, np.ndarray]] = []
        self.grippers: List[float] = []
        self.tcp: List[PoseStamped] = []
        self.diag: List[Tuple[str, Dict[str, str]]] = []
        self.joint_msgs: List[np.ndarray] = []
        deep = QoSProfile(depth=2000, reliability=ReliabilityPolicy.RELIABLE)
        n = self.node
        self.pub_graph = n.create_publisher(type(conv.graph_msg([], [])), '/psm/graph',
                                            LATCHED_QOS)
        self.pub_named = n.create_publisher(JointState, '/psm/named', RELIABLE_QOS)
        self.pub_joints = n.create_publisher(JointState, '/joint_states', RELIABLE_QOS)
        self.pub_clock = n.create_publisher(Clock, '/clock', RELIABLE_QOS)
        self._rate = rate
        self.pub_hand = {s: n.create_publisher(PoseStamped, f'/human/{s}_hand', SENSOR_QOS)
                         for s in ('left', 'right')}
        self.sub_arm = n.create_subscription(Float64MultiArray, '/arm_controller/commands',
                                             self._on_arm, deep)
        n.create_subscription(Float64MultiArray, '/gripper_controller/commands',
                              lambda m: self._add(self.grippers, float(m.data[0])), deep)
        n.create_subscription(PoseStamped, '/robot/tcp_pose', lambda m: self._add(self.tcp, m),
                              deep)
        n.create_subscription(DiagnosticArray, '/diagnostics', self._on_diag, RELIABLE_QOS)
        self.timer = n.create_timer(1.0 / rate, self._publish)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(n)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        """Spin until shutdown."""
        try:
            self.executor.spin()
        except Exception:  # noqa: BLE001 - the context was shut down under the executor
            pass

    def _add(self, target: list, value) -> None:
        """Append under the lock."""
        with self.lock:
            target.append(value)

    def _on_arm(self, msg: Float64MultiArray) -> None:
        """Record a command (receive time, 7 values)."""
        self._add(self.commands, (time.monotonic(), np.array(msg.data, dtype=float)))

    def _on_diag(self, msg: DiagnosticArray) -> None:
        """Record the controller's diagnostics."""
        for st in msg.status:
            if st.name.startswith('handover_controller'):
                self._add(self.diag, (st.message, {kv.key: kv.value for kv in st.values}))

    def _publish(self) -> None:
        """Publish the scripted Λ/Φ, the hands and the joint state of this moment."""
        stamp = self.node.get_clock().now().to_msg()
        if self.sim_time is not None:
            self.sim_time += 1.0 / self._rate
            msg = Clock()
            msg.clock.sec = int(self.sim_time)
            msg.clock.nanosec = int(round((self.sim_time % 1.0) * 1e9)) % 1_000_000_000
            self.pub_clock.publish(msg)
        if self.joints_on:
            with self.lock:
                if self.echo and self.commands:
                    self.q_meas = self.commands[-1][1].copy()
                q = self.q_meas.copy()
            js = JointState(name=ARM + ['panda_finger_joint1', 'panda_finger_joint2'],
                            position=list(map(float, q)) + [0.04, 0.04])
            js.header.stamp = stamp
            self.pub_joints.publish(js)
            self._add(self.joint_msgs, q)
        if self.t0 is None:
            return
        t = time.monotonic() - self.t0
        frame = self.script(t)
        if frame is not None:
            self.pub_named.publish(named_msg(*frame, stamp))
        for side, pos in self.hands(t).items():
            if pos is not None:
                msg = pos if isinstance(pos, PoseStamped) else pose_msg(pos)
                msg.header.stamp = stamp
                self.pub_hand[side].publish(msg)

    def start(self) -> None:
        """Start the script clock."""
        self.t0 = time.monotonic()

    def command_array(self) -> np.ndarray:
        """Return the commands received so far, (k, 7)."""
        with self.lock:
            return np.array([c for _, c in self.commands]).reshape(-1, 7)

    def last_diag(self) -> Tuple[str, Dict[str, str]]:
        """Return the latest (message, values) of the controller's diagnostics."""
        with self.lock:
            return self.diag[-1] if self.diag else ('', {})

    def wait_diag(self, pred: Callable[[Dict[str, str]], bool], timeout: float, what: str):
        """Wait for a diagnostics message whose values satisfy pred; return it."""
        def seen():
            with self.lock:
                for item in reversed(self.diag):
                    if pred(item[1]):
                        return item
            return None
        item = wait_for(seen, timeout, 0.05)
        assert item, f'no diagnostics with {what} in {timeout} s; last: {self.last_diag()}'
        return item

    def wait_matched(self, timeout: float = 20.0) -> None:
        """Wait until the node's endpoints are matched with the rig's (discovery)."""
        wait_for(lambda: (self.sub_arm.get_publisher_count() >= 1
                          and self.pub_joints.get_subscription_count() >= 1
                          and self.pub_named.get_subscription_count() >= 1), timeout, 0.05,
                 raise_on_timeout=True, what='controller endpoints matched')

    def close(self) -> None:
        """Shut down the executor, the node and the context."""
        self.executor.shutdown(timeout_sec=1.0)
        self.node.destroy_node()
        rclpy.try_shutdown(context=self.context)
        self._thread.join(timeout=2.0)


@pytest.fixture()
def rig_node():
    """Yield a factory ``(q0, *ros_args) -> (rig, proc)``; stop both, require a clean exit."""
    made = []

    def make(q0=Q_HOME, *args: str):
        proc = start_controller_node(*args)
        rig = Rig(q0)
        made.append((rig, proc))
        rig.pub_graph.publish(conv.graph_msg(STATES, TRANSITIONS))
        rig.wait_matched()
        return rig, proc

    yield make
    for rig, proc in made:
        rig.close()
        if proc.running():
            code = proc.stop(timeout=10.0)
            assert code == 0, f'exit code {code}\n{proc.output}'


def check_limits(cmds: np.ndarray, what: str) -> Tuple[np.ndarray, np.ndarray]:
    """Assert the command stream's finite differences stay within the Panda's limits."""
    assert cmds.shape[0] > 10 and np.all(np.isfinite(cmds)), what
    assert np.all(cmds >= LIMITS.q_min - 1e-9) and np.all(cmds <= LIMITS.q_max + 1e-9), what
    v = np.diff(cmds, axis=0) / DT
    a = np.diff(cmds, n=2, axis=0) / DT ** 2
    v_ratio = np.max(np.abs(v) / LIMITS.v_max)
    a_ratio = np.max(np.abs(a) / LIMITS.a_max)
    assert v_ratio <= 1.0 + 1e-6, f'{what}: velocity {v_ratio:.3f} x the limit'
    assert a_ratio <= 1.0 + 1e-6, f'{what}: acceleration {a_ratio:.3f} x the limit'
    return v, a


def tcp(q: np.ndarray) -> np.ndarray:
    """Return the TCP position of joints q."""
    return KIN.fk(q)[0]


def test_commands_start_at_measured_joints_and_reach_the_object(rig_node) -> None:
    """No command before a joint state; the first is the measured one; the reach stays legal."""
    q0 = Q_HOME + np.array([0.05, -0.03, 0.0, 0.04, 0.0, 0.0, -0.05])
    rig, proc = rig_node(q0)

    def script(t: float) -> Frame:
        if t < 0.5:
            return state_frame('home')
        if t < 2.0:
            return edge_frame('home', 'at_object', (t - 0.5) / 1.5, 1.0 / 1.5)
        return state_frame('at_object')
    # Λ/Φ without joint states: nothing may be commanded
    rig.script = lambda t: state_frame('home')
    rig.start()
    time.sleep(1.0)
    assert rig.command_array().shape[0] == 0, 'commanded before any joint state'
    assert not rig.tcp, 'TCP pose before any joint state'
    rig.joints_on = True
    wait_for(lambda: rig.command_array().shape[0] > 0, 5.0, raise_on_timeout=True,
             what='first command')
    rig.script = script
    rig.start()
    goal = np.array(_MOTION.key_poses['at_object'].position)

    def dist_now() -> float:
        cmds = rig.command_array()
        return float(np.linalg.norm(tcp(cmds[-1]) - goal))
    # settled at the object (the node's tick rate drops on a loaded machine: wait, don't sleep)
    assert wait_for(lambda: time.monotonic() - rig.t0 > 2.5 and dist_now() < 0.005, 15.0, 0.1), \
        f'the TCP did not reach the object: {dist_now():.3f} m away'
    cmds = rig.command_array()
    assert np.max(np.abs(cmds[0] - q0)) < 1e-3, f'first command {cmds[0]} jumps from {q0}'
    check_limits(cmds, 'reach to the object')
    d = np.array([np.linalg.norm(tcp(c) - goal) for c in cmds])
    d0 = d[0]
    assert np.max(d) <= d0 + 1e-3, 'moved away from the goal at the start'
    # moving towards the goal: once within 5 cm it stays within 5 cm (the primitive's end and the
    # limit filter's lag dip ~2 cm past the object centre, see docs/controller_node.md)
    near = int(np.argmax(d < 0.05))
    assert d[near] < 0.05 and np.all(d[near:] < 0.05), f'left the goal: {d[near:].max():.3f}'
    half = [np.median(d[k * len(d) // 4:(k + 1) * len(d) // 4]) for k in range(4)]
    assert all(b < a for a, b in zip(half, half[1:])), f'not approaching: {np.round(half, 3)}'
    # /robot/tcp_pose is the FK of the measured (echoed) joints, in panda_link0
    with rig.lock:
        last = rig.tcp[-1]
        q_last = rig.joint_msgs[-1]
    p = last.pose.position
    assert last.header.frame_id == 'panda_link0'
    assert np.linalg.norm(np.array([p.x, p.y, p.z]) - tcp(q_last)) < 2e-3
    o = last.pose.orientation
    assert abs(math.sqrt(o.x ** 2 + o.y ** 2 + o.z ** 2 + o.w ** 2) - 1.0) < 1e-9
    _, values = rig.wait_diag(lambda v: v.get('active') == 'True', 3.0, 'active diagnostics')
    assert float(values['tick.core_p99_ms']) > 0.0
    # only Λ/Φ that arrived before the latched graph may have been rejected (as 'no_graph')
    bad = {k: v for k, v in values.items()
           if '.rejected.' in k and not k.endswith('.no_graph') and int(v) != 0}
    assert not bad, bad


def test_offer_follows_a_moving_hand_and_falls_back_when_lost(rig_node) -> None:
    """Λ on offer_left: the commanded TCP ends at hand + 5 cm; a lost hand: the default pose."""
    rig, proc = rig_node()
    start = np.array([0.60, -0.20, 0.40])
    end = np.array([0.50, -0.05, 0.33])

    hand_on = [True]

    def left(t: float):
        if not hand_on[0]:
            return None
        s = min(max((t - 1.0) / 2.0, 0.0), 1.0)
        return start + s * (end - start)
    rig.script = lambda t: state_frame('offer_left')
    rig.hands = lambda t: {'left': left(t)}
    rig.joints_on = True
    rig.start()
    target = end + np.array([0.0, 0.0, 0.05])

    def err_to(p: np.ndarray) -> float:
        return float(np.linalg.norm(tcp(rig.command_array()[-1]) - p))
    assert wait_for(lambda: time.monotonic() - rig.t0 > 3.0 and err_to(target) < 0.02, 15.0,
                    0.1), f'TCP {err_to(target):.3f} m from hand + 5 cm {target}'
    default = np.array(_MOTION.key_poses['offer_left'].position)
    assert err_to(default) > 0.1, 'the TCP did not leave the default offer pose'
    rig.wait_diag(lambda v: v.get('ik.left') == 'converged', 3.0, 'IK converged')
    # the hand is lost: after hand_timeout the target is the default offer pose again
    hand_on[0] = False
    lost = time.monotonic()
    time.sleep(0.4)
    assert err_to(target) < 0.02, 'the target changed before hand_timeout'
    assert wait_for(lambda: err_to(default) < 0.02, 15.0, 0.1), \
        f'TCP {err_to(default):.3f} m from the default offer {default}'
    assert time.monotonic() - lost > 0.5
    check_limits(rig.command_array(), 'offer')
    rig.wait_diag(lambda v: v.get('ik.left') == 'default', 3.0, 'IK back to default')


def test_stale_inputs_hold_without_a_jump(rig_node) -> None:
    """Stale Λ/Φ, then stale joint states: the commands decelerate to a stop within the limits."""
    rig, proc = rig_node()
    rig.joints_on = True
    stop_at = [0.8]
    rig.script = lambda t: (None if t > stop_at[0] else
                            edge_frame('home', 'at_object', min(t / 1.2, 1.0), 1 / 1.2))
    rig.start()
    time.sleep(0.8)
    moving = rig.command_array()
    assert np.max(np.abs(moving[-1] - moving[-2])) / DT > 0.05, 'not moving before the stop'
    time.sleep(1.2)
    cmds = rig.command_array()
    n_after = cmds.shape[0] - moving.shape[0]
    assert n_after > 100, f'only {n_after} commands in 1.2 s while holding'
    check_limits(cmds, 'hold after stale Λ/Φ')
    tail = np.abs(np.diff(cmds[-50:], axis=0)).max()
    assert tail < 1e-6, f'still moving while holding: {tail:.2e} rad per tick'
    message, values = rig.wait_diag(lambda v: v.get('held') == 'True', 3.0, 'held diagnostics')
    assert 'stale Λ/Φ' in values['hold_reason'], values
    # Λ/Φ again: moving; then the joint states stop: hold again
    stop_at[0] = 1e9
    rig.start()
    time.sleep(0.5)
    resumed = rig.command_array()
    assert np.max(np.abs(resumed[-1] - resumed[-2])) / DT > 0.05, 'not moving after resume'
    rig.joints_on = False
    time.sleep(1.0)
    cmds = rig.command_array()
    check_limits(cmds, 'hold after stale joint states')
    assert np.abs(np.diff(cmds[-50:], axis=0)).max() < 1e-6
    rig.wait_diag(lambda v: v.get('hold_reason') == 'stale /joint_states', 3.0, 'stale joints')


def test_bad_inputs_are_rejected_and_counted(rig_node) -> None:
    """Bad graph, NaN / short / misnamed Λ, NaN / wrong-frame hands: counted, running."""
    rig, proc = rig_node(Q_HOME, '--params-file', str(PARAMS_FILE))
    bad_graph = conv.graph_msg(STATES + ['dance'], TRANSITIONS + [('home', 'dance')])
    rig.pub_graph.publish(bad_graph)
    rig.wait_diag(lambda v: int(v.get('graph.rejected.graph', 0)) >= 1, 5.0, 'bad graph')
    message, _ = rig.last_diag()
    assert 'dance' in message
    rig.pub_graph.publish(conv.graph_msg(STATES, TRANSITIONS))
    rig.wait_diag(lambda v: v.get('graph.error') == '', 5.0, 'graph error cleared')
    rig.joints_on = True
    rig.script = lambda t: state_frame('home')
    rig.hands = lambda t: {'left': [math.nan, 0.0, 0.3],
                           'right': pose_msg([0.6, 0.2, 0.4], frame='world')}
    rig.start()
    time.sleep(0.3)
    nan_lam = state_frame('home')[0]
    nan_lam[1, 0] = math.nan
    missing = named_msg(*state_frame('home'))
    missing.name = missing.name[1:]
    for field in ('position', 'velocity', 'effort'):
        setattr(missing, field, list(getattr(missing, field))[1:])
    short = named_msg(*state_frame('home'))
    short.effort = list(short.effort)[:-1]
    bad = [(rig.pub_named, named_msg(nan_lam, np.zeros((N, N)), None)),
           (rig.pub_named, missing), (rig.pub_named, short),
           (rig.pub_joints, JointState(name=['panda_joint1'], position=[0.0]))]

    def counted() -> bool:
        """Publish one batch of bad inputs; True once each kind has been counted 3 times."""
        for pub, msg in bad:
            pub.publish(msg)
        _, v = rig.last_diag()
        keys = ('psm.rejected.nonfinite', 'psm.rejected.names', 'psm.rejected.size',
                'joint_states.rejected.names',
                'left_hand.rejected.nonfinite', 'right_hand.rejected.frame')
        return bool(v) and all(int(v[k]) >= 3 for k in keys)
    assert wait_for(counted, 10.0, 0.1), f'rejections not counted: {rig.last_diag()}'
    values = rig.last_diag()[1]
    assert int(values['graph.states']) == N
    assert values['graph.error'] == ''
    assert proc.running()
    n0 = rig.command_array().shape[0]
    time.sleep(0.5)
    cmds = rig.command_array()
    assert cmds.shape[0] - n0 > 25, 'commands stopped after bad inputs'
    check_limits(cmds, 'bad inputs')
    assert np.max(np.abs(cmds[-1] - Q_HOME)) < 1e-3
    os.kill(proc.pid, signal.SIGTERM)
    code = proc.wait(10.0)
    assert code == 0, f'exit code {code} on SIGTERM\n{proc.output}'


def test_sim_time_drives_the_ticks(rig_node) -> None:
    """With use_sim_time the ticks follow /clock: no clock, no new commands (and no stale hold)."""
    rig, proc = rig_node(Q_HOME, '-p', 'use_sim_time:=true')
    rig.sim_time = 100.0
    rig.joints_on = True
    rig.script = lambda t: state_frame('home')
    rig.start()
    assert wait_for(lambda: rig.command_array().shape[0] > 30, 10.0, 0.05), 'no commands'
    rig.sim_time = None
    time.sleep(0.3)
    n_paused = rig.command_array().shape[0]
    time.sleep(0.7)
    assert rig.command_array().shape[0] == n_paused, 'commands while /clock is paused'
    rig.sim_time = 200.0
    assert wait_for(lambda: rig.command_array().shape[0] > n_paused + 30, 10.0, 0.05)
    _, values = rig.wait_diag(lambda v: int(v['ticks']) > 0, 3.0, 'diagnostics')
    assert float(values['joint_states.age']) < 1.0, values['joint_states.age']
