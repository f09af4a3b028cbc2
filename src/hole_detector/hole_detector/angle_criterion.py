"""Angle criterion: largest angular gap of the neighbours on the tangent plane (thesis eq. 3.3)."""

from __future__ import annotations

import math

import numba as nb
import numpy as np

__all__ = ["angle_probability", "angular_gap", "tangent_basis"]

TWO_PI = 2.0 * math.pi


@nb.njit(cache=True, inline="always")
def tangent_basis(nx: float, ny: float, nz: float) -> tuple[float, float, float, float, float, float]:
    """Two unit vectors u, v spanning the plane orthogonal to the unit normal n."""
    if abs(nx) < 0.9:
        ux, uy, uz = 0.0, nz, -ny
    else:
        ux, uy, uz = -nz, 0.0, nx
    s = 1.0 / math.sqrt(ux * ux + uy * uy + uz * uz)
    ux *= s
    uy *= s
    uz *= s
    vx = ny * uz - nz * uy
    vy = nz * ux - nx * uz
    vz = nx * uy - ny * ux
    return ux, uy, uz, vx, vy, vz


@nb.njit(cache=True)
def angular_gap(
    points: np.ndarray,
    i: int,
    row: np.ndarray,
    nx: float,
    ny: float,
    nz: float,
    ang: np.ndarray,
    who: np.ndarray,
) -> tuple[float, int, int]:
    """Largest angle between consecutive neighbours of point i projected on its tangent plane.

    Returns the gap in radians and the two neighbours (point indices) bounding it; neighbours
    projecting onto p itself carry no direction and are skipped. Fewer than two directions give
    a gap of 2 pi and no bounding pair (-1, -1). ``ang`` and ``who`` are scratch buffers
    (float64 and int64) at least as long as ``row``.
    """
    m = row.shape[0]
    ux, uy, uz, vx, vy, vz = tangent_basis(nx, ny, nz)
    px = points[i, 0]
    py = points[i, 1]
    pz = points[i, 2]
    c = 0
    for t in range(m):
        j = row[t]
        dx = points[j, 0] - px
        dy = points[j, 1] - py
        dz = points[j, 2] - pz
        x = dx * ux + dy * uy + dz * uz
        y = dx * vx + dy * vy + dz * vz
        if x * x + y * y <= 1e-30:
            continue
        a = math.atan2(y, x)
        b = c - 1
        while b >= 0 and ang[b] > a:
            ang[b + 1] = ang[b]
            who[b + 1] = who[b]
            b -= 1
        ang[b + 1] = a
        who[b + 1] = j
        c += 1
    if c < 2:
        return TWO_PI, -1, -1
    best = TWO_PI - (ang[c - 1] - ang[0])
    ia = who[c - 1]
    ib = who[0]
    for t in range(1, c):
        g = ang[t] - ang[t - 1]
        if g > best:
            best = g
            ia = who[t - 1]
            ib = who[t]
    return best, ia, ib


def angle_probability(gap_rad: np.ndarray, neighbour_count: np.ndarray) -> np.ndarray:
    """Pi_angle = min((g - 2 pi/|N|) / (pi - 2 pi/|N|), 1), clipped at 0 (eq. 3.3).

    Points with fewer than three neighbours have no meaningful gap and get probability 1.
    """
    count = np.asarray(neighbour_count, dtype=np.float64)
    gap = np.asarray(gap_rad, dtype=np.float64)
    out = np.ones(gap.shape, dtype=np.float64)
    ok = count >= 3
    even = TWO_PI / count[ok]
    out[ok] = np.clip((gap[ok] - even) / (math.pi - even), 0.0, 1.0)
    return out
