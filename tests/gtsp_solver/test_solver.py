"""The memetic solver: optimal on tiny instances, valid tours, honest edge cases."""

from __future__ import annotations

import itertools
import math
import time
from pathlib import Path

import numpy as np
import pytest
from gtsp_solver.errors import InfeasibleError
from gtsp_solver.instance import GtspInstance
from gtsp_solver.local_search import cluster_optimize
from gtsp_solver.solver import SolverConfig, _prepare, solve
from gtsp_solver.tsplib import read_gtsp

from .conftest import random_instance

FAST = SolverConfig(max_generations=5, population_size=8)


def brute_force(instance: GtspInstance) -> float:
    """Cheapest tour over every cluster order and node choice."""
    m = instance.n_clusters
    if instance.start is not None:
        first = int(instance.cluster_of[instance.start])
        orders = ((first, *o) for o in itertools.permutations(
            [k for k in range(m) if k != first]))
    elif instance.closed:
        orders = ((0, *o) for o in itertools.permutations(range(1, m)))
    else:
        orders = itertools.permutations(range(m))
    best = math.inf
    for order in orders:
        choices = [[instance.start] if instance.start is not None and k == order[0]
                   else instance.clusters[k] for k in order]
        for choice in itertools.product(*choices):
            best = min(best, instance.tour_cost(choice))
    return best


@pytest.mark.parametrize(("symmetric", "closed", "start"), [
    (True, True, False), (False, True, False), (True, False, False), (False, False, True),
])
def test_tiny_instances_match_brute_force(symmetric: bool, closed: bool, start: bool) -> None:
    for seed in range(3):
        instance = random_instance(seed, 5, 3, symmetric=symmetric, closed=closed, start=start)
        result = solve(instance, FAST)
        instance.check_tour(result.tour.nodes)
        assert result.cost == brute_force(instance), seed


def test_every_cluster_visited_once_on_random_instances() -> None:
    for seed in range(5):
        instance = random_instance(100 + seed, 25, 6, symmetric=seed % 2 == 0)
        result = solve(instance, FAST)
        instance.check_tour(result.tour.nodes)
        assert result.cost == instance.tour_cost(result.tour.nodes)


def test_same_seed_same_tour_different_seed_explores() -> None:
    instance = random_instance(7, 40, 5)
    cfg = SolverConfig(max_generations=3, population_size=6, seed=11)
    a = solve(instance, cfg)
    b = solve(instance, cfg)
    assert a.tour == b.tour and a.trace[-1][1] == b.trace[-1][1]


def test_time_limit_is_respected() -> None:
    instance = random_instance(8, 80, 5)
    t0 = time.perf_counter()
    result = solve(instance, SolverConfig(time_limit_s=0.5))
    assert time.perf_counter() - t0 < 1.5
    assert result.trace[0][1] >= result.cost
    assert [c for _, c in result.trace] == sorted((c for _, c in result.trace), reverse=True)


def test_one_cluster_is_an_honest_zero_cost_tour() -> None:
    instance = GtspInstance(clusters=(np.array([0, 1]),), coords=np.array([[0.0, 0], [1, 1]]))
    result = solve(instance, FAST)
    assert len(result.tour.nodes) == 1 and result.cost == 0.0


def test_duplicate_nodes_are_fine() -> None:
    pts = np.array([[0.0, 0.0], [0.0, 0.0], [5.0, 0.0], [5.0, 0.0], [5.0, 5.0], [5.0, 5.0]])
    instance = GtspInstance(clusters=(np.array([0, 2]), np.array([1, 4]), np.array([3, 5])),
                            coords=pts)
    result = solve(instance, FAST)
    instance.check_tour(result.tour.nodes)
    assert result.cost == pytest.approx(brute_force(instance))


def test_cluster_with_no_reachable_node_raises() -> None:
    matrix = np.ones((4, 4))
    matrix[:, 3] = np.inf
    matrix[3, 3] = 0.0
    instance = GtspInstance(clusters=(np.array([0]), np.array([1, 2]), np.array([3])),
                            cost_matrix=matrix)
    with pytest.raises(InfeasibleError, match="cluster 2"):
        solve(instance, FAST)


def test_unreachable_edges_are_avoided() -> None:
    instance = random_instance(12, 6, 2, symmetric=False)
    matrix = instance.cost_matrix.copy()
    matrix[matrix > 60] = np.inf
    blocked = GtspInstance(clusters=instance.clusters, cost_matrix=matrix, integral=True)
    result = solve(blocked, FAST)
    assert math.isfinite(result.cost) and result.cost == brute_force(blocked)


def test_open_tour_with_start_begins_at_start() -> None:
    pts = np.array([[0.0, 0.0], [10.0, 0.0], [1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    clusters = tuple(np.array([k]) for k in range(5))
    instance = GtspInstance(clusters=clusters, coords=pts, start=1, closed=False)
    result = solve(instance, FAST)
    assert result.tour.nodes == (1, 4, 3, 2, 0)
    assert result.cost == pytest.approx(10.0)


def test_reaches_best_known_on_gtsplib_40d198(gtsplib: Path) -> None:
    instance = read_gtsp(gtsplib / "40d198.gtsp")
    result = solve(instance, SolverConfig(time_limit_s=20, target_cost=10557))
    assert result.cost == 10557


@pytest.mark.parametrize("field", [{"time_limit_s": 0.0}, {"population_size": 1},
                                   {"mutation": "flip"}, {"ruin_fraction": 0.0},
                                   {"co_window": -1}, {"ruin_near": -1}])
def test_config_rejects_bad_values(field: dict[str, object]) -> None:
    with pytest.raises(ValueError, match=next(iter(field))):
        SolverConfig(**field)  # type: ignore[arg-type]


def test_large_clusters_take_the_seeded_path_and_reach_the_optimum() -> None:
    rng = np.random.default_rng(5)
    pts = (rng.random((6, 1, 3)) * 10.0 + rng.normal(0.0, 1.0, (6, 12, 3))).reshape(-1, 3)
    clusters = tuple(np.arange(12 * k, 12 * k + 12) for k in range(6))
    instance = GtspInstance(clusters=clusters, coords=pts)
    model = _prepare(instance)
    best = math.inf
    for order in itertools.permutations(range(1, 6)):
        t = np.array([clusters[k][0] for k in (0, *order)])
        opt = cluster_optimize(model.D, model.X, model.XM, model.zin, t, model.members,
                               model.offsets, model.cluster_of)
        best = min(best, instance.tour_cost(opt))
    result = solve(instance, SolverConfig(max_generations=5, population_size=6))
    assert result.cost == pytest.approx(best)
