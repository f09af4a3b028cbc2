import numpy as np
import pytest
from scan_area_planner.errors import PlannerError
from scan_area_planner.occupancy import build_occupancy, segments_blocked


def test_segment_walk_hits_an_occupied_voxel_only_when_crossing_it():
    occ = np.zeros((10, 10, 10), dtype=bool)
    occ[5, 5, 5] = True
    origin = np.zeros(3)
    starts = np.array([[0.5, 0.5, 0.5], [0.5, 0.5, 0.5], [5.5, 0.5, 5.5], [9.5, 9.5, 9.5]])
    ends = np.array([[9.5, 9.5, 9.5], [9.5, 0.5, 9.5], [5.5, 9.5, 5.5], [5.6, 5.6, 5.6]])
    assert segments_blocked(occ, origin, 1.0, starts, ends).tolist() == [True, False, True, True]


def test_segment_stopping_short_of_the_voxel_is_free():
    occ = np.zeros((10, 10, 10), dtype=bool)
    occ[5, 5, 5] = True
    assert not segments_blocked(occ, np.zeros(3), 1.0, np.array([[0.5, 5.5, 5.5]]), np.array([[4.9, 5.5, 5.5]]))[0]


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
