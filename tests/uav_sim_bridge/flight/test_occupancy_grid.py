"""Occupancy grid: inflation by clearance, bounds, line of sight."""

from __future__ import annotations

import numpy as np
import pytest
from uav_sim_bridge.flight.errors import PlanningError
from uav_sim_bridge.flight.occupancy_grid import GridConfig, OccupancyGrid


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
    with pytest.raises(PlanningError):
        OccupancyGrid.from_points(np.empty((0, 3)))


def test_config_rejects_a_non_positive_resolution() -> None:
    with pytest.raises(ValueError, match="resolution_m"):
        GridConfig(resolution_m=0.0)


def test_voxel_traversal_agrees_with_dense_sampling() -> None:
    rng = np.random.default_rng(7)
    blocked = rng.random((20, 20, 20)) < 0.04
    grid = OccupancyGrid(blocked, [0.0, 0.0, 0.0], 0.1)
    a = rng.uniform(0.0, 2.0, size=(400, 3))
    b = rng.uniform(0.0, 2.0, size=(400, 3))
    fast = grid.segments_free(a, b)
    t = np.linspace(0.0, 1.0, 2000)[None, :, None]
    samples = (a[:, None] + t * (b - a)[:, None]).reshape(-1, 3)
    dense = grid.is_free(samples).reshape(400, -1).all(axis=1)
    assert np.array_equal(fast, dense)
    assert 0 < fast.sum() < len(fast)
