"""``cloud_publisher`` node: publishes a cloud file on ``cloud`` (latched, reliable).

It re-reads and republishes when its ``cloud_file`` parameter changes, which is how the
closed loop hands the merged cloud back to the detector and planner.
"""

from __future__ import annotations

from collections.abc import Sequence

from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2

from holefill.cloud_io import read_cloud
from holefill.errors import HolefillError
from holefill.node import run_node
from holefill.pointcloud2 import to_pointcloud2
from holefill.qos import LATCHED_QOS

__all__ = ["CloudPublisher", "main"]


class CloudPublisher(Node):
    """Reads ``cloud_file`` and publishes it in ``frame_id`` on the ``cloud`` topic."""

    def __init__(self) -> None:
        super().__init__("cloud_publisher")
        self.declare_parameter("cloud_file", "")
        self.declare_parameter("frame_id", "map")
        self._publisher = self.create_publisher(PointCloud2, "cloud", LATCHED_QOS)
        self.add_on_set_parameters_callback(self._on_parameters)
        path = self.get_parameter("cloud_file").value
        if path:
            self._publish(str(path))
        else:
            self.get_logger().warning("parameter cloud_file is empty: nothing published yet")

    def _publish(self, path: str) -> bool:
        try:
            cloud = read_cloud(path)
        except HolefillError as exc:
            self.get_logger().error(str(exc))
            return False
        frame_id = str(self.get_parameter("frame_id").value)
        stamp_ns = self.get_clock().now().nanoseconds
        self._publisher.publish(to_pointcloud2(cloud.points_m, frame_id=frame_id, stamp_ns=stamp_ns))
        self.get_logger().info(f"published {len(cloud)} points from {path} on cloud")
        return True

    def _on_parameters(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == "cloud_file" and parameter.value:
                if not self._publish(str(parameter.value)):
                    return SetParametersResult(successful=False, reason=f"cannot read {parameter.value}")
        return SetParametersResult(successful=True)


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``cloud_publisher``."""
    return run_node(CloudPublisher, args)
