"""ROS message <-> numpy helpers of psm_node (the only module besides psm_node.py using msgs)."""

from __future__ import annotations

import array
import json
import struct
import time
from typing import Dict, Mapping, Optional, Sequence, Tuple

from builtin_interfaces.msg import Time
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from geometry_msgs.msg import PoseStamped
import numpy as np
from rclpy.clock import Clock, ClockType
from rclpy.serialization import deserialize_message, serialize_message
from sensor_msgs.msg import JointState
from std_msgs.msg import Float64MultiArray, MultiArrayDimension, String

__all__ = [
    'stamp_to_sec', 'clock_now_ns', 'pose_to_tuple', 'make_matrix_msg', 'set_matrix',
    'matrix_from_msg', 'make_joint_state', 'set_joint_state', 'graph_msg', 'graph_from_msg',
    'diagnostics_msg', 'MATRIX_DIMS', 'SerializedMessage', 'SerializedString', 'TickMessages',
    'RELEASE_REFUSED_TOPIC',
]

#: std_msgs/Bool, latched, from handover_controller to psm_node: true while the release
#: interlock holds the gripper closed (published on change)
RELEASE_REFUSED_TOPIC = '/handover/release_refused'

#: Layout labels of the n x n outputs: row = successor j, column = predecessor i (T[j, i]).
MATRIX_DIMS = ('successor', 'predecessor')


def stamp_to_sec(stamp: Time) -> float:
    """Return a builtin_interfaces/Time as float seconds."""
    return float(stamp.sec) + 1e-9 * float(stamp.nanosec)


def clock_now_ns(clock: Clock) -> int:
    """Return ``clock.now().nanoseconds``, cheaply for a ROS clock that ``/clock`` does not drive.

    Such a clock reads the system clock (``CLOCK_REALTIME``, as ``time.time_ns()`` does), so
    this reads it directly instead of building an rclpy ``Time`` (several µs a call).
    """
    if clock.clock_type == ClockType.ROS_TIME and not clock.ros_time_is_active:
        return time.time_ns()
    return clock.now().nanoseconds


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


class SerializedMessage:
    """A message of fixed layout kept serialized (CDR), for publishing numbers at a high rate.

    rclpy's ``Publisher.publish`` also takes the serialized bytes of a message; then it copies
    them to the middleware without converting a Python message into a C one and serializing
    it, which costs most of a small message's publication. With fixed string contents and
    sequence lengths, the float64 sequences and the header stamp of a message sit at fixed byte
    offsets of its serialization: ``arrays[field]`` are writable float64 views of them, and
    :meth:`payload` returns the bytes to publish, the same message as one filled field by field
    (padding bytes aside, which CDR leaves undefined).

    Parameters
    ----------
    msg : ROS message
        The template: names, layout, lengths and initial values (e.g. from
        :func:`make_joint_state` or :func:`make_matrix_msg`).
    fields : sequence of str
        Top-level float64 sequence fields to expose (``'data'``, ``'position'``, ...).
    stamped : bool
        Expose ``header.stamp`` through :meth:`set_stamp`.

    Raises
    ------
    ValueError
        If the serialization is not little-endian CDR or a field cannot be located uniquely
        (the construction checks itself by a round trip through ``deserialize_message``).

    """

    def __init__(self, msg, fields: Sequence[str], stamped: bool = False) -> None:
        """Serialize the template, locate the fields and check the result by a round trip."""
        self.msg_type = type(msg)
        self.fields = tuple(fields)
        self.stamped = bool(stamped)
        probe = deserialize_message(serialize_message(msg), self.msg_type)
        probes = {}
        for k, name in enumerate(self.fields):
            size = len(getattr(msg, name))
            values = array.array('d', (1.0e6 * (k + 1) + j + 0.0123456789 for j in range(size)))
            setattr(probe, name, values)
            probes[name] = values
        if stamped:
            probe.header.stamp.sec = 0x3A5C7E19
            probe.header.stamp.nanosec = 876543219
        raw = serialize_message(probe)
        self.buf = bytearray(serialize_message(msg))
        if raw[:2] != b'\x00\x01' or len(raw) != len(self.buf):
            raise ValueError(f'{self.msg_type.__name__}: expected a little-endian CDR '
                             f'serialization of fixed size, got header {bytes(raw[:4])!r}')
        self.arrays: Dict[str, np.ndarray] = {}
        for name, values in probes.items():
            offset = _unique_offset(raw, values.tobytes(), name) if len(values) else 4
            self.arrays[name] = np.frombuffer(self.buf, dtype='<f8', count=len(values),
                                              offset=offset)
        self._stamp_offset: Optional[int] = None
        if stamped:
            self._stamp_offset = _unique_offset(raw, struct.pack('<iI', 0x3A5C7E19, 876543219),
                                                'header.stamp')
        self._check(probe, probes)

    def _check(self, probe, probes: Mapping[str, array.array]) -> None:
        """Write the probe values into the buffer and compare its deserialization with them."""
        keep = bytes(self.buf)
        for name, values in probes.items():
            self.arrays[name][:] = values
        if self.stamped:
            self.set_stamp(probe.header.stamp.sec, probe.header.stamp.nanosec)
        back = deserialize_message(self.payload(), self.msg_type)
        self.buf[:] = keep
        if back != probe:
            raise ValueError(f'{self.msg_type.__name__}: the located fields do not round-trip')

    def set_stamp(self, sec: int, nanosec: int) -> None:
        """Write ``header.stamp`` (requires ``stamped=True``)."""
        struct.pack_into('<iI', self.buf, self._stamp_offset, sec, nanosec)

    def payload(self) -> bytes:
        """Return the serialized message to pass to ``Publisher.publish``."""
        return bytes(self.buf)

    def to_msg(self):
        """Return the current contents as a message object."""
        return deserialize_message(self.payload(), self.msg_type)


def _unique_offset(raw: bytes, pattern: bytes, name: str) -> int:
    """Return the only offset of ``pattern`` in ``raw``; ValueError if absent or repeated."""
    offset = raw.find(pattern)
    if offset < 0 or raw.find(pattern, offset + 1) >= 0:
        raise ValueError(f'{name}: cannot locate the field in the serialized message')
    return offset


class SerializedString:
    """A std_msgs/String kept serialized; it is serialized again only when the text changes."""

    def __init__(self) -> None:
        """Start with the empty text."""
        self.text: Optional[str] = None
        self._payload = b''

    def payload(self, text: str) -> bytes:
        """Return the serialized ``String(data=text)``."""
        if text != self.text:
            self._payload = serialize_message(String(data=text))
            self.text = text
        return self._payload


class TickMessages:
    """psm_node's five per-tick messages, kept serialized and filled from a tick's outputs.

    ``/psm/activations`` and ``/psm/phases`` (n x n, :func:`make_matrix_msg`), ``/psm/named``
    (edges then states: position = Φ, velocity = dΦ/dt, effort = Λ), ``/psm/cues`` and
    ``/psm/state``: the same messages as filling fresh ones with :func:`set_matrix` and
    :func:`set_joint_state` (the matrix entries off the edges and the diagonal, and the
    states' phases and phase velocities, stay 0 in the template and are never written).

    Parameters
    ----------
    states : sequence of str
        State names (matrix index order).
    transitions : sequence of (str, str)
        Edges (from, to) in edge order.
    cue_names : sequence of str
        Names of ``/psm/cues``.

    """

    def __init__(self, states: Sequence[str], transitions: Sequence[Tuple[str, str]],
                 cue_names: Sequence[str]) -> None:
        """Build the templates."""
        states = list(states)
        n = len(states)
        index = {s: k for k, s in enumerate(states)}
        self.n_edges = len(transitions)
        self.cells = np.array([index[b] * n + index[a] for a, b in transitions], dtype=np.intp)
        self.act = SerializedMessage(make_matrix_msg(n), ('data',))
        self.phase = SerializedMessage(make_matrix_msg(n), ('data',))
        self.named = SerializedMessage(
            make_joint_state([f'{a}->{b}' for a, b in transitions] + states),
            ('position', 'velocity', 'effort'), stamped=True)
        self.cues = SerializedMessage(make_joint_state(cue_names), ('position',), stamped=True)
        self.state = SerializedString()
        self._act = self.act.arrays['data']
        self._diag = self._act[::n + 1]
        self._phase = self.phase.arrays['data']
        ne = self.n_edges
        named = self.named.arrays
        self._phi = named['position'][:ne]
        self._dphi = named['velocity'][:ne]
        self._lam = named['effort'][:ne]
        self._st = named['effort'][ne:]
        self._cue_values = self.cues.arrays['position']

    def fill(self, edge_activations: np.ndarray, edge_phases: np.ndarray,
             edge_phase_velocities: np.ndarray, state_activations: np.ndarray,
             cues: np.ndarray, stamp_ns: int) -> None:
        """Write one tick's values and stamp (integer nanoseconds) into the messages."""
        self._act[self.cells] = edge_activations
        self._diag[:] = state_activations
        self._phase[self.cells] = edge_phases
        self._phi[:] = edge_phases
        self._dphi[:] = edge_phase_velocities
        self._lam[:] = edge_activations
        self._st[:] = state_activations
        self._cue_values[:] = cues
        sec, nanosec = divmod(stamp_ns, 1_000_000_000)
        self.named.set_stamp(sec, nanosec)
        self.cues.set_stamp(sec, nanosec)
