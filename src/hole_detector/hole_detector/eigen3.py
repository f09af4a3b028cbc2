"""Closed-form eigen-decomposition of symmetric 3x3 matrices, for per-point PCA inside numba kernels."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["pca_normal", "sym3_eigenvalues", "sym3_eigenvalues_batch", "sym3_eigenvector", "weighted_moments"]


@nb.njit(cache=True, inline="always")
def sym3_eigenvalues(
    a00: float, a01: float, a02: float, a11: float, a12: float, a22: float
) -> tuple[float, float, float]:
    """Eigenvalues of a symmetric 3x3 matrix, largest first (trigonometric method, Smith 1961)."""
    p1 = a01 * a01 + a02 * a02 + a12 * a12
    q = (a00 + a11 + a22) / 3.0
    b00 = a00 - q
    b11 = a11 - q
    b22 = a22 - q
    p2 = b00 * b00 + b11 * b11 + b22 * b22 + 2.0 * p1
    if p2 <= 1e-300:
        return q, q, q
    p = math.sqrt(p2 / 6.0)
    inv = 1.0 / p
    c00 = b00 * inv
    c11 = b11 * inv
    c22 = b22 * inv
    c01 = a01 * inv
    c02 = a02 * inv
    c12 = a12 * inv
    det = c00 * (c11 * c22 - c12 * c12) - c01 * (c01 * c22 - c12 * c02) + c02 * (c01 * c12 - c11 * c02)
    r = 0.5 * det
    if r <= -1.0:
        phi = math.pi / 3.0
    elif r >= 1.0:
        phi = 0.0
    else:
        phi = math.acos(r) / 3.0
    e0 = q + 2.0 * p * math.cos(phi)
    e2 = q + 2.0 * p * math.cos(phi + 2.0 * math.pi / 3.0)
    e1 = 3.0 * q - e0 - e2
    return e0, e1, e2


@nb.njit(cache=True, inline="always")
def sym3_eigenvector(
    a00: float, a01: float, a02: float, a11: float, a12: float, a22: float, lam: float
) -> tuple[float, float, float]:
    """Unit eigenvector of eigenvalue ``lam`` (the best-conditioned cross product of rows of A - lam I)."""
    r0x, r0y, r0z = a00 - lam, a01, a02
    r1x, r1y, r1z = a01, a11 - lam, a12
    r2x, r2y, r2z = a02, a12, a22 - lam
    c0x = r0y * r1z - r0z * r1y
    c0y = r0z * r1x - r0x * r1z
    c0z = r0x * r1y - r0y * r1x
    c1x = r0y * r2z - r0z * r2y
    c1y = r0z * r2x - r0x * r2z
    c1z = r0x * r2y - r0y * r2x
    c2x = r1y * r2z - r1z * r2y
    c2y = r1z * r2x - r1x * r2z
    c2z = r1x * r2y - r1y * r2x
    n0 = c0x * c0x + c0y * c0y + c0z * c0z
    n1 = c1x * c1x + c1y * c1y + c1z * c1z
    n2 = c2x * c2x + c2y * c2y + c2z * c2z
    if n0 >= n1 and n0 >= n2 and n0 > 0.0:
        s = 1.0 / math.sqrt(n0)
        return c0x * s, c0y * s, c0z * s
    if n1 >= n2 and n1 > 0.0:
        s = 1.0 / math.sqrt(n1)
        return c1x * s, c1y * s, c1z * s
    if n2 > 0.0:
        s = 1.0 / math.sqrt(n2)
        return c2x * s, c2y * s, c2z * s
    return 0.0, 0.0, 1.0


@nb.njit(cache=True, inline="always")
def weighted_moments(
    points: np.ndarray, i: int, indices: np.ndarray, lo: int, hi: int, inv_sigma2: float, self_weight: float
) -> tuple[float, float, float, float, float, float, float, float, float, float]:
    """Total weight, mean and covariance (about the mean) of indices[lo:hi] relative to point i.

    Each neighbour q weighs exp(-|q - p|^2 inv_sigma2) (eq. 3.6; 1 when ``inv_sigma2`` is 0);
    point i itself adds ``self_weight`` at the origin. Returns (w, mx, my, mz, c00, c01, c02,
    c11, c12, c22); all zeros when the total weight is 0.
    """
    wsum = self_weight
    sx = sy = sz = 0.0
    sxx = sxy = sxz = syy = syz = szz = 0.0
    for t in range(lo, hi):
        j = indices[t]
        dx = points[j, 0] - points[i, 0]
        dy = points[j, 1] - points[i, 1]
        dz = points[j, 2] - points[i, 2]
        w = math.exp(-(dx * dx + dy * dy + dz * dz) * inv_sigma2) if inv_sigma2 > 0.0 else 1.0
        wsum += w
        sx += w * dx
        sy += w * dy
        sz += w * dz
        sxx += w * dx * dx
        sxy += w * dx * dy
        sxz += w * dx * dz
        syy += w * dy * dy
        syz += w * dy * dz
        szz += w * dz * dz
    if wsum <= 0.0:
        return 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0
    mx = sx / wsum
    my = sy / wsum
    mz = sz / wsum
    return (
        wsum,
        mx,
        my,
        mz,
        sxx / wsum - mx * mx,
        sxy / wsum - mx * my,
        sxz / wsum - mx * mz,
        syy / wsum - my * my,
        syz / wsum - my * mz,
        szz / wsum - mz * mz,
    )


@nb.njit(cache=True, inline="always")
def pca_normal(points: np.ndarray, i: int, indices: np.ndarray, lo: int, hi: int) -> tuple[float, float, float]:
    """Unit normal (smallest-eigenvalue eigenvector of the covariance) of point i and indices[lo:hi].

    Coordinates are taken relative to point i and the covariance is scaled to unit trace, so
    clouds far from the origin keep their precision.
    """
    _, _, _, _, c00, c01, c02, c11, c12, c22 = weighted_moments(points, i, indices, lo, hi, 0.0, 1.0)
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
    return sym3_eigenvector(c00, c01, c02, c11, c12, c22, l2)


@nb.njit(cache=True)
def sym3_eigenvalues_batch(mats: np.ndarray) -> np.ndarray:
    """Eigenvalues (largest first) of each symmetric matrix in an (n, 3, 3) array."""
    out = np.empty((mats.shape[0], 3))
    for i in range(mats.shape[0]):
        m = mats[i]
        e0, e1, e2 = sym3_eigenvalues(m[0, 0], m[0, 1], m[0, 2], m[1, 1], m[1, 2], m[2, 2])
        out[i, 0] = e0
        out[i, 1] = e1
        out[i, 2] = e2
    return out
