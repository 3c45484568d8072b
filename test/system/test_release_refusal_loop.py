"""The release interlock's loop over DDS: handover_controller refuses, psm_node decides.

psm_node and handover_controller run as subprocesses; the test process plays the person (its
poses at 30 Hz, :class:`psm_node_fixtures.Harness`) and the robot: joint states that echo the
arm command, with fingers that an object held between them keeps at least ``OBJECT_FINGER``
apart once they have closed on it. The person holds on: once the gripper has come to the
offered hand (within the contact cue's ``contact_near``), the hand stays 5 cm below the TCP and
the arm stays there (the measured joints no longer follow the command, so that no tracking lag
of a following hand takes it away from the gripper). The controller's release radius is set
below those 5 cm, so that it refuses to open the gripper with the hand at the gripper (contact
1 in psm_node): the refusal reaches psm_node, which must not turn the release back to the
offer, on either side, and must read the contact of the side released.
"""

from __future__ import annotations

import threading
import time
from typing import List, Optional

import numpy as np
import pytest

pytest.importorskip('rclpy')

from geometry_msgs.msg import PoseStamped  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import Bool, Float64MultiArray  # noqa: E402

from conftest import REPO  # noqa: E402
from controller_node_fixtures import start_controller_node  # noqa: E402
from handover_node import interfaces as topics  # noqa: E402
from handover_node.decision.cues import CueConfig  # noqa: E402
from handover_node.robot import ARM_JOINTS, FINGER_JOINTS, Q_HOME  # noqa: E402
from handover_node.ros.qos import CONTROL_QOS, LATCHED_QOS, RELIABLE_QOS  # noqa: E402
from psm_node_fixtures import Harness, Person, start_psm_node  # noqa: E402
from psm_tools.waiting import wait_for  # noqa: E402

pytestmark = [pytest.mark.ros, pytest.mark.integration, pytest.mark.slow,
              pytest.mark.timeout(180)]

#: m per finger: half the 5 cm object of the simulation
OBJECT_FINGER = 0.025
#: m: below the 5 cm the controller keeps between its TCP and an offered hand (the contact
#: cue of psm_node is 1 within 6 cm), so that it refuses a release with the hand at the gripper
RELEASE_RADIUS = 0.02
#: m: the gripper has come to a hand this near (the contact cue's full-contact distance)
CONTACT_NEAR = CueConfig().contact_near
#: m: where a hand that holds the object at the gripper is, from the TCP
HAND_BELOW_TCP = np.array([0.0, 0.0, 0.05])
#: s: how long the refusal is watched once psm_node has received it
WATCH = 3.0


class HoldingOnPerson(Person):
    """A person whose offered hand, once the gripper has come to it, stays at the gripper."""

    def __init__(self, robot: 'Robot') -> None:
        """Stand in front of the robot; ``robot`` tells where its TCP is."""
        super().__init__()
        self.robot = robot
        self.holding_on: Optional[str] = None

    def poses(self):
        """Return the model's poses, the hand that holds on 5 cm below the TCP."""
        torso, quat, left, right = super().poses()
        tcp = self.robot.tcp()
        hands = {'left': left, 'right': right}
        for side in ('left', 'right'):
            reached = (tcp is not None and getattr(self, side) == 1.0
                       and np.linalg.norm(tcp - hands[side]) < CONTACT_NEAR)
            if self.holding_on is None and reached:
                self.holding_on = side
                self.robot.arm_held = True
        if self.holding_on is not None:
            hands[self.holding_on] = tcp - HAND_BELOW_TCP
        return torso, quat, hands['left'], hands['right']


class Robot:
    """Ideal joint tracking and an object between the fingers, on the harness's node."""

    def __init__(self, harness: Harness, rate: float = 100.0) -> None:
        """Subscribe to the commands, TCP and refusal; publish joint states at ``rate``."""
        self.lock = threading.Lock()
        self._tcp: Optional[np.ndarray] = None
        #: the measured arm stays where it is (held at the hand), whatever the command
        self.arm_held = False
        self.q = np.array(Q_HOME, dtype=float)
        self.finger: Optional[float] = None   # commanded opening per finger (m)
        self.grasped = False
        self.refused: List[bool] = []
        node = harness.node
        node.create_subscription(Float64MultiArray, topics.ARM_COMMANDS, self._on_arm,
                                 CONTROL_QOS)
        node.create_subscription(Float64MultiArray, topics.GRIPPER_COMMANDS, self._on_gripper,
                                 CONTROL_QOS)
        node.create_subscription(Bool, topics.RELEASE_REFUSED,
                                 lambda m: self._add(bool(m.data)), LATCHED_QOS)
        node.create_subscription(PoseStamped, topics.TCP_POSE, self._on_tcp, RELIABLE_QOS)
        self.pub = node.create_publisher(JointState, topics.JOINT_STATES, RELIABLE_QOS)
        self.timer = node.create_timer(1.0 / rate, self._publish)
        self.node = node

    def _add(self, refused: bool) -> None:
        """Keep one /handover/release_refused value."""
        with self.lock:
            self.refused.append(refused)

    def _on_tcp(self, msg: PoseStamped) -> None:
        """Keep the TCP position the controller reports."""
        p = msg.pose.position
        with self.lock:
            self._tcp = np.array([p.x, p.y, p.z])

    def tcp(self) -> Optional[np.ndarray]:
        """Return the last TCP position (m), or None."""
        with self.lock:
            return None if self._tcp is None else self._tcp.copy()

    def _on_arm(self, msg: Float64MultiArray) -> None:
        """Track the arm command exactly, unless the arm is held."""
        with self.lock:
            if not self.arm_held:
                self.q = np.array(msg.data, dtype=float)

    def _on_gripper(self, msg: Float64MultiArray) -> None:
        """Follow the finger command; the object stays between fingers that closed on it."""
        with self.lock:
            self.finger = float(msg.data[0])
            if self.finger < OBJECT_FINGER:
                self.grasped = True
            elif self.finger > OBJECT_FINGER + 0.005:
                self.grasped = False  # opened: the object has been let go

    def opening(self) -> float:
        """Return the measured opening per finger (m): the command, or the object's width."""
        finger = 0.04 if self.finger is None else self.finger
        return max(finger, OBJECT_FINGER) if self.grasped else finger

    def _publish(self) -> None:
        """Publish the measured joints."""
        with self.lock:
            q, opening = self.q.copy(), self.opening()
        msg = JointState(name=list(ARM_JOINTS) + list(FINGER_JOINTS),
                         position=[float(v) for v in q] + [opening, opening])
        msg.header.stamp = self.node.get_clock().now().to_msg()
        self.pub.publish(msg)


@pytest.fixture
def loop(tmp_path):
    """Start psm_node, the controller (release radius RELEASE_RADIUS), the person and robot."""
    motion = (REPO / 'config' / 'motion.yaml').read_text()
    shipped = 'release_radius: 0.07'
    assert shipped in motion
    config = tmp_path / 'motion.yaml'
    config.write_text(motion.replace(shipped, f'release_radius: {RELEASE_RADIUS}'))
    procs = [start_psm_node('gains.b_start:=0.1', 'gains.b_grasp:=0.01')]
    procs.append(start_controller_node('--params-file',
                                       str(REPO / 'config' / 'handover_controller.yaml'),
                                       '-p', f'motion_config:={config}'))
    harness = Harness(Person())
    robot = Robot(harness)
    harness.person = HoldingOnPerson(robot)
    yield harness, robot, procs
    harness.close()
    for proc in procs:
        proc.stop()


def psm_values(harness: Harness) -> dict:
    """Return the latest psm_node diagnostics values ({} before the first)."""
    with harness.lock:
        return dict(harness.diagnostics[-1]) if harness.diagnostics else {}


@pytest.mark.parametrize('side', ('left', 'right'))
def test_a_refusal_with_the_hand_at_the_gripper_is_not_reversed_over_dds(loop, side):
    """The controller refuses with the hand at the gripper; psm_node does not block the release.

    The refusal arrives (``release.refused`` True in psm_node's diagnostics) while that side's
    contact is 1, and no release is blocked while it lasts: a block read from the other side's
    contact (0, that hand is down) would turn the release back to the offer.
    """
    harness, robot, procs = loop
    logs = lambda: '\n'.join(p.output[-3000:] for p in procs)  # noqa: E731
    assert wait_for(lambda: (harness.last_state() or '').startswith('state holding'), 40.0), \
        (harness.last_state(), logs())
    assert wait_for(lambda: robot.grasped, 10.0), 'the gripper never closed on the object'
    setattr(harness.person, side, 1.0)
    assert wait_for(lambda: psm_values(harness).get('release.refused') == 'True', 40.0), \
        (harness.last_state(), psm_values(harness), logs())
    assert harness.person.holding_on == side
    with robot.lock:
        assert True in robot.refused
    with harness.lock:
        before = len(harness.diagnostics)
    seen = []
    deadline = time.monotonic() + WATCH
    while time.monotonic() < deadline:
        seen.append(psm_values(harness))
        cues = harness.last_cues()
        assert cues['contact_' + side] > 0.5 and cues['contact_' + other(side)] == 0.0, \
            (cues, harness.last_state(), robot.tcp(), harness.person.poses(),
             {k: v for k, v in seen[-1].items() if 'tcp' in k or 'hand' in k})
        time.sleep(0.05)
    with harness.lock:
        assert len(harness.diagnostics) > before, 'psm_node stopped reporting'
    assert [v.get('release.blocked') for v in seen] == ['0'] * len(seen), seen[-1]
    assert robot.grasped, 'the interlock let the gripper open'


def other(side: str) -> str:
    """Return the other side."""
    return 'right' if side == 'left' else 'left'
