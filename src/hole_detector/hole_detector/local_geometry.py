"""One parallel pass over the neighbourhood graph computing what the three criteria need per point."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from hole_detector.angle_criterion import angular_gap
from hole_detector.eigen3 import pca_normal, sym3_eigenvalues, weighted_moments
from hole_detector.neighbourhood import Neighbourhood

__all__ = ["LocalGeometry", "compute_local_geometry"]

#: Points per parallel work item (each item allocates its scratch buffers once).
_CHUNK = 2048


@dataclass(frozen=True)
class LocalGeometry:
    """Per-point quantities of sec. 3.2, all in the cloud's (centred) metric frame."""

    #: Unit PCA normal of N_p U {p} (smallest eigenvector), (n, 3).
    normals: np.ndarray
    #: r_p: mean distance from p to its neighbours, (n,).
    mean_distance_m: np.ndarray
    #: mu_bar - p: tangent projection of the Gaussian-weighted mean (eq. 3.5) minus p, (n, 3).
    halfdisc_offset_m: np.ndarray
    #: Eigenvalues, largest first, of the Gaussian-weighted covariance about mu_p (eq. 3.7), (n, 3).
    eigenvalues: np.ndarray
    #: Largest angular gap g of the neighbours on the tangent plane, radians (eq. 3.3), (n,).
    gap_rad: np.ndarray
    #: |N_p|, (n,).
    neighbour_count: np.ndarray


def compute_local_geometry(points_m: np.ndarray, nbr: Neighbourhood, sigma_factor: float = 1.0 / 3.0) -> LocalGeometry:
    """Normals, r_p, half-disc offsets, weighted-covariance eigenvalues and angular gaps of all points.

    The Gaussian weights of eq. 3.5-3.7 use sigma = ``sigma_factor`` r_p (the paper's 1/3).
    """
    n = points_m.shape[0]
    normals = np.empty((n, 3))
    mean_dist = np.empty(n)
    offset = np.empty((n, 3))
    eig = np.empty((n, 3))
    gap = np.empty(n)
    _geometry_kernel(points_m, nbr.indptr, nbr.indices, float(sigma_factor), normals, mean_dist, offset, eig, gap)
    return LocalGeometry(
        normals=normals,
        mean_distance_m=mean_dist,
        halfdisc_offset_m=offset,
        eigenvalues=eig,
        gap_rad=gap,
        neighbour_count=np.diff(nbr.indptr).astype(np.int32),
    )


@nb.njit(cache=True, parallel=True)
def _geometry_kernel(
    points: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
    sigma_factor: float,
    normals: np.ndarray,
    mean_dist: np.ndarray,
    offset: np.ndarray,
    eig: np.ndarray,
    gap: np.ndarray,
) -> None:
    n = points.shape[0]
    widest = 1
    for i in range(n):
        widest = max(widest, indptr[i + 1] - indptr[i])
    chunks = (n + _CHUNK - 1) // _CHUNK
    for c in nb.prange(chunks):
        ang_buf = np.empty(widest)
        who_buf = np.empty(widest, dtype=np.int64)
        for i in range(c * _CHUNK, min(n, (c + 1) * _CHUNK)):
            _point_geometry(points, indptr, indices, sigma_factor, normals, mean_dist, offset, eig, gap, i, ang_buf, who_buf)


@nb.njit(cache=True)
def _point_geometry(
    points: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
    sigma_factor: float,
    normals: np.ndarray,
    mean_dist: np.ndarray,
    offset: np.ndarray,
    eig: np.ndarray,
    gap: np.ndarray,
    i: int,
    ang_buf: np.ndarray,
    who_buf: np.ndarray,
) -> None:
    lo = indptr[i]
    hi = indptr[i + 1]
    m = hi - lo
    px = points[i, 0]
    py = points[i, 1]
    pz = points[i, 2]
    if m == 0:
        normals[i, 0] = 0.0
        normals[i, 1] = 0.0
        normals[i, 2] = 1.0
        mean_dist[i] = 0.0
        offset[i, 0] = 0.0
        offset[i, 1] = 0.0
        offset[i, 2] = 0.0
        eig[i, 0] = 0.0
        eig[i, 1] = 0.0
        eig[i, 2] = 0.0
        gap[i] = 2.0 * math.pi
        return
    # PCA of N_p U {p}, in coordinates relative to p for accuracy.
    nx, ny, nz = pca_normal(points, i, indices, lo, hi)
    rsum = 0.0
    for t in range(lo, hi):
        j = indices[t]
        dx = points[j, 0] - px
        dy = points[j, 1] - py
        dz = points[j, 2] - pz
        rsum += math.sqrt(dx * dx + dy * dy + dz * dz)
    normals[i, 0] = nx
    normals[i, 1] = ny
    normals[i, 2] = nz
    r = rsum / m
    mean_dist[i] = r
    # Gaussian-weighted mean mu_p (eq. 3.5-3.6, sigma = factor r_p) and covariance about it (eq. 3.7).
    sigma = sigma_factor * r
    inv_s2 = 1.0 / (sigma * sigma) if sigma > 0.0 else 0.0
    wsum, ax, ay, az, e00, e01, e02, e11, e12, e22 = weighted_moments(points, i, indices, lo, hi, inv_s2, 0.0)
    if wsum > 0.0:
        along = ax * nx + ay * ny + az * nz
        offset[i, 0] = ax - along * nx
        offset[i, 1] = ay - along * ny
        offset[i, 2] = az - along * nz
        e0, e1, e2 = sym3_eigenvalues(e00, e01, e02, e11, e12, e22)
        eig[i, 0] = e0
        eig[i, 1] = e1
        eig[i, 2] = e2
    else:
        offset[i, 0] = 0.0
        offset[i, 1] = 0.0
        offset[i, 2] = 0.0
        eig[i, 0] = 0.0
        eig[i, 1] = 0.0
        eig[i, 2] = 0.0
    g, _, _ = angular_gap(points, i, indices[lo:hi], nx, ny, nz, ang_buf, who_buf)
    gap[i] = g
