"""QoS profiles of the psm_node topics (``docs/interfaces.md``: the topics table)."""

from rclpy.qos import (QoSDurabilityPolicy, QoSHistoryPolicy, QoSProfile,
                       QoSReliabilityPolicy)

__all__ = ['SENSOR_QOS', 'RELIABLE_QOS', 'LATCHED_QOS']

#: Perception streams (``/human/*``): best effort, keep last 10.
SENSOR_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=10,
                        reliability=QoSReliabilityPolicy.BEST_EFFORT,
                        durability=QoSDurabilityPolicy.VOLATILE)

#: Outputs, ``/robot/tcp_pose``, ``/diagnostics``: reliable, keep last 10.
RELIABLE_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=10,
                          reliability=QoSReliabilityPolicy.RELIABLE,
                          durability=QoSDurabilityPolicy.VOLATILE)

#: Static structure (``/psm/graph``): reliable, transient local, depth 1.
LATCHED_QOS = QoSProfile(history=QoSHistoryPolicy.KEEP_LAST, depth=1,
                         reliability=QoSReliabilityPolicy.RELIABLE,
                         durability=QoSDurabilityPolicy.TRANSIENT_LOCAL)
