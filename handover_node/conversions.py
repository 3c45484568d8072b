"""ROS message <-> numpy helpers of psm_node (the only module besides psm_node.py using msgs)."""

from __future__ import annotations

import array
import json
from typing import Dict, Mapping, Sequence, Tuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
import numpy as np
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

__all__ = [
    'stamp_to_sec', 'pose_to_tuple', 'make_matrix_msg', 'set_matrix', 'matrix_from_msg',
    'make_joint_state', 'set_joint_state', 'graph_msg', 'graph_from_msg', 'diagnostics_msg',
    'MATRIX_DIMS',
]

#: Layout labels of the n x n outputs: row = successor j, column = predecessor i (T[j, i]).
MATRIX_DIMS = ('successor', 'predecessor')


def stamp_to_sec(stamp: Time) -> float:
    """Return a builtin_interfaces/Time as float seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def pose_to_tuple(msg: PoseStamped) -> Tuple[Tuple[float, float, float],
                                             Tuple[float, float, float, float], float, str]:
    """Return ``(position, quaternion xyzw, header stamp (s), frame_id)`` of a PoseStamped."""
    p = msg.pose.position
    q = msg.pose.orientation
    return ((p.x, p.y, p.z), (q.x, q.y, q.z, q.w), stamp_to_sec(msg.header.stamp),
            msg.header.frame_id)


def make_matrix_msg(n: int) -> Float64MultiArray:
    """Return an n x n Float64MultiArray with the layout dims 'successor' x 'predecessor'."""
    msg = Float64MultiArray()
    msg.layout.dim = [MultiArrayDimension(label=MATRIX_DIMS[0], size=n, stride=n * n),
                      MultiArrayDimension(label=MATRIX_DIMS[1], size=n, stride=n)]
    msg.layout.data_offset = 0
    msg.data = array.array('d', bytes(8 * n * n))
    return msg


def set_matrix(msg: Float64MultiArray, values: np.ndarray) -> Float64MultiArray:
    """Fill ``msg.data`` with a row-major (n, n) matrix (fast path through array.array)."""
    msg.data = array.array('d', np.ascontiguousarray(values, dtype=np.float64).tobytes())
    return msg


def matrix_from_msg(msg: Float64MultiArray) -> np.ndarray:
    """Return the (rows, cols) matrix of a 2-D Float64MultiArray; ValueError if malformed."""
    dims = msg.layout.dim
    if len(dims) != 2:
        raise ValueError(f'msg.layout.dim: expected 2 dimensions, got {len(dims)}')
    rows, cols = int(dims[0].size), int(dims[1].size)
    data = np.asarray(msg.data, dtype=float)
    off = int(msg.layout.data_offset)
    if data.size < off + rows * cols:
        raise ValueError(f'msg.data: expected {rows}x{cols} values, got {data.size - off}')
    return data[off:off + rows * cols].reshape(rows, cols)


def make_joint_state(names: Sequence[str], frame_id: str = '') -> JointState:
    """Return a JointState with the given names and zero position/velocity/effort."""
    msg = JointState()
    msg.header.frame_id = frame_id
    msg.name = list(names)
    zeros = array.array('d', bytes(8 * len(names)))
    msg.position = zeros
    msg.velocity = array.array('d', zeros)
    msg.effort = array.array('d', zeros)
    return msg


def set_joint_state(msg: JointState, stamp: Time, position: np.ndarray,
                    velocity: np.ndarray = None, effort: np.ndarray = None) -> JointState:
    """Fill the stamp and the value arrays of a JointState made by :func:`make_joint_state`."""
    msg.header.stamp = stamp
    msg.position = array.array('d', np.asarray(position, dtype=np.float64).tobytes())
    if velocity is not None:
        msg.velocity = array.array('d', np.asarray(velocity, dtype=np.float64).tobytes())
    if effort is not None:
        msg.effort = array.array('d', np.asarray(effort, dtype=np.float64).tobytes())
    return msg


def graph_msg(states: Sequence[str], transitions: Sequence[Tuple[str, str]]) -> String:
    """Return the /psm/graph JSON ``{"states": [...], "transitions": [[from, to], ...]}``."""
    return String(data=json.dumps({'states': list(states),
                                   'transitions': [list(t) for t in transitions]}))


def graph_from_msg(msg: String) -> Dict[str, list]:
    """Parse a /psm/graph message; ValueError if it is not the expected JSON."""
    data = json.loads(msg.data)
    if not isinstance(data, dict) or 'states' not in data or 'transitions' not in data:
        raise ValueError('msg.data: expected JSON with "states" and "transitions"')
    return data


def diagnostics_msg(stamp: Time, name: str, hardware_id: str, level: int, message: str,
                    values: Mapping[str, object]) -> DiagnosticArray:
    """Return a DiagnosticArray with one status whose key/values are ``str(value)``."""
    status = DiagnosticStatus(level=bytes([level]), name=name, message=message,
                              hardware_id=hardware_id)
    status.values = [KeyValue(key=str(k), value=str(v)) for k, v in values.items()]
    out = DiagnosticArray()
    out.header.stamp = stamp
    out.status = [status]
    return out
