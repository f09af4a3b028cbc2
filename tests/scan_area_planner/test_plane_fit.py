import numpy as np
from scan_area_planner.plane_fit import fit_hole_planes, is_degenerate, ransac_plane

KW = dict(iterations=300, threshold_m=0.03, planar_inlier_ratio=0.85, max_planes=3, min_plane_points=6)


def _wall_loop(rng, noise_m=0.005):
    t = np.linspace(0, 2 * np.pi, 120, endpoint=False)
    pts = np.stack([np.full_like(t, 4.0), 2.0 + 0.8 * np.cos(t), 1.5 + 0.5 * np.sin(t)], axis=1)
    return pts + rng.normal(0, noise_m, pts.shape)


def test_ransac_finds_the_wall_plane_despite_outliers():
    rng = np.random.default_rng(1)
    pts = _wall_loop(rng)
    pts[:10, 0] += rng.uniform(0.3, 0.6, 10)
    plane, inliers = ransac_plane(pts, 300, 0.03, np.random.default_rng(0))
    assert abs(abs(plane.normal[0]) - 1.0) < 1e-3
    assert abs(plane.point_m[0] - 4.0) < 0.01
    assert inliers[10:].all() and not inliers[:10].any()


def test_ransac_is_deterministic_for_a_seed():
    pts = _wall_loop(np.random.default_rng(2), noise_m=0.02)
    a, _ = ransac_plane(pts, 50, 0.01, np.random.default_rng(7))
    b, _ = ransac_plane(pts, 50, 0.01, np.random.default_rng(7))
    np.testing.assert_array_equal(a.normal, b.normal)


def test_planar_hole_is_reported_planar():
    fitted = fit_hole_planes(_wall_loop(np.random.default_rng(3)), rng=np.random.default_rng(0), **KW)
    assert fitted.planar and len(fitted.segments) == 1 and fitted.best_inlier_ratio > 0.95


def test_corner_hole_is_split_into_its_two_walls():
    # a missing room corner: the loop runs 1 m along wall x=5 and 1 m along wall y=5
    s = np.linspace(0, 1, 40, endpoint=False)
    z0, z1 = 1.0, 2.0
    wall_x = [np.stack([np.full_like(s, 5.0), 4.0 + s, np.full_like(s, z)], axis=1) for z in (z0, z1)]
    wall_y = [np.stack([4.0 + s, np.full_like(s, 5.0), np.full_like(s, z)], axis=1) for z in (z0, z1)]
    zs = np.linspace(z0, z1, 20)
    verticals = [np.stack([np.full_like(zs, 5.0), np.full_like(zs, 4.0), zs], axis=1),
                 np.stack([np.full_like(zs, 4.0), np.full_like(zs, 5.0), zs], axis=1)]
    pts = np.vstack(wall_x + wall_y + verticals)
    fitted = fit_hole_planes(pts, rng=np.random.default_rng(0), **KW)
    assert not fitted.planar
    assert len(fitted.segments) == 2
    normals = np.array(sorted(tuple(np.abs(seg.plane.normal)) for seg in fitted.segments))
    np.testing.assert_allclose(normals, [[0.0, 1.0, 0.0], [1.0, 0.0, 0.0]], atol=0.05)


def test_collinear_boundary_is_degenerate():
    pts = np.stack([np.linspace(0, 1, 30), np.linspace(0, 2, 30), np.full(30, 1.0)], axis=1)
    assert is_degenerate(pts)
    assert fit_hole_planes(pts, rng=np.random.default_rng(0), **KW) is None
