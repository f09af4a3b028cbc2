"""Symmetric K-nearest U epsilon-ball neighbourhood graph stored as CSR (thesis eq. 3.1-3.2)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.spatial import cKDTree

__all__ = ["Neighbourhood", "build_neighbourhood", "knn_query", "symmetrize"]


@dataclass(frozen=True)
class Neighbourhood:
    """Graph G(P, E) of eq. 3.2: row i of the CSR lists N_p (eq. 3.1), nearest first, without i."""

    indptr: np.ndarray
    indices: np.ndarray
    #: Median distance to the nearest other point (the cloud's measured spacing).
    spacing_m: float
    #: Radius of the epsilon-ball that was united with the K nearest neighbours.
    epsilon_m: float

    @property
    def size(self) -> int:
        """Number of points (graph nodes)."""
        return int(self.indptr.shape[0] - 1)

    def degrees(self) -> np.ndarray:
        """|N_p| of every point."""
        return np.diff(self.indptr)

    def row(self, i: int) -> np.ndarray:
        """N_p of point ``i`` as point indices, nearest first."""
        return self.indices[self.indptr[i] : self.indptr[i + 1]]


def knn_query(tree: cKDTree, points_m: np.ndarray, k: int) -> tuple[np.ndarray, np.ndarray]:
    """K nearest other points of every point (self included in column 0 by the tree query)."""
    k_eff = min(k + 1, points_m.shape[0])
    dist, idx = tree.query(points_m, k=k_eff, workers=-1)
    return np.asarray(dist, dtype=np.float64).reshape(-1, k_eff), np.asarray(idx).reshape(-1, k_eff)


def build_neighbourhood(
    points_m: np.ndarray,
    k: int,
    *,
    epsilon_m: float | None = None,
    epsilon_spacing_factor: float = 2.0,
    max_ball_neighbours: int = 48,
    tree: cKDTree | None = None,
    knn: tuple[np.ndarray, np.ndarray] | None = None,
) -> Neighbourhood:
    """Neighbourhood of eq. 3.1 for every point: K nearest united with the epsilon-ball, symmetrized.

    The ball is queried only for points whose K-th neighbour lies inside epsilon (elsewhere it
    adds nothing) and is capped at ``max_ball_neighbours`` nearest points. ``epsilon_m=None``
    takes ``epsilon_spacing_factor`` times the measured spacing. ``knn`` passes a query already
    made (distances and indices of the k+1 nearest, self included).
    """
    n = points_m.shape[0]
    if tree is None:
        tree = cKDTree(points_m)
    dist, idx = knn if knn is not None else knn_query(tree, points_m, k)
    spacing = float(np.median(dist[:, 1])) if dist.shape[1] > 1 else 0.0
    eps = float(epsilon_m) if epsilon_m is not None else epsilon_spacing_factor * spacing
    ball_rows = np.flatnonzero(dist[:, -1] < eps) if eps > 0.0 and dist.shape[1] > 1 else np.empty(0, np.int64)
    ball_pos = np.full(n, -1, dtype=np.int64)
    if ball_rows.size and max_ball_neighbours > k:
        m_ball = min(max_ball_neighbours + 1, n)
        ball_dist, ball_idx = tree.query(points_m[ball_rows], k=m_ball, distance_upper_bound=eps, workers=-1)
        ball_idx = np.asarray(ball_idx, dtype=np.int64).reshape(-1, m_ball)
        ball_dist = np.asarray(ball_dist, dtype=np.float64).reshape(-1, m_ball)
        ball_pos[ball_rows] = np.arange(ball_rows.size)
    else:
        ball_idx = np.empty((0, 1), dtype=np.int64)
        ball_dist = np.empty((0, 1), dtype=np.float64)
    if ball_idx.shape[0] == 0 and idx.shape[1] > 1 and np.array_equal(idx[:, 0], np.arange(n)):
        width = idx.shape[1] - 1
        fwd_ptr = np.arange(n + 1, dtype=np.int64) * width
        fwd_idx = idx[:, 1:].astype(np.int32).reshape(-1)
        fwd_dist = dist[:, 1:].reshape(-1)
    else:
        fwd_ptr, fwd_idx, fwd_dist = _forward_csr(n, dist, idx, ball_pos, ball_dist, ball_idx)
    indptr, indices = symmetrize(points_m, fwd_ptr, fwd_idx, fwd_dist)
    return Neighbourhood(indptr=indptr, indices=indices, spacing_m=spacing, epsilon_m=eps)


def symmetrize(
    points_m: np.ndarray, fwd_ptr: np.ndarray, fwd_idx: np.ndarray, fwd_dist: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """CSR of {q | q in F(p) or p in F(q)} (eq. 3.1) from the directed lists F, rows nearest first.

    ``fwd_*`` is a CSR of F(p) without p, each row sorted by distance. Only the non-mutual pairs
    (p in F(q) but q not in F(p)) are added, merged into each row by distance.
    """
    n = points_m.shape[0]
    one_way = _one_way(fwd_ptr, fwd_idx, fwd_dist)
    ext_ptr, ext_idx = _reverse_of(n, fwd_ptr, fwd_idx, one_way)
    indptr = fwd_ptr + ext_ptr
    indices = np.empty(int(indptr[-1]), dtype=np.int32)
    _merge_rows(points_m, fwd_ptr, fwd_idx, fwd_dist, ext_ptr, ext_idx, indptr, indices)
    return indptr, indices


@nb.njit(cache=True, parallel=True)
def _forward_csr(
    n: int, dist: np.ndarray, idx: np.ndarray, ball_pos: np.ndarray, ball_dist: np.ndarray, ball_idx: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Directed lists N^ke_p (K nearest, or the capped ball where it is larger), self and padding dropped."""
    counts = np.zeros(n + 1, dtype=np.int64)
    for i in nb.prange(n):
        c = 0
        if ball_pos[i] >= 0:
            row = ball_idx[ball_pos[i]]
            for t in range(row.shape[0]):
                if row[t] < n and row[t] != i:
                    c += 1
        else:
            for t in range(idx.shape[1]):
                if idx[i, t] < n and idx[i, t] != i:
                    c += 1
        counts[i + 1] = c
    ptr = np.cumsum(counts)
    out = np.empty(ptr[n], dtype=np.int32)
    out_d = np.empty(ptr[n], dtype=np.float64)
    for i in nb.prange(n):
        w = ptr[i]
        if ball_pos[i] >= 0:
            b = ball_pos[i]
            for t in range(ball_idx.shape[1]):
                j = ball_idx[b, t]
                if j < n and j != i:
                    out[w] = j
                    out_d[w] = ball_dist[b, t]
                    w += 1
        else:
            for t in range(idx.shape[1]):
                j = idx[i, t]
                if j < n and j != i:
                    out[w] = j
                    out_d[w] = dist[i, t]
                    w += 1
    return ptr, out, out_d


@nb.njit(cache=True, parallel=True)
def _one_way(fwd_ptr: np.ndarray, fwd_idx: np.ndarray, fwd_dist: np.ndarray) -> np.ndarray:
    """For each directed entry q of F(p): True when p is not in F(q).

    F(q) holds the points nearest to q up to its last distance, so p is in it exactly when
    |pq| is below that radius; only ties at the radius need a scan of the row.
    """
    n = fwd_ptr.shape[0] - 1
    radius = np.full(n, -1.0)
    for j in nb.prange(n):
        if fwd_ptr[j + 1] > fwd_ptr[j]:
            radius[j] = fwd_dist[fwd_ptr[j + 1] - 1]
    out = np.zeros(fwd_idx.shape[0], dtype=np.bool_)
    for i in nb.prange(n):
        for t in range(fwd_ptr[i], fwd_ptr[i + 1]):
            j = fwd_idx[t]
            d = fwd_dist[t]
            if d < radius[j]:
                continue
            if d > radius[j]:
                out[t] = True
                continue
            found = False
            for s in range(fwd_ptr[j], fwd_ptr[j + 1]):
                if fwd_idx[s] == i:
                    found = True
                    break
            out[t] = not found
    return out


@nb.njit(cache=True)
def _reverse_of(
    n: int, fwd_ptr: np.ndarray, fwd_idx: np.ndarray, one_way: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """CSR of the missing reverse entries: row q lists every p with q in F(p) but p not in F(q)."""
    counts = np.zeros(n + 1, dtype=np.int64)
    for t in range(fwd_idx.shape[0]):
        if one_way[t]:
            counts[fwd_idx[t] + 1] += 1
    ptr = np.cumsum(counts)
    fill = ptr[:-1].copy()
    out = np.empty(ptr[n], dtype=np.int32)
    for i in range(n):
        for t in range(fwd_ptr[i], fwd_ptr[i + 1]):
            if one_way[t]:
                j = fwd_idx[t]
                out[fill[j]] = i
                fill[j] += 1
    return ptr, out


@nb.njit(cache=True, parallel=True)
def _merge_rows(
    points: np.ndarray,
    fwd_ptr: np.ndarray,
    fwd_idx: np.ndarray,
    fwd_dist: np.ndarray,
    ext_ptr: np.ndarray,
    ext_idx: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
) -> None:
    n = fwd_ptr.shape[0] - 1
    for i in nb.prange(n):
        lo = indptr[i]
        e_lo = ext_ptr[i]
        m_ext = ext_ptr[i + 1] - e_lo
        f_lo = fwd_ptr[i]
        f_hi = fwd_ptr[i + 1]
        if m_ext == 0:
            for t in range(f_lo, f_hi):
                indices[lo + t - f_lo] = fwd_idx[t]
            continue
        key = np.empty(m_ext)
        val = np.empty(m_ext, dtype=np.int32)
        for t in range(m_ext):
            j = ext_idx[e_lo + t]
            dx = points[j, 0] - points[i, 0]
            dy = points[j, 1] - points[i, 1]
            dz = points[j, 2] - points[i, 2]
            kv = math.sqrt(dx * dx + dy * dy + dz * dz)
            b = t - 1
            while b >= 0 and key[b] > kv:
                key[b + 1] = key[b]
                val[b + 1] = val[b]
                b -= 1
            key[b + 1] = kv
            val[b + 1] = j
        a = f_lo
        b = 0
        w = lo
        while a < f_hi or b < m_ext:
            if b >= m_ext or (a < f_hi and fwd_dist[a] <= key[b]):
                indices[w] = fwd_idx[a]
                a += 1
            else:
                indices[w] = val[b]
                b += 1
            w += 1
