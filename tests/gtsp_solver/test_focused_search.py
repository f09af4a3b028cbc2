"""Don't-look-bit local search for large clusters."""

from __future__ import annotations

import numpy as np
from gtsp_solver.focused_search import (
    changed_clusters,
    focused_local_search,
    swapped_local_search,
)
from gtsp_solver.instance import GtspInstance
from gtsp_solver.solver import SolverConfig, _Memetic, _prepare

from gtsp_solver import focused_search as fs
from gtsp_solver import local_search as ls


def blobs(seed: int, m: int, size: int) -> GtspInstance:
    rng = np.random.default_rng(seed)
    centres = rng.random((m, 3)) * 20.0
    pts = (centres[:, None, :] + rng.normal(0.0, 0.7, (m, size, 3))).reshape(-1, 3)
    return GtspInstance(clusters=tuple(np.arange(k * size, (k + 1) * size) for k in range(m)),
                        coords=pts)


def test_changed_clusters_marks_new_adjacencies_and_their_neighbours() -> None:
    instance = blobs(1, 10, 3)
    model = _prepare(instance)
    t = np.array([instance.clusters[k][0] for k in range(10)])
    child = t.copy()
    child[[3, 4]] = child[[4, 3]]
    dirty = changed_clusters(child, t, model.cluster_of, 10)
    assert set(np.flatnonzero(dirty).tolist()) == {1, 2, 3, 4, 5, 6}
    assert not changed_clusters(np.roll(t, 3), t, model.cluster_of, 10).any()


def test_range_refresh_matches_the_full_refresh_after_each_kind_of_move() -> None:
    """Positions and prefix costs after a 2-opt reversal, a node moved either way and a node
    re-picked in place, refreshed over the changed range only, equal a full refresh: on
    coordinates with a free edge into ``zin`` (an open tour) and on an asymmetric matrix."""
    rng = np.random.default_rng(4)
    m = 30
    X = rng.random((m + 5, 3))
    A = rng.random((m + 5, m + 5))
    cluster_of = np.arange(m + 5) % m
    for D, zin in ((None, 7), (A, -1)):
        t = rng.permutation(m).astype(np.int64)
        pos = np.empty(m, dtype=np.int64)
        fwd = np.empty(m + 1)
        bwd = np.empty(m)
        fs._refresh(D, X, zin, t, cluster_of, pos, fwd, bwd)
        buf = np.empty(m, dtype=np.int64)
        for _ in range(200):
            kind = rng.integers(0, 3)
            if kind == 0:
                i, j = sorted(rng.choice(m, 2, replace=False).tolist())
                ls._reverse(t, i, j)
                lo, hi = i, j
            elif kind == 1:
                i, j = rng.choice(m, 2, replace=False).tolist()
                ls.move_node(t, i, j, t[i], buf)
                lo, hi = (i, j) if i < j else (j + 1, i)
            else:
                i = int(rng.integers(0, m))
                t[i] = t[i] + m if t[i] < 5 else t[i] % m
                lo = hi = i
            fs._refresh_range(D, X, zin, t, cluster_of, pos, fwd, bwd, lo, hi)
            full_pos = np.empty_like(pos)
            full_fwd = np.empty_like(fwd)
            full_bwd = np.empty_like(bwd)
            fs._refresh(D, X, zin, t, cluster_of, full_pos, full_fwd, full_bwd)
            np.testing.assert_array_equal(pos, full_pos)
            np.testing.assert_allclose(fwd, full_fwd, rtol=0.0, atol=1e-9)
            np.testing.assert_allclose(bwd, full_bwd, rtol=0.0, atol=1e-9)


def test_focused_search_from_scratch_reaches_a_local_optimum() -> None:
    instance = blobs(2, 40, 15)
    model = _prepare(instance)
    run = _Memetic(model, SolverConfig())
    t = run.random_tour()
    dirty = np.ones(40, dtype=bool)
    opt = focused_local_search(model.D, model.X, model.XM, model.zin, t, model.members,
                               model.offsets, model.cluster_of, run.nbr, model.eps, 3, dirty, 0, True,
                               model.nearest)
    instance.check_tour(opt)
    assert not dirty.any()
    assert instance.tour_cost(opt) < instance.tour_cost(t)
    again = opt.copy()
    assert not ls.two_opt_pass(model.D, model.X, model.zin, again, model.cluster_of, run.nbr,
                               model.eps)


def test_focused_search_repairs_a_ruined_tour() -> None:
    instance = blobs(3, 40, 15)
    model = _prepare(instance)
    run = _Memetic(model, SolverConfig())
    parent = run.improve(run.random_tour())
    child = run.recreate(parent, 3, 8)
    dirty = changed_clusters(child, parent, model.cluster_of, 40)
    out = focused_local_search(model.D, model.X, model.XM, model.zin, child, model.members,
                               model.offsets, model.cluster_of, run.nbr, model.eps, 3, dirty, 3, True,
                               model.nearest)
    instance.check_tour(out)
    assert instance.tour_cost(out) <= instance.tour_cost(child) + 1e-9


def _searched_from_random(seed: int, radius: int):  # type: ignore[no-untyped-def]
    """30 blobs of 12 points, a random tour and its focused local optimum (all dirty)."""
    instance = blobs(seed, 30, 12)
    model = _prepare(instance)
    run = _Memetic(model, SolverConfig())
    dirty = np.ones(30, dtype=bool)
    opt = focused_local_search(model.D, model.X, model.XM, model.zin, run.random_tour(),
                               model.members, model.offsets, model.cluster_of, run.nbr,
                               model.eps, 3, dirty, radius, True, model.nearest)
    instance.check_tour(opt)
    return model, run, opt


def test_windowed_co_leaves_no_gaining_window_of_the_radius() -> None:
    model, _, opt = _searched_from_random(4, 2)
    work = np.empty((1, 12), model.XM.dtype)
    layers = np.empty((30, 12), model.XM.dtype)
    path = np.empty(30, dtype=np.int64)
    for a in range(30):
        assert not ls.window_optimize(model.D, model.X, model.XM, model.zin, opt.copy(), a, 5,
                                      model.members, model.offsets, model.cluster_of,
                                      model.eps, work, layers, path)


def test_focused_search_with_repick_leaves_no_gaining_repick_move() -> None:
    model, run, opt = _searched_from_random(5, 0)
    dirty = np.zeros(30, dtype=bool)
    pos = np.empty(30, dtype=np.int64)
    fwd = np.empty(31)
    bwd = np.empty(30)
    fs._refresh(model.D, model.X, model.zin, opt, model.cluster_of, pos, fwd, bwd)
    ends = np.empty((2, 2 * run.nbr.shape[1]), dtype=np.int64)
    work = np.empty((3, 12))
    edges = np.empty((2, 1), dtype=np.int64)
    no_cache = np.zeros((0, 0), model.XM.dtype)
    for p in range(30):
        for nearest in (model.nearest, no_cache):
            trial = opt.copy()
            assert not fs._try_two_opt_repick(model.D, model.X, model.XM, model.zin, trial, p,
                                              model.members, model.offsets, model.cluster_of,
                                              run.nbr, pos.copy(), fwd.copy(), bwd.copy(),
                                              model.eps, dirty.copy(), ends, work, edges, nearest)


def test_swap_kick_exchanges_two_clusters_and_searches_again() -> None:
    """Neighbours, clusters two apart, far apart and across the tour's end: each kick returns
    a valid tour, no dearer than the bare exchange, with its true cost, at a local optimum;
    the order of the pair does not matter."""
    instance = blobs(6, 30, 12)
    model = _prepare(instance)
    run = _Memetic(model, SolverConfig())
    parent = run.improve(run.random_tour())
    clusters = model.cluster_of[parent]
    for i, j in ((4, 5), (4, 6), (3, 20), (0, 29), (1, 28)):
        a, b = int(clusters[i]), int(clusters[j])
        bare = parent.copy()
        bare[[i, j]] = bare[[j, i]]
        out, cost = swapped_local_search(model.D, model.X, model.XM, model.zin, parent, a, b,
                                         model.members, model.offsets, model.cluster_of,
                                         model.nearest, run.nbr, model.eps, 1, 3, True)
        instance.check_tour(out)
        assert abs(cost - instance.tour_cost(out)) < 1e-9
        assert cost <= instance.tour_cost(bare) + 1e-9
        again = out.copy()
        assert not ls.two_opt_pass(model.D, model.X, model.zin, again, model.cluster_of,
                                   run.nbr, model.eps)
        other, other_cost = swapped_local_search(model.D, model.X, model.XM, model.zin, parent,
                                                 b, a, model.members, model.offsets,
                                                 model.cluster_of, model.nearest, run.nbr,
                                                 model.eps, 1, 3, True)
        assert other.tolist() == out.tolist() and other_cost == cost
