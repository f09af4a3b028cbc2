"""Path planner: collision-free shortened paths and the GTSP cost matrix."""

from __future__ import annotations

import numpy as np
import pytest
from holefill.occupancy import OccupancyGrid
from uav_sim_bridge.flight.errors import PlanningError
from uav_sim_bridge.flight.path_planner import PathPlanner, PlannerConfig, pairwise_path_lengths


def _polyline_free(grid: OccupancyGrid, pts: np.ndarray) -> bool:
    return bool(grid.segments_free(pts[:-1], pts[1:]).all())


def test_visible_goal_gives_the_straight_segment(room_planner: PathPlanner) -> None:
    path = room_planner.plan([1.5, 1.5, 1.5], [4.0, 5.0, 1.2])
    assert len(path.points_m) == 2
    assert path.length_m == pytest.approx(np.linalg.norm([2.5, 3.5, -0.3]))


def test_path_through_the_door_is_free_and_near_optimal(room_planner: PathPlanner, room_grid: OccupancyGrid) -> None:
    a, b = np.array([2.0, 1.5, 1.5]), np.array([8.0, 1.5, 1.5])
    path = room_planner.plan(a, b)
    assert _polyline_free(room_grid, path.points_m)
    assert np.allclose(path.points_m[0], a) and np.allclose(path.points_m[-1], b)
    # The clearance leaves the door free for y in about [4.17, 4.83] and the wall's band blocked
    # for x in about [4.43, 5.57]: the taut string bends around the band's two lower corners.
    c1, c2 = np.array([4.43, 4.17, 1.5]), np.array([5.57, 4.17, 1.5])
    taut = np.linalg.norm(c1 - a) + np.linalg.norm(c2 - c1) + np.linalg.norm(b - c2)
    assert taut - 0.1 <= path.length_m <= 1.1 * taut


def test_blocked_start_is_refused(room_planner: PathPlanner) -> None:
    with pytest.raises(PlanningError, match="clearance"):
        room_planner.plan([5.0, 1.0, 1.5], [2.0, 2.0, 1.5])


def test_cost_matrix_is_euclidean_where_visible_and_the_path_length_otherwise(
    room_planner: PathPlanner, room_grid: OccupancyGrid
) -> None:
    pts = np.array([[2.0, 1.5, 1.5], [8.0, 1.5, 1.5], [2.0, 3.0, 1.0], [8.0, 2.5, 2.0]])
    cost = room_planner.pairwise_lengths(pts)
    assert np.allclose(cost, cost.T)
    assert np.allclose(np.diag(cost), 0.0)
    assert cost[0, 2] == pytest.approx(np.linalg.norm(pts[0] - pts[2]))
    assert cost[0, 1] > np.linalg.norm(pts[0] - pts[1]) + 1.0


def test_cost_matrix_holds_the_length_of_every_flown_leg(room_planner: PathPlanner, room_grid: OccupancyGrid) -> None:
    rng = np.random.default_rng(5)
    pts = rng.uniform([0.5, 0.5, 0.5], [9.5, 5.5, 2.5], size=(60, 3))
    pts = pts[room_grid.is_free(pts)][:24]
    cost = room_planner.pairwise_lengths(pts)
    blocked = 0
    for i in range(len(pts)):
        for j in range(i + 1, len(pts)):
            leg = room_planner.plan(pts[i], pts[j])
            back = room_planner.plan(pts[j], pts[i])
            assert _polyline_free(room_grid, leg.points_m)
            assert np.array_equal(back.points_m, leg.points_m[::-1])
            assert cost[i, j] == cost[j, i] == leg.length_m == back.length_m
            assert leg.length_m == pytest.approx(np.linalg.norm(np.diff(leg.points_m, axis=0), axis=1).sum())
            blocked += len(leg.points_m) > 2
    assert blocked > 20


def test_cost_matrix_marks_blocked_points_unreachable(room_grid: OccupancyGrid) -> None:
    cfg = PlannerConfig(unreachable_cost_m=1e5)
    cost = pairwise_path_lengths(room_grid, [[2.0, 1.5, 1.5], [5.0, 1.0, 1.5]], cfg)
    assert cost[0, 1] == 1e5 and cost[1, 0] == 1e5


def test_disconnected_space_has_no_path() -> None:
    blocked = np.zeros((30, 10, 10), dtype=bool)
    blocked[:, :, :1] = blocked[:, :, -1:] = True
    blocked[15, :, :] = True  # a wall with no door
    planner = PathPlanner(OccupancyGrid(blocked, [0.0, 0.0, 0.0], 0.2))
    with pytest.raises(PlanningError, match="no collision-free path"):
        planner.plan([1.0, 1.0, 1.0], [5.0, 1.0, 1.0])


def test_open_space_gets_one_node_per_wide_block() -> None:
    blocked = np.zeros((40, 40, 40), dtype=bool)
    for axis in range(3):
        blocked[(slice(None),) * axis + (0,)] = blocked[(slice(None),) * axis + (-1,)] = True
    planner = PathPlanner(OccupancyGrid(blocked, [0.0, 0.0, 0.0], 0.2))
    # Blocks of 4 cells; the 3 x 3 x 3 blocks of 8 cells clear of the walls get one node each.
    assert len(planner.nodes_m) == 10**3 - 27 * 8 + 27
    cost = planner.pairwise_lengths([[1.0, 1.0, 1.0], [7.0, 7.0, 7.0], [1.0, 7.0, 1.0]])
    assert cost[0, 1] == pytest.approx(np.sqrt(3 * 36.0))
