"""Local search with don't-look bits, for instances with large clusters (viewpoints).

The same neighbourhoods as :mod:`gtsp_solver.local_search` (2-opt, GK insertion, Or-opt, CO,
and optionally 2-opt with new nodes at both ends of the reversed segment),
but tried only around clusters marked dirty: a child made by ruin and recreate is examined
where it differs from its parent, and CO runs only over windows around what changed (a
shortest path between the window's fixed tour neighbours, exact within the window), which
makes each local search several times cheaper when CO over clusters of many nodes dominates.
The kernels that make a child (ruin and recreate, or a swap of two clusters) and search it
run in one call, so that worker threads take the GIL once per child.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from gtsp_solver.local_search import (
    FAST_MATH,
    _detour_bound,
    _positions,
    _prefix,
    _reverse,
    _two_opt_delta,
    best_insertion_move,
    best_or_opt_move,
    cluster_optimize,
    edge_cost,
    move_node,
    move_segment,
    repick_bound,
    ruin_recreate,
    sequence_cost,
    two_opt_repick_delta,
    window_optimize,
)

__all__ = ["changed_clusters", "focused_local_search", "ruined_local_search",
           "swapped_local_search"]


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _refresh(D, X, zin, t, cluster_of, pos, fwd, bwd):  # type: ignore[no-untyped-def]
    """Recompute positions and prefix costs after a move."""
    _positions(t, cluster_of, pos)
    _prefix(D, X, zin, t, fwd, bwd)


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _refresh_range(D, X, zin, t, cluster_of, pos, fwd, bwd, lo, hi):  # type: ignore[no-untyped-def]
    """:func:`_refresh` after a move that changed only t[lo..hi]: positions and prefix costs
    recomputed there and those after shifted by the change, O(hi - lo) edge costs instead of
    O(m) (at 1000 clusters of 9 viewpoints, half the time of a ruin-and-recreate child)."""
    m = t.size
    for k in range(lo, hi + 1):
        pos[cluster_of[t[k]]] = k
    end = min(hi + 1, m - 1)
    old_f = fwd[end]
    old_b = bwd[end]
    for k in range(max(lo, 1), end + 1):
        fwd[k] = fwd[k - 1] + edge_cost(D, X, zin, t[k - 1], t[k])
        bwd[k] = bwd[k - 1] + edge_cost(D, X, zin, t[k], t[k - 1])
    df = fwd[end] - old_f
    db = bwd[end] - old_b
    for k in range(end + 1, m):
        fwd[k] += df
        bwd[k] += db
    fwd[m] = fwd[m - 1] + edge_cost(D, X, zin, t[m - 1], t[0])


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _mark(t, cluster_of, dirty, k):  # type: ignore[no-untyped-def]
    """Mark the cluster at position k (cyclic) for another look."""
    dirty[cluster_of[t[k % t.size]]] = True


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _two_opt_candidates(t, p, cluster_of, nbr, pos, min_len, ends):  # type: ignore[no-untyped-def]
    """The 2-opt moves reversing t[i+1..j], j - i >= min_len, that put the cluster at position
    p next to a neighbour cluster: written to ``ends`` (2 x 2 neighbours) as (i, j) in the
    order tried; returns how many."""
    m = t.size
    ca = cluster_of[t[p]]
    n = 0
    for r in range(nbr.shape[1]):
        q = pos[nbr[ca, r]]
        for shift in range(2):
            i = min(p, q) - shift
            j = max(p, q) - shift
            if i < 0:
                i += m
                if i < j:
                    continue
                i, j = j, i
            if j - i >= min_len:
                ends[0, n] = i
                ends[1, n] = j
                n += 1
    return n


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _try_two_opt(D, X, zin, t, p, cluster_of, nbr, pos, fwd, bwd, eps, dirty, ends):  # type: ignore[no-untyped-def]
    """First improving 2-opt move with a new edge at the node of position p; applied."""
    for h in range(_two_opt_candidates(t, p, cluster_of, nbr, pos, 2, ends)):
        i = ends[0, h]
        j = ends[1, h]
        if _two_opt_delta(D, X, zin, t, fwd, bwd, i, j) < -eps:
            _reverse(t, i + 1, j)
            for k in (i, i + 1, j, j + 1):
                _mark(t, cluster_of, dirty, k)
            _refresh_range(D, X, zin, t, cluster_of, pos, fwd, bwd, i + 1, j)
            return True
    return False


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _try_two_opt_repick(D, X, XM, zin, t, p, members, offsets, cluster_of, nbr, pos, fwd, bwd,  # type: ignore[no-untyped-def]
                        eps, dirty, ends, work, edges, nearest):
    """Best 2-opt move with a new edge at the cluster of position p whose reversed segment
    (three clusters or more) takes new nodes at both ends; applied if it gains. ``work`` is
    3 x (largest cluster), ``nearest`` the cache of
    :func:`gtsp_solver.local_search.bounded_insertion` (0 x 0: none)."""
    cached = nearest.shape[0] > 0
    best = -eps
    best_i = -1
    best_j = -1
    best_u = -1
    best_v = -1
    for h in range(_two_opt_candidates(t, p, cluster_of, nbr, pos, 3, ends)):
        i = ends[0, h]
        j = ends[1, h]
        bound = repick_bound(D, X, zin, t, fwd, bwd, i, j)
        if bound >= 0.0:
            # most candidates end here, before the heavier call that scans nodes
            continue
        if cached and bound + _repick_detours(X, XM, zin, t, i, j, members, offsets,
                                              cluster_of, nearest, work[2]) >= best:
            # and most of the rest here: the new end nodes' detours through the nearest
            # nodes of their clusters cannot make up for it (ruin children of 150 x 100
            # viewpoints: 19% of the candidates pass the first test, 17% of those this one)
            continue
        delta, u, v = two_opt_repick_delta(D, X, XM, zin, t, fwd, bwd, i, j, members, offsets,
                                           cluster_of, work, edges)
        if delta < best:
            best = delta
            best_i = i
            best_j = j
            best_u = u
            best_v = v
    if best_i < 0:
        return False
    _reverse(t, best_i + 1, best_j)
    t[best_i + 1] = best_u
    t[best_j] = best_v
    for k in (best_i, best_i + 1, best_i + 2, best_j - 1, best_j, best_j + 1):
        _mark(t, cluster_of, dirty, k)
    _refresh_range(D, X, zin, t, cluster_of, pos, fwd, bwd, best_i + 1, best_j)
    return True


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _repick_detours(X, XM, zin, t, i, j, members, offsets, cluster_of, nearest, tmp):  # type: ignore[no-untyped-def]
    """A lower bound on the two detours of :func:`two_opt_repick_delta` (coordinates): each
    new end node's walk between its new tour neighbours is at least their distances to the
    nearest node of its cluster (:func:`gtsp_solver.local_search._detour_bound`), less the
    edge between them; each at least 0."""
    m = t.size
    a = t[i]
    a3 = t[i + 2]
    b0 = t[j - 1]
    b2 = t[(j + 1) % m]
    cb = cluster_of[t[j]]
    ca = cluster_of[t[i + 1]]
    du = (_detour_bound(X, XM, zin, nearest, a, b0, cb, offsets[cb], offsets[cb + 1], tmp)
          - edge_cost(None, X, zin, a, b0))
    dv = (_detour_bound(X, XM, zin, nearest, a3, b2, ca, offsets[ca], offsets[ca + 1], tmp)
          - edge_cost(None, X, zin, a3, b2))
    return max(du, 0.0) + max(dv, 0.0)


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _try_insertion(D, X, XM, zin, t, c, members, offsets, cluster_of, nbr, pos, fwd, bwd, eps,  # type: ignore[no-untyped-def]
                   dirty, buf, work, edges, nearest):
    """Best move of cluster c (with its best node) next to a neighbour cluster, or its best
    node in place (GK "insertion"); applied if it gains."""
    m = t.size
    i = pos[c]
    best_j, best_v = best_insertion_move(D, X, XM, zin, t, c, i, members, offsets, nbr, pos, eps,
                                         work, edges, nearest)
    if best_j == -1:
        return False
    dirty[cluster_of[t[(i - 1) % m]]] = True
    dirty[cluster_of[t[(i + 1) % m]]] = True
    dirty[c] = True
    if best_j == -2:
        t[i] = best_v
        _refresh_range(D, X, zin, t, cluster_of, pos, fwd, bwd, i, i)
        return True
    dirty[cluster_of[t[best_j]]] = True
    dirty[cluster_of[t[(best_j + 1) % m]]] = True
    move_node(t, i, best_j, best_v, buf)
    if i < best_j:
        _refresh_range(D, X, zin, t, cluster_of, pos, fwd, bwd, i, best_j)
    else:
        _refresh_range(D, X, zin, t, cluster_of, pos, fwd, bwd, best_j + 1, i)
    return True


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _try_or_opt(D, X, zin, t, i, length, cluster_of, nbr, pos, fwd, bwd, eps, dirty, buf):  # type: ignore[no-untyped-def]
    """Best move of the segment t[i..i+length-1] next to a neighbour cluster of either end,
    forward or reversed; applied if it gains."""
    m = t.size
    if m - length < 3:
        return False
    i = i % m
    best_j, best_rev = best_or_opt_move(D, X, zin, t, i, length, cluster_of, nbr, pos, eps)
    if best_j < 0:
        return False
    for k in (-1, 0, length - 1, length):
        dirty[cluster_of[t[(i + k) % m]]] = True
    dirty[cluster_of[t[best_j]]] = True
    dirty[cluster_of[t[(best_j + 1) % m]]] = True
    move_segment(t, i, length, best_j, best_rev, buf)
    _refresh(D, X, zin, t, cluster_of, pos, fwd, bwd)
    return True


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def _workspace(t, cluster_of):  # type: ignore[no-untyped-def]
    m = t.size
    n_clusters = cluster_of.max() + 1
    return (np.empty(n_clusters, dtype=np.int64), np.empty(m + 1), np.empty(m),
            np.empty(m, dtype=t.dtype))


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def _window_pass(D, X, XM, zin, t, members, offsets, cluster_of, pos, eps, touched, radius,  # type: ignore[no-untyped-def]
                 dirty, work, layers, path):
    """CO restricted to the windows within ``radius`` positions of a touched cluster (one
    window per run of such positions); marks re-picked clusters and their tour neighbours
    dirty, returns whether any window gained."""
    m = t.size
    inwin = np.zeros(m, dtype=np.bool_)
    for c in range(offsets.size - 1):
        if touched[c]:
            for d in range(-radius, radius + 1):
                inwin[(pos[c] + d) % m] = True
    start = 0
    while start < m and inwin[start]:
        start += 1
    if start == m:
        # everything is in a window: all but one node, in one
        inwin[0] = False
        start = 0
    old = t.copy()
    gained = False
    k = 0
    while k < m:
        p = (start + k) % m
        if not inwin[p]:
            k += 1
            continue
        w = 0
        while k + w < m and inwin[(start + k + w) % m]:
            w += 1
        if window_optimize(D, X, XM, zin, t, p, w, members, offsets, cluster_of, eps, work,
                           layers, path):
            gained = True
        k += w
    if gained:
        for q in range(m):
            if t[q] != old[q]:
                for d in (q - 1, q, q + 1):
                    _mark(t, cluster_of, dirty, d)
    return gained


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def focused_local_search(D, X, XM, zin, t, members, offsets, cluster_of, nbr, eps, max_or_len,  # type: ignore[no-untyped-def]
                         dirty, radius, repick, nearest):
    """Apply the neighbourhoods around clusters marked in ``dirty`` (don't-look bits, updated
    in place) until none improves, then CO: over the whole tour when ``radius`` is 0, else
    only within ``radius`` positions of the clusters examined since the last CO (O(radius s^2)
    per change instead of O(m s^2)); with ``repick`` a cluster also tries 2-opt moves that
    re-pick the nodes at both ends of the reversed segment; ``nearest`` is the cache of
    :func:`gtsp_solver.local_search.bounded_insertion` (filled in place); returns the local
    optimum."""
    t = t.copy()
    m = t.size
    if m < 3:
        return cluster_optimize(D, X, XM, zin, t, members, offsets, cluster_of)
    pos, fwd, bwd, buf = _workspace(t, cluster_of)
    maxsize = np.diff(offsets).max()
    work = np.empty((3, maxsize), XM.dtype)
    layers = np.empty((m, maxsize), XM.dtype)
    path = np.empty(m, dtype=np.int64)
    edges = np.empty((3, 1 + 2 * nbr.shape[1]), dtype=np.int64)
    edges2 = np.empty((2, 1), dtype=np.int64)
    ends = np.empty((2, 2 * nbr.shape[1]), dtype=np.int64)
    touched = np.zeros(offsets.size - 1, dtype=np.bool_)
    _refresh(D, X, zin, t, cluster_of, pos, fwd, bwd)
    while True:
        active = True
        while active:
            active = False
            for c in range(offsets.size - 1):
                if not dirty[c]:
                    continue
                active = True
                touched[c] = True
                if _try_two_opt(D, X, zin, t, pos[c], cluster_of, nbr, pos, fwd, bwd, eps,
                                dirty, ends):
                    continue
                if _try_insertion(D, X, XM, zin, t, c, members, offsets, cluster_of, nbr, pos,
                                  fwd, bwd, eps, dirty, buf, work, edges, nearest):
                    continue
                moved = False
                for length in range(2, max_or_len + 1):
                    p = pos[c]
                    if _try_or_opt(D, X, zin, t, p, length, cluster_of, nbr, pos, fwd, bwd, eps,
                                   dirty, buf) or _try_or_opt(
                            D, X, zin, t, p - length + 1, length, cluster_of, nbr, pos, fwd,
                            bwd, eps, dirty, buf):
                        moved = True
                        break
                if moved:
                    continue
                if repick and _try_two_opt_repick(D, X, XM, zin, t, pos[c], members, offsets,
                                                  cluster_of, nbr, pos, fwd, bwd, eps, dirty,
                                                  ends, work, edges2, nearest):
                    continue
                dirty[c] = False
        if radius > 0:
            if not _window_pass(D, X, XM, zin, t, members, offsets, cluster_of, pos, eps,
                                touched, radius, dirty, work, layers, path):
                return t
            touched[:] = False
            _refresh(D, X, zin, t, cluster_of, pos, fwd, bwd)
            continue
        before = fwd[m]
        opt = cluster_optimize(D, X, XM, zin, t, members, offsets, cluster_of)
        if sequence_cost(D, X, zin, opt) >= before - eps:
            return t
        k0 = 0
        while opt[k0] != t[0] and cluster_of[opt[k0]] != cluster_of[t[0]]:
            k0 += 1
        for k in range(m):
            v = opt[(k0 + k) % m]
            if v != t[k]:
                for d in (k - 1, k, k + 1):
                    _mark(t, cluster_of, dirty, d)
            t[k] = v
        _refresh(D, X, zin, t, cluster_of, pos, fwd, bwd)


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def changed_clusters(child, parent, cluster_of, n_clusters):  # type: ignore[no-untyped-def]
    """Clusters of ``child`` whose node or tour neighbours differ from ``parent``."""
    m = child.size
    succ = np.full(n_clusters, -1, dtype=np.int64)
    node = np.full(n_clusters, -1, dtype=np.int64)
    for k in range(parent.size):
        c = cluster_of[parent[k]]
        succ[c] = cluster_of[parent[(k + 1) % parent.size]]
        node[c] = parent[k]
    dirty = np.zeros(n_clusters, dtype=np.bool_)
    for k in range(m):
        c = cluster_of[child[k]]
        nxt = cluster_of[child[(k + 1) % m]]
        prv = cluster_of[child[(k - 1) % m]]
        if node[c] != child[k] or (succ[c] != nxt and succ[nxt] != c) or (
                succ[prv] != c and succ[c] != prv):
            dirty[c] = True
            dirty[nxt] = True
            dirty[prv] = True
    return dirty


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def ruined_local_search(D, X, XM, zin, parent, members, offsets, cluster_of, order, removed,  # type: ignore[no-untyped-def]
                        near, nearest, nbr, eps, max_or_len, radius, repick):
    """:func:`gtsp_solver.local_search.ruin_recreate` of ``removed`` in ``parent``, then
    :func:`focused_local_search` begun where the child differs from the parent: one call per
    child. Returns the local optimum and its cost."""
    child = ruin_recreate(D, X, XM, zin, parent, members, offsets, cluster_of, order, removed,
                          near, nearest)
    dirty = changed_clusters(child, parent, cluster_of, offsets.size - 1)
    out = focused_local_search(D, X, XM, zin, child, members, offsets, cluster_of, nbr, eps,
                               max_or_len, dirty, radius, repick, nearest)
    return out, sequence_cost(D, X, zin, out)


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def swapped_local_search(D, X, XM, zin, parent, a, b, members, offsets, cluster_of, nearest,  # type: ignore[no-untyped-def]
                         nbr, eps, max_or_len, radius, repick):
    """Clusters ``a`` and ``b`` of ``parent`` exchange places, the nodes within one position of
    each are re-picked by CO, then :func:`focused_local_search` runs where the child differs
    from the parent. A swap kick: the local search alone cannot make it, since either half
    of it loses (the node a cluster keeps from its old place is far from its new
    neighbours). Returns the local optimum and its cost."""
    m = parent.size
    child = parent.copy()
    i = -1
    j = -1
    for k in range(m):
        c = cluster_of[parent[k]]
        if c == a:
            i = k
        elif c == b:
            j = k
    child[i] = parent[j]
    child[j] = parent[i]
    if m >= 5:
        maxsize = np.diff(offsets).max()
        work = np.empty((3, maxsize), XM.dtype)
        layers = np.empty((m, maxsize), XM.dtype)
        path = np.empty(m, dtype=np.int64)
        lo = min(i, j)
        hi = max(i, j)
        if hi - lo <= 3 or m - (hi - lo) <= 3:
            # the two windows touch: one window over both, the short way round
            start, w = (lo - 1, hi - lo + 3) if hi - lo <= 3 else (hi - 1, m - (hi - lo) + 3)
            window_optimize(D, X, XM, zin, child, start % m, min(w, m - 1), members, offsets,
                            cluster_of, eps, work, layers, path)
        else:
            for p in (lo, hi):
                window_optimize(D, X, XM, zin, child, (p - 1) % m, 3, members, offsets,
                                cluster_of, eps, work, layers, path)
    dirty = changed_clusters(child, parent, cluster_of, offsets.size - 1)
    out = focused_local_search(D, X, XM, zin, child, members, offsets, cluster_of, nbr, eps,
                               max_or_len, dirty, radius, repick, nearest)
    return out, sequence_cost(D, X, zin, out)
