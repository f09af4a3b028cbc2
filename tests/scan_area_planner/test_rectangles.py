import numpy as np
import pytest
from scan_area_planner.rectangles import bounding_rectangle, inside_polygon, plane_basis, split_rectangle


def _gap_points():
    y, z = np.meshgrid(np.linspace(3.0, 4.5, 16), np.linspace(1.0, 2.0, 11))
    return np.stack([np.full(y.size, 10.0), y.ravel(), z.ravel()], axis=1)


def test_plane_basis_is_horizontal_then_up():
    u, v = plane_basis(np.array([-1.0, 0.0, 0.0]))
    assert u[2] == pytest.approx(0.0) and v == pytest.approx([0.0, 0.0, 1.0])
    assert np.cross(u, v) == pytest.approx([-1.0, 0.0, 0.0])


def test_bounding_rectangle_of_a_wall_gap_is_analytic():
    rect = bounding_rectangle(_gap_points(), np.array([10.0, 3.0, 1.0]), np.array([-1.0, 0.0, 0.0]), min_size_m=0.1)
    assert rect.center_m == pytest.approx([10.0, 3.75, 1.5])
    assert (rect.half_width_m, rect.half_height_m) == pytest.approx((0.75, 0.5))
    corners = {tuple(np.round(c, 6)) for c in rect.corners_m}
    assert corners == {(10.0, 3.0, 1.0), (10.0, 4.5, 1.0), (10.0, 4.5, 2.0), (10.0, 3.0, 2.0)}


def test_large_rectangle_splits_into_footprints_no_larger_than_the_sensor():
    y, z = np.meshgrid(np.linspace(0.0, 5.0, 11), np.linspace(0.0, 2.5, 6))
    pts = np.stack([np.full(y.size, 0.0), y.ravel(), z.ravel()], axis=1)
    rect = bounding_rectangle(pts, pts[0], np.array([1.0, 0.0, 0.0]), min_size_m=0.1)
    tiles = split_rectangle(rect, 3.4641, 2.0)
    assert len(tiles) == 4
    assert all(2 * t.half_width_m <= 3.4641 and 2 * t.half_height_m <= 2.0 for t in tiles)
    area = sum(4 * t.half_width_m * t.half_height_m for t in tiles)
    assert area == pytest.approx(5.0 * 2.5)


def test_tiles_outside_an_l_shaped_hole_are_dropped():
    loop = np.array([[0, 0, 0], [0, 4, 0], [0, 4, 1], [0, 1, 1], [0, 1, 4], [0, 0, 4]], dtype=float)
    dense = np.vstack([np.linspace(loop[i], loop[(i + 1) % 6], 20, endpoint=False) for i in range(6)])
    rect = bounding_rectangle(dense, dense[0], np.array([1.0, 0.0, 0.0]), min_size_m=0.1)
    tiles = split_rectangle(rect, 1.0, 1.0, dense)
    assert len(tiles) == 7  # of the 4 x 4 grid only the L's 7 cells hold hole


def test_even_odd_polygon_test_on_an_l_shape():
    loop = np.array([[0, 0], [4, 0], [4, 1], [1, 1], [1, 4], [0, 4]], dtype=float)
    probes = np.array([[0.5, 0.5], [3.5, 0.5], [0.5, 3.5], [2.5, 2.5], [5.0, 0.5]])
    assert inside_polygon(probes, loop).tolist() == [True, True, True, False, False]
