"""Conversions at the sim_bridge boundaries: quaternion order and ROS message <-> arrays.

ROS messages and Pinocchio use quaternions ``(x, y, z, w)``, MuJoCo ``(w, x, y, z)``; convert only
with :func:`quat_xyzw_to_wxyz` / :func:`quat_wxyz_to_xyzw`. The message helpers import their ROS
message packages lazily, so this module (and the physics that uses it) imports without ROS.
"""

from __future__ import annotations

from typing import Any, Sequence

import numpy as np


def _check_quat(q: Any, name: str) -> np.ndarray:
    """Return ``q`` as a float array of shape (..., 4) with finite entries, or raise ValueError."""
    arr = np.array(q, dtype=float)
    if arr.ndim < 1 or arr.shape[-1] != 4:
        raise ValueError(f'{name}: expected shape (..., 4), got {arr.shape}')
    if not np.all(np.isfinite(arr)):
        raise ValueError(f'{name}: expected finite values, got {arr}')
    return arr


def quat_xyzw_to_wxyz(q: Any) -> np.ndarray:
    """Return a quaternion (ROS / Pinocchio order ``x, y, z, w``) in MuJoCo order ``w, x, y, z``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        The quaternion(s) to reorder, finite.

    Returns
    -------
    ndarray, shape (..., 4)
        A new array.

    """
    arr = _check_quat(q, 'q')
    return np.concatenate([arr[..., 3:], arr[..., :3]], axis=-1)


def quat_wxyz_to_xyzw(q: Any) -> np.ndarray:
    """Return a quaternion (MuJoCo order ``w, x, y, z``) in ROS / Pinocchio order ``x, y, z, w``.

    Parameters
    ----------
    q : array_like, shape (..., 4)
        The quaternion(s) to reorder, finite.

    Returns
    -------
    ndarray, shape (..., 4)
        A new array.

    """
    arr = _check_quat(q, 'q')
    return np.concatenate([arr[..., 1:], arr[..., :1]], axis=-1)


def yaw_to_quat_xyzw(yaw: float) -> np.ndarray:
    """Return the quaternion ``(x, y, z, w)`` of a rotation by ``yaw`` (rad) about +z."""
    return np.array([0.0, 0.0, np.sin(yaw / 2.0), np.cos(yaw / 2.0)])


def seconds_to_stamp(t: float) -> Any:
    """Return a ``builtin_interfaces/Time`` for ``t`` seconds (t >= 0)."""
    from builtin_interfaces.msg import Time
    if not np.isfinite(t) or t < 0:
        raise ValueError(f't: expected a finite time >= 0 s, got {t!r}')
    ns = int(round(t * 1e9))
    return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


def stamp_to_seconds(stamp: Any) -> float:
    """Return the time in seconds of a ``builtin_interfaces/Time``."""
    return stamp.sec + stamp.nanosec * 1e-9


def clock_msg(t: float) -> Any:
    """Return a ``rosgraph_msgs/Clock`` for sim time ``t`` (s)."""
    from rosgraph_msgs.msg import Clock
    return Clock(clock=seconds_to_stamp(t))


def pose_to_arrays(pose: Any) -> tuple[np.ndarray, np.ndarray]:
    """Return ``(position (3,), quaternion xyzw (4,))`` of a ``geometry_msgs/Pose``."""
    p, o = pose.position, pose.orientation
    return np.array([p.x, p.y, p.z]), np.array([o.x, o.y, o.z, o.w])


def pose_stamped_msg(pos: Sequence[float], quat_xyzw: Sequence[float], t: float,
                     frame_id: str = 'panda_link0') -> Any:
    """Return a ``geometry_msgs/PoseStamped`` of a position and an ``(x, y, z, w)`` quaternion."""
    from geometry_msgs.msg import PoseStamped
    msg = PoseStamped()
    msg.header.stamp = seconds_to_stamp(t)
    msg.header.frame_id = frame_id
    p, q = np.asarray(pos, float), np.asarray(quat_xyzw, float)
    msg.pose.position.x, msg.pose.position.y, msg.pose.position.z = (float(v) for v in p)
    (msg.pose.orientation.x, msg.pose.orientation.y, msg.pose.orientation.z,
     msg.pose.orientation.w) = (float(v) for v in q)
    return msg


def joint_state_msg(names: Sequence[str], position: Sequence[float], velocity: Sequence[float],
                    effort: Sequence[float], t: float) -> Any:
    """Return a ``sensor_msgs/JointState`` stamped with sim time ``t``."""
    from sensor_msgs.msg import JointState
    msg = JointState()
    msg.header.stamp = seconds_to_stamp(t)
    msg.name = list(names)
    msg.position = [float(v) for v in position]
    msg.velocity = [float(v) for v in velocity]
    msg.effort = [float(v) for v in effort]
    return msg


def joint_state_to_arrays(msg: Any, names: Sequence[str]) -> np.ndarray:
    """Return the positions of ``names`` (in that order) from a ``sensor_msgs/JointState``.

    Raises
    ------
    ValueError
        If a name is missing from the message.

    """
    index = {n: i for i, n in enumerate(msg.name)}
    missing = [n for n in names if n not in index]
    if missing:
        raise ValueError(f'msg: joint state lacks joints {missing}')
    return np.array([msg.position[index[n]] for n in names], dtype=float)
