"""One parallel pass over the neighbourhood graph computing what the three criteria need per point."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np

from hole_detector.angle_criterion import angular_gap
from hole_detector.eigen3 import sym3_eigenvalues, sym3_eigenvector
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
    sx = 0.0
    sy = 0.0
    sz = 0.0
    sxx = 0.0
    sxy = 0.0
    sxz = 0.0
    syy = 0.0
    syz = 0.0
    szz = 0.0
    rsum = 0.0
    for t in range(lo, hi):
        j = indices[t]
        dx = points[j, 0] - px
        dy = points[j, 1] - py
        dz = points[j, 2] - pz
        sx += dx
        sy += dy
        sz += dz
        sxx += dx * dx
        sxy += dx * dy
        sxz += dx * dz
        syy += dy * dy
        syz += dy * dz
        szz += dz * dz
        rsum += math.sqrt(dx * dx + dy * dy + dz * dz)
    cnt = m + 1.0
    mx = sx / cnt
    my = sy / cnt
    mz = sz / cnt
    c00 = sxx / cnt - mx * mx
    c01 = sxy / cnt - mx * my
    c02 = sxz / cnt - mx * mz
    c11 = syy / cnt - my * my
    c12 = syz / cnt - my * mz
    c22 = szz / cnt - mz * mz
    scale = c00 + c11 + c22
    if scale > 0.0:
        inv = 1.0 / scale
        c00 *= inv
        c01 *= inv
        c02 *= inv
        c11 *= inv
        c12 *= inv
        c22 *= inv
    _, _, l2 = sym3_eigenvalues(c00, c01, c02, c11, c12, c22)
    nx, ny, nz = sym3_eigenvector(c00, c01, c02, c11, c12, c22, l2)
    normals[i, 0] = nx
    normals[i, 1] = ny
    normals[i, 2] = nz
    r = rsum / m
    mean_dist[i] = r
    # Gaussian-weighted mean mu_p (eq. 3.5-3.6, sigma = factor r_p) and covariance about it (eq. 3.7).
    sigma = sigma_factor * r
    inv_s2 = 1.0 / (sigma * sigma) if sigma > 0.0 else 0.0
    wsum = 0.0
    wx = 0.0
    wy = 0.0
    wz = 0.0
    wxx = 0.0
    wxy = 0.0
    wxz = 0.0
    wyy = 0.0
    wyz = 0.0
    wzz = 0.0
    for t in range(lo, hi):
        j = indices[t]
        dx = points[j, 0] - px
        dy = points[j, 1] - py
        dz = points[j, 2] - pz
        w = math.exp(-(dx * dx + dy * dy + dz * dz) * inv_s2)
        wsum += w
        wx += w * dx
        wy += w * dy
        wz += w * dz
        wxx += w * dx * dx
        wxy += w * dx * dy
        wxz += w * dx * dz
        wyy += w * dy * dy
        wyz += w * dy * dz
        wzz += w * dz * dz
    if wsum > 0.0:
        ax = wx / wsum
        ay = wy / wsum
        az = wz / wsum
        along = ax * nx + ay * ny + az * nz
        offset[i, 0] = ax - along * nx
        offset[i, 1] = ay - along * ny
        offset[i, 2] = az - along * nz
        e0, e1, e2 = sym3_eigenvalues(
            wxx / wsum - ax * ax,
            wxy / wsum - ax * ay,
            wxz / wsum - ax * az,
            wyy / wsum - ay * ay,
            wyz / wsum - ay * az,
            wzz / wsum - az * az,
        )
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
