"""Numba local search for the GTSP over a node sequence ``t`` (one node per cluster).

Neighbourhoods follow Gutin and Karapetyan (2010, "A memetic algorithm for the generalized
traveling salesman problem", section 4): 2-opt, cluster insertion with vertex re-selection,
Or-opt of segments of two and three clusters, and cluster optimization (CO): the optimal node
per cluster for a fixed cluster order by a shortest path through the layered graph (eq. 3).
Asymmetric costs are handled exactly through prefix sums of forward and backward edge costs.

Every kernel takes the cost as ``(D, X, zin)``: ``D`` an n x n matrix, or None with ``X`` the
node coordinates (Euclidean cost computed on the fly, nodes past ``X`` are zero-cost dummies and
edges into node ``zin`` are free: an open tour). None rather than an empty matrix lets numba
compile each kind without the other's branches. Kernels that allocate nothing are compiled
without numba's reference counting (``_nrt=False``; allocating there fails to compile):
otherwise each call increfs and decrefs its array arguments, atomics that were a quarter of a
1 s viewpoint run (local search on 150 x 100 ruin children: 0.53 -> 0.41 ms). Kernels that
scan whole clusters also take ``XM``, the coordinates in ``members`` order with one row per
dimension, so the costs from one node to every node of a cluster are computed by contiguous
(SIMD) loops. Those
scans run in the precision of ``XM`` and of the work buffers (float32 for coordinates: twice
the SIMD lanes); every move they find is costed again exactly from ``X`` before it is taken.
"""

from __future__ import annotations

import numpy as np
from numba import njit, uint64

__all__ = [
    "FAST_MATH",
    "best_path",
    "bounded_insertion",
    "cluster_distances",
    "cluster_optimize",
    "edge_cost",
    "insertion_pass",
    "local_search",
    "nearest_member",
    "or_opt_pass",
    "repick_bound",
    "sequence_cost",
    "two_opt_pass",
    "two_opt_repick_delta",
    "window_optimize",
]

#: LLVM fast-math flags of every kernel: no NaN reaches them (the instance rejects NaN and a
#: search makes infinite costs finite), so comparisons and min reductions vectorize, and no
#: sum is reassociated (the same tours as strict arithmetic on 150 x 100 viewpoint runs of
#: fixed budget, a ruin child there 4-8% cheaper; docs/gtsp_solver.md, "Model").
FAST_MATH = {"nnan", "nsz"}


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False, inline="always")
def edge_cost(D, X, zin, i, j):  # type: ignore[no-untyped-def]
    """Cost of the edge from node i to node j; on coordinates, dummy ends and the free edge
    into ``zin`` are masked arithmetically rather than branched on."""
    if D is not None:
        return D[i, j]
    n = X.shape[0]
    ii = i - (i >= n) * (i - n + 1)
    jj = j - (j >= n) * (j - n + 1)
    s = 0.0
    for k in range(X.shape[1]):
        d = X[ii, k] - X[jj, k]
        s += d * d
    return np.sqrt(s) * (j != zin) * (i < n) * (j < n)


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False, inline="always")
def _euclid_to_cluster(X, XM, u, lo, size, out):  # type: ignore[no-untyped-def]
    """out[k] = distance from node u to member lo + k (coordinates of the members in XM)."""
    for k in range(size):
        out[k] = 0.0
    for d in range(XM.shape[0]):
        xu = XM.dtype.type(X[u, d])
        xs = XM[d, lo:lo + size]
        for k in range(size):
            e = xu - xs[k]
            out[k] += e * e
    for k in range(size):
        out[k] = np.sqrt(out[k])


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False, inline="always")
def costs_from(D, X, XM, zin, u, members, lo, hi, out):  # type: ignore[no-untyped-def]
    """out[k] = cost of the edge from node u to node members[lo + k], for lo + k < hi."""
    size = hi - lo
    if size == 1:
        out[0] = edge_cost(D, X, zin, u, members[lo])
    elif D is not None:
        for k in range(size):
            out[k] = D[u, members[lo + k]]
    elif u >= X.shape[0]:
        for k in range(size):
            out[k] = 0.0
    else:
        _euclid_to_cluster(X, XM, u, lo, size, out)


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False, inline="always")
def costs_to(D, X, XM, zin, u, members, lo, hi, out):  # type: ignore[no-untyped-def]
    """out[k] = cost of the edge from node members[lo + k] to node u, for lo + k < hi."""
    size = hi - lo
    if size == 1:
        out[0] = edge_cost(D, X, zin, members[lo], u)
    elif D is not None:
        for k in range(size):
            out[k] = D[members[lo + k], u]
    elif u >= X.shape[0] or u == zin:
        for k in range(size):
            out[k] = 0.0
    else:
        _euclid_to_cluster(X, XM, u, lo, size, out)


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def sequence_cost(D, X, zin, t):  # type: ignore[no-untyped-def]
    """Length of the closed tour through ``t``."""
    m = t.size
    total = 0.0
    for k in range(m):
        total += edge_cost(D, X, zin, t[k], t[(k + 1) % m])
    return total


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _prefix(D, X, zin, t, fwd, bwd):  # type: ignore[no-untyped-def]
    """fwd[k] = cost of t[0] -> ... -> t[k], fwd[m] that of the closed tour (fwd holds m + 1);
    bwd[k] = cost of the reverse walk t[k] -> ... -> t[0]."""
    m = t.size
    fwd[0] = 0.0
    bwd[0] = 0.0
    for k in range(1, m):
        fwd[k] = fwd[k - 1] + edge_cost(D, X, zin, t[k - 1], t[k])
        bwd[k] = bwd[k - 1] + edge_cost(D, X, zin, t[k], t[k - 1])
    fwd[m] = fwd[m - 1] + edge_cost(D, X, zin, t[m - 1], t[0])


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def cluster_distances(D, X, zin, members, offsets):  # type: ignore[no-untyped-def]
    """m x m cheapest edge either way between every two clusters (inf on the diagonal)."""
    m = offsets.size - 1
    dist = np.full((m, m), np.inf)
    for a in range(m):
        for b in range(a + 1, m):
            best = np.inf
            for ui in range(offsets[a], offsets[a + 1]):
                u = members[ui]
                for vi in range(offsets[b], offsets[b + 1]):
                    v = members[vi]
                    if D is not None:
                        d = min(D[u, v], D[v, u])
                    elif u >= X.shape[0] or v >= X.shape[0]:
                        d = 0.0
                    else:
                        d = 0.0
                        for k in range(X.shape[1]):
                            e = X[u, k] - X[v, k]
                            d += e * e
                    if d < best:
                        best = d
            if D is None:
                best = np.sqrt(best)
            dist[a, b] = best
            dist[b, a] = best
    return dist


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _positions(t, cluster_of, pos):  # type: ignore[no-untyped-def]
    for k in range(t.size):
        pos[cluster_of[t[k]]] = k


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _reverse(t, lo, hi):  # type: ignore[no-untyped-def]
    """Reverse t[lo..hi] in place."""
    while lo < hi:
        tmp = t[lo]
        t[lo] = t[hi]
        t[hi] = tmp
        lo += 1
        hi -= 1


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _two_opt_delta(D, X, zin, t, fwd, bwd, i, j):  # type: ignore[no-untyped-def]
    """Gain of reversing t[i+1..j] (0 <= i, i + 2 <= j < m)."""
    m = t.size
    return (edge_cost(D, X, zin, t[i], t[j]) + edge_cost(D, X, zin, t[i + 1], t[(j + 1) % m])
            + (bwd[j] - bwd[i + 1]) - (fwd[j + 1] - fwd[i]))


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def repick_bound(D, X, zin, t, fwd, bwd, i, j):  # type: ignore[no-untyped-def]
    """A lower bound on :func:`two_opt_repick_delta` for metric costs, from the tour alone: a
    detour a -> u -> b0 is at least the edge a -> b0 (callers skip the node scans when it is
    not negative)."""
    m = t.size
    return (edge_cost(D, X, zin, t[i], t[j - 1]) + edge_cost(D, X, zin, t[i + 2], t[(j + 1) % m])
            + bwd[j - 1] - bwd[i + 2] - (fwd[j + 1] - fwd[i]))


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def two_opt_repick_delta(D, X, XM, zin, t, fwd, bwd, i, j, members, offsets, cluster_of, work,  # type: ignore[no-untyped-def]
                         edges):
    """Gain of reversing t[i+1..j] (0 <= i, i + 3 <= j < m) with a new node for each end of
    the reversed segment, the cheapest between its new tour neighbours (O(s) for clusters of s
    nodes): ``(delta, u, v)``, u to go at i + 1 (cluster of t[j]), v at j (cluster of t[i+1]),
    or ``(bound, -1, -1)`` with a lower bound >= 0 when no choice gains (triangle inequality,
    so for metric costs). ``work`` is 2 x (largest cluster), ``edges`` 2 x 1."""
    m = t.size
    a = t[i]
    a2 = t[i + 1]
    a3 = t[i + 2]
    b0 = t[j - 1]
    b = t[j]
    b2 = t[(j + 1) % m]
    old = fwd[j + 1] - fwd[i]
    bound = repick_bound(D, X, zin, t, fwd, bwd, i, j)
    if bound >= 0.0:
        # no node choice can gain: each detour a -> u -> b0 is at least the edge a -> b0
        return bound, -1, -1
    cb = cluster_of[b]
    edges[0, 0] = a
    edges[1, 0] = b0
    du, _, u = cheapest_insertion(D, X, XM, zin, edges, 1, members, offsets[cb], offsets[cb + 1],
                                  work[0], work[1], np.inf)
    ca = cluster_of[a2]
    edges[0, 0] = a3
    edges[1, 0] = b2
    dv, _, v = cheapest_insertion(D, X, XM, zin, edges, 1, members, offsets[ca], offsets[ca + 1],
                                  work[0], work[1], np.inf)
    new = (du + edge_cost(D, X, zin, a, b0) + dv + edge_cost(D, X, zin, a3, b2)
           + bwd[j - 1] - bwd[i + 2])
    return new - old, u, v


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def two_opt_pass(D, X, zin, t, cluster_of, nbr, eps):  # type: ignore[no-untyped-def]
    """2-opt (segment reversal) over neighbour-list candidate edges, first improvement, until
    no move gains; returns whether any did."""
    m = t.size
    if m < 3:
        return False
    fwd = np.empty(m + 1)
    bwd = np.empty(m)
    pos = np.empty(cluster_of.max() + 2, dtype=np.int64)
    _prefix(D, X, zin, t, fwd, bwd)
    _positions(t, cluster_of, pos)
    improved = False
    moved = True
    while moved:
        moved = False
        for p in range(m):
            ca = cluster_of[t[p]]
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
                    if j - i < 2:
                        continue
                    if _two_opt_delta(D, X, zin, t, fwd, bwd, i, j) < -eps:
                        _reverse(t, i + 1, j)
                        _prefix(D, X, zin, t, fwd, bwd)
                        _positions(t, cluster_of, pos)
                        moved = True
                        improved = True
    return improved


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def cheapest_by_coords(D, X, XM, zin, a, b, members, lo, hi, fa, tb, best):  # type: ignore[no-untyped-def]
    """First node of members[lo:hi] whose detour a -> v -> b minus the Euclidean edge a -> b is
    below ``best`` (``D`` None): ``(detour, v)``, or ``(best, -1)``; ``fa`` and ``tb`` hold the
    cluster. The scan runs in the precision of ``XM``, with dummy ends and a free edge into
    ``zin`` masked rather than branched on; the detour returned is exact."""
    e = edge_cost(D, X, zin, a, b)
    size = hi - lo
    if size == 1:
        v = members[lo]
        detour = edge_cost(D, X, zin, a, v) + edge_cost(D, X, zin, v, b) - e
        if detour < best:
            return detour, v
        return best, -1
    n = X.shape[0]
    real = XM.dtype.type
    wa = real(a < n)
    wb = real((b < n) & (b != zin))
    ia = a - (a >= n) * (a - n + 1)
    ib = b - (b >= n) * (b - n + 1)
    if XM.shape[0] == 3:
        ax = real(X[ia, 0])
        ay = real(X[ia, 1])
        az = real(X[ia, 2])
        bx = real(X[ib, 0])
        by = real(X[ib, 1])
        bz = real(X[ib, 2])
        # unsigned indices: no negative-index check (which makes gathers) and no views
        base = uint64(lo)
        for k in range(uint64(size)):
            vx = XM[0, base + k]
            vy = XM[1, base + k]
            vz = XM[2, base + k]
            dx = ax - vx
            dy = ay - vy
            dz = az - vz
            ex = bx - vx
            ey = by - vy
            ez = bz - vz
            fa[k] = (wa * np.sqrt(dx * dx + dy * dy + dz * dz)
                     + wb * np.sqrt(ex * ex + ey * ey + ez * ez))
    else:
        for k in range(size):
            fa[k] = 0.0
            tb[k] = 0.0
        for q in range(XM.shape[0]):
            xa = real(X[ia, q])
            xb = real(X[ib, q])
            for k in range(size):
                da = xa - XM[q, lo + k]
                db = xb - XM[q, lo + k]
                fa[k] += da * da
                tb[k] += db * db
        for k in range(size):
            fa[k] = wa * np.sqrt(fa[k]) + wb * np.sqrt(tb[k])
    below = fa.dtype.type(best + e)
    best_v = -1
    for k in range(size):
        if fa[k] < below:
            below = fa[k]
            best_v = members[lo + k]
    if best_v < 0:
        return best, -1
    exact = edge_cost(D, X, zin, a, best_v) + edge_cost(D, X, zin, best_v, b) - e
    if exact < best:
        return exact, best_v
    return best, -1


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def cheapest_insertion(D, X, XM, zin, edges, ne, members, lo, hi, fa, tb, best):  # type: ignore[no-untyped-def]
    """First (edge h, node v of members[lo:hi]) whose detour edges[0, h] -> v -> edges[1, h]
    minus that edge is below ``best``, edges in order: ``(detour, h, v)`` or ``(best, -1, -1)``.
    One call scans every candidate edge, so small clusters pay no call per edge."""
    best_h = -1
    best_v = -1
    for h in range(ne):
        a = edges[0, h]
        b = edges[1, h]
        if D is not None:
            e = D[a, b]
            for k in range(lo, hi):
                v = members[k]
                ins = D[a, v] + D[v, b] - e
                if ins < best:
                    best = ins
                    best_h = h
                    best_v = v
        else:
            best, v = cheapest_by_coords(D, X, XM, zin, a, b, members, lo, hi, fa, tb, best)
            if v >= 0:
                best_h = h
                best_v = v
    return best, best_h, best_v


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def nearest_member(X, XM, nearest, v, c, lo, hi, tmp):  # type: ignore[no-untyped-def]
    """Distance from real node v to the nearest node of cluster c (members[lo:hi]), from the
    cache ``nearest[v, c]`` (negative: not yet known; then scanned in the precision of ``XM``
    into ``tmp``, shrunk by 1e-5 so that it stays a lower bound of that scan, and stored)."""
    known = nearest[v, c]
    if known >= 0.0:
        return known
    real = XM.dtype.type
    size = hi - lo
    for k in range(size):
        tmp[k] = 0.0
    for q in range(XM.shape[0]):
        xv = real(X[v, q])
        for k in range(size):
            e = xv - XM[q, lo + k]
            tmp[k] += e * e
    closest = np.inf
    for k in range(size):
        closest = min(closest, tmp[k])
    known = np.sqrt(closest) * (1.0 - 1e-5)
    nearest[v, c] = known
    return known


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _detour_bound(X, XM, zin, nearest, a, b, c, lo, hi, tmp):  # type: ignore[no-untyped-def]
    """A lower bound on the walk a -> (a node of cluster c) -> b on coordinates: the distances
    from a and from b to their nearest nodes of c (:func:`nearest_member`), zero for dummy
    ends and for the free edge into ``zin``."""
    n = X.shape[0]
    bound = 0.0
    if a < n:
        bound += nearest_member(X, XM, nearest, a, c, lo, hi, tmp)
    if b < n and b != zin:
        bound += nearest_member(X, XM, nearest, b, c, lo, hi, tmp)
    return bound


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def bounded_insertion(D, X, XM, zin, edges, ne, members, offsets, c, nearest, work, best):  # type: ignore[no-untyped-def]
    """:func:`cheapest_insertion` of cluster c; on coordinates with a ``nearest`` cache (see
    :func:`nearest_member`; 0 x 0: none) an edge whose detour through the nearest nodes of c
    to its ends cannot beat ``best`` is not scanned (at a local optimum of 150 x 100
    viewpoints, 93% of the insertion edges). ``work`` is 3 x (largest cluster)."""
    lo = offsets[c]
    hi = offsets[c + 1]
    if D is not None or nearest.shape[0] == 0:
        return cheapest_insertion(D, X, XM, zin, edges, ne, members, lo, hi, work[0], work[1],
                                  best)
    best_h = -1
    best_v = -1
    for h in range(ne):
        a = edges[0, h]
        b = edges[1, h]
        if (_detour_bound(X, XM, zin, nearest, a, b, c, lo, hi, work[2])
                - edge_cost(D, X, zin, a, b) >= best):
            continue
        best, v = cheapest_by_coords(D, X, XM, zin, a, b, members, lo, hi, work[0], work[1],
                                     best)
        if v >= 0:
            best_h = h
            best_v = v
    return best, best_h, best_v


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def best_insertion_move(D, X, XM, zin, t, c, i, members, offsets, nbr, pos, eps, work, edges,  # type: ignore[no-untyped-def]
                        nearest):
    """Best gaining GK insertion of cluster c (at t[i]) with its best node: ``(j, v)`` to put
    node v after t[j], ``(-2, v)`` to re-pick v in place, or ``(-1, -1)``; ``work`` is
    3 x (largest cluster), ``edges`` 3 x (1 + 2 * neighbours), ``nearest`` as for
    :func:`bounded_insertion`."""
    m = t.size
    p = t[(i - 1) % m]
    x = t[i]
    q = t[(i + 1) % m]
    best = (edge_cost(D, X, zin, p, x) + edge_cost(D, X, zin, x, q)
            - edge_cost(D, X, zin, p, q) - eps)
    edges[0, 0] = p
    edges[1, 0] = q
    edges[2, 0] = -2
    ne = 1
    for r in range(nbr.shape[1]):
        jn = pos[nbr[c, r]]
        for shift in range(2):
            j = (jn - shift) % m
            if j == i or j == (i - 1) % m:
                continue
            edges[0, ne] = t[j]
            edges[1, ne] = t[(j + 1) % m]
            edges[2, ne] = j
            ne += 1
    _, h, v = bounded_insertion(D, X, XM, zin, edges, ne, members, offsets, c, nearest, work,
                                best)
    if h < 0:
        return -1, -1
    return edges[2, h], v


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def move_node(t, i, j, v, buf):  # type: ignore[no-untyped-def]
    """Remove t[i] and put node v after t[j], in place; ``buf`` holds m."""
    m = t.size
    w = 0
    for k in range(m):
        if k == i:
            continue
        buf[w] = t[k]
        w += 1
        if k == j:
            buf[w] = v
            w += 1
    for k in range(m):
        t[k] = buf[k]


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def insertion_pass(D, X, XM, zin, t, members, offsets, cluster_of, nbr, eps):  # type: ignore[no-untyped-def]
    """Move each cluster, with its best node, next to a neighbour cluster or re-pick its node
    in place (GK "insertion"); in place, returns whether any move gained."""
    m = t.size
    if m < 3:
        return False
    improved = False
    buf = np.empty(m, dtype=t.dtype)
    pos = np.empty(cluster_of.max() + 2, dtype=np.int64)
    work = np.empty((3, np.diff(offsets).max()), XM.dtype)
    edges = np.empty((3, 1 + 2 * nbr.shape[1]), dtype=np.int64)
    no_cache = np.empty((0, 0), XM.dtype)
    _positions(t, cluster_of, pos)
    for c in range(offsets.size - 1):
        i = pos[c]
        best_j, best_v = best_insertion_move(D, X, XM, zin, t, c, i, members, offsets, nbr, pos,
                                             eps, work, edges, no_cache)
        if best_j == -1:
            continue
        improved = True
        if best_j == -2:
            t[i] = best_v
            continue
        move_node(t, i, best_j, best_v, buf)
        _positions(t, cluster_of, pos)
    return improved


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def best_or_opt_move(D, X, zin, t, i, length, cluster_of, nbr, pos, eps):  # type: ignore[no-untyped-def]
    """Best gaining re-insertion of segment t[i..i+length-1] next to a neighbour cluster of
    either end, forward or reversed: ``(j, reversed)`` to go after t[j], or ``(-1, False)``."""
    m = t.size
    s0 = t[i]
    sl = t[(i + length - 1) % m]
    p = t[(i - 1) % m]
    q = t[(i + length) % m]
    fwd_int = 0.0
    rev_int = 0.0
    for k in range(length - 1):
        u = t[(i + k) % m]
        v = t[(i + k + 1) % m]
        fwd_int += edge_cost(D, X, zin, u, v)
        rev_int += edge_cost(D, X, zin, v, u)
    gain = edge_cost(D, X, zin, p, s0) + edge_cost(D, X, zin, sl, q) - edge_cost(D, X, zin, p, q)
    best = gain - eps
    best_j = -1
    best_rev = False
    for end in range(2):
        ce = cluster_of[s0] if end == 0 else cluster_of[sl]
        for r in range(nbr.shape[1]):
            jn = pos[nbr[ce, r]]
            for shift in range(2):
                j = (jn - shift) % m
                # the edge (t[j], t[j+1]) must lie outside the segment and its ends
                if (j - (i - 1)) % m <= length:
                    continue
                a = t[j]
                b = t[(j + 1) % m]
                e = edge_cost(D, X, zin, a, b)
                d_f = edge_cost(D, X, zin, a, s0) + edge_cost(D, X, zin, sl, b) - e
                if d_f < best:
                    best = d_f
                    best_j = j
                    best_rev = False
                d_r = edge_cost(D, X, zin, a, sl) + edge_cost(D, X, zin, s0, b) - e + rev_int - fwd_int
                if d_r < best:
                    best = d_r
                    best_j = j
                    best_rev = True
    return best_j, best_rev


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def move_segment(t, i, length, j, reverse, buf):  # type: ignore[no-untyped-def]
    """Move segment t[i..i+length-1] (reversed if asked) to follow t[j], in place; ``buf`` holds m."""
    m = t.size
    for k in range(m):
        buf[k] = t[(i + k) % m]
    at = (j - (i + length)) % m
    w = 0
    for k in range(m - length):
        t[w] = buf[length + k]
        w += 1
        if k == at:
            for s in range(length):
                t[w] = buf[length - 1 - s] if reverse else buf[s]
                w += 1


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def or_opt_pass(D, X, zin, t, cluster_of, nbr, eps, max_len):  # type: ignore[no-untyped-def]
    """Move segments of 2..max_len clusters next to a neighbour cluster of either end, forward
    or reversed; in place, returns whether any move gained."""
    m = t.size
    improved = False
    buf = np.empty(m, dtype=t.dtype)
    pos = np.empty(cluster_of.max() + 2, dtype=np.int64)
    for length in range(2, max_len + 1):
        if m - length < 3:
            break
        _positions(t, cluster_of, pos)
        for i in range(m):
            best_j, best_rev = best_or_opt_move(D, X, zin, t, i, length, cluster_of, nbr, pos, eps)
            if best_j < 0:
                continue
            improved = True
            move_segment(t, i, length, best_j, best_rev, buf)
            _positions(t, cluster_of, pos)
    return improved


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _relax_euclid(XM, plo, phi, lo, hi, prev, cur):  # type: ignore[no-untyped-def]
    """One layer of :func:`best_path` between two clusters of real nodes with Euclidean cost:
    cur[v] = min over u of prev[u] + |u v|, by one elementwise-min loop over v per u (SIMD in
    the precision of ``XM``; the argmin is recovered on the way back), skipping the u that
    :func:`best_path` pruned (prev[u] infinite). ``np.minimum``, not
    ``min``: LLVM turns a ``min`` and store into a masked store, which AMD Zen 3 runs at a
    third of the speed of the blend ``np.minimum`` becomes (0.91 and 0.30 ns per node pair)."""
    size = hi - lo
    for vi in range(size):
        cur[vi] = np.inf
    xs = XM[0, lo:hi]
    ys = XM[1, lo:hi]
    if XM.shape[0] == 3:
        zs = XM[2, lo:hi]
        for ui in range(phi - plo):
            pu = prev[ui]
            if pu == np.inf:
                continue
            ux = XM[0, plo + ui]
            uy = XM[1, plo + ui]
            uz = XM[2, plo + ui]
            for vi in range(size):
                dx = ux - xs[vi]
                dy = uy - ys[vi]
                dz = uz - zs[vi]
                cur[vi] = np.minimum(cur[vi], pu + np.sqrt(dx * dx + dy * dy + dz * dz))
    else:
        for ui in range(phi - plo):
            pu = prev[ui]
            if pu == np.inf:
                continue
            ux = XM[0, plo + ui]
            uy = XM[1, plo + ui]
            for vi in range(size):
                dx = ux - xs[vi]
                dy = uy - ys[vi]
                cur[vi] = np.minimum(cur[vi], pu + np.sqrt(dx * dx + dy * dy))


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _argmin_plus(a, b, size):  # type: ignore[no-untyped-def]
    """First k < size minimising a[k] + b[k], and that sum."""
    best = np.inf
    idx = 0
    for k in range(size):
        val = a[k] + b[k]
        if val < best:
            best = val
            idx = k
    return idx, best


#: Relative slack of the bounds :func:`best_path` prunes by, above the float32 rounding of
#: its layers (about 1e-5 relative over a whole tour of 150 clusters), so that every walk
#: cheaper than the bound survives.
_BOUND_SLACK = 1e-4


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _prunable(X, zin, t, a, w, members, offsets, cluster_of):  # type: ignore[no-untyped-def]
    """Whether every walk through the clusters of t[a..a+w-1] costs at least the Euclidean
    distance between its ends: coordinates, and no dummy node or free edge into ``zin`` inside
    (both single-node clusters), whose zero-cost edges would break the triangle inequality."""
    m = t.size
    n = X.shape[0]
    for k in range(w):
        c = cluster_of[t[(a + k) % m]]
        lo = offsets[c]
        if offsets[c + 1] - lo == 1 and (members[lo] >= n or members[lo] == zin):
            return False
    return True


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def best_path(D, X, XM, zin, t, a, w, left, right, members, offsets, cluster_of, work, layers,  # type: ignore[no-untyped-def]
              out, bound):
    """Cheapest walk left -> a node of the cluster of each of t[a..a+w-1] (cyclic, that order)
    -> right: a shortest path through the layered graph (GK eq. 3), O(w s^2) for clusters of s
    nodes. layers[k] holds the cheapest walk from left to each node of the k-th cluster; the
    path is read back from them. Writes the nodes to out[:w] and returns the cost, in the
    precision of ``layers`` (w x (largest cluster)); ``work`` is 1 x (largest cluster).

    Only walks cheaper than ``bound`` are sought (np.inf: all): on coordinates a node u whose
    cheapest walk from left plus its straight line to right reaches ``bound`` cannot lie on one
    (the rest of the walk is at least that line), so it is not relaxed further (on 150 x 100
    viewpoints, at windows of 7 clusters of a good tour, 13% of the node pairs remain). When no
    walk is cheaper than ``bound`` the result is some walk at least as dear."""
    m = t.size
    dist = work[0]
    prune = bound < np.inf and D is None and _prunable(X, zin, t, a, w, members, offsets,
                                                       cluster_of)
    c = cluster_of[t[a % m]]
    lo = offsets[c]
    hi = offsets[c + 1]
    costs_from(D, X, XM, zin, left, members, lo, hi, layers[0])
    for k in range(1, w):
        plo = lo
        phi = hi
        c = cluster_of[t[(a + k) % m]]
        lo = offsets[c]
        hi = offsets[c + 1]
        size = hi - lo
        prev = layers[k - 1]
        cur = layers[k]
        if prune:
            costs_to(D, X, XM, zin, right, members, plo, phi, dist)
            for ui in range(phi - plo):
                if prev[ui] + dist[ui] >= bound:
                    prev[ui] = np.inf
        if D is None and size > 1 and phi - plo > 1:
            _relax_euclid(XM, plo, phi, lo, hi, prev, cur)
            continue
        for vi in range(size):
            cur[vi] = np.inf
        for ui in range(phi - plo):
            costs_from(D, X, XM, zin, members[plo + ui], members, lo, hi, dist)
            pu = prev[ui]
            for vi in range(size):
                cur[vi] = np.minimum(cur[vi], pu + dist[vi])
    costs_to(D, X, XM, zin, right, members, lo, hi, dist)
    idx, total = _argmin_plus(layers[w - 1], dist, hi - lo)
    for k in range(w - 1, 0, -1):
        v = members[lo + idx]
        out[k] = v
        c = cluster_of[t[(a + k - 1) % m]]
        lo = offsets[c]
        hi = offsets[c + 1]
        costs_to(D, X, XM, zin, v, members, lo, hi, dist)
        idx, _ = _argmin_plus(layers[k - 1], dist, hi - lo)
    out[0] = members[lo + idx]
    return total


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def cluster_optimize(D, X, XM, zin, t, members, offsets, cluster_of):  # type: ignore[no-untyped-def]
    """Best node of every cluster for the cluster order of ``t`` (GK eq. 3); returns the new
    tour, begun at the smallest cluster.

    Shortest cycle through the layered graph, started once from every node of the smallest
    cluster: O(|C_min| * sum |C_k| |C_k+1|).
    """
    m = t.size
    pos0 = 0
    smallest = 1 << 62
    maxsize = 0
    for p in range(m):
        c = cluster_of[t[p]]
        size = offsets[c + 1] - offsets[c]
        if size < smallest:
            smallest = size
            pos0 = p
        if size > maxsize:
            maxsize = size
    out = t.copy()
    best_total = np.inf
    # no cycle is sought above the tour's own cost (nor, later, the best so far)
    bound = sequence_cost(D, X, zin, t) * (1.0 + _BOUND_SLACK)
    c0 = cluster_of[t[pos0]]
    work = np.empty((1, maxsize), XM.dtype)
    layers = np.empty((max(m - 1, 1), maxsize), XM.dtype)
    path = np.empty(max(m - 1, 1), dtype=np.int64)
    for si in range(offsets[c0], offsets[c0 + 1]):
        s = members[si]
        if m == 1:
            total = edge_cost(D, X, zin, s, s)
        else:
            total = best_path(D, X, XM, zin, t, pos0 + 1, m - 1, s, s, members, offsets,
                              cluster_of, work, layers, path,
                              min(bound, best_total * (1.0 + _BOUND_SLACK)))
        if total < best_total:
            best_total = total
            out[0] = s
            out[1:] = path[:m - 1]
    return out


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def window_optimize(D, X, XM, zin, t, a, w, members, offsets, cluster_of, eps, work, layers,  # type: ignore[no-untyped-def]
                    path):
    """Re-pick the nodes of t[a..a+w-1] (cyclic, w <= m - 1) for the cheapest walk between
    their fixed tour neighbours (CO restricted to a window); in place, returns whether it
    gained. Buffers as for :func:`best_path`."""
    m = t.size
    left = t[(a - 1) % m]
    right = t[(a + w) % m]
    before = 0.0
    u = left
    for k in range(w):
        v = t[(a + k) % m]
        before += edge_cost(D, X, zin, u, v)
        u = v
    before += edge_cost(D, X, zin, u, right)
    best_path(D, X, XM, zin, t, a, w, left, right, members, offsets, cluster_of, work, layers,
              path, before * (1.0 + _BOUND_SLACK))
    after = 0.0
    u = left
    for k in range(w):
        after += edge_cost(D, X, zin, u, path[k])
        u = path[k]
    after += edge_cost(D, X, zin, u, right)
    if after >= before - eps:
        return False
    for k in range(w):
        t[(a + k) % m] = path[k]
    return True


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def local_search(D, X, XM, zin, t, members, offsets, cluster_of, nbr, eps, max_or_len):  # type: ignore[no-untyped-def]
    """Apply the neighbourhoods until none improves, CO last; returns the local optimum."""
    t = t.copy()
    while True:
        improved = two_opt_pass(D, X, zin, t, cluster_of, nbr, eps)
        if insertion_pass(D, X, XM, zin, t, members, offsets, cluster_of, nbr, eps):
            improved = True
        if max_or_len >= 2 and or_opt_pass(D, X, zin, t, cluster_of, nbr, eps, max_or_len):
            improved = True
        if improved:
            continue
        before = sequence_cost(D, X, zin, t)
        opt = cluster_optimize(D, X, XM, zin, t, members, offsets, cluster_of)
        if sequence_cost(D, X, zin, opt) < before - eps:
            t = opt
            continue
        return t


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def ruin_recreate(D, X, XM, zin, t, members, offsets, cluster_of, order, removed, near,  # type: ignore[no-untyped-def]
                  nearest):
    """Remove the clusters ``removed`` (at most m - 2) from the tour, then reinsert them one by
    one in that order at the cheapest edge with their cheapest node; returns the new tour.

    With ``near`` > 0 only the edges beside the ``near`` nearest clusters still in the tour are
    tried (``order[c]``: clusters by distance from c, c first; O(near s) per insertion instead
    of O(m s) for clusters of s nodes), nearest first so that the bound of
    :func:`bounded_insertion` (cache ``nearest``) skips most of the others.
    """
    m = t.size
    k = removed.size
    gone = np.zeros(offsets.size - 1, dtype=np.bool_)
    for r in range(k):
        gone[removed[r]] = True
    cur = np.empty(m, dtype=t.dtype)
    where = np.full(offsets.size - 1, -1, dtype=np.int64)
    n = 0
    for s in range(m):
        if not gone[cluster_of[t[s]]]:
            cur[n] = t[s]
            where[cluster_of[t[s]]] = n
            n += 1
    work = np.empty((3, np.diff(offsets).max()), XM.dtype)
    edges = np.empty((2, max(m, 2 * near)), dtype=np.int64)
    for r in range(k):
        c = removed[r]
        nc = 0
        if near <= 0:
            for j in range(n):
                edges[0, j] = j
            nc = n
        else:
            for q in range(1, order.shape[1]):
                jn = where[order[c, q]]
                if jn < 0:
                    continue
                edges[0, nc] = (jn - 1) % n
                edges[0, nc + 1] = jn
                nc += 2
                if nc == 2 * near:
                    break
        for h in range(nc):
            j = edges[0, h]
            edges[0, h] = cur[j]
            edges[1, h] = cur[(j + 1) % n]
        _, h, best_v = bounded_insertion(D, X, XM, zin, edges, nc, members, offsets, c, nearest,
                                         work, np.inf)
        if h < 0:
            best_j = 0
            best_v = members[offsets[c]]
        else:
            best_j = where[cluster_of[edges[0, h]]]
        for s in range(n, best_j + 1, -1):
            cur[s] = cur[s - 1]
            where[cluster_of[cur[s]]] = s
        cur[best_j + 1] = best_v
        where[c] = best_j + 1
        n += 1
    return cur
