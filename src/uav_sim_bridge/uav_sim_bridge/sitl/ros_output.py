"""Thin rclpy adapter: SITL ground truth, LiDAR scans and the sim clock as ROS 2 topics.

``uav/lidar/points`` (PointCloud2 in frame ``lidar``: x, y, z float32, intensity float32,
ring uint16; stamp = sim time of the scan), ``uav/ground_truth/odometry`` (nav_msgs/Odometry,
``map`` ENU, child ``base_link`` FLU; one at every scan stamp too), both on STREAM_QOS, and
``/clock`` (rosgraph_msgs/Clock) so nodes may run with ``use_sim_time``.
"""

from __future__ import annotations

import threading
from collections.abc import Sequence
from types import TracebackType

from holefill.pointcloud2 import to_pointcloud2
from holefill.qos import STREAM_QOS
from holefill.stamps import to_time_msg

from uav_sim_bridge.sitl.lidar import LidarScan
from uav_sim_bridge.sitl.simulator import GroundTruth

__all__ = ["LIDAR_FRAME", "RosOutput"]

LIDAR_FRAME = "lidar"
BODY_FRAME = "base_link"
MAP_FRAME = "map"


class RosOutput:
    """Publishes what the SITL produces; a context manager owning its rclpy context and node."""

    def __init__(self, args: Sequence[str] | None = None, node_name: str = "uav_sitl") -> None:
        self._args = list(args) if args is not None else None
        self._node_name = node_name
        # one lock per publisher: the sim thread never waits for a scan being published
        self._lock = threading.Lock()
        self._scan_lock = threading.Lock()
        self.published_scans = 0
        self.published_odometry = 0

    def __enter__(self) -> RosOutput:
        import rclpy
        from nav_msgs.msg import Odometry
        from rclpy.context import Context
        from rosgraph_msgs.msg import Clock
        from sensor_msgs.msg import PointCloud2

        self._odometry_type = Odometry
        self._clock_type = Clock
        self.context = Context()
        rclpy.init(args=self._args, context=self.context)
        self.node = rclpy.create_node(self._node_name, context=self.context)
        self._points = self.node.create_publisher(PointCloud2, "uav/lidar/points", STREAM_QOS)
        self._odometry = self.node.create_publisher(Odometry, "uav/ground_truth/odometry", STREAM_QOS)
        self._clock = self.node.create_publisher(Clock, "/clock", 10)
        self._last_clock_ns = -1
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        with self._lock, self._scan_lock:
            self.node.destroy_node()
            self.context.try_shutdown()

    def clock(self, stamp_ns: int) -> None:
        """Publish /clock at most every 10 ms of sim time."""
        if stamp_ns - self._last_clock_ns < 10_000_000:
            return
        self._last_clock_ns = stamp_ns
        msg = self._clock_type()
        msg.clock = to_time_msg(stamp_ns)
        with self._lock:
            self._clock.publish(msg)

    def odometry(self, truth: GroundTruth) -> None:
        """Ground-truth odometry, map ENU, body FLU twist."""
        msg = self._odometry_type()
        msg.header.stamp = to_time_msg(truth.stamp_ns)
        msg.header.frame_id = MAP_FRAME
        msg.child_frame_id = BODY_FRAME
        p, q = truth.position_map_m, truth.quaternion_map
        pose = msg.pose.pose
        pose.position.x, pose.position.y, pose.position.z = p
        pose.orientation.w, pose.orientation.x, pose.orientation.y, pose.orientation.z = q
        # twist in the child frame (REP-105): rotate the map velocity into the body
        w, x, y, z = q
        vx, vy, vz = truth.velocity_map_mps
        r00, r01, r02 = 1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)
        r10, r11, r12 = 2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)
        r20, r21, r22 = 2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)
        lin = msg.twist.twist.linear
        lin.x = r00 * vx + r10 * vy + r20 * vz
        lin.y = r01 * vx + r11 * vy + r21 * vz
        lin.z = r02 * vx + r12 * vy + r22 * vz
        ang = msg.twist.twist.angular
        ang.x, ang.y, ang.z = truth.angular_velocity_flu_radps
        with self._lock:
            self._odometry.publish(msg)
            self.published_odometry += 1

    def scan(self, scan: LidarScan, truth: GroundTruth) -> None:
        """One scan as PointCloud2 in the sensor frame, stamped with the scan's sim time."""
        msg = to_pointcloud2(scan.points_sensor_m, frame_id=LIDAR_FRAME, stamp_ns=scan.stamp_ns,
                             fields={"intensity": scan.intensity, "ring": scan.ring})
        with self._scan_lock:
            self._points.publish(msg)
            self.published_scans += 1
