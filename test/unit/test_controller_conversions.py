"""The handover_controller message checks: layout, size, finiteness, names, frames, quaternions."""

from __future__ import annotations

import math

import numpy as np
import pytest

pytest.importorskip('std_msgs')

from geometry_msgs.msg import PoseStamped  # noqa: E402
from sensor_msgs.msg import JointState  # noqa: E402
from std_msgs.msg import MultiArrayDimension, String  # noqa: E402

from handover_node import controller_conversions as cc  # noqa: E402
from handover_node import conversions as conv  # noqa: E402


def _reason(fn, *args) -> str:
    """Return the rejection reason of fn(*args) (fails if it does not reject)."""
    with pytest.raises(cc.InputRejected) as info:
        fn(*args)
    return info.value.reason


def test_matrix_checks_layout_size_and_finiteness() -> None:
    """A good n x n message round-trips; bad labels, sizes and NaN are rejected by reason."""
    m = np.arange(9.0).reshape(3, 3)
    msg = conv.set_matrix(conv.make_matrix_msg(3), m)
    np.testing.assert_array_equal(cc.matrix_from_msg(msg, 3, 'x'), m)
    assert _reason(cc.matrix_from_msg, msg, 4, 'x') == 'size'
    bad = conv.set_matrix(conv.make_matrix_msg(3), m)
    bad.layout.dim[0].label = 'rows'
    assert _reason(cc.matrix_from_msg, bad, 3, 'x') == 'layout'
    short = conv.make_matrix_msg(3)
    short.data = [0.0] * 8
    assert _reason(cc.matrix_from_msg, short, 3, 'x') == 'size'
    nan = conv.set_matrix(conv.make_matrix_msg(3), np.where(m == 4, math.nan, m))
    assert _reason(cc.matrix_from_msg, nan, 3, 'x') == 'nonfinite'
    one_dim = conv.make_matrix_msg(3)
    one_dim.layout.dim = [MultiArrayDimension(label='successor', size=9, stride=9)]
    assert _reason(cc.matrix_from_msg, one_dim, 3, 'x') == 'layout'


def test_joint_state_is_read_by_name_in_any_order() -> None:
    """Arm joints are picked by name; missing names and NaN are rejected; finger optional."""
    names = list(reversed(cc.ARM_JOINTS)) + [cc.FINGER_JOINT]
    pos = [7.0, 6.0, 5.0, 4.0, 3.0, 2.0, 1.0, 0.03]
    msg = JointState(name=names, position=pos, velocity=[0.1] * 8)
    q, dq, finger = cc.arm_from_joint_state(msg)
    np.testing.assert_array_equal(q, np.arange(1.0, 8.0))
    np.testing.assert_array_equal(dq, np.full(7, 0.1))
    assert finger == pytest.approx(0.03)
    q, dq, finger = cc.arm_from_joint_state(JointState(name=names[:7], position=pos[:7]))
    assert dq is None and finger is None
    assert _reason(cc.arm_from_joint_state, JointState(name=names[:6], position=pos[:6])) \
        == 'names'
    pos[2] = math.nan
    assert _reason(cc.arm_from_joint_state, JointState(name=names, position=pos)) == 'nonfinite'
    assert _reason(cc.arm_from_joint_state, JointState(name=names, position=pos[:5])) == 'size'


def test_named_velocities_fill_the_transition_entries() -> None:
    """/psm/named velocities land at [to, from]; a missing transition is rejected."""
    states, edges = ['a', 'b', 'c'], [('a', 'b'), ('b', 'c')]
    msg = JointState(name=['a->b', 'b->c', 'a', 'b', 'c'], position=[0.0] * 5,
                     velocity=[0.5, -0.25, 0.0, 0.0, 0.0])
    d = cc.phase_velocities_from_named(msg, states, edges)
    expected = np.zeros((3, 3))
    expected[1, 0], expected[2, 1] = 0.5, -0.25
    np.testing.assert_array_equal(d, expected)
    assert cc.phase_velocities_from_named(JointState(name=['a->b']), states, edges) is None
    missing = JointState(name=['a->b'], position=[0.0], velocity=[1.0])
    assert _reason(cc.phase_velocities_from_named, missing, states, edges) == 'names'


def test_hand_pose_frame_and_finiteness() -> None:
    """Hands must be finite and in the base frame."""
    msg = PoseStamped()
    msg.header.frame_id = 'panda_link0'
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = 0.6, -0.2, 0.4
    np.testing.assert_allclose(cc.hand_from_pose(msg, 'panda_link0', 'h'), [0.6, -0.2, 0.4])
    assert _reason(cc.hand_from_pose, msg, 'world', 'h') == 'frame'
    msg.pose.position.z = math.inf
    assert _reason(cc.hand_from_pose, msg, 'panda_link0', 'h') == 'nonfinite'


def test_graph_parse_and_rejects() -> None:
    """The /psm/graph JSON parses into names and edges; malformed or duplicate states reject."""
    states, edges = cc.parse_graph(conv.graph_msg(['a', 'b'], [('a', 'b')]))
    assert states == ['a', 'b'] and edges == [('a', 'b')]
    assert _reason(cc.parse_graph, String(data='{"states": ["a"]}')) == 'graph'
    assert _reason(cc.parse_graph, String(data='not json')) == 'graph'
    assert _reason(cc.parse_graph, String(data='{"states": ["a", "a"], "transitions": []}')) \
        == 'graph'


def _quat_to_rot(q: np.ndarray) -> np.ndarray:
    """Return the rotation matrix of a unit quaternion (x, y, z, w)."""
    x, y, z, w = q
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def test_rotation_to_quaternion_round_trips_on_random_rotations() -> None:
    """rot_to_quat_xyzw inverts the quaternion formula on seeded random and 180° rotations."""
    rng = np.random.default_rng(3)
    quats = [q / np.linalg.norm(q) for q in rng.normal(size=(200, 4))]
    quats += [np.array([1.0, 0, 0, 0]), np.array([0, 1.0, 0, 0]), np.array([0, 0, 1.0, 0])]
    for q in quats:
        q = q if q[3] >= 0 else -q
        out = cc.rot_to_quat_xyzw(_quat_to_rot(q))
        assert out[3] >= 0 and abs(np.linalg.norm(out) - 1.0) < 1e-12
        np.testing.assert_allclose(_quat_to_rot(out), _quat_to_rot(q), atol=1e-12)
    down = np.diag([1.0, -1.0, -1.0])  # gripper pointing down: 180° about x
    np.testing.assert_allclose(np.abs(cc.rot_to_quat_xyzw(down)), [1.0, 0, 0, 0], atol=1e-12)


def test_offer_cues_from_psm_cues_message():
    msg = JointState(name=['readiness', 'proximity', 'extension_left', 'extension_right'],
                     position=[0.9, 1.0, 0.7, 0.1])
    assert cc.offer_cues_from_msg(msg) == {'readiness': 0.9, 'extension_left': 0.7,
                                           'extension_right': 0.1}
    for bad, reason in ((JointState(name=['readiness'], position=[1.0]), 'names'),
                        (JointState(name=['readiness', 'extension_left', 'extension_right'],
                                    position=[1.0, 0.5]), 'size'),
                        (JointState(name=['readiness', 'extension_left', 'extension_right'],
                                    position=[1.0, math.nan, 0.0]), 'nonfinite')):
        with pytest.raises(cc.InputRejected) as err:
            cc.offer_cues_from_msg(bad)
        assert err.value.reason == reason
