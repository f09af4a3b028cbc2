"""Truth holes on hand-made scenes whose answer is known analytically."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from uav_sim_bridge.scene.errors import SceneError
from uav_sim_bridge.scene.survey import ScannerConfig
from uav_sim_bridge.scene.truth import Truth, TruthConfig, compute_truth, sample_surface

from .conftest import HEIGHT_M, PILLAR, ROOM_M, STATION, empty_room

FULL_SPHERE = ScannerConfig(min_elevation_deg=-90.0, max_incidence_deg=89.5)
FINE = TruthConfig(sample_spacing_m=0.03)


def _shoelace(poly: np.ndarray) -> float:
    x, y = poly[:, 0], poly[:, 1]
    return 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))


def _pillar_shadow_area_m2() -> float:
    """Floor + ceiling wedge behind the pillar, the lit wall strip, and the two back faces."""
    lo, hi = PILLAR
    a, b = np.array([hi, lo]), np.array([lo, hi])  # silhouette corners seen from the station
    s = STATION[:2]
    exits = []
    for corner in (a, b):
        d = corner - s
        t = (ROOM_M - s[0]) / d[0]
        exit_ = s + t * d
        assert exit_[1] < ROOM_M  # both shadow rays leave through the wall x = 10
        exits.append(exit_)
    wedge = _shoelace(np.array([a, exits[0], exits[1], b, [hi, hi]]))
    wall = (exits[1][1] - exits[0][1]) * HEIGHT_M
    back_faces = 2 * (hi - lo) * HEIGHT_M
    return 2 * wedge + wall + back_faces


@pytest.fixture(scope="module")
def pillar_truth() -> Truth:
    """The truth of the pillar room surveyed from its one station (computed once)."""
    from .conftest import pillar_room_mesh

    v, f = pillar_room_mesh()
    return compute_truth(v, f, STATION[None, :], FULL_SPHERE, FINE)


def test_pillar_shadow_is_the_one_hole_with_its_analytic_area(pillar_truth: Truth) -> None:
    truth = pillar_truth
    assert len(truth.holes) == 1
    expected = _pillar_shadow_area_m2()
    assert truth.holes[0].area_m2 == pytest.approx(expected, rel=0.05)
    assert truth.holes[0].reachable


def test_faces_hidden_inside_the_pillar_are_interior_not_holes(pillar_truth: Truth) -> None:
    truth = pillar_truth
    footprint = (PILLAR[1] - PILLAR[0]) ** 2
    assert truth.summary["interior_area_m2"] == pytest.approx(2 * footprint, rel=0.15)
    lo, hi = PILLAR
    inside = np.all((truth.samples_m[:, :2] > lo + 0.01) & (truth.samples_m[:, :2] < hi - 0.01), axis=1)
    assert not inside.any()


def test_hole_boundary_is_seen_surface_along_the_shadow_edge(pillar_truth: Truth) -> None:
    truth = pillar_truth
    boundary = truth.hole_boundary(0)
    assert len(boundary) > 100
    samples = truth.hole_samples(0)
    gap = np.min(np.linalg.norm(boundary[:, None, :] - samples[None, ::50, :], axis=2), axis=1)
    assert np.median(gap) < 0.3  # boundary hugs the hole, it is not scattered over the room


def test_tripod_blind_cone_leaves_a_floor_disc_of_analytic_area() -> None:
    v, f = empty_room()
    scanner = ScannerConfig(min_elevation_deg=-60.0, max_incidence_deg=89.5)
    truth = compute_truth(v, f, np.array([[5.0, 5.0, 1.5]]), scanner, FINE)
    radius = 1.5 / np.tan(np.deg2rad(60.0))
    assert len(truth.holes) == 1
    assert truth.holes[0].area_m2 == pytest.approx(np.pi * radius**2, rel=0.05)
    np.testing.assert_allclose(truth.holes[0].centroid_m, (5.0, 5.0, 0.0), atol=0.05)


def test_opposed_surfaces_under_a_low_slab_are_separate_unreachable_holes(slab_room) -> None:
    v, f = slab_room
    truth = compute_truth(v, f, STATION[None, :], FULL_SPHERE, FINE)
    under = [h for h in truth.holes
             if 1.3 < h.centroid_m[0] < 3.7 and 6.3 < h.centroid_m[1] < 8.7 and h.area_m2 > 3.0]
    assert len(under) == 2
    heights = sorted(h.centroid_m[2] for h in under)
    assert heights[0] == pytest.approx(0.0, abs=0.01)
    assert heights[1] == pytest.approx(0.06, abs=0.01)
    assert not any(h.reachable for h in under)


def test_surface_samples_carry_the_whole_mesh_area(pillar_room) -> None:
    v, f = pillar_room
    samples = sample_surface(v, f, 0.05)
    total = 2 * ROOM_M**2 + 4 * ROOM_M * HEIGHT_M + 4 * (PILLAR[1] - PILLAR[0]) * HEIGHT_M
    assert samples.area_m2.sum() == pytest.approx(total, rel=1e-9)
    assert len(samples.points_m) == pytest.approx(total / 0.05**2, rel=0.05)
    np.testing.assert_allclose(np.linalg.norm(samples.normals, axis=1), 1.0)


def test_save_load_round_trip_is_byte_reproducible(pillar_room, tmp_path: Path) -> None:
    v, f = pillar_room
    truth = compute_truth(v, f, STATION[None, :], FULL_SPHERE, TruthConfig(sample_spacing_m=0.06))
    (tmp_path / "a").mkdir()
    (tmp_path / "b").mkdir()
    truth.save(tmp_path / "a")
    truth.save(tmp_path / "b")
    for name in ("truth.npz", "truth.json"):
        assert (tmp_path / "a" / name).read_bytes() == (tmp_path / "b" / name).read_bytes()
    back = Truth.load(tmp_path / "a")
    np.testing.assert_array_equal(back.samples_m, truth.samples_m)
    np.testing.assert_array_equal(back.boundary_hole, truth.boundary_hole)
    assert back.holes == truth.holes


def test_loading_a_missing_truth_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match=r"truth\.npz"):
        Truth.load(tmp_path)


def test_zero_stations_is_an_error(pillar_room) -> None:
    v, f = pillar_room
    with pytest.raises(SceneError, match="no survey stations"):
        compute_truth(v, f, np.zeros((0, 3)), FULL_SPHERE, FINE)
