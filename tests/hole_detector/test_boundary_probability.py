"""Criteria combination (eq. 3.10)."""

from __future__ import annotations

import numpy as np
import pytest
from hole_detector.boundary_probability import combine
from hole_detector.config import DetectorConfig
from hole_detector.pipeline import detect_holes


def test_combination_is_the_weighted_sum() -> None:
    out = combine(np.array([1.0, 0.0]), np.array([0.5, 1.0]), np.array([0.0, 1.0]), (0.6, 0.4, 0.0))
    assert out == pytest.approx([0.8, 0.4])


def test_pipeline_reports_the_combination_of_its_criteria(make_annulus) -> None:
    cfg = DetectorConfig(weight_angle=0.2, weight_halfdisc=0.3, weight_shape=0.5)
    p = detect_holes(make_annulus(), cfg).probabilities
    np.testing.assert_allclose(p.combined, 0.2 * p.angle + 0.3 * p.halfdisc + 0.5 * p.shape)
    assert np.all((p.combined >= 0.0) & (p.combined <= 1.0))
