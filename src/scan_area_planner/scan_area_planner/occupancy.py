"""Voxel occupancy of the cloud: clearance, building free space and ray visibility through voxels.

Occupied voxels hold cloud points. The building's free space is the set of empty voxels
enclosed by occupied ones along at least ``min_enclosed_directions`` of the six axis
directions (indoors every axis line meets a wall, floor or ceiling; outside at least two
escape), restricted to one connected component of the configuration space (voxels at least
the clearance from occupied ones), so that the inside of furniture or a closed-off void is not
free space. Visibility walks each segment voxel by voxel (Amanatides-Woo) in numba.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.spatial import cKDTree

from scan_area_planner.errors import PlannerError

__all__ = ["OccupancyMap", "build_occupancy", "segments_blocked"]

_MAX_VOXELS = 40_000_000
_PAD_VOXELS = 3


@numba.njit(cache=True, nogil=True)
def _walk_blocked(
    occ: np.ndarray, origin: np.ndarray, voxel_m: float, starts: np.ndarray, ends: np.ndarray
) -> np.ndarray:  # pragma: no cover - compiled
    n = starts.shape[0]
    nx, ny, nz = occ.shape
    out = np.zeros(n, dtype=np.bool_)
    for r in range(n):
        p0 = np.empty(3)
        d = np.empty(3)
        for k in range(3):
            p0[k] = (starts[r, k] - origin[k]) / voxel_m
            d[k] = (ends[r, k] - origin[k]) / voxel_m - p0[k]
        idx = np.empty(3, dtype=np.int64)
        step = np.empty(3, dtype=np.int64)
        t_max = np.empty(3)
        t_delta = np.empty(3)
        for k in range(3):
            idx[k] = math.floor(p0[k])
            if d[k] > 0.0:
                step[k] = 1
                t_delta[k] = 1.0 / d[k]
                t_max[k] = (idx[k] + 1.0 - p0[k]) / d[k]
            elif d[k] < 0.0:
                step[k] = -1
                t_delta[k] = -1.0 / d[k]
                t_max[k] = (idx[k] - p0[k]) / d[k]
            else:
                step[k] = 0
                t_delta[k] = np.inf
                t_max[k] = np.inf
        while True:
            if 0 <= idx[0] < nx and 0 <= idx[1] < ny and 0 <= idx[2] < nz:
                if occ[idx[0], idx[1], idx[2]]:
                    out[r] = True
                    break
            axis = 0
            if t_max[1] < t_max[axis]:
                axis = 1
            if t_max[2] < t_max[axis]:
                axis = 2
            if t_max[axis] > 1.0:
                break
            idx[axis] += step[axis]
            t_max[axis] += t_delta[axis]
    return out


def segments_blocked(
    occupied: npt.NDArray[np.bool_],
    origin_m: npt.NDArray[np.float64],
    voxel_m: float,
    starts_m: npt.NDArray[np.float64],
    ends_m: npt.NDArray[np.float64],
) -> npt.NDArray[np.bool_]:
    """Whether each segment ``starts_m[i] -> ends_m[i]`` passes through an occupied voxel."""
    if len(starts_m) == 0:
        return np.zeros(0, dtype=bool)
    return _walk_blocked(
        np.ascontiguousarray(occupied),
        np.ascontiguousarray(origin_m, dtype=np.float64),
        float(voxel_m),
        np.ascontiguousarray(starts_m, dtype=np.float64),
        np.ascontiguousarray(ends_m, dtype=np.float64),
    )


def _enclosed_count(occ: npt.NDArray[np.bool_]) -> npt.NDArray[np.uint8]:
    """Per voxel, how many of the six axis directions meet an occupied voxel."""
    count = np.zeros(occ.shape, dtype=np.uint8)
    for axis in range(3):
        fwd = np.maximum.accumulate(occ, axis=axis)
        bwd = np.flip(np.maximum.accumulate(np.flip(occ, axis=axis), axis=axis), axis=axis)
        count += fwd.astype(np.uint8)
        count += bwd.astype(np.uint8)
    return count


@dataclass(frozen=True)
class OccupancyMap:
    """Voxel grid over the cloud (index ``floor((p - origin_m) / voxel_m)``) and its free space."""

    origin_m: npt.NDArray[np.float64]
    voxel_m: float
    occupied: npt.NDArray[np.bool_]
    thick: npt.NDArray[np.bool_]
    free: npt.NDArray[np.bool_]
    tree: cKDTree
    centroid_m: npt.NDArray[np.float64]

    @property
    def shape(self) -> tuple[int, int, int]:
        """Voxel counts along x, y, z."""
        return self.occupied.shape  # type: ignore[return-value]

    def index(self, points_m: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.bool_]]:
        """Voxel indices of the points and whether each lies inside the grid."""
        idx = np.floor((np.atleast_2d(points_m) - self.origin_m) / self.voxel_m).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < np.asarray(self.shape)), axis=1)
        return idx, inside

    def in_free_space(self, points_m: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """Whether each point lies in the building's free space (see the module docstring)."""
        idx, inside = self.index(points_m)
        out = np.zeros(len(idx), dtype=bool)
        ii = idx[inside]
        out[inside] = self.free[ii[:, 0], ii[:, 1], ii[:, 2]]
        return out

    def clearance_m(self, points_m: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Exact distance from each point to the nearest cloud point."""
        dist, _ = self.tree.query(np.atleast_2d(points_m), k=1)
        return np.asarray(dist, dtype=np.float64)

    def blocked(self, starts_m: npt.NDArray[np.float64], ends_m: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """Whether each segment crosses an occupied voxel of the thickened (dilated) grid."""
        return segments_blocked(self.thick, self.origin_m, self.voxel_m, starts_m, ends_m)


def build_occupancy(
    points_m: npt.NDArray[np.float64],
    *,
    voxel_m: float,
    clearance_m: float,
    min_enclosed_directions: int = 5,
    seed_m: npt.NDArray[np.float64] | None = None,
) -> OccupancyMap:
    """Occupancy map of the cloud; the voxel grows if the grid would exceed 40 M voxels."""
    pts = np.asarray(points_m, dtype=np.float64)
    pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 3:
        raise PlannerError(f"the cloud has {len(pts)} finite points; at least 3 are needed")
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    extent = hi - lo
    volume = float(np.prod(extent + 2 * _PAD_VOXELS * voxel_m))
    if volume / voxel_m**3 > _MAX_VOXELS:
        voxel_m = (volume / _MAX_VOXELS) ** (1.0 / 3.0) * 1.01
    origin = lo - _PAD_VOXELS * voxel_m
    shape = np.floor((hi - origin) / voxel_m).astype(np.int64) + 1 + _PAD_VOXELS
    occupied = np.zeros(tuple(shape), dtype=bool)
    idx = np.floor((pts - origin) / voxel_m).astype(np.int64)
    occupied[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    thick = ndimage.binary_dilation(occupied, structure=np.ones((3, 3, 3), dtype=bool))
    enclosed = _enclosed_count(occupied) >= min_enclosed_directions
    distance = ndimage.distance_transform_edt(~occupied) * voxel_m
    cspace = enclosed & ~occupied & (distance >= max(clearance_m - voxel_m, 0.0))
    labels, count = ndimage.label(cspace)
    free = np.zeros_like(cspace)
    if count:
        chosen = 0
        if seed_m is not None:
            s = np.floor((np.asarray(seed_m) - origin) / voxel_m).astype(np.int64)
            if np.all((s >= 0) & (s < shape)):
                chosen = int(labels[s[0], s[1], s[2]])
            if chosen == 0:
                raise PlannerError(f"free_space_seed_m {tuple(seed_m)} is not in the cloud's free space")
        else:
            sizes = np.bincount(labels.ravel())
            sizes[0] = 0
            chosen = int(sizes.argmax())
        free = labels == chosen
    return OccupancyMap(
        origin_m=origin,
        voxel_m=float(voxel_m),
        occupied=occupied,
        thick=thick,
        free=free,
        tree=cKDTree(pts),
        centroid_m=pts.mean(axis=0),
    )
