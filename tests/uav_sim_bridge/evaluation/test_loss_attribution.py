"""Loss attribution: each unfilled reachable truth sample gets the first cause that applies."""

from __future__ import annotations

import numpy as np
import pytest
from uav_sim_bridge.evaluation.coverage import TruthSamples
from uav_sim_bridge.evaluation.loss_attribution import CAUSES, SensorReach, attribute_losses, inside_loops
from uav_sim_bridge.raycast import MeshRaycaster

from .conftest import hole_loop

#: In front of the hole (the wall is y = 2, the hole x in [-0.5, 0.5], z in [1, 2]), 2 m away.
FRONT = np.array([[0.0, 0.0, 1.5]])


def _truth(wall) -> TruthSamples:
    n = len(wall.truth_m)
    normals = np.tile([0.0, -1.0, 0.0], (n, 1))
    return TruthSamples(wall.truth_m, np.zeros(n, np.int64), np.full(n, 1e-4), np.ones(n, bool), normals)


def _box(lo: list[float], hi: list[float]) -> MeshRaycaster:
    """A closed axis-aligned box as 12 triangles."""
    corners = np.array([[x, y, z] for x in (lo[0], hi[0]) for y in (lo[1], hi[1]) for z in (lo[2], hi[2])])
    faces = [(0, 1, 3), (0, 3, 2), (4, 6, 7), (4, 7, 5), (0, 4, 5), (0, 5, 1),
             (2, 3, 7), (2, 7, 6), (0, 2, 6), (0, 6, 4), (1, 5, 7), (1, 7, 3)]
    return MeshRaycaster(corners, np.array(faces))


def _main(wall, **kwargs) -> str:
    truth = _truth(wall)
    filled = np.zeros(len(truth.points_m), dtype=bool)
    result = attribute_losses(truth, filled, kwargs.pop("loops", [hole_loop()]), kwargs.pop("planned", [True]),
                              kwargs.pop("positions", FRONT), SensorReach(), **kwargs)
    assert sum(result.lost_m2.values()) == pytest.approx(result.reachable_area_m2)
    (hole,) = result.holes
    assert hole.main_cause is not None
    return hole.main_cause


def test_an_undetected_hole_is_not_detected(wall) -> None:
    assert _main(wall, loops=[], planned=[]) == "not_detected"


def test_a_detected_hole_without_a_cluster_is_not_planned(wall) -> None:
    assert _main(wall, planned=[False]) == "not_planned"


def test_scans_far_away_are_out_of_range(wall) -> None:
    assert _main(wall, positions=np.array([[0.0, -8.0, 1.5]])) == "out_of_range"


def test_scans_straight_below_see_nothing_of_a_level_lidar(wall) -> None:
    assert _main(wall, positions=np.array([[0.0, 1.6, -1.5]])) == "outside_fov"


def test_scans_in_the_plane_of_the_wall_are_grazing(wall) -> None:
    assert _main(wall, positions=np.array([[-3.0, 2.0, 1.5]])) == "grazing"


def test_a_plate_between_scan_and_hole_occludes_it(wall) -> None:
    plate = _box([-1.5, 0.9, -0.5], [1.5, 1.0, 3.5])
    assert _main(wall, raycaster=plate) == "occluded"


def test_a_seen_but_unhit_hole_is_sparse(wall) -> None:
    assert _main(wall, raycaster=_box([-3.0, 5.0, 0.0], [3.0, 5.1, 3.0])) == "sparse"


def test_a_hole_sealed_in_a_box_is_beyond_the_sensor(wall) -> None:
    sealed = _box([-1.0, 1.8, 0.5], [1.0, 2.2, 2.5])
    assert _main(wall, raycaster=sealed) == "beyond_sensor"


def test_filled_and_unreachable_samples_lose_nothing(wall) -> None:
    truth = _truth(wall)
    filled = truth.points_m[:, 0] < 0.0
    truth = TruthSamples(truth.points_m, truth.hole_id, truth.area_m2, truth.points_m[:, 2] < 1.5, truth.normals)
    result = attribute_losses(truth, filled, [], [], FRONT, SensorReach())
    open_reachable = truth.reachable & ~filled
    assert (result.sample_cause >= 0).sum() == open_reachable.sum()
    assert result.lost_m2["not_detected"] == pytest.approx(truth.area_m2[open_reachable].sum())
    report = result.to_dict()
    assert report["lost_area_m2"] == pytest.approx(report["reachable_area_m2"] - report["filled_area_m2"])
    assert set(report["lost_m2"]) == set(CAUSES)


def test_inside_loops_respects_the_depth_window(wall) -> None:
    points = np.array([[0.0, 2.0, 1.5], [0.0, 2.8, 1.5], [0.0, 4.0, 1.5], [1.5, 2.0, 1.5]])
    inside = inside_loops(points, [hole_loop()], depth_window_m=1.0)
    assert inside[:, 0].tolist() == [True, True, False, False]


def test_the_nearest_loop_plane_owns_a_point_held_by_two() -> None:
    square = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
    top = np.column_stack([square, np.full(4, 2.3)])
    underside = np.column_stack([square, np.full(4, 1.3)])
    again = np.column_stack([square * 1.1, np.full(4, 2.35)])
    points = np.array([[0.0, 0.0, 1.3], [0.0, 0.0, 2.3], [0.0, 0.0, 1.8]])
    inside = inside_loops(points, [top, underside, again], depth_window_m=1.0)
    assert inside.tolist() == [[False, True, False], [True, False, True], [True, True, True]]
