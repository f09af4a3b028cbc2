import numpy as np
import pytest
from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.hole_surface import TARGETS_PER_TILE, surface_points, tile_targets
from scan_area_planner.pipeline import HoleInput, plan_scan_areas
from scan_area_planner.rectangles import bounding_rectangle

LIDAR = SensorModel.ouster_os0_64()
PARAMS = PlannerConfig(ransac_iterations=200, max_samples_per_cluster=12)
UP = np.array([0.0, 0.0, 1.0])
SPACING_M = 0.05


def _segment(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    n = max(1, round(float(np.linalg.norm(b - a)) / SPACING_M))
    return a + (b - a) * (np.arange(n) / n)[:, None]


def _half_circle(radius_m, z_m, centre=(5.0, 0.0), reverse=False):
    """Points of the half circle x >= centre x, from -y to +y (or back), last one left off."""
    t = np.linspace(-np.pi / 2, np.pi / 2, max(2, int(np.pi * radius_m / SPACING_M)))[:-1]
    t = -t if reverse else t
    return np.stack([centre[0] + radius_m * np.cos(t), centre[1] + radius_m * np.sin(t), np.full(len(t), z_m)], axis=1)


def _half_band(r_lo, r_hi, z_m):
    """Points of the half annulus r_lo..r_hi at height z_m (a floor, a ceiling, a ledge's underside)."""
    return np.vstack([_half_circle(r, z_m) for r in np.arange(max(r_lo, SPACING_M), r_hi + 1e-9, SPACING_M)])


def _half_wall(radius_m, z_lo, z_hi):
    """Points of the half cylinder of ``radius_m`` between two heights."""
    return np.vstack([_half_circle(radius_m, z) for z in np.arange(z_lo, z_hi + 1e-9, SPACING_M)])


@pytest.fixture
def apse_ledge(box_factory):
    """A 5 x 6 x 6 m room opening east into a half-round apse (radius 3 m) with a 0.38 m ledge
    around it at 3.65..4 m: the scan saw its front face and underside, not its top, nor the
    apse wall up to 4.4 m behind it. The hole's loop runs along the lip and back along the
    wall 0.4 m higher: like a church's apse cornice, its two arcs fit one horizontal plane
    whose centroid hangs in the middle of the apse."""
    radius, depth, bottom, lip, rim = 3.0, 0.38, 3.65, 4.0, 4.4
    box = box_factory((5.0, 6.0, 6.0)) - np.array([0.0, 3.0, 0.0])
    box = box[np.abs(box[:, 0] - 5.0) > 1e-6]
    cloud = np.vstack([
        box, _half_band(0.0, radius, 0.0), _half_band(0.0, radius, 6.0),
        _half_wall(radius, 0.0, bottom), _half_wall(radius, rim, 6.0),
        _half_wall(radius - depth, bottom, lip), _half_band(radius - depth, radius, bottom),
    ])
    loop = np.vstack([
        _half_circle(radius - depth, lip), _segment((5, radius - depth, lip), (5, radius, lip)),
        _segment((5, radius, lip), (5, radius, rim)), _half_circle(radius, rim, reverse=True),
        _segment((5, -radius, rim), (5, -radius, lip)), _segment((5, -radius, lip), (5, -radius + depth, lip)),
    ])
    return cloud, loop, (radius - depth, radius, lip)


def test_surface_points_of_a_ledge_loop_lie_on_the_ledge_not_in_the_apse(apse_ledge):
    _, loop, (inner, outer, _) = apse_ledge
    points = surface_points(loop, np.array([6.7, 0.0, 4.2]), UP, spacing_m=0.1)
    radius = np.hypot(points[:, 0] - 5.0, points[:, 1])
    assert len(points) >= 100
    assert (radius >= inner - 0.05).all() and (radius <= outer + 0.05).all()
    assert points[:, 2] == pytest.approx(4.2)


def test_a_loop_thinner_than_the_grid_still_gives_surface_points():
    # a 0.12 m wide strip (a parapet's top): the 0.1 m grid is refined until points fall inside
    loop = np.vstack([_segment((0, 0, 0), (2, 0, 0)), _segment((2, 0, 0), (2, 0.12, 0)),
                      _segment((2, 0.12, 0), (0, 0.12, 0)), _segment((0, 0.12, 0), (0, 0, 0))])
    points = surface_points(loop, np.zeros(3), UP, spacing_m=0.1)
    assert len(points) >= 20
    assert ((points[:, 1] > 0.0) & (points[:, 1] < 0.12)).all()


def test_tile_targets_are_the_surface_points_inside_the_tile():
    square = np.array([[x, y, 0.0] for x in np.linspace(0.05, 0.95, 10) for y in np.linspace(0.05, 0.95, 10)])
    rect = bounding_rectangle(np.array([[0, 0, 0], [2, 0, 0], [2, 1, 0], [0, 1, 0]], float), np.zeros(3), UP, min_size_m=0.1)
    targets = tile_targets(rect, square, np.empty((0, 3)))
    assert targets is not None and targets.shape == (TARGETS_PER_TILE, 3)
    assert (targets[:, 0] <= 0.95 + 1e-9).all()  # the right half of the tile holds no missing surface
    assert len({tuple(t) for t in np.round(targets, 6)}) == TARGETS_PER_TILE
    far = bounding_rectangle(np.array([[5, 5, 0], [6, 6, 0]], float), np.zeros(3), UP, min_size_m=0.1)
    assert tile_targets(far, square, np.empty((0, 3))) is None


def test_apse_ledge_top_is_scanned_from_above_the_ledge(apse_ledge):
    cloud, loop, (inner, outer, lip) = apse_ledge
    plan = plan_scan_areas([HoleInput(0, loop)], cloud, LIDAR, PARAMS)
    (report,) = plan.planes
    top = [i for i, p in enumerate(report.planes) if abs(p.normal[2]) > 0.9]
    assert len(top) == 1 and report.planes[top[0]].normal[2] > 0.9
    top_clusters = [c for c in plan.clusters if c.rectangle.normal[2] > 0.9]
    assert top_clusters
    for cluster in top_clusters:
        assert (cluster.positions_m[:, 2] > lip + 0.5).all()  # above the lip: they see the top
        radius = np.hypot(cluster.rectangle.targets_m[:, 0] - 5.0, cluster.rectangle.targets_m[:, 1])
        assert ((radius >= inner - 0.05) & (radius <= outer + 0.05)).all()


def test_underside_of_a_thin_shelf_is_scanned_from_below(box_factory):
    # a 0.08 m board along the wall x = 0 at 2.5..2.58 m: its top and front edge were scanned, not
    # its underside; seen from above, the board's own top, thinner than the voxels, hides it
    room = box_factory((10.0, 8.0, 6.0))
    ys, xs = np.arange(1.0, 7.0 + 1e-9, SPACING_M), np.arange(0.0, 1.5 + 1e-9, SPACING_M)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    top = np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, 2.58)], axis=1)
    gy, gz = np.meshgrid(ys, [2.5, 2.54, 2.58], indexing="ij")
    front = np.stack([np.full(gy.size, 1.5), gy.ravel(), gz.ravel()], axis=1)
    loop = np.vstack([_segment((0, 1, 2.5), (1.5, 1, 2.5)), _segment((1.5, 1, 2.5), (1.5, 7, 2.5)),
                      _segment((1.5, 7, 2.5), (0, 7, 2.5)), _segment((0, 7, 2.5), (0, 1, 2.5))])
    plan = plan_scan_areas([HoleInput(0, loop)], np.vstack([room, top, front]), LIDAR, PARAMS)
    assert plan.planes[0].planes[0].normal == pytest.approx([0.0, 0.0, -1.0], abs=0.02)
    assert plan.clusters
    assert all((c.positions_m[:, 2] < 2.5).all() for c in plan.clusters)
