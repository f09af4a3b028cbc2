"""Sheet separation: drop neighbours that lie on another, parallel sheet (beyond the paper).

The two faces of a board or panel thinner than the neighbourhood radius fall into one N_p
(eq. 3.1). The far face then fills the empty side of a hole in the near face on the tangent
plane, and its points tilt the PCA normal, so the criteria of sec. 3.2 see no boundary (the top
of a pew back, the back of a thin panel). An edge p-q is removed when the two points' local
normals (PCA of their nearest few neighbours) are near parallel and q lies off p's plane and p
off q's, both by more than a fraction of |pq|. Faces meeting at a crease have crossing normals
and stay neighbours, so a crease keeps the tilted normal that makes it interior. The test is
symmetric in p and q, so the graph stays symmetric (eq. 3.2).
"""

from __future__ import annotations

import math

import numba as nb
import numpy as np

from hole_detector.eigen3 import pca_normal
from hole_detector.neighbourhood import Neighbourhood

__all__ = ["local_normals", "separate_sheets"]


def local_normals(points_m: np.ndarray, nbr: Neighbourhood, neighbours: int) -> np.ndarray:
    """Unit PCA normal of each point and its ``neighbours`` nearest neighbours, (n, 3)."""
    return _local_normals(points_m, nbr.indptr, nbr.indices, int(neighbours))


def separate_sheets(
    points_m: np.ndarray, nbr: Neighbourhood, *, normal_neighbours: int, parallel_cosine: float, offset_fraction: float
) -> tuple[Neighbourhood, int]:
    """The neighbourhood without edges between parallel sheets, and the number of edges removed.

    An edge p-q goes when |n_p . n_q| >= ``parallel_cosine`` and both |n_p . (q - p)| and
    |n_q . (q - p)| exceed ``offset_fraction`` |q - p|, with normals from
    :func:`local_normals` over ``normal_neighbours`` neighbours.
    """
    normals = local_normals(points_m, nbr, normal_neighbours)
    keep, counts = _edges_kept(
        points_m, nbr.indptr, nbr.indices, normals, float(parallel_cosine), float(offset_fraction)
    )
    removed = int(keep.size - counts.sum())
    if removed == 0:
        return nbr, 0
    indptr = np.zeros(nbr.size + 1, dtype=np.int64)
    np.cumsum(counts, out=indptr[1:])
    filtered = Neighbourhood(
        indptr=indptr, indices=nbr.indices[keep], spacing_m=nbr.spacing_m, epsilon_m=nbr.epsilon_m
    )
    return filtered, removed


@nb.njit(cache=True, parallel=True)
def _local_normals(points: np.ndarray, indptr: np.ndarray, indices: np.ndarray, m: int) -> np.ndarray:
    n = points.shape[0]
    out = np.empty((n, 3))
    for i in nb.prange(n):
        nx, ny, nz = pca_normal(points, i, indices, indptr[i], min(indptr[i + 1], indptr[i] + m))
        out[i, 0] = nx
        out[i, 1] = ny
        out[i, 2] = nz
    return out


@nb.njit(cache=True, parallel=True)
def _edges_kept(
    points: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
    normals: np.ndarray,
    parallel_cosine: float,
    offset_fraction: float,
) -> tuple[np.ndarray, np.ndarray]:
    """Mask of the edges kept and the number kept per row."""
    n = points.shape[0]
    keep = np.ones(indices.shape[0], dtype=np.bool_)
    counts = np.empty(n, dtype=np.int64)
    for i in nb.prange(n):
        counts[i] = indptr[i + 1] - indptr[i]
        for t in range(indptr[i], indptr[i + 1]):
            j = indices[t]
            dot = normals[i, 0] * normals[j, 0] + normals[i, 1] * normals[j, 1] + normals[i, 2] * normals[j, 2]
            if abs(dot) < parallel_cosine:
                continue
            dx = points[j, 0] - points[i, 0]
            dy = points[j, 1] - points[i, 1]
            dz = points[j, 2] - points[i, 2]
            limit = offset_fraction * math.sqrt(dx * dx + dy * dy + dz * dz)
            off_i = abs(normals[i, 0] * dx + normals[i, 1] * dy + normals[i, 2] * dz)
            off_j = abs(normals[j, 0] * dx + normals[j, 1] * dy + normals[j, 2] * dz)
            if off_i > limit and off_j > limit:
                keep[t] = False
                counts[i] -= 1
    return keep, counts
