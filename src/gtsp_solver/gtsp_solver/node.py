"""``gtsp_solver_node``: orders one viewpoint per scan-area cluster into ``tour/waypoints``.

Subscribes ``scan_areas/clusters`` (PointCloud2 x, y, z, cluster_id, hole_id, yaw, target_x,
target_y, target_z) and ``scan_areas/cost_matrix`` (Float64MultiArray, N x N over the cluster
cloud's points in message order, used when its size matches); publishes ``nav_msgs/Path`` of the
chosen viewpoints in flight order (orientation = yaw toward the target) on LATCHED_QOS, and
solves again whenever the clusters or the matching matrix change.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from geometry_msgs.msg import PoseStamped
from holefill.node import guarded_callback, run_node
from holefill.params import declare_config
from holefill.pointcloud2 import pointcloud2_to_arrays
from holefill.qos import LATCHED_QOS
from nav_msgs.msg import Path
from rclpy.node import Node
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float64MultiArray

from gtsp_solver.errors import GtspError
from gtsp_solver.solver import SolverConfig, warm_up
from gtsp_solver.viewpoints import ViewpointSet, ViewpointTour, plan_tour

__all__ = ["GtspNodeConfig", "GtspSolverNode", "clusters_to_viewpoints", "main", "tour_to_path"]

_FIELDS = ("cluster_id", "yaw", "target_x", "target_y", "target_z")


@dataclass(frozen=True)
class GtspNodeConfig:
    """Node parameters: take-off point ``start`` (x, y, z m, map ENU; empty = none) and the
    solver's time limit, seed and threads (``workers``)."""

    start: tuple[float, ...] = ()
    time_limit_s: float = 2.0
    seed: int = 0
    workers: int = 1
    closed: bool = True
    frame_id: str = "map"

    def __post_init__(self) -> None:
        if len(self.start) not in (0, 3):
            raise ValueError(f"start must be empty or x, y, z, got {self.start}")
        if not self.time_limit_s > 0:
            raise ValueError(f"time_limit_s must be positive, got {self.time_limit_s}")
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")


def clusters_to_viewpoints(msg: PointCloud2) -> ViewpointSet:
    """The candidate viewpoints carried by a ``scan_areas/clusters`` cloud, in message order."""
    points, fields = pointcloud2_to_arrays(msg, skip_invalid=False)
    missing = [name for name in _FIELDS if name not in fields]
    if missing:
        raise GtspError(f"scan_areas/clusters lacks field(s) {missing}")
    targets = np.column_stack([fields[f"target_{a}"].astype(np.float64) for a in "xyz"])
    return ViewpointSet(positions_m=points, yaw_rad=fields["yaw"].astype(np.float64),
                        targets_m=targets.reshape(-1, 3),
                        cluster_ids=fields["cluster_id"].astype(np.int64))


def tour_to_path(tour: ViewpointTour, *, frame_id: str, stamp: object) -> Path:
    """A Path of the tour's viewpoints; each orientation is the yaw about +z."""
    path = Path()
    path.header.frame_id = frame_id
    path.header.stamp = stamp
    for w in tour.waypoints:
        pose = PoseStamped()
        pose.header = path.header
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = w.position_m
        pose.pose.orientation.z = math.sin(0.5 * w.yaw_rad)
        pose.pose.orientation.w = math.cos(0.5 * w.yaw_rad)
        path.poses.append(pose)
    return path


class GtspSolverNode(Node):
    """Thin adapter around :func:`gtsp_solver.viewpoints.plan_tour`."""

    def __init__(self) -> None:
        super().__init__("gtsp_solver_node")
        self.config = declare_config(self, GtspNodeConfig)
        warm_up()
        self.views: ViewpointSet | None = None
        self.matrix: np.ndarray | None = None
        self.solved_key: tuple[bytes, ...] | None = None
        self.publisher = self.create_publisher(Path, "tour/waypoints", LATCHED_QOS)
        self.create_subscription(PointCloud2, "scan_areas/clusters", self.on_clusters,
                                 LATCHED_QOS)
        self.create_subscription(Float64MultiArray, "scan_areas/cost_matrix", self.on_matrix,
                                 LATCHED_QOS)

    @guarded_callback
    def on_clusters(self, msg: PointCloud2) -> None:
        """New clusters: solve again if they differ from the last solved ones."""
        self.views = clusters_to_viewpoints(msg)
        self.solve_if_changed()

    @guarded_callback
    def on_matrix(self, msg: Float64MultiArray) -> None:
        """New flight-cost matrix: kept, and used as soon as its size matches the clusters."""
        data = np.asarray(msg.data, dtype=np.float64)
        side = round(math.sqrt(data.size))
        if side * side != data.size:
            raise GtspError(f"cost matrix has {data.size} values, not a square")
        self.matrix = data.reshape(side, side)
        if self.views is not None:
            self.solve_if_changed()

    def _matching_matrix(self) -> np.ndarray | None:
        if self.matrix is None or self.views is None:
            return None
        n = len(self.views.cluster_ids)
        if self.matrix.shape[0] == n or (self.config.start and self.matrix.shape[0] == n + 1):
            return self.matrix
        self.get_logger().warn(f"cost matrix is {self.matrix.shape[0]}^2 for {n} viewpoints: "
                               "using Euclidean costs")
        return None

    def solve_if_changed(self) -> None:
        """Solve and publish unless the clusters and matrix are those solved last."""
        views = self.views
        if views is None:
            return
        matrix = self._matching_matrix()
        key = (views.positions_m.tobytes(), views.cluster_ids.tobytes(), views.yaw_rad.tobytes(),
               views.targets_m.tobytes(), b"" if matrix is None else matrix.tobytes())
        if key == self.solved_key:
            return
        self.solved_key = key
        stamp = self.get_clock().now().to_msg()
        if len(views.cluster_ids) == 0:
            self.get_logger().warn("scan_areas/clusters is empty: publishing an empty tour")
            empty = Path()
            empty.header.frame_id = self.config.frame_id
            empty.header.stamp = stamp
            self.publisher.publish(empty)
            return
        cfg = self.config
        start = tuple(cfg.start) if cfg.start else None
        solver = SolverConfig(time_limit_s=cfg.time_limit_s, seed=cfg.seed, workers=cfg.workers)
        tour = plan_tour(views, solver, start_m=start, cost_matrix=matrix, closed=cfg.closed)  # type: ignore[arg-type]
        self.publisher.publish(tour_to_path(tour, frame_id=cfg.frame_id, stamp=stamp))
        self.get_logger().info(f"tour of {len(tour.waypoints)} waypoints, cost {tour.cost:.3f} "
                               f"({'matrix' if matrix is not None else 'Euclidean'} costs)")


def main(args: Sequence[str] | None = None) -> int:
    """Console script ``gtsp_solver_node``."""
    return run_node(GtspSolverNode, args)
