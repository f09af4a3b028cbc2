"""Half-disc criterion (eq. 3.4-3.6): weighted mean offset against the half-disc centroid."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hole_detector.halfdisc_criterion import gaussian_weight, halfdisc_probability
from hole_detector.local_geometry import compute_local_geometry
from hole_detector.neighbourhood import build_neighbourhood
from hole_detector.pipeline import detect_holes


def offset_of_origin(points: np.ndarray, sigma_factor: float) -> tuple[float, float]:
    nbr = build_neighbourhood(points, len(points) - 1, epsilon_m=1e-9)
    geo = compute_local_geometry(points, nbr, sigma_factor)
    return float(np.linalg.norm(geo.halfdisc_offset_m[0])), float(geo.mean_distance_m[0])


def test_gaussian_kernel_is_exp_minus_d2_over_sigma2() -> None:
    assert gaussian_weight(np.array([0.0, 1.0, 2.0]), 2.0) == pytest.approx(np.exp([0.0, -0.25, -1.0]))


def test_equidistant_t_shape_gives_pi_over_four() -> None:
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]) * 0.05
    offset, r = offset_of_origin(points, 1.0 / 3.0)
    assert r == pytest.approx(0.05)
    assert offset == pytest.approx(0.05 / 3)
    assert halfdisc_probability(np.array([offset]), np.array([r]))[0] == pytest.approx(math.pi / 4)


def test_weighted_mean_uses_sigma_times_mean_distance() -> None:
    q = np.array([[1.0, 0.0, 0.0], [-2.0, 0.0, 0.0], [0.0, 1.5, 0.0]])
    points = np.vstack([np.zeros(3), q])
    for factor in (1.0 / 3.0, 1.0):
        d = np.linalg.norm(q, axis=1)
        w = gaussian_weight(d, factor * d.mean())
        mu = (w[:, None] * q).sum(axis=0) / w.sum()
        offset, _ = offset_of_origin(points, factor)
        assert offset == pytest.approx(np.linalg.norm(mu), rel=1e-9)


def test_offset_is_projected_on_the_tangent_plane() -> None:
    points = np.array([[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [-1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, -1.0, 0.0]])
    points = np.vstack([points, [[0.7, 0.7, 0.0], [-0.7, -0.7, 0.0]]])
    points[0, 2] = 0.2
    offset, _ = offset_of_origin(points, 1.0)
    assert offset < 1e-3


def test_full_disc_centre_scores_zero_and_half_disc_edge_scores_high() -> None:
    a = np.arange(-8, 9) * 0.01
    grid = np.stack(np.meshgrid(a, a, indexing="ij"), -1).reshape(-1, 2)
    disc = np.column_stack([grid, np.zeros(len(grid))])
    centre = int(np.argmin(np.linalg.norm(disc, axis=1)))
    half = disc[disc[:, 1] >= -1e-9]
    edge = int(np.argmin(np.linalg.norm(half, axis=1)))
    p_disc = detect_holes(disc).probabilities.halfdisc[centre]
    p_half = detect_holes(half).probabilities.halfdisc[edge]
    assert p_disc < 0.05
    assert p_half > 0.8
