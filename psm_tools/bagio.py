"""Shared rosbag2 helpers (rosbags, typestore ``Stores.ROS2_JAZZY``): read, write, compare, QoS.

Used by ``psm-bag-play``, ``psm-bag-record``, the tests and the plots.  rclpy is imported only by
the QoS converters and `ros_message_class`.
"""

from __future__ import annotations

import dataclasses
import functools
import importlib
import math
import pathlib
from typing import Any, Iterable, Iterator, Optional, Sequence

import numpy as np
import yaml
from rosbags.interfaces import (Qos, QosDurability, QosHistory, QosLiveliness, QosReliability,
                                QosTime)
from rosbags.rosbag2 import Reader, StoragePlugin, Writer
from rosbags.typesys import get_typestore, Stores

__all__ = [
    'typestore', 'read_messages', 'read_recorded', 'read_raw', 'bag_info', 'write_bag',
    'to_builtin', 'messages_equal', 'ros_message_class', 'bag_qos_to_rclpy', 'rclpy_qos_to_bag',
    'stamp_ns', 'BAG_VERSION',
]

BAG_VERSION = Writer.VERSION_LATEST  # 9: the metadata version rosbag2 Jazzy writes and reads
_INFINITE_SEC = 2147483647
_INFINITE_NSEC = 4294967295


@functools.lru_cache(maxsize=1)
def typestore():
    """Return the (cached) rosbags typestore of ROS 2 Jazzy."""
    return get_typestore(Stores.ROS2_JAZZY)


def _check_bag(bag_dir: str | pathlib.Path) -> pathlib.Path:
    """Return bag_dir as a path if it looks like a rosbag2 directory, else raise ValueError."""
    path = pathlib.Path(bag_dir)
    if not (path / 'metadata.yaml').is_file():
        raise ValueError(f'bag_dir: {str(path)!r} is not a rosbag2 bag (no metadata.yaml)')
    return path


def read_raw(bag_dir: str | pathlib.Path, topics: Optional[Sequence[str]] = None
             ) -> Iterator[tuple[Any, int, bytes]]:
    """Yield ``(connection, t_ns, cdr_bytes)`` in bag-time order.

    Parameters
    ----------
    bag_dir : path
        The bag directory (MCAP or sqlite3).
    topics : sequence of str, optional
        Only these topics (all if None).

    """
    with Reader(_check_bag(bag_dir)) as reader:
        conns = [c for c in reader.connections if topics is None or c.topic in topics]
        for conn, t_ns, raw in reader.messages(connections=conns):
            yield conn, t_ns, bytes(raw)


def read_messages(bag_dir: str | pathlib.Path, topics: Optional[Sequence[str]] = None
                  ) -> list[tuple[str, int, Any]]:
    """Return ``[(topic, t_ns, msg)]`` with deserialised (rosbags) messages, in time order."""
    store = typestore()
    return [(conn.topic, t_ns, store.deserialize_cdr(raw, conn.msgtype))
            for conn, t_ns, raw in read_raw(bag_dir, topics)]


def read_recorded(bag_dir: str | pathlib.Path, topics: Optional[Sequence[str]] = None
                  ) -> list[tuple[str, int, Any]]:
    """Return ``[(topic, t_ns, msg)]`` of an MCAP bag in the order its messages were written.

    That is the order the recorder received them. Time order interleaves two streams when the
    recorder's clock went back (a restarted simulator starts its clock again); this order keeps
    them apart.
    """
    from mcap.reader import make_reader
    store = typestore()
    out = []
    for path in sorted(_check_bag(bag_dir).glob('*.mcap')):
        with open(path, 'rb') as f:
            for schema, channel, message in make_reader(f).iter_messages(
                    topics=topics, log_time_order=False):
                out.append((channel.topic, message.log_time,
                            store.deserialize_cdr(message.data, schema.name)))
    return out


def bag_info(bag_dir: str | pathlib.Path) -> dict[str, Any]:
    """Summarise a bag.

    Returns
    -------
    dict
        ``start_ns``, ``end_ns``, ``duration_s``, ``message_count``, ``storage``, ``version``,
        ``topics``: ``{topic: {'type': str, 'count': int, 'qos': list[Qos]}}``.

    """
    path = _check_bag(bag_dir)
    with Reader(path) as reader:
        topics = {}
        for conn in reader.connections:
            entry = topics.setdefault(conn.topic, {'type': conn.msgtype, 'count': 0, 'qos': []})
            entry['count'] += conn.msgcount
            entry['qos'].extend(getattr(conn.ext, 'offered_qos_profiles', []) or [])
        count = reader.message_count
        return {
            'start_ns': reader.start_time if count else 0,
            'end_ns': reader.end_time if count else 0,
            'duration_s': reader.duration * 1e-9 if count else 0.0,
            'message_count': count,
            'storage': _metadata(path).get('storage_identifier'),
            'version': _metadata(path).get('version'),
            'topics': topics,
        }


def _metadata(path: pathlib.Path) -> dict[str, Any]:
    """Return the ``rosbag2_bagfile_information`` mapping of a bag's metadata.yaml."""
    data = yaml.safe_load((path / 'metadata.yaml').read_text()) or {}
    return data.get('rosbag2_bagfile_information', {}) or {}


def write_bag(bag_dir: str | pathlib.Path, items: Iterable[tuple[str, str, int, Any]],
              qos: Optional[dict[str, Sequence[Qos]]] = None, storage: str = 'mcap') -> None:
    """Write deserialised messages into a new bag (fixtures, synthetic data).

    Parameters
    ----------
    bag_dir : path
        Bag directory to create (must not exist).
    items : iterable of (topic, msgtype, t_ns, msg)
        ``msgtype`` like ``'geometry_msgs/msg/PoseStamped'``, ``msg`` a rosbags message.
    qos : dict, optional
        Offered QoS profiles per topic, stored in the metadata.
    storage : str
        ``'mcap'`` or ``'sqlite3'``.

    """
    plugins = {'mcap': StoragePlugin.MCAP, 'sqlite3': StoragePlugin.SQLITE3}
    if storage not in plugins:
        raise ValueError(f'storage: expected one of {list(plugins)}, got {storage!r}')
    store = typestore()
    writer = Writer(pathlib.Path(bag_dir), version=BAG_VERSION, storage_plugin=plugins[storage])
    writer.open()
    try:
        conns = {}
        for topic, msgtype, t_ns, msg in items:
            if topic not in conns:
                conns[topic] = writer.add_connection(
                    topic, msgtype, typestore=store,
                    offered_qos_profiles=list((qos or {}).get(topic, ())))
            writer.write(conns[topic], int(t_ns), store.serialize_cdr(msg, msgtype))
    finally:
        writer.close()


def to_builtin(value: Any) -> Any:
    """Convert a rosbags or rclpy message recursively into dicts, lists and Python scalars."""
    if dataclasses.is_dataclass(value) and not isinstance(value, type):
        return {f.name: to_builtin(getattr(value, f.name)) for f in dataclasses.fields(value)
                if f.name != '__msgtype__'}
    if hasattr(value, 'get_fields_and_field_types'):  # rclpy message
        return {name: to_builtin(getattr(value, name))
                for name in value.get_fields_and_field_types()}
    if isinstance(value, np.ndarray):
        return [to_builtin(v) for v in value.tolist()]
    if isinstance(value, (list, tuple)) or type(value).__name__ == 'array':
        return [to_builtin(v) for v in value]
    if isinstance(value, np.generic):
        return value.item()
    return value


def messages_equal(a: Any, b: Any, rel: float = 0.0) -> bool:
    """Return True if two messages have the same fields and values (floats within rel)."""
    return _equal(to_builtin(a), to_builtin(b), rel)


def _equal(a: Any, b: Any, rel: float) -> bool:
    """Compare builtin trees; NaN equals NaN."""
    if isinstance(a, dict) and isinstance(b, dict):
        return a.keys() == b.keys() and all(_equal(a[k], b[k], rel) for k in a)
    if isinstance(a, list) and isinstance(b, list):
        return len(a) == len(b) and all(_equal(x, y, rel) for x, y in zip(a, b))
    if isinstance(a, float) or isinstance(b, float):
        if not isinstance(a, (int, float)) or not isinstance(b, (int, float)):
            return False
        if math.isnan(a) and math.isnan(b):
            return True
        return a == b or math.isclose(a, b, rel_tol=rel, abs_tol=0.0)
    return a == b


def stamp_ns(msg: Any) -> int:
    """Return ``msg.header.stamp`` in nanoseconds."""
    stamp = msg.header.stamp
    return int(stamp.sec) * 1_000_000_000 + int(stamp.nanosec)


def ros_message_class(msgtype: str) -> type:
    """Return the rclpy message class of a type name like ``'std_msgs/msg/String'``.

    Raises
    ------
    ValueError
        If the name is malformed or the class cannot be imported.

    """
    parts = msgtype.split('/')
    if len(parts) == 2:
        parts = [parts[0], 'msg', parts[1]]
    if len(parts) != 3 or not all(parts):
        raise ValueError(f'msgtype: expected <package>/msg/<Type>, got {msgtype!r}')
    pkg, kind, name = parts
    try:
        return getattr(importlib.import_module(f'{pkg}.{kind}'), name)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f'msgtype: cannot import {msgtype!r}: {exc}') from exc


def _duration_to_bag(duration: Any) -> QosTime:
    """Convert an rclpy Duration into a rosbags QosTime (huge = infinite)."""
    ns = int(duration.nanoseconds)
    if ns <= 0 or ns >= _INFINITE_SEC * 1_000_000_000:
        return QosTime(_INFINITE_SEC, _INFINITE_NSEC) if ns > 0 else QosTime(0, 0)
    return QosTime(ns // 1_000_000_000, ns % 1_000_000_000)


def rclpy_qos_to_bag(profile: Any) -> Qos:
    """Convert an rclpy QoSProfile into the rosbags Qos stored in ``offered_qos_profiles``."""
    return Qos(
        QosHistory(int(profile.history)), int(profile.depth),
        QosReliability(int(profile.reliability)), QosDurability(int(profile.durability)),
        _duration_to_bag(profile.deadline), _duration_to_bag(profile.lifespan),
        QosLiveliness(int(profile.liveliness)),
        _duration_to_bag(profile.liveliness_lease_duration),
        bool(profile.avoid_ros_namespace_conventions))


def bag_qos_to_rclpy(qos: Optional[Qos], default_depth: int = 10) -> Any:
    """Return an rclpy QoSProfile for republishing what a bag recorded with the offered QoS qos.

    Reliability and durability are kept when known (else reliable, volatile); history is keep
    last with the recorded depth (at least default_depth). Deadlines and lifespans are dropped.
    """
    from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
    reliability = ReliabilityPolicy.RELIABLE
    durability = DurabilityPolicy.VOLATILE
    depth = default_depth
    if qos is not None:
        if qos.reliability == QosReliability.BEST_EFFORT:
            reliability = ReliabilityPolicy.BEST_EFFORT
        if qos.durability == QosDurability.TRANSIENT_LOCAL:
            durability = DurabilityPolicy.TRANSIENT_LOCAL
        depth = max(default_depth, int(qos.depth))
    return QoSProfile(history=HistoryPolicy.KEEP_LAST, depth=depth, reliability=reliability,
                      durability=durability)
