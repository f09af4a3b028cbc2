"""Scanning region of a rectangle (thesis 4.2.3) and the sampling of its boundary (thesis 4.3.2).

In rectangle coordinates (x along u, y along v, z height on the open side, half extents a, b)
a point p belongs to the region when

* ``dist(p, R) >= d_min``: ``sqrt(max(|x|-a,0)^2 + max(|y|-b,0)^2 + z^2) >= d_min``;
* it lies within d_max of every point of R (intersection of spheres, i.e. of the corners'):
  ``sqrt((|x|+a)^2 + (|y|+b)^2 + z^2) <= d_max``;
* it sees every point of R at no less than phi above the plane:
  ``sqrt((|x|+a)^2 + (|y|+b)^2) <= z cot(phi)``, the farthest corner being the binding one.

Along a ray from the centre into the open half-space each of the three quantities is
monotone, so the region meets the ray in one interval ``[t_in, t_out]``; its two ends trace
the inner (d_min / incidence) and outer (d_max) boundary surfaces that are sampled.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from scan_area_planner.rectangles import Rectangle

__all__ = [
    "RegionLimits",
    "fibonacci_hemisphere",
    "ray_intervals",
    "region_contains",
    "region_outline",
    "sample_region_boundary",
]



@dataclass(frozen=True)
class RegionLimits:
    """Distance and incidence limits of the scanning region (thesis 4.2.3)."""

    d_min_m: float
    d_max_m: float
    min_incidence_deg: float


def region_contains(
    rect: Rectangle, points_m: npt.NDArray[np.float64], limits: RegionLimits, *, tol_m: float = 1e-9
) -> npt.NDArray[np.bool_]:
    """Whether each point satisfies the d_min, d_max and incidence limits of ``rect``."""
    local = rect.to_local(np.atleast_2d(points_m))
    ax, ay, z = np.abs(local[:, 0]), np.abs(local[:, 1]), local[:, 2]
    a, b = rect.half_width_m, rect.half_height_m
    near = np.sqrt(np.maximum(ax - a, 0.0) ** 2 + np.maximum(ay - b, 0.0) ** 2 + z**2)
    far_inplane = np.hypot(ax + a, ay + b)
    far = np.hypot(far_inplane, z)
    cot_phi = 1.0 / math.tan(math.radians(limits.min_incidence_deg))
    return (
        (z > 0.0)
        & (near >= limits.d_min_m - tol_m)
        & (far <= limits.d_max_m + tol_m)
        & (far_inplane <= z * cot_phi + tol_m)
    )


def fibonacci_hemisphere(count: int) -> npt.NDArray[np.float64]:
    """``count`` nearly uniform unit directions with z > 0 (golden-angle spiral)."""
    k = np.arange(count, dtype=np.float64) + 0.5
    z = 1.0 - k / count
    r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    theta = k * math.pi * (3.0 - math.sqrt(5.0))
    return np.stack([r * np.cos(theta), r * np.sin(theta), z], axis=1)


def _distance_crossing(
    wx: npt.NDArray[np.float64],
    wy: npt.NDArray[np.float64],
    wz: npt.NDArray[np.float64],
    a: float,
    b: float,
    d: float,
) -> npt.NDArray[np.float64]:
    """Smallest t with ``dist(t * w, R) = d``; the distance is piecewise quadratic in t.

    Pieces end where ``t |wx| = a`` and ``t |wy| = b``: before both only the height counts,
    between them one in-plane excess joins it, after both all three (``|w| = 1``).
    """
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = np.where(wx > 0.0, a / wx, np.inf)
        t2 = np.where(wy > 0.0, b / wy, np.inf)
        first_x = t1 <= t2
        t_a, t_b = np.minimum(t1, t2), np.maximum(t1, t2)
        wp = np.where(first_x, wx, wy)
        cp = np.where(first_x, a, b)
        t0 = np.where(wz > 0.0, d / wz, np.inf)
        q = wp * wp + wz * wz
        t1_root = (cp * wp + np.sqrt(np.maximum(cp * cp * wp * wp - q * (cp * cp - d * d), 0.0))) / q
        lin = a * wx + b * wy
        t2_root = lin + np.sqrt(np.maximum(lin * lin - (a * a + b * b - d * d), 0.0))
        f_b = np.where(np.isfinite(t_b), (t_b * wp - cp) ** 2 + (t_b * wz) ** 2, np.inf)
    return np.where(t0 <= t_a, t0, np.where(f_b >= d * d, t1_root, t2_root))


def ray_intervals(
    rect: Rectangle, directions_local: npt.NDArray[np.float64], limits: RegionLimits
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """``(t_in, t_out)`` along each local unit direction from the centre; ``t_in > t_out`` = empty."""
    wx, wy, wz = np.abs(directions_local[:, 0]), np.abs(directions_local[:, 1]), directions_local[:, 2]
    a, b = rect.half_width_m, rect.half_height_m
    r2 = a * a + b * b
    lin = a * wx + b * wy
    c_out = r2 - limits.d_max_m**2
    if c_out >= 0.0:
        inf = np.full(len(directions_local), np.inf)
        return inf, np.zeros(len(directions_local))
    t_out = -lin + np.sqrt(lin * lin - c_out)
    k = 1.0 / math.tan(math.radians(limits.min_incidence_deg))
    quad = wz * wz * k * k - (wx * wx + wy * wy)
    with np.errstate(divide="ignore", invalid="ignore"):
        t_inc = np.where(quad > 0.0, (lin + np.sqrt(lin * lin + quad * r2)) / quad, np.inf)
    t_near = _distance_crossing(wx, wy, wz, a, b, limits.d_min_m)
    t_in = np.maximum(t_near, t_inc)
    return t_in, t_out


def sample_region_boundary(
    rect: Rectangle,
    limits: RegionLimits,
    *,
    spacing_m: float,
    interior_layers: int = 0,
    margin_m: float = 0.0,
) -> npt.NDArray[np.float64]:
    """Samples (M x 3, map ENU) on the region's inner and outer boundary, ``spacing_m`` apart.

    The curved boundary surfaces are sampled at discrete directions from the rectangle centre
    (a piecewise-flat approximation of the thesis' arcs, Fig. 4.10); ``interior_layers`` adds
    evenly spaced shells between them. Samples sit ``margin_m`` inside the boundary so that
    they satisfy every limit strictly. Empty region -> an empty array.
    """
    layers = [0.0, 1.0] + [(i + 1) / (interior_layers + 1) for i in range(interior_layers)]
    basis = np.stack([rect.u_axis, rect.v_axis, rect.normal])
    probe = fibonacci_hemisphere(256)
    t_in, t_out = ray_intervals(rect, probe, limits)
    ok = t_out - t_in >= 2.0 * margin_m
    if not ok.any():
        return np.empty((0, 3))
    solid_fraction = float(ok.mean())
    inner_r, outer_r = float(np.median(t_in[ok])), float(np.median(t_out[ok]))
    chunks = []
    for f in layers:
        radius = inner_r + f * (outer_r - inner_r)
        count = max(1, math.ceil(2.0 * math.pi * radius * radius * solid_fraction / spacing_m**2))
        dirs = fibonacci_hemisphere(max(8, math.ceil(count / solid_fraction)))
        lo, hi = ray_intervals(rect, dirs, limits)
        keep = hi - lo >= 2.0 * margin_m
        lo, hi, dirs = lo[keep] + margin_m, hi[keep] - margin_m, dirs[keep]
        t = lo + f * (hi - lo)
        chunks.append(rect.center_m + (dirs * t[:, None]) @ basis)
    return np.vstack(chunks)


def region_outline(rect: Rectangle, limits: RegionLimits, *, count: int = 48) -> list[npt.NDArray[np.float64]]:
    """Closed outlines (map ENU) of the region in the rectangle's two central cross-sections.

    Each outline runs out along the inner boundary and back along the outer one, for drawing.
    """
    basis = np.stack([rect.u_axis, rect.v_axis, rect.normal])
    angles = np.linspace(0.0, math.pi, count)
    outlines = []
    for axis in (0, 1):
        dirs = np.zeros((count, 3))
        dirs[:, axis] = np.cos(angles)
        dirs[:, 2] = np.sin(angles)
        t_in, t_out = ray_intervals(rect, dirs, limits)
        ok = t_in <= t_out
        if not ok.any():
            continue
        inner = rect.center_m + (dirs[ok] * t_in[ok, None]) @ basis
        outer = rect.center_m + (dirs[ok] * t_out[ok, None]) @ basis
        outlines.append(np.vstack([inner, outer[::-1], inner[:1]]))
    return outlines
