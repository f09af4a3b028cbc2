"""``hole_detector_node``: cloud in (topic ``cloud`` or parameter ``cloud_file``), hole loops out.

Publishes ``holes/boundaries`` (PointCloud2 x, y, z, hole_id, order; latched) and
``holes/markers`` (MarkerArray of closed line strips). Every new cloud is detected again, which
is how the closed loop re-detects the merged cloud. Bad clouds are logged, never fatal.
"""

from __future__ import annotations

import colorsys
import warnings
from collections.abc import Sequence

import numpy as np
from geometry_msgs.msg import Point
from holefill.cloud_io import read_cloud
from holefill.errors import HolefillError
from holefill.node import guarded_callback, run_node
from holefill.params import declare_config
from holefill.pointcloud2 import pointcloud2_to_arrays, to_pointcloud2
from holefill.qos import LATCHED_QOS
from holefill.stamps import from_time_msg
from rcl_interfaces.msg import SetParametersResult
from rclpy.node import Node
from rclpy.parameter import Parameter
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import ColorRGBA
from visualization_msgs.msg import Marker, MarkerArray

from hole_detector.config import DetectorConfig
from hole_detector.pipeline import HoleSet, detect_holes

__all__ = ["HoleDetectorNode", "boundaries_message", "main", "markers_message"]

#: Line width of the RViz loop markers, metres.
MARKER_WIDTH_M = 0.03


def boundaries_message(result: HoleSet, *, frame_id: str, stamp_ns: int) -> PointCloud2:
    """All loops in one cloud: x, y, z (float32), hole_id and order (uint32) along each loop."""
    holes = result.holes
    points = np.vstack([h.boundary_m for h in holes]) if holes else np.empty((0, 3))
    hole_id = np.concatenate([np.full(len(h.indices), h.id, np.uint32) for h in holes]) if holes else np.empty(0, np.uint32)
    order = np.concatenate([np.arange(len(h.indices), dtype=np.uint32) for h in holes]) if holes else np.empty(0, np.uint32)
    return to_pointcloud2(points, frame_id=frame_id, stamp_ns=stamp_ns, fields={"hole_id": hole_id, "order": order})


def markers_message(result: HoleSet, *, frame_id: str, stamp: object) -> MarkerArray:
    """A DELETEALL marker, then one closed LINE_STRIP per hole (namespace ``holes``, id = hole id)."""
    clear = Marker(action=Marker.DELETEALL)
    clear.header.frame_id = frame_id
    markers = [clear]
    for hole in result.holes:
        marker = Marker(ns="holes", id=int(hole.id), type=Marker.LINE_STRIP, action=Marker.ADD)
        marker.header.frame_id = frame_id
        marker.header.stamp = stamp
        marker.pose.orientation.w = 1.0
        marker.scale.x = MARKER_WIDTH_M
        r, g, b = colorsys.hsv_to_rgb((hole.id * 0.61803398875) % 1.0, 0.9, 1.0)
        marker.color = ColorRGBA(r=r, g=g, b=b, a=1.0)
        loop = np.vstack([hole.boundary_m, hole.boundary_m[:1]])
        marker.points = [Point(x=float(x), y=float(y), z=float(z)) for x, y, z in loop]
        markers.append(marker)
    return MarkerArray(markers=markers)


class HoleDetectorNode(Node):
    """Thin adapter: ROS parameters to DetectorConfig, PointCloud2 to points, HoleSet to topics."""

    def __init__(self) -> None:
        super().__init__("hole_detector_node")
        warnings.filterwarnings("ignore", message="The TBB threading layer")
        self.config = declare_config(self, DetectorConfig)
        self.declare_parameter("cloud_file", "")
        self.declare_parameter("frame_id", "map")
        self._boundaries = self.create_publisher(PointCloud2, "holes/boundaries", LATCHED_QOS)
        self._markers = self.create_publisher(MarkerArray, "holes/markers", LATCHED_QOS)
        self.create_subscription(PointCloud2, "cloud", self._on_cloud, LATCHED_QOS)
        self.add_on_set_parameters_callback(self._on_parameters)
        path = str(self.get_parameter("cloud_file").value)
        if path:
            self._detect_file(path)

    @guarded_callback
    def _on_cloud(self, msg: PointCloud2) -> None:
        points, _ = pointcloud2_to_arrays(msg, skip_invalid=False)
        frame_id = msg.header.frame_id or str(self.get_parameter("frame_id").value)
        self._detect(points, frame_id, from_time_msg(msg.header.stamp), f"topic cloud ({msg.width * msg.height} points)")

    def _detect_file(self, path: str) -> bool:
        try:
            cloud = read_cloud(path)
        except HolefillError as exc:
            self.get_logger().error(str(exc))
            return False
        self._detect(cloud.points_m, str(self.get_parameter("frame_id").value), self.get_clock().now().nanoseconds, path)
        return True

    def _detect(self, points: np.ndarray, frame_id: str, stamp_ns: int, source: str) -> None:
        try:
            result = detect_holes(points, self.config)
        except HolefillError as exc:
            self.get_logger().error(f"{source}: {exc}")
            return
        for text in result.warnings:
            self.get_logger().warning(f"{source}: {text}")
        if not result.holes:
            self.get_logger().warning(f"{source}: no holes found")
        boundaries = boundaries_message(result, frame_id=frame_id, stamp_ns=stamp_ns)
        self._boundaries.publish(boundaries)
        self._markers.publish(markers_message(result, frame_id=frame_id, stamp=boundaries.header.stamp))
        total = sum(result.timings_s.values())
        self.get_logger().info(f"{source}: {len(result.holes)} holes in {total:.2f} s, published on holes/boundaries")

    def _on_parameters(self, parameters: Sequence[Parameter]) -> SetParametersResult:
        for parameter in parameters:
            if parameter.name == "cloud_file" and parameter.value:
                if not self._detect_file(str(parameter.value)):
                    return SetParametersResult(successful=False, reason=f"cannot read {parameter.value}")
        return SetParametersResult(successful=True)


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``hole_detector_node``."""
    return run_node(HoleDetectorNode, args)
