"""QoS profiles every holefill node uses, so publishers and subscribers always match.

Clouds are RELIABLE: best effort drops every large (1M point) message on this middleware.
Stage results are latched (transient local) so a late subscriber still gets the last one.
"""

from __future__ import annotations

from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

__all__ = ["CLOUD_QOS", "LATCHED_QOS", "STATE_QOS", "STREAM_QOS"]

#: Large point clouds between stages: reliable, only the newest kept.
CLOUD_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=2,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: Stage results (clouds, holes, clusters, tours, trajectories): reliable and latched.
LATCHED_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=1,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)

#: Sensor streams that must lose nothing (LiDAR scans, odometry): reliable, deep queue.
STREAM_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=200,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.VOLATILE,
)

#: Low-rate status (vehicle state): reliable, latched, a few kept.
STATE_QOS = QoSProfile(
    history=HistoryPolicy.KEEP_LAST,
    depth=10,
    reliability=ReliabilityPolicy.RELIABLE,
    durability=DurabilityPolicy.TRANSIENT_LOCAL,
)
