"""Sheet separation: edges between parallel sheets go, edges across a crease stay."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
from hole_detector.config import DetectorConfig
from hole_detector.neighbourhood import build_neighbourhood
from hole_detector.pipeline import detect_holes
from hole_detector.sheet_separation import local_normals, separate_sheets

#: Point spacing of the synthetic plates, metres.
SPACING_M = 0.01
SETTINGS = {"normal_neighbours": 8, "parallel_cosine": 0.5, "offset_fraction": 0.3}


Grid = Callable[..., np.ndarray]


def two_sheets(grid: Grid, gap_m: float, hole_radius_m: float = 0.0) -> tuple[np.ndarray, int]:
    """Two parallel 0.4 m plates gap_m apart (z = 0 and z = gap_m); the first plate's point count."""
    xy = grid(0.4, SPACING_M, 0.1, 5)
    low = np.column_stack([xy, np.zeros(len(xy))])
    high_xy = grid(0.4, SPACING_M, 0.1, 6)
    high_xy = high_xy[np.linalg.norm(high_xy - 0.2, axis=1) > hole_radius_m]
    high = np.column_stack([high_xy, np.full(len(high_xy), gap_m)])
    return np.vstack([low, high]), len(low)


def crease(grid: Grid) -> np.ndarray:
    """A floor (z = 0) and a wall (x = 0) meeting at a right angle."""
    floor = grid(0.3, SPACING_M, 0.1, 7)
    wall = grid(0.3, SPACING_M, 0.1, 8) + np.array([0.0, SPACING_M / 2])
    return np.vstack([np.column_stack([floor, np.zeros(len(floor))]), np.column_stack([np.zeros(len(wall)), wall])])


def test_local_normals_of_a_plate_are_its_normal(make_grid: Grid) -> None:
    points, _ = two_sheets(make_grid, 1.0)
    nbr = build_neighbourhood(points, 12)
    normals = local_normals(points, nbr, 8)
    assert np.all(np.abs(normals[:, 2]) > 0.99)


def test_steep_edges_between_two_close_sheets_are_removed_and_none_within(make_grid: Grid) -> None:
    points, split = two_sheets(make_grid, 2 * SPACING_M)
    nbr = build_neighbourhood(points, 20, epsilon_m=2 * SPACING_M)
    rows = np.repeat(np.arange(nbr.size), nbr.degrees())
    across = (rows < split) != (nbr.indices < split)
    step = points[nbr.indices] - points[rows]
    steep = across & (np.abs(step[:, 2]) > SETTINGS["offset_fraction"] * np.linalg.norm(step, axis=1))
    assert steep.sum() > 1000
    filtered, removed = separate_sheets(points, nbr, **SETTINGS)
    inner = np.all(np.abs(points[:, :2] - 0.2) < 0.15, axis=1)
    kept_rows = np.repeat(np.arange(filtered.size), filtered.degrees())
    kept = {(int(a), int(b)) for a, b in zip(kept_rows, filtered.indices, strict=True) if inner[a] and inner[b]}
    expected = {(int(a), int(b)) for a, b in zip(rows[~steep], nbr.indices[~steep], strict=True) if inner[a] and inner[b]}
    assert kept == expected
    assert removed >= steep[inner[rows] & inner[nbr.indices]].sum()


def test_crease_keeps_its_edges_off_the_crease_line(make_grid: Grid) -> None:
    points = crease(make_grid)
    nbr = build_neighbourhood(points, 20, epsilon_m=2 * SPACING_M)
    filtered, removed = separate_sheets(points, nbr, **SETTINGS)
    rows = np.repeat(np.arange(nbr.size), nbr.degrees())
    kept_rows = np.repeat(np.arange(filtered.size), filtered.degrees())
    gone = set(zip(rows.tolist(), nbr.indices.tolist(), strict=True)) - set(
        zip(kept_rows.tolist(), filtered.indices.tolist(), strict=True)
    )
    assert len(gone) == removed < 0.005 * len(rows)
    to_line = np.linalg.norm(points[:, [0, 2]], axis=1)
    assert all(to_line[a] < 1.5 * SPACING_M and to_line[b] < 1.5 * SPACING_M for a, b in gone)


def test_filtered_graph_stays_symmetric(make_grid: Grid) -> None:
    points, _ = two_sheets(make_grid, 2 * SPACING_M)
    filtered, _ = separate_sheets(points, build_neighbourhood(points, 20), **SETTINGS)
    rows = np.repeat(np.arange(filtered.size), filtered.degrees())
    pairs = set(zip(rows.tolist(), filtered.indices.tolist(), strict=True))
    assert all((j, i) in pairs for i, j in pairs)


def test_hole_in_one_face_of_a_thin_board_is_found_only_with_separation(make_grid: Grid) -> None:
    points, split = two_sheets(make_grid, 3 * SPACING_M, hole_radius_m=0.06)
    found = detect_holes(points)
    inner = [h for h in found.holes if np.all(h.indices >= split) and np.linalg.norm(h.centroid_m[:2] - 0.2) < 0.02]
    assert len(inner) == 1
    assert np.all(np.abs(np.linalg.norm(inner[0].boundary_m[:, :2] - 0.2, axis=1) - 0.06) < 0.02)
    paper = detect_holes(points, DetectorConfig(sheet_normal_neighbours=0))
    assert not any(np.linalg.norm(h.centroid_m[:2] - 0.2) < 0.02 for h in paper.holes)
