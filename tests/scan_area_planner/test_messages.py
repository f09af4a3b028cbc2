import numpy as np
from holefill.pointcloud2 import pointcloud2_to_structured, structured_to_pointcloud2
from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.messages import (
    boundaries_from_pointcloud2,
    boundaries_to_pointcloud2,
    clusters_from_pointcloud2,
    clusters_to_pointcloud2,
    plan_markers,
)
from scan_area_planner.pipeline import HoleInput, plan_scan_areas
from scan_area_planner.region_sampling import limits_of


def test_boundaries_round_trip_restores_loop_order():
    a = np.array([[0.0, 0, 0], [1, 0, 0], [1, 1, 0]])
    b = np.array([[5.0, 5, 5], [6, 5, 5], [6, 6, 5], [5, 6, 5]])
    msg = boundaries_to_pointcloud2([HoleInput(2, a), HoleInput(5, b)])
    # reverse the rows as a publisher might
    rows = pointcloud2_to_structured(msg)[::-1].copy()
    holes = boundaries_from_pointcloud2(structured_to_pointcloud2(rows))
    assert [h.hole_id for h in holes] == [2, 5]
    np.testing.assert_allclose(holes[1].boundary_m, b)


def test_clusters_cloud_carries_every_viewpoint_and_the_markers_every_rectangle(default_room):
    params = PlannerConfig(ransac_iterations=100)
    plan = plan_scan_areas([HoleInput(0, default_room.boundaries[0])], default_room.points_m, SensorModel(), params)
    points, fields = clusters_from_pointcloud2(clusters_to_pointcloud2(plan))
    (cluster,) = plan.clusters
    np.testing.assert_allclose(points, cluster.positions_m, atol=1e-5)
    assert (fields["cluster_id"] == cluster.cluster_id).all() and (fields["hole_id"] == 0).all()
    np.testing.assert_allclose(fields["yaw"], cluster.yaw_rad, atol=1e-6)
    np.testing.assert_allclose(fields["target_y"], 3.75, atol=1e-6)
    markers = plan_markers(plan, limits_of(params))
    spaces = [m.ns for m in markers.markers]
    assert spaces.count("rectangles") == 1 and spaces.count("samples") == 1 and spaces.count("regions") == 2
