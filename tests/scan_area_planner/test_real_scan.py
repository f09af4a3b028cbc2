"""The planner on a real laser scan (PCL's room_scan1.pcd) with a ceiling patch cut out."""

import numpy as np
from holefill.cloud_io import read_points
from scan_area_planner.scan_region import RegionLimits, region_contains

from scan_area_planner import HoleInput, PlannerConfig, SensorModel, plan_scan_areas


def test_ceiling_gap_in_a_real_scan_is_planned_from_inside_the_room(shared_data):
    points = read_points(shared_data / "scans" / "room_scan1.pcd")
    near = (np.abs(points[:, 0] - 1.0) < 0.5) & (np.abs(points[:, 1] - 1.0) < 0.5) & (points[:, 2] > 1.55)
    gap = near & (np.abs(points[:, 0] - 1.0) < 0.4) & (np.abs(points[:, 1] - 1.0) < 0.4)
    params = PlannerConfig(ransac_iterations=200)
    plan = plan_scan_areas([HoleInput(0, points[near & ~gap])], points[~gap], SensorModel(), params)
    (report,) = plan.planes
    assert report.planar and report.planes[0].normal[2] < -0.99  # open side: down, into the room
    assert plan.clusters and plan.infeasible == ()
    limits = RegionLimits(params.d_min_m, params.d_max_m, params.min_incidence_deg)
    floor_z, ceiling_z = np.percentile(points[:, 2], 1), 1.67
    for cluster in plan.clusters:
        assert region_contains(cluster.rectangle, cluster.positions_m, limits).all()
        assert (cluster.positions_m[:, 2] > floor_z + params.clearance_m).all()
        assert (cluster.positions_m[:, 2] < ceiling_z - params.clearance_m).all()
