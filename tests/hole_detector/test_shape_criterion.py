"""Shape criterion (eq. 3.7-3.9): decision vectors against the reference shapes of table 3.1."""

from __future__ import annotations

import numpy as np
import pytest
from hole_detector.local_geometry import compute_local_geometry
from hole_detector.neighbourhood import build_neighbourhood
from hole_detector.shape_criterion import REFERENCE_VECTORS, Shape, decision_vectors, shape_probabilities

TABLE = {
    Shape.BOUNDARY: (2 / 3, 1 / 3, 0.0),
    Shape.INTERIOR: (1 / 2, 1 / 2, 0.0),
    Shape.RIDGE: (1 / 2, 1 / 4, 1 / 4),
    Shape.CORNER: (1 / 3, 1 / 3, 1 / 3),
}
CENTROID = np.array([11.0, 5.0, 2.0]) / 18.0


def shape_at_origin(points: np.ndarray, k: int, sigma_factor: float) -> np.ndarray:
    points = np.unique(points, axis=0)
    geo = compute_local_geometry(points, build_neighbourhood(points, k), sigma_factor)
    i = int(np.argmin(np.linalg.norm(points, axis=1)))
    return shape_probabilities(decision_vectors(geo.eigenvalues[i : i + 1]))[0]


def grid(u: np.ndarray, v: np.ndarray) -> np.ndarray:
    return np.stack(np.meshgrid(u, v, indexing="ij"), -1).reshape(-1, 2)


FULL = np.arange(-10, 11) * 0.01
HALF = np.arange(0, 11) * 0.01


def test_boundary_reference_vector_gets_the_equation_value() -> None:
    lam = np.array([TABLE[Shape.BOUNDARY]])
    sigma = {s: np.linalg.norm(np.array(v) - CENTROID) / 3 for s, v in TABLE.items()}
    tentative = {s: np.exp(-np.sum((lam[0] - np.array(v)) ** 2) / sigma[s] ** 2) for s, v in TABLE.items()}
    expected = tentative[Shape.BOUNDARY] / sum(tentative.values())
    assert shape_probabilities(lam)[0, Shape.BOUNDARY] == pytest.approx(expected, rel=1e-12)


def test_each_reference_vector_is_most_likely_its_own_shape() -> None:
    probs = shape_probabilities(REFERENCE_VECTORS)
    assert list(probs.argmax(axis=1)) == [Shape.BOUNDARY, Shape.INTERIOR, Shape.RIDGE, Shape.CORNER]
    np.testing.assert_allclose(probs.sum(axis=1), 1.0)


def test_decision_vector_sorts_and_normalizes_eigenvalues() -> None:
    np.testing.assert_allclose(decision_vectors(np.array([[1.0, 3.0, 0.0]])), [[0.75, 0.25, 0.0]])


def test_flat_interior_is_interior() -> None:
    plane = np.column_stack([grid(FULL, FULL), np.zeros(FULL.size**2)])
    assert shape_at_origin(plane, 20, 1.0).argmax() == Shape.INTERIOR


def test_straight_edge_of_a_half_plane_is_boundary() -> None:
    half = np.column_stack([grid(FULL, HALF), np.zeros(FULL.size * HALF.size)])
    assert shape_at_origin(half, 20, 1.0).argmax() == Shape.BOUNDARY


def test_ridge_of_two_perpendicular_half_planes_is_ridge_with_the_papers_sigma() -> None:
    g = grid(FULL, HALF)
    ridge = np.vstack([np.column_stack([g, np.zeros(len(g))]), np.column_stack([g[:, 0], np.zeros(len(g)), g[:, 1]])])
    assert shape_at_origin(ridge, 20, 1.0 / 3.0).argmax() == Shape.RIDGE


def test_isotropic_corner_neighbourhood_is_corner() -> None:
    axes = np.vstack([np.eye(3), -np.eye(3)]) * 0.01
    corner = np.vstack([np.zeros(3), axes, 2 * axes])
    assert shape_at_origin(corner, 12, 1.0).argmax() == Shape.CORNER
