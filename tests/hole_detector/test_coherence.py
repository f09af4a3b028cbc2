"""Coherence iteration (sec. 3.3.1): candidates whose gap-bounding neighbours are candidates stay."""

from __future__ import annotations

import numpy as np
from hole_detector.coherence import coherent_boundary, gap_bounding_pairs
from hole_detector.neighbourhood import build_neighbourhood


def half_plane_with_edge() -> tuple[np.ndarray, np.ndarray]:
    """Grid on y >= 0: the y = 0 row is the boundary."""
    a = np.arange(0, 20) * 0.01
    grid = np.stack(np.meshgrid(a, a, indexing="ij"), -1).reshape(-1, 2)
    points = np.column_stack([grid, np.zeros(len(grid))])
    return points, np.abs(points[:, 1]) < 1e-9


def run(points: np.ndarray, candidates: np.ndarray, **kw: object):
    nbr = build_neighbourhood(points, 8)
    normals = np.tile([0.0, 0.0, 1.0], (len(points), 1))
    return coherent_boundary(points, nbr, normals, candidates, **{"neighbours": 0, "max_iterations": 100, "rule": "both", **kw})


def test_edge_points_bound_each_others_gaps() -> None:
    points, edge = half_plane_with_edge()
    nbr = build_neighbourhood(points, 8)
    which = np.flatnonzero(edge & (points[:, 0] > 0.02) & (points[:, 0] < 0.17))
    pairs = gap_bounding_pairs(points, nbr, np.tile([0.0, 0.0, 1.0], (len(points), 1)), which, 0)
    assert edge[pairs].all()


def border(points: np.ndarray) -> dict[str, np.ndarray]:
    x, y = points[:, 0], points[:, 1]
    return {
        "bottom": np.abs(y) < 1e-9,
        "top": np.abs(y - 0.19) < 1e-9,
        "left": np.abs(x) < 1e-9,
        "right": np.abs(x - 0.19) < 1e-9,
    }


def test_a_closed_border_survives_whole() -> None:
    points, _ = half_plane_with_edge()
    side = border(points)
    candidates = side["bottom"] | side["top"] | side["left"] | side["right"]
    result = run(points, candidates)
    assert result.converged
    assert (result.boundary_mask == candidates).all()


def test_an_isolated_candidate_is_removed() -> None:
    points, edge = half_plane_with_edge()
    candidates = edge.copy()
    lone = int(np.argmin(np.linalg.norm(points[:, :2] - [0.1, 0.1], axis=1)))
    candidates[lone] = True
    result = run(points, candidates)
    assert not result.boundary_mask[lone]


def test_an_open_border_dissolves_from_its_ends() -> None:
    points, _ = half_plane_with_edge()
    side = border(points)
    candidates = side["bottom"] | side["top"] | side["left"]
    result = run(points, candidates)
    assert result.converged
    assert not result.boundary_mask.any()
    assert result.iterations > 2


def test_iteration_limit_stops_the_cascade() -> None:
    points, _ = half_plane_with_edge()
    side = border(points)
    candidates = side["bottom"] | side["top"] | side["left"]
    result = run(points, candidates, max_iterations=1)
    assert not result.converged
    assert result.iterations == 1
    assert result.boundary_mask.any()


def test_either_rule_keeps_an_open_border() -> None:
    points, _ = half_plane_with_edge()
    side = border(points)
    candidates = side["bottom"] | side["top"] | side["left"]
    result = run(points, candidates, rule="either")
    assert (result.boundary_mask == candidates).all()
