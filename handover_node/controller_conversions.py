"""ROS message <-> numpy helpers of the ``handover_controller`` node (input checks, outputs).

Every ``*_from_msg`` helper returns arrays of the right shape and dtype or raises
:class:`InputRejected` (a ``ValueError``) whose ``reason`` (one of :data:`REJECT_REASONS`) the
node counts per topic; nodes never branch on message strings.
"""

from __future__ import annotations

import array
import json
import math
from typing import Dict, List, Optional, Sequence, Tuple

from geometry_msgs.msg import PoseStamped
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

from handover_node.conversions import MATRIX_DIMS

__all__ = ['InputRejected', 'REJECT_REASONS', 'ARM_JOINTS', 'FINGER_JOINT', 'parse_graph',
           'matrix_from_msg', 'arm_from_joint_state', 'phase_velocities_from_named',
           'hand_from_pose', 'rot_to_quat_xyzw', 'make_command_msg', 'set_command',
           'make_tcp_pose', 'set_tcp_pose', 'count_table']

#: Reasons an input message is rejected (counted per topic in /diagnostics).
REJECT_REASONS = ('layout', 'size', 'nonfinite', 'frame', 'names', 'no_graph', 'graph')
#: The Panda's arm joints, in command order.
ARM_JOINTS = tuple(f'panda_joint{i}' for i in range(1, 8))
#: The finger joint whose position is the gripper opening per finger (m).
FINGER_JOINT = 'panda_finger_joint1'


class InputRejected(ValueError):
    """An input message failed a check; ``reason`` is one of :data:`REJECT_REASONS`."""

    def __init__(self, reason: str, message: str) -> None:
        """Store the reason (one of REJECT_REASONS) and the message."""
        if reason not in REJECT_REASONS:
            raise ValueError(f'reason must be one of {REJECT_REASONS}, got {reason!r}')
        super().__init__(message)
        self.reason = reason


def parse_graph(msg: String) -> Tuple[List[str], List[Tuple[str, str]]]:
    """Return ``(states, transitions)`` of a /psm/graph JSON message; InputRejected('graph')."""
    try:
        data = json.loads(msg.data)
        states = [str(s) for s in data['states']]
        transitions = [(str(a), str(b)) for a, b in data['transitions']]
    except (ValueError, KeyError, TypeError) as exc:
        raise InputRejected('graph', f'/psm/graph: expected JSON {{"states": [...], '
                                     f'"transitions": [[from, to], ...]}}: {exc}') from exc
    if not states or len(set(states)) != len(states):
        raise InputRejected('graph', f'/psm/graph: states must be non-empty and unique, '
                                     f'got {states}')
    return states, transitions


def matrix_from_msg(msg: Float64MultiArray, n: int, topic: str) -> np.ndarray:
    """Return the (n, n) matrix of a Λ or Φ message (dims successor x predecessor, finite)."""
    dims = msg.layout.dim
    labels = tuple(d.label for d in dims)
    if labels != MATRIX_DIMS:
        raise InputRejected('layout', f'{topic}: layout dims must be {MATRIX_DIMS}, got {labels}')
    if int(dims[0].size) != n or int(dims[1].size) != n:
        raise InputRejected('size', f'{topic}: expected {n}x{n}, got '
                                    f'{dims[0].size}x{dims[1].size}')
    off = int(msg.layout.data_offset)
    data = np.asarray(msg.data, dtype=float)
    if data.size != off + n * n:
        raise InputRejected('size', f'{topic}: expected {off + n * n} values, got {data.size}')
    m = data[off:].reshape(n, n)
    if not np.all(np.isfinite(m)):
        raise InputRejected('nonfinite', f'{topic}: non-finite values')
    return m


def arm_from_joint_state(msg: JointState, arm_joints: Sequence[str] = ARM_JOINTS,
                         finger_joint: str = FINGER_JOINT
                         ) -> Tuple[np.ndarray, Optional[np.ndarray], Optional[float]]:
    """Return ``(q (7,), dq (7,) or None, finger opening or None)`` picked by joint name."""
    index = {name: k for k, name in enumerate(msg.name)}
    missing = [j for j in arm_joints if j not in index]
    if missing:
        raise InputRejected('names', f'/joint_states: missing joints {missing}')
    pos = np.asarray(msg.position, dtype=float)
    if pos.size != len(msg.name):
        raise InputRejected('size', f'/joint_states: {len(msg.name)} names but {pos.size} '
                                    'positions')
    sel = [index[j] for j in arm_joints]
    q = pos[sel]
    if not np.all(np.isfinite(q)):
        raise InputRejected('nonfinite', '/joint_states: non-finite arm position')
    dq = None
    vel = np.asarray(msg.velocity, dtype=float)
    if vel.size == len(msg.name):
        dq = vel[sel]
        if not np.all(np.isfinite(dq)):
            dq = None
    finger = None
    if finger_joint in index:
        value = float(pos[index[finger_joint]])
        finger = value if math.isfinite(value) else None
    return q, dq, finger


def phase_velocities_from_named(msg: JointState, states: Sequence[str],
                                transitions: Sequence[Tuple[str, str]]) -> Optional[np.ndarray]:
    """Return dΦ/dt (n, n) from /psm/named (velocity per ``from->to`` name), None if absent.

    Transitions missing from the message, or with a non-finite velocity, are rejected as a
    whole (InputRejected): the core then uses its own phase velocity estimate (none).
    """
    vel = np.asarray(msg.velocity, dtype=float)
    if vel.size == 0:
        return None
    if vel.size != len(msg.name):
        raise InputRejected('size', f'/psm/named: {len(msg.name)} names but {vel.size} '
                                    'velocities')
    index = {name: k for k, name in enumerate(msg.name)}
    sidx = {s: i for i, s in enumerate(states)}
    out = np.zeros((len(states), len(states)))
    for src, dst in transitions:
        k = index.get(f'{src}->{dst}')
        if k is None:
            raise InputRejected('names', f'/psm/named: transition {src}->{dst} missing')
        out[sidx[dst], sidx[src]] = vel[k]
    if not np.all(np.isfinite(out)):
        raise InputRejected('nonfinite', '/psm/named: non-finite phase velocity')
    return out


#: The /psm/cues entries the controller uses (which hands the person offers).
OFFER_CUES = ('readiness', 'extension_left', 'extension_right')


def offer_cues_from_msg(msg: JointState) -> Dict[str, float]:
    """Return readiness and the hand extensions from /psm/cues (names -> position, finite)."""
    if len(msg.position) != len(msg.name):
        raise InputRejected('size', f'/psm/cues: {len(msg.name)} names but '
                                    f'{len(msg.position)} positions')
    index = {name: k for k, name in enumerate(msg.name)}
    out = {}
    for name in OFFER_CUES:
        k = index.get(name)
        if k is None:
            raise InputRejected('names', f'/psm/cues: cue {name!r} missing')
        value = float(msg.position[k])
        if not math.isfinite(value):
            raise InputRejected('nonfinite', f'/psm/cues: non-finite {name}')
        out[name] = value
    return out


def hand_from_pose(msg: PoseStamped, frame_id: str, topic: str) -> np.ndarray:
    """Return the hand position (3,) of a PoseStamped in ``frame_id`` (finite)."""
    if msg.header.frame_id != frame_id:
        raise InputRejected('frame', f'{topic}: frame must be {frame_id!r}, got '
                                     f'{msg.header.frame_id!r}')
    p = msg.pose.position
    pos = np.array([p.x, p.y, p.z], dtype=float)
    if not np.all(np.isfinite(pos)):
        raise InputRejected('nonfinite', f'{topic}: non-finite position')
    return pos


def rot_to_quat_xyzw(rot: np.ndarray) -> np.ndarray:
    """Return the unit quaternion (x, y, z, w) of a rotation matrix (3, 3), w >= 0."""
    r = np.asarray(rot, dtype=float)
    tr = r[0, 0] + r[1, 1] + r[2, 2]
    if tr > 0.0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [(r[2, 1] - r[1, 2]) / s, (r[0, 2] - r[2, 0]) / s, (r[1, 0] - r[0, 1]) / s, s / 4]
    elif r[0, 0] > r[1, 1] and r[0, 0] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[0, 0] - r[1, 1] - r[2, 2])
        q = [s / 4, (r[0, 1] + r[1, 0]) / s, (r[0, 2] + r[2, 0]) / s, (r[2, 1] - r[1, 2]) / s]
    elif r[1, 1] > r[2, 2]:
        s = 2.0 * math.sqrt(1.0 + r[1, 1] - r[0, 0] - r[2, 2])
        q = [(r[0, 1] + r[1, 0]) / s, s / 4, (r[1, 2] + r[2, 1]) / s, (r[0, 2] - r[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r[2, 2] - r[0, 0] - r[1, 1])
        q = [(r[0, 2] + r[2, 0]) / s, (r[1, 2] + r[2, 1]) / s, s / 4, (r[1, 0] - r[0, 1]) / s]
    out = np.array(q)
    out /= np.linalg.norm(out)
    return -out if out[3] < 0 else out


def make_command_msg(size: int, label: str) -> Float64MultiArray:
    """Return a 1-D Float64MultiArray of ``size`` zeros (the forward controller convention)."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=label, size=size, stride=size)]
    msg.data = array.array('d', bytes(8 * size))
    return msg


def set_command(msg: Float64MultiArray, values: np.ndarray) -> Float64MultiArray:
    """Fill ``msg.data`` with a 1-D vector."""
    msg.data = array.array('d', np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return msg


def make_tcp_pose(frame_id: str) -> PoseStamped:
    """Return a PoseStamped in ``frame_id`` for /robot/tcp_pose."""
    msg = PoseStamped()
    msg.header.frame_id = frame_id
    return msg


def set_tcp_pose(msg: PoseStamped, stamp, pos: np.ndarray, rot: np.ndarray) -> PoseStamped:
    """Fill the stamp, position (3,) and orientation (rotation matrix (3, 3)) of a TCP pose."""
    msg.header.stamp = stamp
    q = rot_to_quat_xyzw(rot)
    p = msg.pose.position
    p.x, p.y, p.z = float(pos[0]), float(pos[1]), float(pos[2])
    o = msg.pose.orientation
    o.x, o.y, o.z, o.w = (float(v) for v in q)
    return msg


def count_table(topics: Sequence[str]) -> Dict[str, Dict[str, int]]:
    """Return a zeroed ``{topic: {reason: 0}}`` rejection table."""
    return {t: {r: 0 for r in REJECT_REASONS} for t in topics}
