"""Start tours for instances with large clusters: clusters inserted one by one, each at the
cheapest edge of the partial tour with its cheapest node (random or farthest insertion)."""

from __future__ import annotations

import numpy as np
from numba import njit

from gtsp_solver.local_search import FAST_MATH, cheapest_insertion

__all__ = ["insertion_tour"]


@njit(cache=True, nogil=True, fastmath=FAST_MATH)
def insertion_tour(D, X, XM, zin, members, offsets, cluster_of, seq):  # type: ignore[no-untyped-def]
    """Tour built from the first node of cluster seq[0] by inserting the clusters seq[1:] in
    that order, each with the node and at the edge of least detour (O(m^2 s) for m clusters of
    s nodes): random-order insertion when ``seq`` is a random permutation."""
    m = seq.size
    cur = np.empty(m, dtype=np.int64)
    cur[0] = members[offsets[seq[0]]]
    fa = np.empty(np.diff(offsets).max(), XM.dtype)
    tb = np.empty_like(fa)
    edges = np.empty((2, m), dtype=np.int64)
    for n in range(1, m):
        c = seq[n]
        for j in range(n):
            edges[0, j] = cur[j]
            edges[1, j] = cur[(j + 1) % n]
        _, h, v = cheapest_insertion(D, X, XM, zin, edges, n, members, offsets[c],
                                     offsets[c + 1], fa, tb, np.inf)
        if h < 0:
            h = n - 1
            v = members[offsets[c]]
        for s in range(n, h + 1, -1):
            cur[s] = cur[s - 1]
        cur[h + 1] = v
    return cur
