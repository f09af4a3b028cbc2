"""Numba local search for the GTSP over a node sequence ``t`` (one node per cluster).

Neighbourhoods follow Gutin and Karapetyan (2010, "A memetic algorithm for the generalized
traveling salesman problem", section 4): 2-opt, cluster insertion with vertex re-selection,
Or-opt of segments of two and three clusters, and cluster optimization (CO): the optimal node
per cluster for a fixed cluster order by a shortest path through the layered graph (eq. 3).
Asymmetric costs are handled exactly through prefix sums of forward and backward edge costs.

Every kernel takes the cost as ``(D, X, zin)``: ``D`` an n x n matrix, or empty with ``X`` the
node coordinates (Euclidean cost computed on the fly, nodes past ``X`` are zero-cost dummies and
edges into node ``zin`` are free: an open tour).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "cluster_distances",
    "cluster_optimize",
    "edge_cost",
    "insertion_pass",
    "local_search",
    "or_opt_pass",
    "sequence_cost",
    "two_opt_pass",
]


@njit(cache=True, inline="always")
def edge_cost(D, X, zin, i, j):  # type: ignore[no-untyped-def]
    """Cost of the edge from node i to node j."""
    if D.shape[0] > 0:
        return D[i, j]
    if j == zin:
        return 0.0
    n = X.shape[0]
    if i >= n or j >= n:
        return 0.0
    s = 0.0
    for k in range(X.shape[1]):
        d = X[i, k] - X[j, k]
        s += d * d
    return np.sqrt(s)


@njit(cache=True)
def sequence_cost(D, X, zin, t):  # type: ignore[no-untyped-def]
    """Length of the closed tour through ``t``."""
    m = t.size
    total = 0.0
    for k in range(m):
        total += edge_cost(D, X, zin, t[k], t[(k + 1) % m])
    return total


@njit(cache=True)
def _prefix(D, X, zin, t, fwd, bwd):  # type: ignore[no-untyped-def]
    """fwd[k] = cost of t[0] -> ... -> t[k]; bwd[k] = cost of the reverse walk t[k] -> ... -> t[0]."""
    fwd[0] = 0.0
    bwd[0] = 0.0
    for k in range(1, t.size):
        fwd[k] = fwd[k - 1] + edge_cost(D, X, zin, t[k - 1], t[k])
        bwd[k] = bwd[k - 1] + edge_cost(D, X, zin, t[k], t[k - 1])


@njit(cache=True)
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
                    if D.shape[0] > 0:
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
            if D.shape[0] == 0:
                best = np.sqrt(best)
            dist[a, b] = best
            dist[b, a] = best
    return dist


@njit(cache=True)
def _positions(t, cluster_of, pos):  # type: ignore[no-untyped-def]
    for k in range(t.size):
        pos[cluster_of[t[k]]] = k


@njit(cache=True)
def _two_opt_delta(D, X, zin, t, fwd, bwd, i, j):  # type: ignore[no-untyped-def]
    """Gain of reversing t[i+1..j] (0 <= i, i + 2 <= j < m)."""
    m = t.size
    a = t[i]
    a2 = t[i + 1]
    b = t[j]
    b2 = t[(j + 1) % m]
    return (edge_cost(D, X, zin, a, b) + edge_cost(D, X, zin, a2, b2)
            - edge_cost(D, X, zin, a, a2) - edge_cost(D, X, zin, b, b2)
            + (bwd[j] - bwd[i + 1]) - (fwd[j] - fwd[i + 1]))


@njit(cache=True)
def two_opt_pass(D, X, zin, t, cluster_of, nbr, eps):  # type: ignore[no-untyped-def]
    """2-opt (segment reversal) over neighbour-list candidate edges, first improvement, until
    no move gains; returns whether any did."""
    m = t.size
    if m < 3:
        return False
    fwd = np.empty(m)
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
                        lo = i + 1
                        hi = j
                        while lo < hi:
                            tmp = t[lo]
                            t[lo] = t[hi]
                            t[hi] = tmp
                            lo += 1
                            hi -= 1
                        _prefix(D, X, zin, t, fwd, bwd)
                        _positions(t, cluster_of, pos)
                        moved = True
                        improved = True
    return improved


@njit(cache=True)
def best_insertion_move(D, X, zin, t, c, i, members, offsets, nbr, pos, eps):  # type: ignore[no-untyped-def]
    """Best gaining GK insertion of cluster c (at t[i]) with its best node: ``(j, v)`` to put
    node v after t[j], ``(-2, v)`` to re-pick v in place, or ``(-1, -1)``."""
    m = t.size
    p = t[(i - 1) % m]
    x = t[i]
    q = t[(i + 1) % m]
    base = edge_cost(D, X, zin, p, q)
    gain = edge_cost(D, X, zin, p, x) + edge_cost(D, X, zin, x, q) - base
    best = gain - eps
    best_j = -1
    best_v = -1
    for k in range(offsets[c], offsets[c + 1]):
        v = members[k]
        ins = edge_cost(D, X, zin, p, v) + edge_cost(D, X, zin, v, q) - base
        if ins < best:
            best = ins
            best_j = -2
            best_v = v
    for r in range(nbr.shape[1]):
        jn = pos[nbr[c, r]]
        for shift in range(2):
            j = (jn - shift) % m
            if j == i or j == (i - 1) % m:
                continue
            a = t[j]
            b = t[(j + 1) % m]
            e = edge_cost(D, X, zin, a, b)
            for k in range(offsets[c], offsets[c + 1]):
                v = members[k]
                ins = edge_cost(D, X, zin, a, v) + edge_cost(D, X, zin, v, b) - e
                if ins < best:
                    best = ins
                    best_j = j
                    best_v = v
    return best_j, best_v


@njit(cache=True)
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
    t[:] = buf


@njit(cache=True)
def insertion_pass(D, X, zin, t, members, offsets, cluster_of, nbr, eps):  # type: ignore[no-untyped-def]
    """Move each cluster, with its best node, next to a neighbour cluster or re-pick its node
    in place (GK "insertion"); in place, returns whether any move gained."""
    m = t.size
    if m < 3:
        return False
    improved = False
    buf = np.empty(m, dtype=t.dtype)
    pos = np.empty(cluster_of.max() + 2, dtype=np.int64)
    _positions(t, cluster_of, pos)
    for c in range(offsets.size - 1):
        i = pos[c]
        best_j, best_v = best_insertion_move(D, X, zin, t, c, i, members, offsets, nbr, pos, eps)
        if best_j == -1:
            continue
        improved = True
        if best_j == -2:
            t[i] = best_v
            continue
        move_node(t, i, best_j, best_v, buf)
        _positions(t, cluster_of, pos)
    return improved


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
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


@njit(cache=True)
def cluster_optimize(D, X, zin, t, members, offsets, cluster_of):  # type: ignore[no-untyped-def]
    """Best node of every cluster for the cluster order of ``t`` (GK eq. 3); returns new tour.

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
    order = np.empty(m, dtype=np.int64)
    for k in range(m):
        order[k] = cluster_of[t[(pos0 + k) % m]]
    prev = np.empty(maxsize)
    cur = np.empty(maxsize)
    parent = np.empty((m, maxsize), dtype=np.int64)
    out = t.copy()
    best_total = np.inf
    c0 = order[0]
    for si in range(offsets[c0], offsets[c0 + 1]):
        s = members[si]
        prev[0] = 0.0
        prev_c = -1
        for k in range(1, m):
            ck = order[k]
            for vi in range(offsets[ck + 1] - offsets[ck]):
                v = members[offsets[ck] + vi]
                bestv = np.inf
                bu = 0
                if k == 1:
                    bestv = edge_cost(D, X, zin, s, v)
                else:
                    for ui in range(offsets[prev_c + 1] - offsets[prev_c]):
                        u = members[offsets[prev_c] + ui]
                        val = prev[ui] + edge_cost(D, X, zin, u, v)
                        if val < bestv:
                            bestv = val
                            bu = ui
                cur[vi] = bestv
                parent[k, vi] = bu
            prev_c = ck
            for vi in range(offsets[ck + 1] - offsets[ck]):
                prev[vi] = cur[vi]
        total = np.inf
        bl = 0
        if m == 1:
            total = edge_cost(D, X, zin, s, s)
        else:
            for vi in range(offsets[prev_c + 1] - offsets[prev_c]):
                v = members[offsets[prev_c] + vi]
                val = prev[vi] + edge_cost(D, X, zin, v, s)
                if val < total:
                    total = val
                    bl = vi
        if total < best_total:
            best_total = total
            out[0] = s
            idx = bl
            for k in range(m - 1, 0, -1):
                ck = order[k]
                out[k] = members[offsets[ck] + idx]
                idx = parent[k, idx]
    return out


@njit(cache=True)
def local_search(D, X, zin, t, members, offsets, cluster_of, nbr, eps, max_or_len):  # type: ignore[no-untyped-def]
    """Apply the neighbourhoods until none improves, CO last; returns the local optimum."""
    t = t.copy()
    while True:
        improved = two_opt_pass(D, X, zin, t, cluster_of, nbr, eps)
        if insertion_pass(D, X, zin, t, members, offsets, cluster_of, nbr, eps):
            improved = True
        if max_or_len >= 2 and or_opt_pass(D, X, zin, t, cluster_of, nbr, eps, max_or_len):
            improved = True
        if improved:
            continue
        before = sequence_cost(D, X, zin, t)
        opt = cluster_optimize(D, X, zin, t, members, offsets, cluster_of)
        if sequence_cost(D, X, zin, opt) < before - eps:
            t = opt
            continue
        return t


@njit(cache=True)
def ruin_recreate(D, X, zin, t, members, offsets, cluster_of, order, seed_cluster, k, picks):  # type: ignore[no-untyped-def]
    """Remove ``seed_cluster`` and its k - 1 nearest clusters (``order[c]``: clusters by distance
    from c, c first; k <= m - 2), then reinsert them
    one by one (in the order of ``picks``, a permutation of 0..k-1) at the cheapest edge with
    their cheapest node; returns the new tour."""
    m = t.size
    removed = np.empty(k, dtype=np.int64)
    removed[0] = seed_cluster
    for r in range(1, k):
        removed[r] = order[seed_cluster, r]
    gone = np.zeros(offsets.size - 1, dtype=np.bool_)
    for r in range(k):
        gone[removed[r]] = True
    cur = np.empty(m, dtype=t.dtype)
    n = 0
    for s in range(m):
        if not gone[cluster_of[t[s]]]:
            cur[n] = t[s]
            n += 1
    for r in range(k):
        c = removed[picks[r]]
        best = np.inf
        best_j = 0
        best_v = members[offsets[c]]
        for j in range(n):
            a = cur[j]
            b = cur[(j + 1) % n]
            e = edge_cost(D, X, zin, a, b)
            for kk in range(offsets[c], offsets[c + 1]):
                v = members[kk]
                ins = edge_cost(D, X, zin, a, v) + edge_cost(D, X, zin, v, b) - e
                if ins < best:
                    best = ins
                    best_j = j
                    best_v = v
        for s in range(n, best_j + 1, -1):
            cur[s] = cur[s - 1]
        cur[best_j + 1] = best_v
        n += 1
    return cur
