import numpy as np
import pytest
from holefill.occupancy import GridConfig, OccupancyGrid
from scan_area_planner.errors import PlannerError
from scan_area_planner.occupancy import build_occupancy


def _single_voxel_cloud() -> np.ndarray:
    """A cloud whose dilated sight grid (0.1 m voxels) blocks exactly the cube [0.9, 1.2]^3 around (1, 1, 1)."""
    return np.array([[1.05, 1.05, 1.05], [0.0, 0.0, 0.0], [2.0, 2.0, 2.0]])


def test_sight_is_blocked_only_by_segments_crossing_an_occupied_voxel():
    occ = build_occupancy(_single_voxel_cloud(), voxel_m=0.1, clearance_m=0.3)
    starts = np.array([[0.5, 0.5, 0.5], [0.5, 1.05, 1.05], [1.05, 0.5, 1.6], [1.6, 1.6, 1.6]])
    ends = np.array([[1.6, 1.6, 1.6], [0.85, 1.05, 1.05], [1.05, 1.6, 1.6], [1.0, 1.0, 1.0]])
    assert occ.blocked(starts, ends).tolist() == [True, False, False, True]


def test_a_viewpoint_the_planner_finds_clear_is_free_in_the_trajectory_grid(default_room):
    occ = build_occupancy(default_room.points_m, voxel_m=0.1, clearance_m=0.5)
    flight = OccupancyGrid.from_points(default_room.points_m, GridConfig(clearance_m=0.5))
    probes = np.random.default_rng(2).uniform([0.0, 0.0, 0.0], [10.0, 8.0, 3.0], size=(4000, 3))
    clear = ~occ.too_close(probes, 0.55)
    assert 500 < clear.sum() < len(probes)
    assert flight.is_free(probes[clear]).all()
    assert occ.clearance_m(probes[clear]).min() >= 0.55


def test_free_space_is_connected_through_free_flight_cells(default_room):
    occ = build_occupancy(default_room.points_m, voxel_m=0.1, clearance_m=0.3)
    assert occ.flight.is_free(occ.flight.center_of(np.argwhere(occ.free))).all()


def test_free_space_is_the_inside_of_the_room(default_room):
    occ = build_occupancy(default_room.points_m, voxel_m=0.1, clearance_m=0.3)
    probes = np.array([[5.0, 4.0, 1.5], [12.0, 4.0, 1.5], [5.0, 4.0, 4.5], [0.1, 4.0, 1.5]])
    assert occ.in_free_space(probes).tolist() == [True, False, False, False]


def test_the_inside_of_a_closed_box_is_not_the_drones_free_space(default_room, box_factory):
    box = box_factory((1.2, 1.2, 1.2)) + np.array([2.0, 2.0, 0.5])
    occ = build_occupancy(np.vstack([default_room.points_m, box]), voxel_m=0.1, clearance_m=0.3)
    assert occ.in_free_space(np.array([[2.6, 2.6, 1.1], [6.0, 5.0, 1.5]])).tolist() == [False, True]


def test_clearance_is_the_distance_to_the_nearest_point(default_room):
    occ = build_occupancy(default_room.points_m, voxel_m=0.1, clearance_m=0.3)
    assert occ.clearance_m(np.array([[5.0, 4.0, 0.4]]))[0] == pytest.approx(0.4, abs=1e-6)


def test_a_cloud_of_two_points_is_rejected():
    with pytest.raises(PlannerError, match="2 finite points"):
        build_occupancy(np.zeros((2, 3)), voxel_m=0.1, clearance_m=0.3)
