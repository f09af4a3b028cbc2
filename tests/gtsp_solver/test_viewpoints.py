"""Viewpoint instances from areas.json: clusters, take-off start, supplied matrices."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from gtsp_solver.errors import GtspError
from gtsp_solver.solver import SolverConfig
from gtsp_solver.viewpoints import load_areas, plan_tour, viewpoint_instance

FAST = SolverConfig(max_generations=5, population_size=6)


def write_areas(path: Path, clusters: list[tuple[int, list[tuple[float, float, float]]]]) -> Path:
    doc = {"clusters": [{"id": cid, "hole_id": cid, "rectangle": [[0, 0, 0]] * 4,
                         "viewpoints": [{"position": list(p), "yaw": 0.25,
                                         "target": [p[0] + 1.0, p[1], p[2]]} for p in views]}
                        for cid, views in clusters],
           "infeasible": [], "sensor": {}, "params": {}}
    path.write_text(json.dumps(doc))
    return path


def line_areas(tmp_path: Path) -> Path:
    """Four clusters along x, each with a near (y = 0) and a far (y = 5) viewpoint."""
    return write_areas(tmp_path / "areas.json", [
        (10 + k, [(float(2 * k + 2), 5.0, 1.0), (float(2 * k + 2), 0.0, 1.0)])
        for k in (2, 0, 3, 1)])


def test_plan_tour_picks_near_viewpoints_in_order_from_start(tmp_path: Path) -> None:
    views = load_areas(line_areas(tmp_path))
    tour = plan_tour(views, FAST, start_m=(0.0, 0.0, 1.0), closed=False)
    assert [w.cluster_id for w in tour.waypoints] == [10, 11, 12, 13]
    assert all(w.position_m[1] == 0.0 for w in tour.waypoints)
    assert tour.cost == pytest.approx(8.0)
    assert tour.waypoints[0].yaw_rad == 0.25 and tour.waypoints[0].target_m == (3.0, 0.0, 1.0)


def test_closed_tour_returns_to_start(tmp_path: Path) -> None:
    views = load_areas(line_areas(tmp_path))
    tour = plan_tour(views, FAST, start_m=(0.0, 0.0, 1.0), closed=True)
    assert tour.cost == pytest.approx(16.0)


def test_supplied_matrix_overrides_euclidean(tmp_path: Path) -> None:
    views = load_areas(line_areas(tmp_path))
    n = len(views.cluster_ids)
    matrix = np.full((n, n), 100.0)
    far = np.flatnonzero(views.positions_m[:, 1] == 5.0)
    matrix[np.ix_(far, far)] = 1.0
    tour = plan_tour(views, FAST, cost_matrix=matrix)
    assert all(w.position_m[1] == 5.0 for w in tour.waypoints)
    assert tour.cost == pytest.approx(4.0)


def test_viewpoint_matrix_with_start_gets_euclidean_start_edges(tmp_path: Path) -> None:
    views = load_areas(line_areas(tmp_path))
    n = len(views.cluster_ids)
    matrix = np.arange(n * n, dtype=np.float64).reshape(n, n)
    start = (0.0, 0.0, 1.0)
    instance, _ = viewpoint_instance(views, start_m=start, cost_matrix=matrix)
    full = instance.cost_matrix
    assert full.shape == (n + 1, n + 1) and instance.start == n
    np.testing.assert_array_equal(full[:n, :n], matrix)
    to_start = np.linalg.norm(views.positions_m - np.array(start), axis=1)
    np.testing.assert_allclose(full[n, :n], to_start)
    np.testing.assert_allclose(full[:n, n], to_start)
    assert full[n, n] == 0.0


def test_matrix_of_the_wrong_size_is_rejected(tmp_path: Path) -> None:
    views = load_areas(line_areas(tmp_path))
    with pytest.raises(GtspError, match="cost matrix"):
        viewpoint_instance(views, cost_matrix=np.zeros((3, 3)))


def test_cluster_without_viewpoints_is_skipped_and_reported(tmp_path: Path) -> None:
    path = write_areas(tmp_path / "a.json", [(1, [(1.0, 0.0, 0.0)]), (2, []),
                                              (3, [(2.0, 0.0, 0.0)])])
    tour = plan_tour(load_areas(path), FAST)
    assert sorted(w.cluster_id for w in tour.waypoints) == [1, 3]
    assert tour.skipped_clusters == (2,)


def test_areas_without_clusters_list_is_an_error(tmp_path: Path) -> None:
    path = tmp_path / "bad.json"
    path.write_text('{"holes": []}')
    with pytest.raises(GtspError, match="clusters"):
        load_areas(path)
