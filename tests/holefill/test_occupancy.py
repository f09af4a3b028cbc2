"""Occupancy grid: the clearance model, bounds, line of sight."""

from __future__ import annotations

import numpy as np
import pytest
from holefill.errors import OccupancyError
from holefill.occupancy import GridConfig, OccupancyGrid
from scipy.spatial import cKDTree


def _plane(corner: tuple[float, float, float], u: tuple[float, float, float], v: tuple[float, float, float]) -> np.ndarray:
    """Points every 0.1 m on the parallelogram corner + s u + t v, s, t in [0, 1]."""
    nu = round(np.linalg.norm(u) / 0.1) + 1
    nv = round(np.linalg.norm(v) / 0.1) + 1
    s, t = np.meshgrid(np.linspace(0, 1, nu), np.linspace(0, 1, nv), indexing="ij")
    return np.asarray(corner) + s.reshape(-1, 1) * np.asarray(u) + t.reshape(-1, 1) * np.asarray(v)


@pytest.fixture(scope="module")
def room_cloud() -> np.ndarray:
    """A 10 x 6 x 3 m box room split at x = 5 m by a wall with a door for y in (3.6, 5.4)."""
    faces = [
        _plane((0, 0, 0), (10, 0, 0), (0, 6, 0)), _plane((0, 0, 3), (10, 0, 0), (0, 6, 0)),
        _plane((0, 0, 0), (0, 6, 0), (0, 0, 3)), _plane((10, 0, 0), (0, 6, 0), (0, 0, 3)),
        _plane((0, 0, 0), (10, 0, 0), (0, 0, 3)), _plane((0, 6, 0), (10, 0, 0), (0, 0, 3)),
    ]
    wall = _plane((5, 0, 0), (0, 6, 0), (0, 0, 3))
    faces.append(wall[(wall[:, 1] <= 3.6 + 1e-9) | (wall[:, 1] >= 5.4 - 1e-9)])
    return np.vstack(faces)


@pytest.fixture(scope="module")
def room_grid(room_cloud: np.ndarray) -> OccupancyGrid:
    """The room at 0.2 m with 0.4 m clearance."""
    return OccupancyGrid.from_points(room_cloud, GridConfig(resolution_m=0.2, clearance_m=0.4))


def test_every_point_of_a_free_cell_keeps_the_clearance(room_cloud: np.ndarray, room_grid: OccupancyGrid) -> None:
    rng = np.random.default_rng(3)
    free = np.argwhere(~room_grid.blocked)
    cells = free[rng.integers(0, len(free), 4000)]
    corners = room_grid.origin_m + (cells + rng.integers(0, 2, (len(cells), 3))) * room_grid.resolution_m
    inner = room_grid.origin_m + (cells + rng.random((len(cells), 3))) * room_grid.resolution_m
    distance, _ = cKDTree(room_cloud).query(np.vstack([corners, inner]))
    assert distance.min() >= 0.4 - 1e-9


def test_free_cells_reach_to_the_clearance_plus_a_cell_diagonal(room_cloud: np.ndarray, room_grid: OccupancyGrid) -> None:
    centres = room_grid.center_of(np.argwhere(room_grid.blocked))
    inside = np.all((centres > 0.0) & (centres < [10.0, 6.0, 3.0]), axis=1)
    distance, _ = cKDTree(room_cloud).query(centres[inside])
    # A blocked cell's centre lies within clearance + half a diagonal of a point.
    assert distance.max() < 0.4 + 0.5 * 0.2 * np.sqrt(3.0) + 1e-9


def test_cells_near_points_are_blocked_and_far_cells_free(room_grid: OccupancyGrid) -> None:
    free = room_grid.is_free([[2.5, 3.0, 1.5], [5.0, 2.0, 1.5], [2.5, 3.0, 0.3], [7.5, 0.3, 1.5]])
    assert free.tolist() == [True, False, False, False]


def test_clearance_radius_sets_the_blocked_band() -> None:
    wall = np.c_[np.zeros(400), np.repeat(np.linspace(-2, 2, 20), 20), np.tile(np.linspace(-2, 2, 20), 20)]
    grid = OccupancyGrid.from_points(wall, GridConfig(resolution_m=0.05, clearance_m=0.5, margin_m=1.5))
    xs = np.arange(0.05, 1.4, 0.05)
    free = grid.is_free(np.c_[xs, np.zeros_like(xs), np.zeros_like(xs)])
    first_free = xs[np.argmax(free)]
    assert 0.5 <= first_free <= 0.5 + 0.1


def test_points_outside_the_grid_are_not_free(room_grid: OccupancyGrid) -> None:
    assert not room_grid.is_free([[50.0, 3.0, 1.5]])[0]


def test_line_of_sight_is_blocked_by_the_wall_and_free_through_the_door(room_grid: OccupancyGrid) -> None:
    assert not room_grid.segment_free([2.0, 1.5, 1.5], [8.0, 1.5, 1.5])
    assert room_grid.segment_free([2.0, 4.5, 1.5], [8.0, 4.5, 1.5])


def test_pairwise_line_of_sight_matches_single_segments(room_grid: OccupancyGrid) -> None:
    pts = np.array([[2.0, 1.5, 1.5], [8.0, 1.5, 1.5], [2.0, 4.5, 1.5], [8.0, 4.5, 1.5]])
    table = room_grid.pairwise_free(pts)
    for i in range(4):
        for j in range(4):
            assert table[i, j] == (i == j or room_grid.segment_free(pts[i], pts[j]))


def test_nearest_free_moves_a_blocked_point_out_of_the_clearance(room_grid: OccupancyGrid) -> None:
    p = room_grid.nearest_free([2.0, 2.0, 0.2])
    assert room_grid.is_free(p)[0]
    assert np.linalg.norm(p - [2.0, 2.0, 0.2]) < 0.8


def test_empty_cloud_is_refused() -> None:
    with pytest.raises(OccupancyError, match="empty cloud"):
        OccupancyGrid.from_points(np.empty((0, 3)))


def test_config_rejects_a_non_positive_resolution() -> None:
    with pytest.raises(ValueError, match="resolution_m"):
        GridConfig(resolution_m=0.0)


@pytest.mark.parametrize(("cells", "density"), [(20, 0.04), (60, 0.0002)])
def test_voxel_traversal_agrees_with_dense_sampling(cells: int, density: float) -> None:
    # Sparse obstacles make the walk jump through open cubes; dense ones keep it stepping.
    rng = np.random.default_rng(7)
    blocked = rng.random((cells, cells, cells)) < density
    grid = OccupancyGrid(blocked, [0.0, 0.0, 0.0], 0.1)
    size = 0.1 * cells
    a = rng.uniform(0.0, size, size=(400, 3))
    b = rng.uniform(0.0, size, size=(400, 3))
    fast = grid.segments_free(a, b)
    t = np.linspace(0.0, 1.0, 2500)[None, :, None]
    samples = (a[:, None] + t * (b - a)[:, None]).reshape(-1, 3)
    dense = grid.is_free(samples).reshape(400, -1).all(axis=1)
    assert np.array_equal(fast, dense)
    assert 0 < fast.sum() < len(fast)


def test_a_larger_clearance_only_blocks_more_cells(room_cloud: np.ndarray, room_grid: OccupancyGrid) -> None:
    wider = OccupancyGrid.from_points(room_cloud, GridConfig(resolution_m=0.2, clearance_m=0.5))
    assert np.array_equal(wider.origin_m, room_grid.origin_m)
    assert not (room_grid.blocked & ~wider.blocked).any()
    assert (wider.blocked & ~room_grid.blocked).any()


def test_line_of_sight_is_the_same_in_both_directions() -> None:
    # Segments between cell centres pass exactly through cell corners and edges.
    rng = np.random.default_rng(11)
    blocked = rng.random((24, 24, 24)) < 0.03
    grid = OccupancyGrid(blocked, [0.0, 0.0, 0.0], 0.1)
    free = np.argwhere(~blocked)
    a = grid.center_of(free[rng.integers(0, len(free), 3000)])
    b = grid.center_of(free[rng.integers(0, len(free), 3000)])
    assert np.array_equal(grid.segments_free(a, b), grid.segments_free(b, a))
