import numpy as np
import pytest
from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.errors import PlannerError
from scan_area_planner.pipeline import HoleInput, plan_scan_areas
from scan_area_planner.scan_region import RegionLimits, region_contains

LIDAR = SensorModel.ouster_os0_64()
PARAMS = PlannerConfig(ransac_iterations=200)
LIMITS = RegionLimits(PARAMS.d_min_m, PARAMS.d_max_m, PARAMS.min_incidence_deg)


def _holes(room):
    return [HoleInput(k, v) for k, v in room.boundaries.items()]


@pytest.fixture(scope="module")
def base_plan(request):
    room = request.getfixturevalue("default_room")
    return plan_scan_areas(_holes(room), room.points_m, LIDAR, PARAMS)


def _xy_distance_to_segment(p, a, b):
    ab = b[:2] - a[:2]
    t = np.clip(((p - a[:2]) @ ab) / (ab @ ab), 0.0, 1.0)
    return np.linalg.norm(a[:2] + t * ab - p)


def test_plane_hole_gives_the_analytic_rectangle_and_region(base_plan):
    assert [r.planar for r in base_plan.planes] == [True]
    assert base_plan.planes[0].planes[0].normal == pytest.approx([-1.0, 0.0, 0.0], abs=1e-6)
    (cluster,) = base_plan.clusters
    rect = cluster.rectangle
    assert rect.center_m == pytest.approx([10.0, 3.75, 1.5], abs=1e-6)
    assert (rect.half_width_m, rect.half_height_m) == pytest.approx((0.75, 0.5), abs=1e-6)
    assert len(cluster.positions_m) >= 10
    assert region_contains(rect, cluster.positions_m, LIMITS).all()
    d = cluster.target_m - cluster.positions_m
    np.testing.assert_allclose(cluster.yaw_rad, np.arctan2(d[:, 1], d[:, 0]))
    assert base_plan.infeasible == ()


def test_large_hole_splits_into_the_expected_number_of_footprints(room_factory):
    room = room_factory(gaps=(((10.0, 1.0, 0.3), (10.0, 6.0, 2.7)),))
    plan = plan_scan_areas(_holes(room), room.points_m, LIDAR, PARAMS)
    width, height = PARAMS.footprint_m(LIDAR)
    assert len(plan.rectangles) == 4  # ceil(5 / 3.46) x ceil(2.4 / 2)
    for r in plan.rectangles:
        assert 2 * r.rectangle.half_width_m <= width and 2 * r.rectangle.half_height_m <= height
        assert r.rectangle.half_width_m == pytest.approx(1.25) and r.rectangle.half_height_m == pytest.approx(0.6)
    assert len(plan.clusters) == 4


def test_overlapping_regions_of_neighbouring_rectangles_share_viewpoints(room_factory):
    room = room_factory(gaps=(((10.0, 1.0, 0.3), (10.0, 6.0, 2.7)),))
    plan = plan_scan_areas(_holes(room), room.points_m, LIDAR, PARAMS)
    shared = [c for c in plan.clusters if c.shared.any()]
    assert shared
    for c in shared:
        assert region_contains(c.rectangle, c.positions_m[c.shared], LIMITS).all()
        own = {tuple(p) for c2 in plan.clusters if c2 is not c for p in c2.positions_m[~c2.shared]}
        assert all(tuple(p) in own for p in c.positions_m[c.shared])


def test_pillar_between_a_sample_and_its_hole_removes_that_sample(default_room, room_factory, pillar_factory, base_plan):
    centre_xy, radius = np.array([8.6, 3.75]), 0.25
    room = room_factory(extra_m=pillar_factory(tuple(centre_xy), radius, 3.0))
    plan = plan_scan_areas(_holes(room), room.points_m, LIDAR, PARAMS)
    (base,) = base_plan.clusters
    (cluster,) = plan.clusters
    target = base.target_m
    behind = [p for p in base.positions_m if _xy_distance_to_segment(centre_xy, p, target) < radius]
    assert behind, "the scene must put some baseline sample behind the pillar"
    kept = {tuple(np.round(p, 9)) for p in cluster.positions_m}
    assert not any(tuple(np.round(p, 9)) in kept for p in behind)
    assert plan.rejected["occluded"] > 0 and base_plan.rejected["occluded"] == 0
    for p in cluster.positions_m:
        for t in cluster.rectangle.targets_m:
            assert _xy_distance_to_segment(centre_xy, p, t) >= radius


def test_empty_hole_list_gives_an_empty_plan(default_room):
    plan = plan_scan_areas([], default_room.points_m, LIDAR, PARAMS)
    assert plan.clusters == () and plan.infeasible == () and plan.n_sampled == 0


def test_collinear_boundary_is_reported_as_degenerate(default_room):
    line = np.stack([np.full(20, 10.0), np.linspace(3, 4, 20), np.full(20, 1.5)], axis=1)
    plan = plan_scan_areas([HoleInput(7, line)], default_room.points_m, LIDAR, PARAMS)
    assert plan.clusters == ()
    assert [(f.hole_id, "degenerate" in f.reason) for f in plan.infeasible] == [(7, True)]


def test_hole_with_no_feasible_viewpoint_is_named(room_factory):
    # a 1.4 m deep closet: d_min 1 m from the hole plus 0.5 m clearance from the back wall cannot both hold
    room = room_factory(size_m=(1.4, 4.0, 3.0), gaps=(((1.4, 1.5, 1.0), (1.4, 2.5, 2.0)),))
    plan = plan_scan_areas([HoleInput(3, room.boundaries[0])], room.points_m, LIDAR, PARAMS)
    assert plan.clusters == ()
    assert plan.infeasible and all(f.hole_id == 3 for f in plan.infeasible)
    assert "no feasible viewpoint" in plan.infeasible[0].reason
    assert "clearance" in plan.infeasible[0].reason


def test_corner_hole_is_split_and_each_plane_faces_the_room(room_factory):
    room = room_factory(gaps=(((10.0, 7.0, 1.0), (10.0, 8.0, 2.0)), ((9.0, 8.0, 1.0), (10.0, 8.0, 2.0))))
    loop = np.vstack(list(room.boundaries.values()))
    loop = loop[~((np.abs(loop[:, 0] - 10.0) < 1e-6) & (np.abs(loop[:, 1] - 8.0) < 1e-6))]
    plan = plan_scan_areas([HoleInput(0, loop)], room.points_m, LIDAR, PARAMS)
    (report,) = plan.planes
    assert not report.planar and len(report.planes) == 2
    normals = sorted(tuple(np.round(p.normal, 1)) for p in report.planes)
    assert normals == [(-1.0, 0.0, 0.0), (0.0, -1.0, 0.0)]
    assert len(plan.clusters) >= 2


def test_ceiling_hole_faces_down_and_a_level_lidar_sees_it_within_its_vertical_fov(room_factory):
    room = room_factory(gaps=(((4.0, 3.0, 3.0), (5.0, 4.0, 3.0)),))
    params = PlannerConfig(ransac_iterations=200, d_max_m=3.5)
    plan = plan_scan_areas(_holes(room), room.points_m, LIDAR, params)
    assert plan.planes[0].planes[0].normal == pytest.approx([0.0, 0.0, -1.0], abs=1e-6)
    (cluster,) = plan.clusters
    d = cluster.rectangle.targets_m[None] - cluster.positions_m[:, None]
    elevation = np.degrees(np.arctan2(d[..., 2], np.hypot(d[..., 0], d[..., 1])))
    assert (elevation <= 45.0 + 1e-6).all() and (cluster.pitch_rad == 0.0).all()


def test_geofence_keeps_every_viewpoint_inside(default_room):
    params = PlannerConfig(ransac_iterations=200, geofence_m=(7.8, 0.0, 0.0, 10.0, 8.0, 3.0))
    plan = plan_scan_areas(_holes(default_room), default_room.points_m, LIDAR, params)
    assert plan.rejected["geofence"] > 0
    assert all((c.positions_m[:, 0] >= 7.8).all() for c in plan.clusters)


def test_d_max_beyond_the_sensor_range_is_an_error(default_room):
    short = SensorModel(max_range_m=2.0)
    with pytest.raises(PlannerError, match="sensor range"):
        plan_scan_areas([], default_room.points_m, short, PARAMS)


def test_thesis_mode_keeps_the_samples_behind_a_pillar(room_factory, pillar_factory):
    room = room_factory(extra_m=pillar_factory((8.6, 3.75), 0.25, 3.0))
    thesis = PlannerConfig(ransac_iterations=200, obstacle_checks=False)
    plan = plan_scan_areas(_holes(room), room.points_m, LIDAR, thesis)
    (cluster,) = plan.clusters
    assert sum(plan.rejected.values()) == 0
    assert any(_xy_distance_to_segment(np.array([8.6, 3.75]), p, cluster.target_m) < 0.25 for p in cluster.positions_m)


def test_floor_hole_a_level_lidar_cannot_frame_whole_is_halved_until_it_can(room_factory):
    # 1.6 m square floor gap: no level 90 deg LiDAR pose within 3 m frames it at >= 30 deg incidence
    room = room_factory(gaps=(((4.0, 3.0, 0.0), (5.6, 4.6, 0.0)),))
    plan = plan_scan_areas(_holes(room), room.points_m, LIDAR, PARAMS)
    assert plan.planes[0].planes[0].normal == pytest.approx([0.0, 0.0, 1.0], abs=1e-6)
    assert len(plan.clusters) >= 4
    assert all(2 * c.rectangle.half_width_m <= 0.8 + 1e-9 for c in plan.clusters)
    covered = sum(4 * r.rectangle.half_width_m * r.rectangle.half_height_m for r in plan.rectangles)
    assert covered == pytest.approx(1.6 * 1.6)


def test_viewpoints_keep_clear_of_other_holes_unscanned_surfaces(default_room, loop_factory):
    # an unscanned panel standing in the room (x = 8): the cloud holds only its rim
    panel = loop_factory((8.0, 1.5, 0.6), (8.0, 6.0, 2.6))
    cloud = np.vstack([default_room.points_m, panel])
    rim_only = plan_scan_areas(_holes(default_room), cloud, LIDAR, PARAMS)
    plan = plan_scan_areas([*_holes(default_room), HoleInput(1, panel)], cloud, LIDAR, PARAMS)
    panel_rect = next(r.rectangle for r in plan.rectangles if r.hole_id == 1)
    (unaware,) = rim_only.clusters
    assert (panel_rect.distance_m(unaware.positions_m) < PARAMS.clearance_m).any()
    aware = [c for c in plan.clusters if c.hole_id == 0]
    assert aware
    for cluster in aware:
        assert (panel_rect.distance_m(cluster.positions_m) >= PARAMS.clearance_m).all()
