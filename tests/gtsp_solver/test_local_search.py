"""Numba neighbourhoods: each keeps one node per cluster and never worsens the tour."""

from __future__ import annotations

import itertools

import numpy as np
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
    opt = ls.cluster_optimize(model.D, model.X, model.zin, t, model.members, model.offsets,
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
    assert ls.insertion_pass(model.D, model.X, model.zin, t, model.members, model.offsets,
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
    opt = ls.local_search(model.D, model.X, model.zin, t, model.members, model.offsets,
                          model.cluster_of, nbr, model.eps, 3)
    instance.check_tour(opt)
    again = opt.copy()
    assert not ls.two_opt_pass(model.D, model.X, model.zin, again, model.cluster_of, nbr,
                               model.eps)
    assert not ls.insertion_pass(model.D, model.X, model.zin, again, model.members,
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
    out = ls.ruin_recreate(model.D, model.X, model.zin, t, model.members, model.offsets,
                           model.cluster_of, order, 3, 6, np.arange(6)[::-1].copy())
    instance.check_tour(out)
