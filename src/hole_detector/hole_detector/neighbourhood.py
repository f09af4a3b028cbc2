"""Symmetric K-nearest U epsilon-ball neighbourhood graph stored as CSR (thesis eq. 3.1-3.2)."""

from __future__ import annotations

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
) -> Neighbourhood:
    """Neighbourhood of eq. 3.1 for every point: K nearest united with the epsilon-ball, symmetrized.

    The ball is queried only for points whose K-th neighbour lies inside epsilon (elsewhere it
    adds nothing) and is capped at ``max_ball_neighbours`` nearest points. ``epsilon_m=None``
    takes ``epsilon_spacing_factor`` times the measured spacing.
    """
    n = points_m.shape[0]
    if tree is None:
        tree = cKDTree(points_m)
    dist, idx = knn_query(tree, points_m, k)
    spacing = float(np.median(dist[:, 1])) if dist.shape[1] > 1 else 0.0
    eps = float(epsilon_m) if epsilon_m is not None else epsilon_spacing_factor * spacing
    ball_rows = np.flatnonzero(dist[:, -1] < eps) if eps > 0.0 and dist.shape[1] > 1 else np.empty(0, np.int64)
    ball_pos = np.full(n, -1, dtype=np.int64)
    if ball_rows.size and max_ball_neighbours > k:
        m_ball = min(max_ball_neighbours + 1, n)
        _, ball_idx = tree.query(points_m[ball_rows], k=m_ball, distance_upper_bound=eps, workers=-1)
        ball_idx = np.asarray(ball_idx, dtype=np.int64).reshape(-1, m_ball)
        ball_pos[ball_rows] = np.arange(ball_rows.size)
    else:
        ball_idx = np.empty((0, 1), dtype=np.int64)
    indptr, indices = symmetrize(points_m, idx.astype(np.int64, copy=False), ball_pos, ball_idx)
    return Neighbourhood(indptr=indptr, indices=indices, spacing_m=spacing, epsilon_m=eps)


def symmetrize(
    points_m: np.ndarray, knn_idx: np.ndarray, ball_pos: np.ndarray, ball_idx: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """CSR of {q | q in N^ke_p or p in N^ke_q} (eq. 3.1), each row sorted by distance.

    ``knn_idx`` is (n, k+1) with self somewhere in each row; row i uses ``ball_idx[ball_pos[i]]``
    instead when ``ball_pos[i] >= 0`` (entries equal to n are padding).
    """
    n = points_m.shape[0]
    fwd_ptr, fwd_idx = _forward_csr(n, knn_idx, ball_pos, ball_idx)
    rev_ptr, rev_idx = _reverse_csr(n, fwd_ptr, fwd_idx)
    counts = _union_counts(fwd_ptr, fwd_idx, rev_ptr, rev_idx)
    indptr = np.zeros(n + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    indices = np.empty(int(indptr[-1]), dtype=np.int32)
    _union_fill(points_m, fwd_ptr, fwd_idx, rev_ptr, rev_idx, indptr, indices)
    return indptr, indices


@nb.njit(cache=True)
def _forward_csr(
    n: int, knn_idx: np.ndarray, ball_pos: np.ndarray, ball_idx: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    counts = np.zeros(n + 1, dtype=np.int64)
    for i in range(n):
        c = 0
        if ball_pos[i] >= 0:
            row = ball_idx[ball_pos[i]]
            for t in range(row.shape[0]):
                j = row[t]
                if j < n and j != i:
                    c += 1
        else:
            for t in range(knn_idx.shape[1]):
                j = knn_idx[i, t]
                if j < n and j != i:
                    c += 1
        counts[i + 1] = c
    ptr = np.cumsum(counts)
    out = np.empty(ptr[n], dtype=np.int32)
    for i in range(n):
        w = ptr[i]
        if ball_pos[i] >= 0:
            row = ball_idx[ball_pos[i]]
            for t in range(row.shape[0]):
                j = row[t]
                if j < n and j != i:
                    out[w] = j
                    w += 1
        else:
            for t in range(knn_idx.shape[1]):
                j = knn_idx[i, t]
                if j < n and j != i:
                    out[w] = j
                    w += 1
    return ptr, out


@nb.njit(cache=True)
def _reverse_csr(n: int, fwd_ptr: np.ndarray, fwd_idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    counts = np.zeros(n + 1, dtype=np.int64)
    for t in range(fwd_idx.shape[0]):
        counts[fwd_idx[t] + 1] += 1
    ptr = np.cumsum(counts)
    fill = ptr[:-1].copy()
    out = np.empty(fwd_idx.shape[0], dtype=np.int32)
    for i in range(n):
        for t in range(fwd_ptr[i], fwd_ptr[i + 1]):
            j = fwd_idx[t]
            out[fill[j]] = i
            fill[j] += 1
    return ptr, out


@nb.njit(cache=True, inline="always")
def _contains(arr: np.ndarray, lo: int, hi: int, value: int) -> bool:
    for t in range(lo, hi):
        if arr[t] == value:
            return True
    return False


@nb.njit(cache=True, parallel=True)
def _union_counts(fwd_ptr: np.ndarray, fwd_idx: np.ndarray, rev_ptr: np.ndarray, rev_idx: np.ndarray) -> np.ndarray:
    n = fwd_ptr.shape[0] - 1
    counts = np.empty(n, dtype=np.int64)
    for i in nb.prange(n):
        c = fwd_ptr[i + 1] - fwd_ptr[i]
        for t in range(rev_ptr[i], rev_ptr[i + 1]):
            if not _contains(fwd_idx, fwd_ptr[i], fwd_ptr[i + 1], rev_idx[t]):
                c += 1
        counts[i] = c
    return counts


@nb.njit(cache=True, parallel=True)
def _union_fill(
    points: np.ndarray,
    fwd_ptr: np.ndarray,
    fwd_idx: np.ndarray,
    rev_ptr: np.ndarray,
    rev_idx: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
) -> None:
    n = fwd_ptr.shape[0] - 1
    for i in nb.prange(n):
        lo = indptr[i]
        m = indptr[i + 1] - lo
        if m == 0:
            continue
        key = np.empty(m, dtype=np.float64)
        val = np.empty(m, dtype=np.int32)
        w = 0
        for t in range(fwd_ptr[i], fwd_ptr[i + 1]):
            val[w] = fwd_idx[t]
            w += 1
        for t in range(rev_ptr[i], rev_ptr[i + 1]):
            q = rev_idx[t]
            if not _contains(fwd_idx, fwd_ptr[i], fwd_ptr[i + 1], q):
                val[w] = q
                w += 1
        px = points[i, 0]
        py = points[i, 1]
        pz = points[i, 2]
        for t in range(m):
            j = val[t]
            dx = points[j, 0] - px
            dy = points[j, 1] - py
            dz = points[j, 2] - pz
            key[t] = dx * dx + dy * dy + dz * dz
        for a in range(1, m):
            kv = key[a]
            vv = val[a]
            b = a - 1
            while b >= 0 and key[b] > kv:
                key[b + 1] = key[b]
                val[b + 1] = val[b]
                b -= 1
            key[b + 1] = kv
            val[b + 1] = vv
        for t in range(m):
            indices[lo + t] = val[t]
