"""The whole detector on clouds whose holes are known."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from hole_detector.config import DetectorConfig
from hole_detector.errors import DetectorError
from hole_detector.pipeline import detect_holes


def radial(points: np.ndarray, centre: tuple[float, float] = (0.5, 0.5)) -> np.ndarray:
    return np.linalg.norm(points[:, :2] - np.asarray(centre), axis=1)


def test_planar_annulus_gives_its_one_loop(make_annulus) -> None:
    points = make_annulus()
    result = detect_holes(points)
    assert len(result.holes) == 1
    hole = result.holes[0]
    r = radial(hole.boundary_m)
    assert np.all(np.abs(r - 0.15) < 0.02)
    assert np.allclose(hole.centroid_m[:2], 0.5, atol=0.01)
    assert 2 * np.pi * 0.15 * 0.95 < hole.length_m < 2 * np.pi * 0.15 * 1.3
    closed = np.vstack([hole.boundary_m, hole.boundary_m[:1]])
    assert np.linalg.norm(np.diff(closed, axis=0), axis=1).max() < 0.04
    assert np.array_equal(points[hole.indices], hole.boundary_m)
    assert result.params["outer_boundaries_dropped"] == 1


def test_outer_border_is_a_loop_when_not_excluded(make_annulus) -> None:
    result = detect_holes(make_annulus(), DetectorConfig(exclude_outer_boundaries=False))
    assert len(result.holes) == 2
    inner, outer = sorted(result.holes, key=lambda h: h.length_m)
    assert np.all(np.abs(radial(inner.boundary_m) - 0.15) < 0.02)
    assert np.all(np.abs(outer.boundary_m[:, :2] - 0.5).max(axis=1) > 0.46)


def test_outer_border_is_strongly_outward(make_annulus) -> None:
    result = detect_holes(make_annulus(), DetectorConfig(outer_boundary_cosine=-0.8))
    assert len(result.holes) == 1
    assert result.params["outer_boundaries_dropped"] == 1


def test_plate_without_holes_gives_none(plate) -> None:
    assert detect_holes(plate).holes == ()


def test_closed_sphere_has_no_holes() -> None:
    n = 6000
    i = np.arange(n) + 0.5
    z = 1.0 - 2.0 * i / n
    phi = np.pi * (1.0 + 5**0.5) * i + np.random.default_rng(4).normal(0.0, 0.01, n)
    rho = np.sqrt(1.0 - z * z)
    result = detect_holes(np.column_stack([rho * np.cos(phi), rho * np.sin(phi), z]))
    assert result.holes == ()


def test_large_offsets_give_the_same_loop(make_annulus) -> None:
    points = make_annulus()
    near = detect_holes(points)
    far = detect_holes(points + np.array([4.5e5, 5.4e6, 120.0]))
    assert len(far.holes) == 1
    assert np.array_equal(np.sort(near.holes[0].indices), np.sort(far.holes[0].indices))


def test_holes_smaller_than_the_minimum_are_dropped(make_annulus) -> None:
    points = make_annulus(hole_radius_m=0.05)
    assert len(detect_holes(points).holes) == 1
    assert detect_holes(points, DetectorConfig(min_hole_radius_m=0.1)).holes == ()


def test_duplicates_and_non_finite_points_are_handled(make_annulus) -> None:
    points = make_annulus()
    dirty = np.vstack([points, points[:500], [[np.nan, 0.0, 0.0], [np.inf, 1.0, 2.0]]])
    result = detect_holes(dirty)
    assert len(result.holes) == 1
    assert any("non-finite" in w for w in result.warnings)
    assert any("duplicate" in w for w in result.warnings)
    assert np.isnan(result.probabilities.combined[-2:]).all()
    assert np.array_equal(result.probabilities.combined[len(points) : len(points) + 500], result.probabilities.combined[:500])
    assert result.holes[0].indices.max() < len(points)


def test_near_duplicates_merge_and_points_sharing_only_x_do_not(make_annulus) -> None:
    points = make_annulus()
    twins = points[:300] + np.array([0.0, 4e-8, -4e-8])
    same_x = points[300:600] * np.array([1.0, 0.0, 1.0]) + np.array([0.0, 2.0, 0.0])
    result = detect_holes(np.vstack([points, twins, same_x]), DetectorConfig(duplicate_tolerance_m=1e-7))
    assert result.params["distinct_points"] == len(points) + 300
    assert "merged 300 duplicate points" in result.warnings
    assert np.array_equal(result.probabilities.combined[len(points) : len(points) + 300], result.probabilities.combined[:300])


def test_exact_and_near_copies_of_a_point_become_that_point(make_annulus) -> None:
    points = make_annulus()
    on_rim = np.flatnonzero(radial(points) < 0.17)
    rim = points[on_rim]
    m = len(rim)
    cloud = np.vstack([rim + np.array([0.0, 4e-8, 0.0]), points, rim])
    result = detect_holes(cloud, DetectorConfig(duplicate_tolerance_m=1e-7))
    assert result.params["distinct_points"] == len(points)
    assert f"merged {2 * m} duplicate points" in result.warnings
    combined = result.probabilities.combined
    assert np.array_equal(combined[-m:], combined[:m])
    loop = result.holes[0].indices
    merged_away = np.concatenate([m + on_rim, np.arange(m + len(points), len(cloud))])
    assert (loop < m).any() and not np.isin(loop, merged_away).any()  # each group keeps its lowest position


def test_copies_sharing_x_with_other_points_merge_into_their_lowest_position(make_annulus) -> None:
    points = make_annulus()
    shared_x = points[:200].copy()
    shared_x[:, 1] += 3.0  # same x as points[:200], another point: three equal x with a copy each
    cloud = np.vstack([points, shared_x, points[:200], shared_x, points[200:400]])
    result = detect_holes(cloud)
    assert result.params["distinct_points"] == len(points) + 200
    combined = result.probabilities.combined
    n = len(points)
    assert np.array_equal(combined[n + 200 : n + 400], combined[:200])
    assert np.array_equal(combined[n + 400 : n + 600], combined[n : n + 200])
    assert np.array_equal(combined[n + 600 :], combined[200:400])
    assert not np.isin(result.boundary_indices, np.arange(n + 200, len(cloud))).any()


def test_warm_up_leaves_nothing_to_compile_for_a_scan_like_cloud(make_annulus, tmp_path: Path) -> None:
    points = make_annulus()
    dense = np.column_stack([np.random.default_rng(2).uniform(0.0, 0.1, (3000, 2)), np.zeros(3000)])
    cloud = np.vstack([points, dense, points - [0.0, 0.0, 0.004], points[:400]])
    np.save(tmp := tmp_path / "cloud.npy", cloud)
    script = (
        "import sys, numpy as np, numba\n"
        "from hole_detector.pipeline import detect_holes, warm_up\n"
        "warm_up()\n"
        "def sigs():\n"
        "    return {(m, a): len(v.signatures) for m, mod in list(sys.modules.items()) if m.startswith('hole_detector')\n"
        "            for a, v in vars(mod).items() if isinstance(v, numba.core.registry.CPUDispatcher)}\n"
        "before = sigs()\n"
        f"detect_holes(np.load({str(tmp)!r}))\n"
        "print(sorted(k for k, v in sigs().items() if v != before.get(k)))\n"
    )
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


def test_fewer_points_than_k_lowers_k_with_a_warning() -> None:
    points = np.random.default_rng(0).uniform(size=(12, 3))
    result = detect_holes(points, DetectorConfig(k_neighbours=20))
    assert result.params["k_neighbours_used"] == 11
    assert any("k_neighbours lowered" in w for w in result.warnings)


def test_too_few_points_give_an_empty_result_with_a_warning() -> None:
    result = detect_holes(np.zeros((5, 3)))
    assert result.holes == ()
    assert any("distinct" in w for w in result.warnings)


def test_wrong_shape_raises_detector_error() -> None:
    with pytest.raises(DetectorError, match=r"\(N, 3\)"):
        detect_holes(np.zeros((10, 2)))


def test_result_reports_chosen_scale_and_stage_timings(make_annulus) -> None:
    result = detect_holes(make_annulus())
    assert result.params["epsilon_derived"] is True
    assert result.params["epsilon_m"] == pytest.approx(2.0 * result.params["spacing_m"])
    assert result.params["min_hole_radius_m"] == pytest.approx(4.0 * result.params["spacing_m"])
    assert result.params["min_hole_width_m"] == pytest.approx(2.0 * result.params["spacing_m"])
    assert result.params["min_hole_width_derived"] is True
    assert set(result.timings_s) == {"prepare", "neighbourhood", "probability", "coherence", "spanning_graph", "loops"}
    assert set(result.boundary_indices) <= set(result.candidate_indices)



def test_a_given_min_hole_width_is_reported_as_given(make_annulus) -> None:
    params = detect_holes(make_annulus(), DetectorConfig(min_hole_width_m=0.05)).params
    assert (params["min_hole_width_m"], params["min_hole_width_derived"]) == (0.05, False)


def test_two_holes_sharing_a_boundary_band_give_two_loops(make_annulus) -> None:
    xy = make_annulus(hole_radius_m=0.0)[:, :2]
    centres = np.array([[0.4, 0.5], [0.6, 0.5]])
    keep = np.linalg.norm(xy[:, None, :] - centres[None], axis=2).min(axis=1) > 0.08
    points = np.column_stack([xy[keep], np.zeros(keep.sum())])
    many = detect_holes(points)
    assert len(many.holes) == 2
    found = np.sort([h.centroid_m[0] for h in many.holes])
    assert np.allclose(found, [0.4, 0.6], atol=0.015)
    assert len(detect_holes(points, DetectorConfig(max_loops_per_component=1)).holes) == 1
