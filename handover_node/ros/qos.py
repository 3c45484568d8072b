"""rclpy QoS profiles of the streams :mod:`handover_node.interfaces` describes."""

from rclpy.qos import (QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile,
                       QoSReliabilityPolicy)

from handover_node import interfaces

__all__ = ['profile', 'SENSOR_QOS', 'RELIABLE_QOS', 'CONTROL_QOS', 'LATCHED_QOS', 'EVENTS_QOS',
           'TF_QOS']


def profile(spec: interfaces.QosSpec) -> QoSProfile:
    """Return the rclpy profile of a :class:`~handover_node.interfaces.QosSpec` (keep last)."""
    return QoSProfile(
        history=QoSHistoryPolicy.KEEP_LAST, depth=spec.depth,
        reliability=(QoSReliabilityPolicy.RELIABLE if spec.reliable
                     else QoSReliabilityPolicy.BEST_EFFORT),
        durability=(QoSDurabilityPolicy.TRANSIENT_LOCAL if spec.latched
                    else QoSDurabilityPolicy.VOLATILE))


SENSOR_QOS = profile(interfaces.SENSOR_QOS)
RELIABLE_QOS = profile(interfaces.RELIABLE_QOS)
CONTROL_QOS = profile(interfaces.CONTROL_QOS)
LATCHED_QOS = profile(interfaces.LATCHED_QOS)
EVENTS_QOS = profile(interfaces.EVENTS_QOS)
TF_QOS = profile(interfaces.TF_QOS)
