"""Test-only node: decodes every cloud on ``cloud`` and re-encodes it on ``cloud_echo``."""

from __future__ import annotations

from holefill.node import guarded_callback, run_node
from holefill.pointcloud2 import pointcloud2_to_arrays, to_pointcloud2
from holefill.qos import LATCHED_QOS
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2


class Relay(Node):
    def __init__(self) -> None:
        super().__init__("cloud_relay")
        self._out = self.create_publisher(PointCloud2, "cloud_echo", LATCHED_QOS)
        self.create_subscription(PointCloud2, "cloud", self._on_cloud, LATCHED_QOS)

    @guarded_callback
    def _on_cloud(self, msg: PointCloud2) -> None:
        points, fields = pointcloud2_to_arrays(msg, skip_invalid=False)
        self._out.publish(to_pointcloud2(points, frame_id=msg.header.frame_id, fields=fields))
        self.get_logger().info(f"relayed {len(points)} points")


def main() -> int:
    return run_node(Relay)
