"""``trajectory_node``: collision-free GTSP costs for the viewpoints and the flown trajectory of the tour.

Subscribes ``cloud`` (the scan: builds the grid and roadmap), ``scan_areas/clusters`` (the
viewpoints; answers ``scan_areas/cost_matrix``, path lengths in cluster-cloud order) and
``tour/waypoints`` (the GTSP tour; answers ``uav/trajectory``, a nav_msgs/Path with stamps).
Each matrix entry is the length of the leg :meth:`PathPlanner.plan` flies between the two
viewpoints, so the tour the solver optimises is the one flown.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field

from holefill.node import guarded_callback, run_node
from holefill.occupancy import GridConfig, OccupancyGrid
from holefill.params import declare_config
from holefill.pointcloud2 import pointcloud2_to_arrays
from holefill.qos import LATCHED_QOS
from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float64MultiArray

from uav_sim_bridge.flight.messages import matrix_to_multiarray, path_to_poses, trajectory_to_path
from uav_sim_bridge.flight.path_planner import PathPlanner, PlannerConfig
from uav_sim_bridge.flight.trajectory import TrajectoryConfig, plan_flight

__all__ = ["TrajectoryNode", "TrajectoryNodeConfig", "main"]


@dataclass(frozen=True)
class TrajectoryNodeConfig:
    """Grid, roadmap and trajectory settings plus the take-off point (map ENU, metres)."""

    grid: GridConfig = field(default_factory=GridConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    start_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    frame_id: str = "map"


class TrajectoryNode(Node):
    """Thin adapter: messages in, :mod:`path_planner` / :mod:`trajectory` calls, messages out."""

    def __init__(self) -> None:
        super().__init__("trajectory_node")
        self.config = declare_config(self, TrajectoryNodeConfig)
        self._planner: PathPlanner | None = None
        self._clusters: PointCloud2 | None = None
        self._tour: Path | None = None
        self._cost_pub = self.create_publisher(Float64MultiArray, "scan_areas/cost_matrix", LATCHED_QOS)
        self._traj_pub = self.create_publisher(Path, "uav/trajectory", LATCHED_QOS)
        self.create_subscription(PointCloud2, "cloud", self._on_cloud, LATCHED_QOS)
        self.create_subscription(PointCloud2, "scan_areas/clusters", self._on_clusters, LATCHED_QOS)
        self.create_subscription(Path, "tour/waypoints", self._on_tour, LATCHED_QOS)

    @guarded_callback
    def _on_cloud(self, msg: PointCloud2) -> None:
        points, _ = pointcloud2_to_arrays(msg)
        grid = OccupancyGrid.from_points(points, self.config.grid)
        self._planner = PathPlanner(grid, self.config.planner)
        self.get_logger().info(
            f"grid {grid.shape} from {len(points)} points, roadmap of {len(self._planner.nodes_m)} nodes"
        )
        if self._clusters is not None:
            self._on_clusters(self._clusters)
        if self._tour is not None:
            self._on_tour(self._tour)

    @guarded_callback
    def _on_clusters(self, msg: PointCloud2) -> None:
        self._clusters = msg
        if self._planner is None:
            return
        viewpoints, _ = pointcloud2_to_arrays(msg)
        began = time.perf_counter()
        cost = self._planner.pairwise_lengths(viewpoints)
        self._cost_pub.publish(matrix_to_multiarray(cost))
        self.get_logger().info(
            f"cost matrix {cost.shape[0]} x {cost.shape[1]} published ({time.perf_counter() - began:.1f} s)"
        )

    @guarded_callback
    def _on_tour(self, msg: Path) -> None:
        self._tour = msg
        if self._planner is None:
            return
        positions, yaws, _ = path_to_poses(msg)
        plan = plan_flight(self._planner, self.config.start_m, positions, yaws, self.config.trajectory)
        stamp_ns = self.get_clock().now().nanoseconds
        self._traj_pub.publish(trajectory_to_path(plan.trajectory, frame_id=self.config.frame_id, start_ns=stamp_ns))
        self.get_logger().info(
            f"trajectory through {len(positions)} viewpoints: {plan.path_length_m:.1f} m, "
            f"{plan.trajectory.duration_s:.1f} s"
        )


def main(args: Sequence[str] | None = None) -> int:
    """Console entry point ``trajectory_node``."""
    return run_node(TrajectoryNode, args)


