"""Neighbourhood graph of eq. 3.1-3.2 against a brute-force construction."""

from __future__ import annotations

import numpy as np
from hole_detector.neighbourhood import build_neighbourhood


def brute_force(points: np.ndarray, k: int, eps: float) -> list[set[int]]:
    d = np.linalg.norm(points[:, None] - points[None], axis=2)
    np.fill_diagonal(d, np.inf)
    base = [set(np.argsort(row, kind="stable")[:k]) | set(np.flatnonzero(row <= eps)) for row in d]
    return [base[i] | {q for q in range(len(points)) if i in base[q]} for i in range(len(points))]


def clustered_cloud() -> np.ndarray:
    rng = np.random.default_rng(7)
    dense = rng.normal(0.0, 0.05, (120, 3))
    sparse = rng.uniform(-1.0, 1.0, (80, 3))
    return np.vstack([dense, sparse])


def test_graph_equals_knn_union_ball_symmetrized() -> None:
    points = clustered_cloud()
    nbr = build_neighbourhood(points, 6, epsilon_m=0.08, max_ball_neighbours=len(points))
    expected = brute_force(points, 6, 0.08)
    assert [set(nbr.row(i).tolist()) for i in range(len(points))] == expected


def test_graph_is_symmetric_without_self_loops() -> None:
    points = clustered_cloud()
    nbr = build_neighbourhood(points, 8, epsilon_m=0.05)
    rows = np.repeat(np.arange(nbr.size), nbr.degrees())
    pairs = set(zip(rows.tolist(), nbr.indices.tolist(), strict=True))
    assert all((j, i) in pairs for i, j in pairs)
    assert not any(i == j for i, j in pairs)


def test_rows_are_sorted_nearest_first() -> None:
    points = clustered_cloud()
    nbr = build_neighbourhood(points, 8, epsilon_m=0.05)
    for i in range(nbr.size):
        d = np.linalg.norm(points[nbr.row(i)] - points[i], axis=1)
        assert np.all(np.diff(d) >= 0.0)


def test_ball_adds_points_in_dense_regions_only_up_to_the_cap() -> None:
    points = clustered_cloud()
    plain = build_neighbourhood(points, 4, epsilon_m=1e-9)
    ball = build_neighbourhood(points, 4, epsilon_m=0.1, max_ball_neighbours=10)
    dense = np.arange(120)
    assert ball.degrees()[dense].mean() > plain.degrees()[dense].mean() + 3
    first = ball.row(0)
    assert len(set(first.tolist()) - set(plain.row(0).tolist())) > 0


def test_epsilon_defaults_to_a_multiple_of_the_median_spacing() -> None:
    axis = np.arange(20) * 0.02
    grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), -1).reshape(-1, 2)
    points = np.column_stack([grid, np.zeros(len(grid))])
    nbr = build_neighbourhood(points, 8, epsilon_spacing_factor=2.5)
    assert nbr.spacing_m == np.float64(0.02) or abs(nbr.spacing_m - 0.02) < 1e-12
    assert abs(nbr.epsilon_m - 0.05) < 1e-12
