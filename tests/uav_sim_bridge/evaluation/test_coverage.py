"""Coverage of detected holes (from their loops) and of truth holes."""

from __future__ import annotations

import numpy as np
import pytest
from uav_sim_bridge.evaluation.coverage import CoverageConfig, TruthSamples, hole_coverage, truth_coverage

from .conftest import hole_loop


def test_open_hole_has_its_area_and_little_cover(wall) -> None:
    (h,) = hole_coverage([hole_loop()], wall.cloud_m, np.zeros((0, 3)), CoverageConfig())
    assert h.area_m2 == pytest.approx(1.04 * 1.04, rel=0.02)
    assert h.fraction_before < 0.3
    assert h.fraction_covered == h.fraction_before
    assert not h.closed and h.points_added == 0


def test_filled_hole_is_closed(wall) -> None:
    (h,) = hole_coverage([hole_loop()], wall.cloud_m, wall.truth_m, CoverageConfig())
    assert h.closed and h.fraction_covered > 0.99
    assert h.points_added == len(wall.truth_m)


def test_half_filled_hole_is_half_covered(wall) -> None:
    half = wall.truth_m[wall.truth_m[:, 0] < 0.0]
    (h,) = hole_coverage([hole_loop()], wall.cloud_m, half, CoverageConfig())
    assert 0.5 < h.fraction_covered < 0.7
    assert not h.closed


def test_points_far_off_the_plane_do_not_cover(wall) -> None:
    off = wall.truth_m + np.array([0.0, -2.0, 0.0])
    (h,) = hole_coverage([hole_loop()], wall.cloud_m, off, CoverageConfig(depth_window_m=0.5))
    assert h.fraction_covered == h.fraction_before


def _truth(wall, reachable: frozenset[int]) -> TruthSamples:
    ids = np.where(wall.truth_m[:, 0] < 0.0, 1, 2).astype(np.int64)
    return TruthSamples(wall.truth_m, ids, np.full(len(ids), 1e-4), np.isin(ids, list(reachable)))


def test_truth_fill_counts_only_reachable_area(wall) -> None:
    truth = _truth(wall, frozenset({1}))
    scans = wall.truth_m[wall.truth_m[:, 0] < 0.0]
    cov = truth_coverage(truth, scans, 0.02)
    assert cov.fill_fraction == pytest.approx(1.0)
    assert cov.unreachable_area_m2 > 0
    assert [h.fill_fraction for h in cov.holes] == pytest.approx([1.0, 0.0], abs=0.05)
    assert cov.holes[1].reachable_area_m2 == 0.0


def test_truth_fill_of_half_the_hole(wall) -> None:
    truth = _truth(wall, frozenset({1, 2}))
    left = wall.truth_m[wall.truth_m[:, 0] < -0.25]
    cov = truth_coverage(truth, left, 0.01)
    assert cov.fill_fraction == pytest.approx(0.25, abs=0.03)
    assert cov.reachable_area_m2 == pytest.approx(len(wall.truth_m) * 1e-4)


def test_bad_config_is_rejected() -> None:
    with pytest.raises(ValueError, match="closed_fraction"):
        CoverageConfig(closed_fraction=1.5)
