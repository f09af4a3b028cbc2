"""Angle criterion (eq. 3.3): largest tangent-plane gap and its probability."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hole_detector.angle_criterion import angle_probability, angular_gap
from hole_detector.pipeline import detect_holes

ROTATION, _ = np.linalg.qr(np.random.default_rng(5).normal(size=(3, 3)))


def fan(angles_deg: list[float], radius_m: float = 0.1, lift_m: float = 0.0) -> tuple[np.ndarray, np.ndarray]:
    """p at the origin, neighbours at the given angles on a tilted plane; returns points and normal."""
    a = np.radians(angles_deg)
    ring = np.column_stack([radius_m * np.cos(a), radius_m * np.sin(a), np.full(len(a), lift_m)])
    points = np.vstack([np.zeros(3), ring]) @ ROTATION.T + np.array([500.0, -300.0, 20.0])
    return points, ROTATION[:, 2]


def gap_of(points: np.ndarray, normal: np.ndarray) -> tuple[float, int, int]:
    row = np.arange(1, len(points), dtype=np.int32)
    return angular_gap(
        points, 0, row, float(normal[0]), float(normal[1]), float(normal[2]), np.empty(len(row)), np.empty(len(row), np.int64)
    )


def test_interior_point_of_a_full_ring_has_probability_zero() -> None:
    points, normal = fan([0, 45, 90, 135, 180, 225, 270, 315])
    gap, _, _ = gap_of(points, normal)
    assert gap == pytest.approx(math.pi / 4)
    assert angle_probability(np.array([gap]), np.array([8]))[0] == pytest.approx(0.0, abs=1e-12)


def test_point_on_the_straight_edge_of_a_half_disc_has_probability_one() -> None:
    points, normal = fan([0, 30, 60, 90, 120, 150, 180])
    gap, a, b = gap_of(points, normal)
    assert gap == pytest.approx(math.pi)
    assert {a, b} == {1, 7}
    assert angle_probability(np.array([gap]), np.array([7]))[0] == pytest.approx(1.0)


def test_one_missing_neighbour_gives_the_equation_value() -> None:
    points, normal = fan([0, 60, 120, 180, 240], lift_m=0.03)
    gap, a, b = gap_of(points, normal)
    assert gap == pytest.approx(2 * math.pi / 3)
    assert {a, b} == {5, 1}
    expected = (2 * math.pi / 3 - 2 * math.pi / 5) / (math.pi - 2 * math.pi / 5)
    assert expected == pytest.approx(4 / 9)
    assert angle_probability(np.array([gap]), np.array([5]))[0] == pytest.approx(expected)


def test_fewer_than_two_directions_give_a_full_turn_and_no_pair() -> None:
    points = np.array([[0.0, 0.0, 0.0], [0.0, 0.0, 0.1]])
    gap, a, b = angular_gap(points, 0, np.array([1], dtype=np.int32), 0.0, 0.0, 1.0, np.empty(1), np.empty(1, np.int64))
    assert (gap, a, b) == (2 * math.pi, -1, -1)


def test_rim_of_a_hole_scores_high_and_the_interior_low(make_annulus) -> None:
    points = make_annulus()
    probs = detect_holes(points).probabilities.angle
    r = np.linalg.norm(points[:, :2] - 0.5, axis=1)
    rim = np.abs(r - 0.15) < 0.006
    interior = (r > 0.25) & (np.abs(points[:, :2] - 0.5).max(axis=1) < 0.4)
    assert np.median(probs[rim]) > 0.6
    assert np.percentile(probs[interior], 99) < 0.35
