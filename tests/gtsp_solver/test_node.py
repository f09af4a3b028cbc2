"""gtsp_solver_node as a real process: clusters in, tour/waypoints out, re-solved on change."""

from __future__ import annotations

import math

import numpy as np
from holefill.pointcloud2 import to_pointcloud2
from holefill.qos import LATCHED_QOS
from holefill.testing import NodeProcess, RosProbe
from nav_msgs.msg import Path
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import Float64MultiArray


def clusters_cloud(n_clusters: int) -> PointCloud2:
    """Clusters along x, each with a near (y = 0) and a far (y = 4) viewpoint."""
    xs = np.repeat(np.arange(1, n_clusters + 1, dtype=np.float64) * 2.0, 2)
    ys = np.tile([4.0, 0.0], n_clusters)
    points = np.column_stack([xs, ys, np.ones_like(xs)])
    ids = np.repeat(np.arange(n_clusters, dtype=np.int32)[::-1], 2)
    yaw = np.full(xs.size, math.pi / 2, dtype=np.float32)
    return to_pointcloud2(points, fields={
        "cluster_id": ids, "hole_id": ids.copy(), "yaw": yaw,
        "target_x": xs.astype(np.float32), "target_y": (ys + 1.0).astype(np.float32),
        "target_z": np.ones(xs.size, dtype=np.float32)})


def test_clusters_to_path_and_resolve_on_change(ros_domain: int, ros_probe: RosProbe) -> None:
    params = {"start": [0.0, 0.0, 1.0], "time_limit_s": 0.3, "closed": False}
    with NodeProcess("gtsp_solver_node", domain_id=ros_domain, params=params) as node:
        ros_probe.publish("scan_areas/clusters", PointCloud2, clusters_cloud(4), LATCHED_QOS)
        path = ros_probe.wait_for("tour/waypoints", Path, LATCHED_QOS, 60.0)
        xs = [p.pose.position.x for p in path.poses]
        assert xs == [2.0, 4.0, 6.0, 8.0], node.output()
        assert all(p.pose.position.y == 0.0 for p in path.poses)
        q = path.poses[0].pose.orientation
        assert math.isclose(2.0 * math.atan2(q.z, q.w), math.pi / 2, abs_tol=1e-6)
        assert path.header.frame_id == "map"

        ros_probe.publish("scan_areas/clusters", PointCloud2, clusters_cloud(6), LATCHED_QOS)
        path = ros_probe.wait_for("tour/waypoints", Path, LATCHED_QOS, 30.0,
                                  predicate=lambda m: len(m.poses) == 6)
        assert [p.pose.position.x for p in path.poses] == [2.0, 4.0, 6.0, 8.0, 10.0, 12.0]
        assert node.alive()


def test_cost_matrix_of_matching_size_is_used(ros_domain: int, ros_probe: RosProbe) -> None:
    params = {"time_limit_s": 0.3}
    with NodeProcess("gtsp_solver_node", domain_id=ros_domain, params=params) as node:
        cloud = clusters_cloud(3)
        ros_probe.publish("scan_areas/clusters", PointCloud2, cloud, LATCHED_QOS)
        ros_probe.wait_for("tour/waypoints", Path, LATCHED_QOS, 60.0)
        n = cloud.width
        matrix = np.full((n, n), 50.0)
        far = np.arange(0, n, 2)  # the y = 4 viewpoints
        matrix[np.ix_(far, far)] = 1.0
        ros_probe.publish("scan_areas/cost_matrix", Float64MultiArray,
                          Float64MultiArray(data=matrix.ravel().tolist()), LATCHED_QOS)
        path = ros_probe.wait_for(
            "tour/waypoints", Path, LATCHED_QOS, 30.0,
            predicate=lambda m: all(p.pose.position.y == 4.0 for p in m.poses))
        assert len(path.poses) == 3, node.output()
