"""The memetic solver: optimal on tiny instances, valid tours, honest edge cases."""

from __future__ import annotations

import dataclasses
import itertools
import math
import time
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import gtsp_solver.solver as solver_module
import numpy as np
import pytest
from gtsp_solver.errors import InfeasibleError
from gtsp_solver.instance import GtspInstance
from gtsp_solver.local_search import cluster_optimize
from gtsp_solver.solver import (
    SolverConfig,
    _anneal,
    _centroid_distances,
    _finish,
    _grows_from_seed,
    _matrix_scale,
    _Memetic,
    _nearest_first,
    _polish,
    _prepare,
    _swap_sweep,
    _Workers,
    solve,
)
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


@pytest.mark.parametrize("search", ["population", "seed_tour"])
@pytest.mark.parametrize(("closed", "start"), [(True, False), (False, False), (False, True)])
def test_negative_costs_match_brute_force(search: str, closed: bool, start: bool) -> None:
    """A matrix with negative costs (a reward for some edges) is solved exactly: a cluster's
    cheapest edge below zero once put it among its own neighbours and the search cycled."""
    for seed in range(4):
        instance = random_instance(seed, 4, 3, symmetric=False, closed=closed, start=start)
        matrix = instance.cost_matrix.copy()
        rng = np.random.default_rng(seed)
        matrix[rng.random(matrix.shape) < 0.2] -= 200.0
        rewarded = GtspInstance(clusters=instance.clusters, cost_matrix=matrix,
                                start=instance.start, closed=closed, integral=True)
        result = solve(rewarded, dataclasses.replace(FAST, search=search, seed=seed))
        rewarded.check_tour(result.tour.nodes)
        assert result.cost == brute_force(rewarded) == result.trace[-1][1], seed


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


@pytest.mark.parametrize("search", ["population", "seed_tour"])
@pytest.mark.parametrize("budget", [{"max_generations": 3}, {"time_limit_s": 0.2}])
def test_tours_of_zero_cost_end_the_search(search: str, budget: dict) -> None:
    """Every viewpoint at one spot: each tour costs nothing, the first is optimal, and the
    annealing (whose temperature scales with the tour's cost) is not entered."""
    clusters = tuple(np.arange(6 * k, 6 * k + 6) for k in range(7))
    for instance in (GtspInstance(clusters=clusters, coords=np.zeros((42, 3))),
                     GtspInstance(clusters=clusters, cost_matrix=np.zeros((42, 42)))):
        result = solve(instance, SolverConfig(search=search, population_size=4, **budget))
        instance.check_tour(result.tour.nodes)
        assert result.cost == 0.0 and result.trace == ((result.trace[0][0], 0.0),)


def test_cluster_with_no_reachable_node_raises() -> None:
    matrix = np.ones((4, 4))
    matrix[:, 3] = np.inf
    matrix[3, 3] = 0.0
    instance = GtspInstance(clusters=(np.array([0]), np.array([1, 2]), np.array([3])),
                            cost_matrix=matrix)
    with pytest.raises(InfeasibleError, match="cluster 2"):
        solve(instance, FAST)


@pytest.mark.parametrize(("cut", "feasible"), [
    ("in", False),      # node 1 and 2 are entered only from each other
    ("split", False),   # node 1 can be entered, node 2 left, but neither both
    ("one_way", True),  # node 2 keeps an edge in and out, through others
])
def test_reachability_counts_only_edges_from_other_clusters(cut: str, feasible: bool) -> None:
    matrix = np.ones((5, 5))
    if cut == "in":
        matrix[[0, 3, 4], 1:3] = np.inf
    elif cut == "split":
        matrix[[0, 3, 4], 2] = np.inf
        matrix[1, [0, 3, 4]] = np.inf
    else:
        matrix[[0, 3, 4], 1] = np.inf
    instance = GtspInstance(clusters=(np.array([0]), np.array([1, 2]), np.array([3, 4])),
                            cost_matrix=matrix)
    if feasible:
        assert math.isfinite(solve(instance, FAST).cost)
    else:
        with pytest.raises(InfeasibleError, match="cluster 1"):
            solve(instance, FAST)


def test_matrix_scale_is_the_median_of_finite_costs(monkeypatch: pytest.MonkeyPatch) -> None:
    rng = np.random.default_rng(3)
    matrix = rng.random((300, 300)) * 50.0
    matrix[rng.random(matrix.shape) < 0.1] = 1e9
    exact = float(np.median(matrix[matrix < 1e9]))
    assert _matrix_scale(matrix, 1e9) == exact
    monkeypatch.setattr(solver_module, "_SCALE_SAMPLES", 5000)
    assert _matrix_scale(matrix, 1e9) == pytest.approx(exact, rel=0.05)
    assert _matrix_scale(np.full((80, 80), 1e9), 1e9) == 1.0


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
                                   {"mutation": "flip"}, {"ruin_fraction": 0.0}, {"max_ruin_clusters": 3},
                                   {"co_window": -1}, {"ruin_near": -1},
                                   {"anneal_fraction": 1.0}, {"anneal_temperature": 0.0},
                                   {"polish_fraction": 1.0}, {"workers": 0},
                                   {"assembly_fraction": 1.0}, {"assembly_fraction": -0.1},
                                   {"anneal_fraction": 0.6, "assembly_fraction": 0.3},
                                   {"lineage_patience": -1}, {"swap_fraction": 1.5},
                                   {"search": "tabu"}])
def test_config_rejects_bad_values(field: dict[str, object]) -> None:
    with pytest.raises(ValueError, match=next(iter(field))):
        SolverConfig(**field)  # type: ignore[arg-type]


def _optimum_by_co(instance: GtspInstance) -> float:
    """Optimum over every cluster order (cluster 0 first), each with its optimal nodes by CO."""
    model = _prepare(instance)
    best = math.inf
    for order in itertools.permutations(range(1, instance.n_clusters)):
        t = np.array([instance.clusters[k][0] for k in (0, *order)])
        opt = cluster_optimize(model.D, model.X, model.XM, model.zin, t, model.members,
                               model.offsets, model.cluster_of)
        best = min(best, instance.tour_cost(opt))
    return best


def _large_cluster_instance(seed: int, m: int = 6) -> GtspInstance:
    """m clusters of 12 3D points (blobs of 1 around random centres in a 10 m cube)."""
    rng = np.random.default_rng(seed)
    pts = (rng.random((m, 1, 3)) * 10.0 + rng.normal(0.0, 1.0, (m, 12, 3))).reshape(-1, 3)
    return GtspInstance(clusters=tuple(np.arange(12 * k, 12 * k + 12) for k in range(m)),
                        coords=pts)


def test_gtsplib_below_130_clusters_keeps_the_population_and_viewpoints_take_the_seed_tour(
        gtsplib: Path) -> None:
    many = set()
    for path in sorted(gtsplib.glob("*.gtsp")):
        model = _prepare(read_gtsp(path))
        m = model.offsets.size - 1
        assert model.seed_tour == (m >= 130), path.name
        if model.seed_tour:
            many.add(path.stem)
    assert many == {"131p654", "132d657", "134gr666", "145u724", "157rat783", "200dsj1000",
                    "201pr1002", "207si1032", "212u1060", "217vm1084"}
    # 60 clusters of 6 viewpoints plus the take-off point's own cluster, and 129 of 5
    assert _grows_from_seed(6 * 60 + 1, 61)
    assert not _grows_from_seed(5 * 129, 129)
    assert _grows_from_seed(5 * 130, 130)


@pytest.mark.parametrize(("search", "small", "large"), [
    ("auto", "population", "seed_tour"), ("population", "population", "population"),
    ("seed_tour", "seed_tour", "seed_tour"),
])
def test_search_family_follows_the_config_and_each_reaches_brute_force(
        search: str, small: str, large: str) -> None:
    cfg = SolverConfig(max_generations=5, population_size=8, search=search)
    for instance, family in ((random_instance(1, 5, 3, symmetric=False), small),
                             (_large_cluster_instance(5), large)):
        assert _prepare(instance, search).seed_tour == (family == "seed_tour")
        result = solve(instance, cfg)
        assert result.search == family
        instance.check_tour(result.tour.nodes)
        assert result.cost == pytest.approx(solve(instance, cfg).cost)
        optimum = (brute_force(instance) if instance.cost_matrix is not None
                   else _optimum_by_co(instance))
        assert result.cost == pytest.approx(optimum), (search, family)


@pytest.mark.parametrize("anneal_fraction", [0.0, 0.4])
def test_large_clusters_take_the_seeded_path_and_reach_the_optimum(
        anneal_fraction: float) -> None:
    instance = _large_cluster_instance(5)
    result = solve(instance, SolverConfig(max_generations=5, population_size=6,
                                          anneal_fraction=anneal_fraction))
    assert result.cost == pytest.approx(_optimum_by_co(instance))


@pytest.mark.parametrize("seed", [0, 11, 14])
def test_annealed_phase_alone_leaves_a_local_optimum_for_the_optimum(seed: int) -> None:
    instance = _large_cluster_instance(seed, m=8)
    optimum = _optimum_by_co(instance)
    run = _Memetic(_prepare(instance), SolverConfig(seed=2))
    run.focused = True
    t = run.improve(run.seed_tour())
    assert run.cost(t) > optimum + 1e-9
    trace: list[tuple[float, float]] = []
    best_t, best_c, _ = _anneal(run, t, time.perf_counter(), 60, -math.inf,
                                trace)
    instance.check_tour(best_t.tolist())
    assert best_c == pytest.approx(run.cost(best_t))
    assert best_c == pytest.approx(optimum)
    assert trace[-1][1] == best_c


@pytest.mark.parametrize("seed", [0, 11, 14])
def test_timed_polish_on_two_workers_walks_a_local_optimum_down_to_the_optimum(seed: int) -> None:
    """Under a time limit the polish workers walk on their own and share the best tour: from
    a first local optimum above the optimum they reach it (and stop there, at the target)."""
    instance = _large_cluster_instance(seed, m=8)
    optimum = _optimum_by_co(instance)
    run = _Memetic(_prepare(instance), SolverConfig(seed=2, workers=2))
    run.focused = True
    t = run.improve(run.seed_tour())
    c = run.cost(t)
    assert c > optimum + 1e-9
    trace: list[tuple[float, float]] = []
    t0 = time.perf_counter()
    with ThreadPoolExecutor(max_workers=2) as pool:
        workers = _Workers(run, pool)
        for r in workers.runs:
            r.focused = True
        best_t, best_c = _polish(workers, t, c, t0 + 5.0, optimum + 1e-9, t0, trace)
    instance.check_tour(best_t.tolist())
    assert best_c == pytest.approx(run.cost(best_t))
    assert best_c == pytest.approx(optimum)
    costs = [cost for _, cost in trace]
    assert costs == sorted(costs, reverse=True) and costs[-1] == best_c


def test_annealed_phase_is_deterministic_for_a_seed() -> None:
    instance = _large_cluster_instance(9)
    cfg = SolverConfig(max_generations=4, population_size=5, seed=3)
    a = solve(instance, cfg)
    b = solve(instance, cfg)
    instance.check_tour(a.tour.nodes)
    assert a.tour == b.tour
    assert [c for _, c in a.trace] == [c for _, c in b.trace]


@pytest.mark.parametrize("instance", [_large_cluster_instance(9, m=8),
                                      random_instance(7, 8, 4, symmetric=False)],
                         ids=["large-clusters", "small-clusters"])
def test_two_workers_are_deterministic_for_a_seed_and_reach_the_optimum(
        instance: GtspInstance) -> None:
    cfg = SolverConfig(max_generations=20, population_size=10, seed=5, workers=2)
    a = solve(instance, cfg)
    b = solve(instance, cfg)
    instance.check_tour(a.tour.nodes)
    assert a.tour == b.tour
    assert a.cost == b.cost == pytest.approx(_optimum_over_orders(instance))
    costs = [c for _, c in a.trace]
    assert costs == sorted(costs, reverse=True) and len(set(costs)) == len(costs)


def _optimum_over_orders(instance: GtspInstance) -> float:
    """Optimum of any instance (fixed start, open tours and dummies included): every order of
    the prepared model's clusters after its first, each with its optimal nodes by CO."""
    model = _prepare(instance)
    n_clusters = model.offsets.size - 1
    best = math.inf
    for order in itertools.permutations(range(1, n_clusters)):
        t = np.array([model.members[model.offsets[k]] for k in (0, *order)])
        opt = cluster_optimize(model.D, model.X, model.XM, model.zin, t, model.members,
                               model.offsets, model.cluster_of)
        best = min(best, _finish(instance, model, opt).cost)
    return best


def _large_clusters(seed: int, *, matrix: str = "", closed: bool = True,
                    start: bool = False, m: int = 5, size: int = 12) -> GtspInstance:
    """m clusters of ``size`` 3D points (blobs around random centres in a 10 m cube), with an
    optional take-off node in a cluster of its own; ``matrix`` "sym" gives their Euclidean
    matrix, "asym" a random asymmetric matrix, "inf" that with a third of the edges cut."""
    rng = np.random.default_rng(seed)
    pts = (rng.random((m, 1, 3)) * 10.0 + rng.normal(0.0, 1.0, (m, size, 3))).reshape(-1, 3)
    clusters = [np.arange(size * k, size * (k + 1)) for k in range(m)]
    if start:
        pts = np.vstack([pts, [[0.0, 0.0, 0.0]]])
        clusters.append(np.array([m * size]))
    common = {"clusters": tuple(clusters), "closed": closed,
              "start": m * size if start else None}
    if not matrix:
        return GtspInstance(coords=pts, **common)  # type: ignore[arg-type]
    cost = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    if matrix in ("asym", "inf"):
        cost = cost * rng.uniform(1.0, 3.0, cost.shape)
    if matrix == "inf":
        cost[rng.random(cost.shape) < 0.33] = np.inf
    return GtspInstance(cost_matrix=cost, **common)  # type: ignore[arg-type]


@pytest.mark.parametrize(("matrix", "closed", "start"), [
    ("", True, False), ("", False, False), ("", False, True), ("", True, True),
    ("sym", False, True), ("asym", True, False), ("asym", False, False), ("asym", False, True),
    ("inf", True, False), ("inf", False, True),
])
def test_large_clusters_reach_the_optimum_in_every_setting(matrix: str, closed: bool,
                                                           start: bool) -> None:
    for seed in range(2):
        instance = _large_clusters(seed, matrix=matrix, closed=closed, start=start)
        model = _prepare(instance)
        assert _grows_from_seed(model.members.size, model.offsets.size - 1)
        result = solve(instance, SolverConfig(max_generations=4, population_size=5, seed=seed))
        instance.check_tour(result.tour.nodes)
        assert math.isfinite(result.cost)
        assert result.cost == pytest.approx(instance.tour_cost(result.tour.nodes))
        assert result.cost == pytest.approx(_optimum_over_orders(instance)), seed


def test_large_clusters_with_duplicate_nodes_reach_the_optimum() -> None:
    base = _large_clusters(3, m=4, size=6)
    pts = base.coords
    # every point twice: once in its own cluster, once in the next cluster
    coords = np.vstack([pts, pts])
    n = pts.shape[0]
    clusters = tuple(np.concatenate([c, n + base.clusters[(k + 1) % 4]])
                     for k, c in enumerate(base.clusters))
    instance = GtspInstance(clusters=clusters, coords=coords)
    result = solve(instance, SolverConfig(max_generations=4, population_size=5))
    instance.check_tour(result.tour.nodes)
    assert result.cost == pytest.approx(_optimum_over_orders(instance))


def test_one_cluster_after_the_start_is_its_nearest_node() -> None:
    instance = _large_clusters(4, m=1, start=True, closed=False)
    result = solve(instance, FAST)
    nearest = int(np.argmin(np.linalg.norm(instance.coords[:12], axis=1)))
    assert result.tour.nodes == (12, nearest)
    assert result.cost == pytest.approx(float(np.linalg.norm(instance.coords[nearest])))


def test_no_tour_of_finite_cost_raises() -> None:
    matrix = np.full((3, 3), np.inf)
    # every node can be entered and left, but 1 and 2 never follow each other
    matrix[0, 1] = matrix[1, 0] = matrix[0, 2] = matrix[2, 0] = 1.0
    instance = GtspInstance(clusters=tuple(np.array([k]) for k in range(3)), cost_matrix=matrix)
    with pytest.raises(InfeasibleError, match="no tour of finite cost"):
        solve(instance, FAST)


def test_restarted_trajectories_are_deterministic_and_their_best_is_kept() -> None:
    instance = _large_cluster_instance(13, m=10)
    ends = []
    for _ in range(2):
        run = _Memetic(_prepare(instance), SolverConfig(seed=4, anneal_patience=3))
        run.focused = True
        t = run.improve(run.seed_tour())
        best_t, best_c, ended = _anneal(run, t, time.perf_counter(), 40,
                                        -math.inf, [])
        ends.append((best_t.tolist(), [c for _, c in ended]))
        instance.check_tour(best_t.tolist())
        # three trajectories or more: from the start, a new insertion tour, then crossovers
        assert len(ended) >= 3
        assert best_c == pytest.approx(min(c for _, c in ended))
        assert all(c == pytest.approx(run.cost(e)) for e, c in ended)
    assert ends[0] == ends[1]


@pytest.mark.parametrize(("instance_seed", "run_seed"), [(0, 1), (12, 0), (6, 0)])
def test_swap_sweep_kicks_a_local_optimum_to_the_optimum(instance_seed: int,
                                                         run_seed: int) -> None:
    """The first local optimum is above the optimum, and one pass of swap kicks reaches it:
    timed with two workers, and in deterministic rounds with one or two."""
    instance = _large_cluster_instance(instance_seed, m=8)
    optimum = _optimum_by_co(instance)
    run = _Memetic(_prepare(instance), SolverConfig(seed=run_seed, workers=2))
    run.focused = True
    t = run.improve(run.seed_tour())
    c = run.cost(t)
    assert c > optimum + 1e-6
    assert run.near_pairs().shape[0] == len({frozenset((a, int(b))) for a in range(8)
                                             for b in run.nbr[a]})
    ends = []
    for pool_size in (None, None, 2, 2):
        trace: list[tuple[float, float]] = []
        run.rng = np.random.default_rng(run_seed)
        if pool_size is None:
            out_t, out_c = _swap_sweep(_Workers(run), t, c, None, -math.inf, 0.0, trace)
        else:
            with ThreadPoolExecutor(max_workers=pool_size) as pool:
                workers = _Workers(run, pool)
                for r in workers.runs:
                    r.focused = True
                out_t, out_c = _swap_sweep(workers, t, c, None, -math.inf, 0.0, trace)
        instance.check_tour(out_t.tolist())
        assert out_c == pytest.approx(run.cost(out_t))
        assert out_c == pytest.approx(optimum)
        assert trace and trace[-1][1] == out_c
        ends.append(out_t.tolist())
    assert ends[0] == ends[1] and ends[2] == ends[3]
    with ThreadPoolExecutor(max_workers=2) as pool:
        workers = _Workers(run, pool)
        for r in workers.runs:
            r.focused = True
        timed_t, timed_c = _swap_sweep(workers, t, c, time.perf_counter() + 5.0, -math.inf,
                                       0.0, [])
    instance.check_tour(timed_t.tolist())
    assert timed_c == pytest.approx(optimum)


@pytest.mark.parametrize("lineage_patience", [0, 1, 2])
def test_a_stalled_lineage_starts_again_from_insertion_tours(lineage_patience: int) -> None:
    """Without lineages every restart after the second crosses over the best trajectory;
    with them, trajectories that stop gaining on the lineage's best begin a new one from
    fresh insertion tours, and the run's best is still the best trajectory's."""
    instance = _large_cluster_instance(13, m=10)
    run = _Memetic(_prepare(instance), SolverConfig(seed=4, anneal_patience=3,
                                                    lineage_patience=lineage_patience))
    run.focused = True
    fresh = []
    seed_tour = run.seed_tour

    def counted() -> np.ndarray:
        fresh.append(1)
        return seed_tour()

    run.seed_tour = counted  # type: ignore[method-assign]
    best_t, best_c, ended = _anneal(run, run.improve(seed_tour()), time.perf_counter(), 200,
                                    -math.inf, [])
    instance.check_tour(best_t.tolist())
    assert best_c == pytest.approx(min(c for _, c in ended))
    if lineage_patience:
        # each lineage lasts at least 1 + lineage_patience trajectories and begins with two
        # fresh ones
        assert len(fresh) >= 3
        assert len(fresh) <= 2 * len(ended) // (1 + lineage_patience) + 1
    else:
        assert len(fresh) == 1


@pytest.mark.parametrize("width", [1, 5, 17, 40, 60])
def test_nearest_first_is_the_prefix_of_a_stable_argsort_with_ties(width: int) -> None:
    rng = np.random.default_rng(width)
    dist = rng.integers(0, 6, size=(40, 40)).astype(np.float64)
    np.fill_diagonal(dist, -1.0)
    full = np.argsort(dist, axis=1, kind="stable")
    assert np.array_equal(_nearest_first(dist, width), full[:, :width])


def test_truncated_nearest_lists_search_exactly_as_the_full_order(
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A deterministic run on 200 clusters over the truncated nearest lists (63 of 200
    columns) ends where a run over the full order does."""
    rng = np.random.default_rng(5)
    pts = (rng.random((200, 1, 2)) * 100.0 + rng.normal(0.0, 2.0, (200, 6, 2))).reshape(-1, 2)
    instance = GtspInstance(clusters=tuple(np.arange(6 * k, 6 * k + 6) for k in range(200)),
                            coords=pts)
    cfg = SolverConfig(seed=2, max_generations=2, population_size=6)
    truncated = solve(instance, cfg)
    monkeypatch.setattr("gtsp_solver.solver._nearest_first",
                        lambda dist, width: np.argsort(dist, axis=1, kind="stable"))
    full = solve(instance, cfg)
    assert truncated.search == "seed_tour"
    assert truncated.tour.nodes == full.tour.nodes


def test_centroid_distances_are_those_of_the_mean_points_with_the_dummy_at_zero() -> None:
    rng = np.random.default_rng(3)
    pts = rng.random((30, 3)) * 50.0
    sizes = (1, 4, 7, 2, 9, 7)
    bounds = np.cumsum((0, *sizes))
    instance = GtspInstance(clusters=tuple(np.arange(a, b) for a, b in itertools.pairwise(bounds)),
                            coords=pts, closed=False)
    model = _prepare(instance)
    cents = np.array([model.X[a:b].mean(axis=0) for a, b in itertools.pairwise(bounds)])
    expected = np.zeros((len(sizes) + 1, len(sizes) + 1))
    expected[:-1, :-1] = np.linalg.norm(cents[:, None] - cents[None], axis=2)
    assert model.dummy >= 0
    assert np.allclose(_centroid_distances(model), expected, rtol=0, atol=1e-9)


@pytest.mark.parametrize(("m", "fraction", "cap", "largest"),
                         [(40, 0.25, 100, 10), (600, 0.25, 100, 100), (600, 0.1, 100, 60)])
def test_ruins_take_a_share_of_the_clusters_up_to_the_cap(m: int, fraction: float, cap: int,
                                                          largest: int) -> None:
    """A ruin removes 3 up to ``ruin_fraction`` of the clusters, never more than
    ``max_ruin_clusters``, and both ends of that range are drawn."""
    rng = np.random.default_rng(m)
    pts = rng.random((2 * m, 2)) * 100.0
    instance = GtspInstance(clusters=tuple(np.arange(2 * k, 2 * k + 2) for k in range(m)),
                            coords=pts)
    run = _Memetic(_prepare(instance), SolverConfig(seed=1, ruin_fraction=fraction,
                                                    max_ruin_clusters=cap))
    sizes = []

    def recorded(p: np.ndarray, seed: int, k: int) -> tuple[np.ndarray, float]:
        sizes.append(k)
        return p, 0.0

    run.ruined = recorded  # type: ignore[method-assign]
    tour = run.random_tour()
    for _ in range(3000):
        run.ruin(tour)
    assert min(sizes) == 3
    assert max(sizes) == largest


def test_polish_sweep_improves_a_short_run_deterministically() -> None:
    """A generation budget's polish is deterministic with one worker or two, and takes a run
    that ended above the best tour (seed 3: 31.03 before the sweep, annealing for 0.8 of the
    budget without assembly and polishing for 0.2) lower."""
    instance = _large_cluster_instance(3, m=14)
    cfg = {"max_generations": 1, "population_size": 4, "seed": 3, "anneal_fraction": 0.8,
           "assembly_fraction": 0.0}
    plain = solve(instance, SolverConfig(polish_fraction=0.0, **cfg))  # type: ignore[arg-type]
    cfg["polish_fraction"] = 0.2
    polished = solve(instance, SolverConfig(**cfg))  # type: ignore[arg-type]
    instance.check_tour(polished.tour.nodes)
    assert polished.cost < plain.cost - 1e-6
    assert solve(instance, SolverConfig(**cfg)).tour == polished.tour  # type: ignore[arg-type]
    costs = [c for _, c in polished.trace]
    assert costs == sorted(costs, reverse=True) and len(set(costs)) == len(costs)
    two = [solve(instance, SolverConfig(workers=2, **cfg)) for _ in range(2)]  # type: ignore[arg-type]
    assert two[0].tour == two[1].tour
    assert two[0].cost < plain.cost - 1e-6


def test_coordinates_far_from_the_origin_keep_their_optimum() -> None:
    """The cluster scans run in float32 on coordinates centred at their mean: a scene given in
    UTM-like metres is solved as well as the same scene near the origin."""
    near = _large_clusters(5, start=True, closed=False)
    far = GtspInstance(clusters=near.clusters, coords=near.coords + np.array([4.5e5, 5.6e6, 310.0]),
                       start=near.start, closed=False)
    assert _prepare(far).XM.dtype == np.float32
    result = solve(far, SolverConfig(max_generations=4, population_size=5))
    far.check_tour(result.tour.nodes)
    assert result.cost == pytest.approx(_optimum_over_orders(near), rel=1e-9)
    matrix = GtspInstance(clusters=near.clusters, cost_matrix=np.ones((61, 61)))
    assert _prepare(matrix).XM.dtype == np.float64


def _hairpin_instance(half_length: int = 40) -> tuple[GtspInstance, np.ndarray]:
    """Clusters of 6 points on two parallel rows 0.5 m apart (1 m between neighbours in a
    row), and the tour out along one row and back along the other: each cluster faces the
    one at the mirrored tour position."""
    rng = np.random.default_rng(0)
    xs = np.arange(half_length, dtype=float)
    centres = np.concatenate([np.stack([xs, np.zeros_like(xs)], axis=1),
                              np.stack([xs[::-1], np.full_like(xs, 0.5)], axis=1)])
    pts = (centres[:, None, :] + rng.normal(0.0, 0.01, (centres.shape[0], 6, 2))).reshape(-1, 2)
    instance = GtspInstance(clusters=tuple(np.arange(6 * k, 6 * k + 6)
                                           for k in range(centres.shape[0])), coords=pts)
    return instance, np.arange(centres.shape[0]) * 6


def test_stretch_regions_pair_the_stretches_a_tour_passes_by_itself_far_apart() -> None:
    """On the hairpin the closest pairs of positions face each other across the rows: the
    regions are two stretches of 15 positions around each of 4 such pairs, the first two at
    least 24 positions apart, none within 3 positions of another; the same from the matrix
    of the distances."""
    instance, t = _hairpin_instance()
    m = t.size
    run = _Memetic(_prepare(instance), SolverConfig())
    regions = run.stretch_regions(t)
    assert len(regions) == 4
    ends = []
    for k, region in enumerate(regions):
        pos = np.sort(region)  # cluster k sits at tour position k
        assert pos.size == 30
        first, second = pos[:15], pos[15:]
        assert np.all(np.diff(first) == 1) and np.all(np.diff(second) == 1)
        a, b = int(first[7]), int(second[7])
        assert a + b == m - 1  # facing across the rows
        assert min(b - a, m - (b - a)) >= (24 if k < 2 else 16)
        ends.append(a)
    assert all(abs(x - y) > 3 for x, y in itertools.combinations(ends, 2))
    matrix = GtspInstance(clusters=instance.clusters,
                          cost_matrix=np.linalg.norm(instance.coords[:, None]
                                                     - instance.coords[None], axis=2))
    from_matrix = _Memetic(_prepare(matrix), SolverConfig()).stretch_regions(t)
    assert [r.tolist() for r in from_matrix] == [r.tolist() for r in regions]


def _ring_instance(m: int = 50) -> tuple[GtspInstance, float]:
    """m clusters of 6 points, one on a circle of radius 10 m and five further out along its
    ray: every tour is at least the perimeter of the polygon of the points on the circle (the
    hull of any choice contains it), which the clusters in angular order reach."""
    rng = np.random.default_rng(3)
    angles = 2.0 * np.pi * np.arange(m) / m
    radii = np.concatenate([[10.0], 10.0 + rng.random(5) * 2.0])
    pts = np.stack([radii[None, :] * np.cos(angles)[:, None],
                    radii[None, :] * np.sin(angles)[:, None]], axis=2).reshape(-1, 2)
    instance = GtspInstance(clusters=tuple(np.arange(6 * k, 6 * k + 6) for k in range(m)),
                            coords=pts)
    return instance, m * 2.0 * 10.0 * math.sin(math.pi / m)


def _scrambled_ring_tour(instance: GtspInstance) -> tuple[np.ndarray, np.ndarray]:
    """The ring's optimal tour with the clusters of positions 5-19 and 30-44 shuffled
    between them and far nodes picked there, and those positions."""
    rng = np.random.default_rng(5)
    positions = np.r_[5:20, 30:45]
    t = np.arange(instance.n_clusters) * 6
    t[positions] = t[rng.permutation(positions)] + rng.integers(1, 6, positions.size)
    return t, positions


def test_stretch_assembly_rebuilds_two_scrambled_stretches_to_the_optimum() -> None:
    """Two stretches of the optimal ring tour with their clusters shuffled between them and
    far nodes picked: the assembly over their clusters returns the optimum, deterministically
    for a seed; from the optimum it returns the tour itself."""
    instance, optimum = _ring_instance()
    run = _Memetic(_prepare(instance), SolverConfig(seed=2))
    run.focused = True
    t, positions = _scrambled_ring_tour(instance)
    c = run.cost(t)
    assert c > optimum * 1.2
    region = instance.cluster_of[t[positions]]
    ends = []
    for _ in range(2):
        run.rng = np.random.default_rng(2)
        out_t, out_c = run.stretch_assembly(t, c, region, None)
        instance.check_tour(out_t.tolist())
        assert out_c == pytest.approx(run.cost(out_t))
        ends.append(out_t.tolist())
    assert out_c == pytest.approx(optimum)
    assert ends[0] == ends[1]
    same_t, same_c = run.stretch_assembly(out_t, out_c, region, None)
    assert same_t is out_t and same_c == out_c


def test_polish_with_stretch_regions_is_deterministic_in_rounds() -> None:
    """A generation budget's polish on a tour long enough for stretch assemblies (the
    scrambled ring) ends at the optimum, at the same tour with one worker or two."""
    instance, optimum = _ring_instance()
    t, _ = _scrambled_ring_tour(instance)
    ends = []
    for width in (1, 1, 2, 2):
        run = _Memetic(_prepare(instance), SolverConfig(seed=4, workers=width))
        run.focused = True
        assert len(run.stretch_regions(t)) == 4
        c = run.cost(t)
        with ThreadPoolExecutor(max_workers=width) as pool:
            workers = _Workers(run, pool) if width > 1 else _Workers(run)
            for r in workers.runs:
                r.focused = True
            out_t, out_c = _polish(workers, t, c, None, -math.inf, 0.0, [])
        instance.check_tour(out_t.tolist())
        assert out_c == pytest.approx(optimum)
        ends.append(out_t.tolist())
    assert ends[0] == ends[1] and ends[2] == ends[3]
