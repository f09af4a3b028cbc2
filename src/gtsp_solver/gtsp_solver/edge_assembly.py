"""Edge assembly crossover (EAX, Nagata and Kobayashi 2013) on the cluster order of GTSP tours.

The union of two parents' cluster edges, less the edges they share, splits into AB-cycles
(edges of A and of B in turn). A child is A with the A-edges of one AB-cycle replaced by its
B-edges ("EAX-single"); the subtours this leaves are joined by the cheapest 2-exchange
between the smallest one and a tour near it. Recombining two locally optimal tours
this way keeps what they share and trades one of their differences at a time, which can
move a tour between the distant funnels of near-equal optima that local moves and fragment
crossovers do not leave. An edge is weighed by the cheapest pair of the parents' nodes of its
clusters (asymmetric costs by their mean both ways); the child takes B's node in the
clusters of the cycle and A's elsewhere, and the local search then re-picks the nodes and
costs the child exactly.
"""

from __future__ import annotations

import numpy as np
from numba import njit

from gtsp_solver.focused_search import changed_clusters, focused_local_search
from gtsp_solver.local_search import FAST_MATH, edge_cost, sequence_cost

__all__ = ["ab_cycles", "assembled_child", "assembled_local_search"]


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def _neighbours(t, cluster_of, n_clusters):  # type: ignore[no-untyped-def]
    """Each cluster's predecessor and successor in ``t`` (n_clusters x 2) and its node."""
    m = t.size
    nb = np.empty((n_clusters, 2), dtype=np.int64)
    node = np.empty(n_clusters, dtype=np.int64)
    for k in range(m):
        c = cluster_of[t[k]]
        nb[c, 0] = cluster_of[t[(k - 1) % m]]
        nb[c, 1] = cluster_of[t[(k + 1) % m]]
        node[c] = t[k]
    return nb, node


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _has(nb, a, b):  # type: ignore[no-untyped-def]
    return nb[a, 0] == b or nb[a, 1] == b


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _drop(rem, count, a, b):  # type: ignore[no-untyped-def]
    """Remove the edge {a, b} from the remaining-edge lists."""
    for x, y in ((a, b), (b, a)):
        for s in range(2):
            if rem[x, s] == y:
                rem[x, s] = -1
                count[x] -= 1
                break


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _pick(rem, x, u):  # type: ignore[no-untyped-def]
    """One of x's remaining edges' other ends, by the uniform draw ``u``."""
    first = rem[x, 0]
    second = rem[x, 1]
    if first >= 0 and second >= 0:
        return first if u < 0.5 else second
    return first if first >= 0 else second


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def ab_cycles(a_tour, b_tour, cluster_of, n_clusters, draws):  # type: ignore[no-untyped-def]
    """The AB-cycles of two tours over the same clusters (nodes in ``a_tour``/``b_tour``), by
    a random walk that takes edges of A and of B in turn and cuts off a cycle whenever it
    returns by a B-edge to a cluster it left by an A-edge; ``draws`` are uniform numbers in
    [0, 1) for its choices (4 per cluster suffice). Returns the clusters of all cycles end to
    end and each cycle's start (one more entry than cycles): cycle k's i-th edge, from its
    i-th cluster to the next (cyclically), is A's for even i and B's for odd i."""
    na, _ = _neighbours(a_tour, cluster_of, n_clusters)
    nb, _ = _neighbours(b_tour, cluster_of, n_clusters)
    m = a_tour.size
    rem_a = np.full((n_clusters, 2), -1, dtype=np.int64)
    rem_b = np.full((n_clusters, 2), -1, dtype=np.int64)
    cnt_a = np.zeros(n_clusters, dtype=np.int64)
    cnt_b = np.zeros(n_clusters, dtype=np.int64)
    for k in range(m):
        c = cluster_of[a_tour[k]]
        for s in range(2):
            if not _has(nb, c, na[c, s]):
                rem_a[c, cnt_a[c]] = na[c, s]
                cnt_a[c] += 1
            if not _has(na, c, nb[c, s]):
                rem_b[c, cnt_b[c]] = nb[c, s]
                cnt_b[c] += 1
    verts = np.empty(2 * m, dtype=np.int64)
    starts = np.zeros(m + 1, dtype=np.int64)
    n_cycles = 0
    n_verts = 0
    path = np.empty(2 * m + 2, dtype=np.int64)
    before = np.empty(2 * m + 2, dtype=np.int64)
    last_even = np.full(n_clusters, -1, dtype=np.int64)
    d = 0
    while True:
        open_clusters = 0
        for k in range(m):
            open_clusters += cnt_a[cluster_of[a_tour[k]]] > 0
        if open_clusters == 0:
            break
        pick = int(draws[d % draws.size] * open_clusters)
        d += 1
        v = -1
        for k in range(m):
            c = cluster_of[a_tour[k]]
            if cnt_a[c] > 0:
                if pick == 0:
                    v = c
                    break
                pick -= 1
        path[0] = v
        before[0] = last_even[v]
        last_even[v] = 0
        length = 1
        while True:
            cur = path[length - 1]
            by_b = (length - 1) & 1
            rem = rem_b if by_b else rem_a
            cnt = cnt_b if by_b else cnt_a
            if cnt[cur] == 0:
                break
            w = _pick(rem, cur, draws[d % draws.size])
            d += 1
            _drop(rem, cnt, cur, w)
            i = length
            path[i] = w
            length += 1
            if not by_b:
                continue
            j = last_even[w]
            if j < 0:
                before[i] = last_even[w]
                last_even[w] = i
                continue
            for k in range(j, i):
                verts[n_verts] = path[k]
                n_verts += 1
            n_cycles += 1
            starts[n_cycles] = n_verts
            for k in range(i - 1, j, -1):
                if k % 2 == 0:
                    last_even[path[k]] = before[k]
            length = j + 1
            if length == 1 and cnt_a[path[0]] == 0:
                break
        for k in range(length - 1, -1, -1):
            if k % 2 == 0:
                last_even[path[k]] = before[k]
    return verts[:n_verts], starts[:n_cycles + 1]


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False, inline="always")
def _weight(D, X, zin, node_a, node_b, p, q):  # type: ignore[no-untyped-def]
    """Cost of joining clusters p and q: the cheaper of their parents' nodes, both ways."""
    best = np.inf
    for u in (node_a[p], node_b[p]):
        for v in (node_a[q], node_b[q]):
            w = 0.5 * (edge_cost(D, X, zin, u, v) + edge_cost(D, X, zin, v, u))
            if w < best:
                best = w
    return best


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def _label(nb, comp, size):  # type: ignore[no-untyped-def]
    """Label the cycles of the 2-regular graph ``nb``; returns how many there are."""
    n = nb.shape[0]
    comp[:] = -1
    count = 0
    for s in range(n):
        if comp[s] >= 0:
            continue
        size[count] = 0
        prev = -1
        cur = s
        while comp[cur] < 0:
            comp[cur] = count
            size[count] += 1
            nxt = nb[cur, 1] if nb[cur, 0] == prev else nb[cur, 0]
            prev = cur
            cur = nxt
        count += 1
    return count


@njit(cache=True, nogil=True, fastmath=FAST_MATH, _nrt=False)
def _replace(nb, a, old, new):  # type: ignore[no-untyped-def]
    if nb[a, 0] == old:
        nb[a, 0] = new
    else:
        nb[a, 1] = new


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def assembled_child(D, X, zin, a_tour, b_tour, cluster_of, near, cycle):  # type: ignore[no-untyped-def]
    """A with the A-edges of ``cycle`` (clusters as from :func:`ab_cycles`) exchanged for its
    B-edges, its subtours joined smallest first by the cheapest 2-exchange with a cluster
    among each member's ``near`` (any cluster when none of those lies outside it); returns
    the child's nodes from A's first cluster on."""
    n_clusters = near.shape[0]
    nb, node_a = _neighbours(a_tour, cluster_of, n_clusters)
    _, node_b = _neighbours(b_tour, cluster_of, n_clusters)
    length = cycle.size
    for k in range(0, length, 2):
        p = cycle[k]
        q = cycle[(k + 1) % length]
        _replace(nb, p, q, -1)
        _replace(nb, q, p, -1)
    for k in range(1, length, 2):
        p = cycle[k]
        q = cycle[(k + 1) % length]
        _replace(nb, p, -1, q)
        _replace(nb, q, -1, p)
    comp = np.empty(n_clusters, dtype=np.int64)
    size = np.zeros(n_clusters, dtype=np.int64)
    count = _label(nb, comp, size)
    while count > 1:
        small = 0
        for c in range(count):
            if size[c] < size[small]:
                small = c
        best = np.inf
        bu = bu2 = bv = bv2 = -1
        cross = False
        for scope in range(2):
            for u in range(n_clusters):
                if comp[u] != small:
                    continue
                n_cand = near.shape[1] if scope == 0 else n_clusters
                for r in range(n_cand):
                    v = near[u, r] if scope == 0 else r
                    if comp[v] == small:
                        continue
                    for s in range(2):
                        u2 = nb[u, s]
                        cut_u = _weight(D, X, zin, node_a, node_b, u, u2)
                        for s2 in range(2):
                            v2 = nb[v, s2]
                            base = cut_u + _weight(D, X, zin, node_a, node_b, v, v2)
                            straight = (_weight(D, X, zin, node_a, node_b, u, v)
                                        + _weight(D, X, zin, node_a, node_b, u2, v2) - base)
                            crossed = (_weight(D, X, zin, node_a, node_b, u, v2)
                                       + _weight(D, X, zin, node_a, node_b, u2, v) - base)
                            if straight < best:
                                best, bu, bu2, bv, bv2, cross = straight, u, u2, v, v2, False
                            if crossed < best:
                                best, bu, bu2, bv, bv2, cross = crossed, u, u2, v, v2, True
            if bu >= 0:
                break
        _replace(nb, bu, bu2, bv2 if cross else bv)
        _replace(nb, bu2, bu, bv if cross else bv2)
        _replace(nb, bv, bv2, bu2 if cross else bu)
        _replace(nb, bv2, bv, bu if cross else bu2)
        into = comp[bv]
        for c in range(n_clusters):
            if comp[c] == small:
                comp[c] = into
        size[into] += size[small]
        count -= 1
        last = count
        if small != last:
            for c in range(n_clusters):
                if comp[c] == last:
                    comp[c] = small
            size[small] = size[last]
    in_cycle = np.zeros(n_clusters, dtype=np.bool_)
    for k in range(length):
        in_cycle[cycle[k]] = True
    m = a_tour.size
    child = np.empty(m, dtype=a_tour.dtype)
    prev = -1
    cur = cluster_of[a_tour[0]]
    for k in range(m):
        child[k] = node_b[cur] if in_cycle[cur] else node_a[cur]
        nxt = nb[cur, 1] if nb[cur, 0] == prev else nb[cur, 0]
        prev = cur
        cur = nxt
    return child


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def assembled_local_search(D, X, XM, zin, a_tour, b_tour, cycle, members, offsets, cluster_of,  # type: ignore[no-untyped-def]
                           near, nearest, nbr, eps, max_or_len, radius, repick):
    """:func:`assembled_child` of ``cycle``, then
    :func:`gtsp_solver.focused_search.focused_local_search` begun where it differs from both
    parents: one call per child. Returns the local optimum and its cost."""
    child = assembled_child(D, X, zin, a_tour, b_tour, cluster_of, near, cycle)
    n_clusters = offsets.size - 1
    dirty = changed_clusters(child, a_tour, cluster_of, n_clusters)
    dirty &= changed_clusters(child, b_tour, cluster_of, n_clusters)
    out = focused_local_search(D, X, XM, zin, child, members, offsets, cluster_of, nbr, eps,
                               max_or_len, dirty, radius, repick, nearest)
    return out, sequence_cost(D, X, zin, out)
