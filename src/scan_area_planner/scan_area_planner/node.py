"""``scan_area_planner_node``: re-plans viewpoint clusters whenever the holes or the cloud change."""

from __future__ import annotations

import time
from collections.abc import Sequence

import numpy as np
from holefill.node import guarded_callback, run_node
from holefill.params import declare_config
from holefill.pointcloud2 import pointcloud2_to_arrays
from holefill.qos import LATCHED_QOS
from holefill.stamps import from_time_msg
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.messages import boundaries_from_pointcloud2, clusters_to_pointcloud2, plan_markers
from scan_area_planner.occupancy import OccupancyMap
from scan_area_planner.pipeline import HoleInput, occupancy_for, plan_scan_areas
from scan_area_planner.region_sampling import limits_of

__all__ = ["ScanAreaPlannerNode", "main"]


class ScanAreaPlannerNode(Node):
    """Subscribes ``holes/boundaries`` and ``cloud``; publishes ``scan_areas/clusters`` and markers."""

    def __init__(self) -> None:
        super().__init__("scan_area_planner")
        self.params = declare_config(self, PlannerConfig)
        self.sensor = declare_config(self, SensorModel, prefix="sensor.")
        self.frame_id = str(self.declare_parameter("frame_id", "map").value)
        self.holes: list[HoleInput] | None = None
        self.cloud: np.ndarray | None = None
        self.occupancy: OccupancyMap | None = None
        self.stamp_ns = 0
        self.dirty = False
        self.clusters_pub = self.create_publisher(PointCloud2, "scan_areas/clusters", LATCHED_QOS)
        self.markers_pub = self.create_publisher(MarkerArray, "scan_areas/markers", LATCHED_QOS)
        self.create_subscription(PointCloud2, "holes/boundaries", self.on_boundaries, LATCHED_QOS)
        self.create_subscription(PointCloud2, "cloud", self.on_cloud, LATCHED_QOS)
        self.create_timer(0.2, self.replan)

    @guarded_callback
    def on_boundaries(self, msg: PointCloud2) -> None:
        """Keep the latest hole loops and mark the plan stale."""
        self.holes = boundaries_from_pointcloud2(msg)
        self.stamp_ns = max(self.stamp_ns, from_time_msg(msg.header.stamp))
        self.dirty = True

    @guarded_callback
    def on_cloud(self, msg: PointCloud2) -> None:
        """Keep the latest cloud and mark the plan stale."""
        self.cloud, _ = pointcloud2_to_arrays(msg)
        self.occupancy = None
        self.stamp_ns = max(self.stamp_ns, from_time_msg(msg.header.stamp))
        self.dirty = True

    @guarded_callback
    def replan(self) -> None:
        """Plan once both inputs are known and one changed; the occupancy map is kept per cloud."""
        if not self.dirty or self.holes is None or self.cloud is None:
            return
        self.dirty = False
        began = time.perf_counter()
        if self.occupancy is None:
            self.occupancy = occupancy_for(self.cloud, self.params)
        plan = plan_scan_areas(self.holes, self.occupancy, self.sensor, self.params)
        self.clusters_pub.publish(clusters_to_pointcloud2(plan, frame_id=self.frame_id, stamp_ns=self.stamp_ns))
        self.markers_pub.publish(plan_markers(plan, limits_of(self.params), frame_id=self.frame_id, stamp_ns=self.stamp_ns))
        self.get_logger().info(
            f"planned {len(self.holes)} holes -> {len(plan.clusters)} clusters, {plan.n_viewpoints} viewpoints, "
            f"{len(plan.infeasible)} infeasible in {time.perf_counter() - began:.2f} s"
        )
        for f in plan.infeasible:
            self.get_logger().warning(f"infeasible hole {f.hole_id}: {f.reason}")


def main(args: Sequence[str] | None = None) -> int:
    """Console entry point ``scan_area_planner_node``."""
    return run_node(ScanAreaPlannerNode, args)
