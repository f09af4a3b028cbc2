"""Coherence filter: a candidate survives only if both neighbours bounding its largest gap do (sec. 3.3.1)."""

from __future__ import annotations

from dataclasses import dataclass

import numba as nb
import numpy as np

from hole_detector.angle_criterion import angular_gap
from hole_detector.neighbourhood import Neighbourhood

__all__ = ["CoherenceResult", "coherent_boundary", "gap_bounding_pairs"]


@dataclass(frozen=True)
class CoherenceResult:
    """Boundary points after the iteration and how it went."""

    #: Mask over all points: candidates that survived.
    boundary_mask: np.ndarray
    #: Sweeps run, counting the final one that changed nothing (0 with no candidates).
    iterations: int
    #: True when the sweeps stopped because nothing changed (not at the iteration limit).
    converged: bool


def gap_bounding_pairs(
    points_m: np.ndarray, nbr: Neighbourhood, normals: np.ndarray, which: np.ndarray, neighbours: int
) -> np.ndarray:
    """The two neighbours bounding the largest tangent-plane gap of each point in ``which``, (m, 2).

    Only the ``neighbours`` nearest entries of each row count (0: the whole row); -1 marks a point
    with fewer than two usable directions.
    """
    return _pairs_kernel(points_m, nbr.indptr, nbr.indices, normals, which.astype(np.int64), int(neighbours))


def coherent_boundary(
    points_m: np.ndarray,
    nbr: Neighbourhood,
    normals: np.ndarray,
    candidate_mask: np.ndarray,
    *,
    neighbours: int,
    max_iterations: int,
    rule: str = "both",
) -> CoherenceResult:
    """Iterate the gap-pair test over the candidates until nothing changes or the limit is hit.

    ``rule="both"`` is the paper's: both gap-bounding neighbours must still be candidates;
    ``"either"`` keeps a candidate while at least one of them is.
    """
    cand = np.flatnonzero(candidate_mask)
    keep = np.asarray(candidate_mask, dtype=np.bool_).copy()
    if cand.size == 0:
        return CoherenceResult(boundary_mask=keep, iterations=0, converged=True)
    pairs = gap_bounding_pairs(points_m, nbr, normals, cand, neighbours)
    iterations, converged = _sweep(cand, pairs, keep, int(max_iterations), rule == "both")
    return CoherenceResult(boundary_mask=keep, iterations=int(iterations), converged=bool(converged))


@nb.njit(cache=True, parallel=True)
def _pairs_kernel(
    points: np.ndarray, indptr: np.ndarray, indices: np.ndarray, normals: np.ndarray, which: np.ndarray, limit: int
) -> np.ndarray:
    out = np.empty((which.shape[0], 2), dtype=np.int64)
    widest = 1
    for t in range(which.shape[0]):
        widest = max(widest, indptr[which[t] + 1] - indptr[which[t]])
    chunk = 1024
    for c in nb.prange((which.shape[0] + chunk - 1) // chunk):
        ang_buf = np.empty(widest)
        who_buf = np.empty(widest, dtype=np.int64)
        for t in range(c * chunk, min(which.shape[0], (c + 1) * chunk)):
            i = which[t]
            lo = indptr[i]
            hi = indptr[i + 1]
            if limit > 0 and hi - lo > limit:
                hi = lo + limit
            _, a, b = angular_gap(
                points, i, indices[lo:hi], normals[i, 0], normals[i, 1], normals[i, 2], ang_buf, who_buf
            )
            out[t, 0] = a
            out[t, 1] = b
    return out


@nb.njit(cache=True)
def _sweep(
    cand: np.ndarray, pairs: np.ndarray, keep: np.ndarray, max_iterations: int, need_both: bool
) -> tuple[int, bool]:
    it = 0
    while it < max_iterations:
        it += 1
        changed = False
        for t in range(cand.shape[0]):
            c = cand[t]
            if not keep[c]:
                continue
            a = pairs[t, 0]
            b = pairs[t, 1]
            if a < 0:
                drop = True
            elif need_both:
                drop = not keep[a] or not keep[b]
            else:
                drop = not keep[a] and not keep[b]
            if drop:
                keep[c] = False
                changed = True
        if not changed:
            return it, True
    return it, False
