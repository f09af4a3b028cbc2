"""Numba neighbourhoods: each keeps one node per cluster and never worsens the tour."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from gtsp_solver.instance import GtspInstance
from gtsp_solver.solver import SolverConfig, _Memetic, _prepare

from gtsp_solver import local_search as ls

from .conftest import random_instance


def _model(seed: int, n_clusters: int, *, symmetric: bool = True):  # type: ignore[no-untyped-def]
    instance = random_instance(seed, n_clusters, 4, symmetric=symmetric)
    model = _prepare(instance)
    nbr = _Memetic(model, SolverConfig(neighbors=8)).nbr
    rng = np.random.default_rng(seed)
    order = rng.permutation(n_clusters)
    t = np.array([model.members[model.offsets[c]] for c in order], dtype=np.int64)
    return instance, model, nbr, t


def test_cluster_optimization_matches_brute_force() -> None:
    instance, model, _, t = _model(4, 5, symmetric=False)
    best = min(instance.tour_cost(choice) for choice in itertools.product(
        *(instance.clusters[int(instance.cluster_of[v])] for v in t)))
    opt = ls.cluster_optimize(model.D, model.X, model.XM, model.zin, t, model.members, model.offsets,
                              model.cluster_of)
    assert instance.tour_cost(opt) == best
    assert [int(instance.cluster_of[v]) for v in np.roll(opt, -list(opt).index(opt[0]))] \
        == [int(instance.cluster_of[v]) for v in np.roll(t, -int(np.flatnonzero(
            instance.cluster_of[t] == instance.cluster_of[opt[0]])[0]))]


def test_two_opt_on_asymmetric_costs_reports_true_gains() -> None:
    instance, model, nbr, t = _model(5, 30, symmetric=False)
    before = instance.tour_cost(t)
    moved = ls.two_opt_pass(model.D, model.X, model.zin, t, model.cluster_of, nbr, model.eps)
    assert moved and instance.tour_cost(t) < before
    instance.check_tour(t)


def test_insertion_keeps_one_node_per_cluster_and_improves() -> None:
    instance, model, nbr, t = _model(6, 30)
    before = instance.tour_cost(t)
    assert ls.insertion_pass(model.D, model.X, model.XM, model.zin, t, model.members, model.offsets,
                             model.cluster_of, nbr, model.eps)
    instance.check_tour(t)
    assert instance.tour_cost(t) < before


def test_or_opt_keeps_one_node_per_cluster_and_improves() -> None:
    instance, model, nbr, t = _model(7, 30, symmetric=False)
    before = instance.tour_cost(t)
    assert ls.or_opt_pass(model.D, model.X, model.zin, t, model.cluster_of, nbr, model.eps, 3)
    instance.check_tour(t)
    assert instance.tour_cost(t) < before


def test_local_search_reaches_a_local_optimum() -> None:
    instance, model, nbr, t = _model(8, 40)
    opt = ls.local_search(model.D, model.X, model.XM, model.zin, t, model.members,
                          model.offsets, model.cluster_of, nbr, model.eps, 3)
    instance.check_tour(opt)
    again = opt.copy()
    assert not ls.two_opt_pass(model.D, model.X, model.zin, again, model.cluster_of, nbr,
                               model.eps)
    assert not ls.insertion_pass(model.D, model.X, model.XM, model.zin, again, model.members,
                                 model.offsets, model.cluster_of, nbr, model.eps)
    assert instance.tour_cost(opt) < instance.tour_cost(t)


def test_cluster_distances_are_cheapest_edges_either_way() -> None:
    instance, model, _, _ = _model(10, 6, symmetric=False)
    dist = ls.cluster_distances(model.D, model.X, model.zin, model.members, model.offsets)
    a, b = instance.clusters[1], instance.clusters[4]
    sub = instance.cost_matrix[np.ix_(a, b)]
    assert dist[1, 4] == min(sub.min(), instance.cost_matrix[np.ix_(b, a)].min())


def test_ruin_recreate_returns_a_complete_tour() -> None:
    instance, model, _, t = _model(9, 20)
    order = _Memetic(model, SolverConfig()).order
    out = ls.ruin_recreate(model.D, model.X, model.XM, model.zin, t, model.members, model.offsets,
                           model.cluster_of, order, order[3, :6][::-1].copy(), 0,
                           model.nearest)
    instance.check_tour(out)


def _blobs(seed: int, m: int, size: int, dims: int, *, start: bool) -> GtspInstance:
    """m clusters of ``size`` points in ``dims`` D; with ``start`` a take-off point of its own
    cluster begins an open tour (edges into it are free)."""
    rng = np.random.default_rng(seed)
    pts = (rng.random((m, 1, dims)) * 10.0 + rng.normal(0.0, 1.0, (m, size, dims)))
    pts = pts.reshape(-1, dims)
    clusters = [np.arange(size * k, size * k + size) for k in range(m)]
    if start:
        pts = np.vstack([pts, np.zeros((1, dims))])
        clusters.append(np.array([m * size]))
    return GtspInstance(clusters=tuple(clusters), coords=pts, start=m * size if start else None,
                        closed=not start)


def _window_brute_force(instance: GtspInstance, t: np.ndarray, a: int, w: int) -> float:
    """Cheapest tour that keeps t outside positions a..a+w-1 and re-picks nodes inside."""
    m = t.size
    idx = [(a + k) % m for k in range(w)]
    best = np.inf
    for choice in itertools.product(*(instance.clusters[int(instance.cluster_of[t[i]])]
                                      for i in idx)):
        trial = t.copy()
        trial[idx] = choice
        best = min(best, instance.tour_cost(np.roll(trial, -int(np.flatnonzero(
            trial == instance.start)[0])) if instance.start is not None else trial))
    return best


@pytest.mark.parametrize(("dims", "start"), [(3, True), (2, False), (3, False)])
def test_coordinate_cluster_optimization_matches_brute_force(dims: int, start: bool) -> None:
    instance = _blobs(dims, 4, 5, dims, start=start)
    model = _prepare(instance)
    order = np.random.default_rng(1).permutation(instance.n_clusters)
    t = np.array([instance.clusters[k][0] for k in order])
    opt = ls.cluster_optimize(model.D, model.X, model.XM, model.zin, t, model.members,
                              model.offsets, model.cluster_of)
    assert instance.tour_cost(np.roll(opt, -int(np.flatnonzero(opt == instance.start)[0]))
                              if start else opt) == pytest.approx(
        _window_brute_force(instance, t, 0, t.size), abs=1e-12)


@pytest.mark.parametrize("symmetric", [True, False])
def test_window_optimization_matches_brute_force_and_keeps_the_rest(symmetric: bool) -> None:
    instance, model, _, t = _model(11, 9, symmetric=symmetric)
    work = np.empty((1, 4), model.XM.dtype)
    layers = np.empty((9, 4), model.XM.dtype)
    path = np.empty(9, dtype=np.int64)
    for a, w in ((7, 4), (2, 3), (0, 1)):
        u = t.copy()
        gained = ls.window_optimize(model.D, model.X, model.XM, model.zin, u, a, w,
                                    model.members, model.offsets, model.cluster_of, model.eps,
                                    work, layers, path)
        inside = np.zeros(9, dtype=bool)
        inside[[(a + k) % 9 for k in range(w)]] = True
        assert (u[~inside] == t[~inside]).all()
        assert instance.tour_cost(u) == _window_brute_force(instance, t, a, w)
        assert gained == (instance.tour_cost(u) < instance.tour_cost(t))


def test_window_optimization_on_coordinates_with_a_free_return_to_start() -> None:
    instance = _blobs(4, 5, 4, 3, start=True)
    model = _prepare(instance)
    t = np.array([instance.clusters[k][-1] for k in (5, 2, 0, 4, 1, 3)])
    work = np.empty((1, 4), model.XM.dtype)
    layers = np.empty((6, 4), model.XM.dtype)
    path = np.empty(6, dtype=np.int64)
    u = t.copy()
    ls.window_optimize(model.D, model.X, model.XM, model.zin, u, 3, 3, model.members,
                       model.offsets, model.cluster_of, model.eps, work, layers, path)
    assert instance.tour_cost(u) == pytest.approx(_window_brute_force(instance, t, 3, 3),
                                                  abs=1e-12)


def _window_cost(model, t: np.ndarray, a: int, w: int) -> float:  # type: ignore[no-untyped-def]
    """Kernel cost of the walk from t[a - 1] through t[a..a+w-1] to t[a + w] (cyclic)."""
    m = t.size
    walk = np.array([t[(a + k) % m] for k in range(-1, w + 1)])
    return float(sum(ls.edge_cost(model.D, model.X, model.zin, walk[k], walk[k + 1])
                     for k in range(w + 1)))


def test_bounded_best_path_finds_every_walk_below_its_bound() -> None:
    instance = _blobs(7, 12, 30, 3, start=False)
    model = _prepare(instance)
    rng = np.random.default_rng(3)
    work = np.empty((1, 30), model.XM.dtype)
    layers = np.empty((12, 30), model.XM.dtype)
    path = np.empty(12, dtype=np.int64)
    pruned = np.empty(12, dtype=np.int64)
    for _ in range(20):
        t = np.array([rng.choice(instance.clusters[k]) for k in rng.permutation(12)])
        for a, w in ((0, 2), (3, 5), (9, 8), (5, 11)):
            left, right = t[(a - 1) % 12], t[(a + w) % 12]
            before = _window_cost(model, t, a, w)
            best = ls.best_path(model.D, model.X, model.XM, model.zin, t, a, w, left, right,
                                model.members, model.offsets, model.cluster_of, work, layers,
                                path, np.inf)
            cost = ls.best_path(model.D, model.X, model.XM, model.zin, t, a, w, left, right,
                                model.members, model.offsets, model.cluster_of, work, layers,
                                pruned, before * 1.0001)
            assert best <= before * (1 + 1e-6)
            assert cost == pytest.approx(best, rel=1e-6)


@pytest.mark.parametrize("start", [True, False])
def test_window_optimization_over_the_open_end_matches_brute_force(start: bool) -> None:
    # the take-off point and the dummy node have free edges, which break the straight-line
    # bound of best_path: windows holding them must still find the cheapest re-pick
    instance = _open_blobs(3, start=start)
    model = _prepare(instance)
    m = model.offsets.size - 1
    special = m - 1 if not start else int(model.cluster_of[instance.start])
    order = [c for c in np.random.default_rng(4).permutation(m) if c != special]
    order.insert(3, special)
    t = model.members[model.offsets[np.array(order)] + 2 * (np.diff(model.offsets)[order] > 2)]
    work = np.empty((1, 15), model.XM.dtype)
    layers = np.empty((m, 15), model.XM.dtype)
    path = np.empty(m, dtype=np.int64)
    for a in (1, 2, 3):
        u = t.copy()
        ls.window_optimize(model.D, model.X, model.XM, model.zin, u, a, 3, model.members,
                           model.offsets, model.cluster_of, model.eps, work, layers, path)
        choices = [model.members[model.offsets[model.cluster_of[t[a + k]]]:
                                 model.offsets[model.cluster_of[t[a + k]] + 1]] for k in range(3)]
        brute = min(_window_cost(model, np.concatenate([t[:a], np.array(c), t[a + 3:]]), a, 3)
                    for c in itertools.product(*choices))
        assert _window_cost(model, u, a, 3) == pytest.approx(brute, abs=1e-12)


def test_cheapest_by_coords_is_the_cheapest_detour() -> None:
    instance = _blobs(6, 3, 7, 3, start=True)
    model = _prepare(instance)
    fa = np.empty(7)
    tb = np.empty(7)
    start = instance.start
    for a, b in ((0, 20), (3, start), (start, 9)):
        best, v = ls.cheapest_by_coords(model.D, model.X, model.XM, model.zin, a, b, model.members, 7,
                                        14, fa, tb, np.inf)
        free_in = b == start
        detours = [instance.cost(a, u) + (0.0 if free_in else instance.cost(u, b))
                   - (0.0 if free_in else instance.cost(a, b)) for u in instance.clusters[1]]
        assert v == instance.clusters[1][int(np.argmin(detours))]
        assert best == pytest.approx(min(detours), abs=1e-12)
        assert ls.cheapest_by_coords(model.D, model.X, model.XM, model.zin, a, b, model.members, 7, 14,
                                     fa, tb, min(detours) - 1e-9) == (min(detours) - 1e-9, -1)


def _open_blobs(seed: int, *, start: bool) -> GtspInstance:
    """8 clusters of 15 3D points (large enough for the nearest-member cache), an open tour:
    from a take-off point (edges into it free) or, without one, through a dummy node."""
    instance = _blobs(seed, 8, 15, 3, start=start)
    if start:
        return instance
    return GtspInstance(clusters=instance.clusters, coords=instance.coords, closed=False)


def test_nearest_member_is_a_cached_lower_bound_of_the_nearest_distance() -> None:
    instance = _open_blobs(2, start=False)
    model = _prepare(instance)
    assert model.nearest.shape == (instance.n_nodes, 9) and (model.nearest < 0).all()
    tmp = np.empty(15, model.XM.dtype)
    for v, c in ((0, 3), (40, 0), (119, 7)):
        lo, hi = model.offsets[c], model.offsets[c + 1]
        exact = min(instance.cost(v, u) for u in instance.clusters[c])
        got = ls.nearest_member(model.X, model.XM, model.nearest, v, c, lo, hi, tmp)
        assert exact * (1.0 - 2e-5) <= got <= exact
        assert model.nearest[v, c] == got
        model.nearest[v, c] = 123.0
        assert ls.nearest_member(model.X, model.XM, model.nearest, v, c, lo, hi, tmp) == 123.0


@pytest.mark.parametrize("start", [True, False])
def test_bounded_insertion_finds_what_the_full_scan_finds(start: bool) -> None:
    """The nearest-member bound only skips edges that cannot beat the best so far, with the
    free edge into the take-off point and the dummy's zero-cost edges."""
    instance = _open_blobs(4, start=start)
    model = _prepare(instance)
    assert model.nearest.size and (model.zin >= 0 or model.dummy >= 0)
    rng = np.random.default_rng(0)
    work = np.empty((3, 15), model.XM.dtype)
    ends = np.append(np.arange(instance.n_nodes), model.dummy if model.dummy >= 0 else model.zin)
    for _ in range(200):
        c = int(rng.integers(0, 8))
        edges = rng.choice(ends, size=(2, 6))
        best = float(rng.choice([np.inf, 0.5, 2.0, 5.0]))
        full = ls.cheapest_insertion(model.D, model.X, model.XM, model.zin, edges, 6,
                                     model.members, model.offsets[c], model.offsets[c + 1],
                                     work[0], work[1], best)
        bounded = ls.bounded_insertion(model.D, model.X, model.XM, model.zin, edges, 6,
                                       model.members, model.offsets, c, model.nearest, work,
                                       best)
        assert bounded == full


def test_ruin_recreate_near_the_ruined_clusters_matches_anywhere_when_all_are_near() -> None:
    instance = _blobs(7, 12, 6, 3, start=True)
    model = _prepare(instance)
    run = _Memetic(model, SolverConfig())
    t = run.random_tour()
    removed = run.order[5, :4][np.array([2, 0, 3, 1])]
    anywhere = ls.ruin_recreate(model.D, model.X, model.XM, model.zin, t, model.members,
                                model.offsets, model.cluster_of, run.order, removed, 0,
                                model.nearest)
    near_all = ls.ruin_recreate(model.D, model.X, model.XM, model.zin, t, model.members,
                                model.offsets, model.cluster_of, run.order, removed, 13,
                                model.nearest)
    near_two = ls.ruin_recreate(model.D, model.X, model.XM, model.zin, t, model.members,
                                model.offsets, model.cluster_of, run.order, removed, 2,
                                model.nearest)
    assert (near_all == anywhere).all()
    instance.check_tour(np.roll(near_two, -int(np.flatnonzero(near_two == instance.start)[0])))


def _repick_brute_force(instance: GtspInstance, t: np.ndarray, i: int, j: int) -> float:
    """Cheapest tour that reverses t[i+1..j] and re-picks the nodes at its two ends."""
    rev = np.concatenate([t[:i + 1], t[i + 1:j + 1][::-1], t[j + 1:]])
    best = np.inf
    for u in instance.clusters[int(instance.cluster_of[t[j]])]:
        for v in instance.clusters[int(instance.cluster_of[t[i + 1]])]:
            rev[i + 1] = u
            rev[j] = v
            best = min(best, instance.tour_cost(rev))
    return best


@pytest.mark.parametrize("kind", ["coords2", "coords3", "asymmetric"])
def test_two_opt_repick_delta_matches_brute_force(kind: str) -> None:
    if kind == "asymmetric":
        instance = random_instance(11, 9, 4, symmetric=False)
    else:
        instance = _blobs(12, 8, 4, int(kind[-1]), start=False)
    model = _prepare(instance)
    run = _Memetic(model, SolverConfig(neighbors=3))
    first_nodes = np.array([c[0] for c in instance.clusters], dtype=np.int64)
    work = np.empty((2, int(np.diff(model.offsets).max())))
    edges = np.empty((2, 1), dtype=np.int64)
    exact = pruned = 0
    # from a poor tour most moves gain; from a local optimum most are pruned
    for t in (first_nodes, run.improve(run.random_tour())):
        m = t.size
        fwd = np.empty(m + 1)
        bwd = np.empty(m)
        ls._prefix(model.D, model.X, model.zin, t, fwd, bwd)
        before = instance.tour_cost(t)
        for i in range(m - 3):
            for j in range(i + 3, m):
                delta, u, v = ls.two_opt_repick_delta(model.D, model.X, model.XM, model.zin, t,
                                                      fwd, bwd, i, j, model.members,
                                                      model.offsets, model.cluster_of, work,
                                                      edges)
                best = _repick_brute_force(instance, t, i, j)
                if u < 0:
                    # pruned by the triangle inequality: no gain, none missed on coordinates
                    pruned += 1
                    assert delta >= 0.0
                    if kind != "asymmetric":
                        assert best - before >= -1e-9
                    continue
                exact += 1
                rev = np.concatenate([t[:i + 1], t[i + 1:j + 1][::-1], t[j + 1:]])
                rev[i + 1] = u
                rev[j] = v
                instance.check_tour(rev)
                assert delta == pytest.approx(best - before)
                assert instance.tour_cost(rev) == pytest.approx(best)
    assert exact > 0 and pruned > 0
