"""Voxel occupancy of the cloud: clearance, building free space and ray visibility through voxels.

Occupied voxels hold cloud points. The building's free space is the set of empty voxels
enclosed by occupied ones along at least ``min_enclosed_directions`` of the six axis
directions (indoors every axis line meets a wall, floor or ceiling; outside at least two
escape), restricted to one connected component of the configuration space (cells at least
half the clearance from occupied ones, in chessboard distance), so that the inside of furniture or a closed-off void is not
free space (computed on a grid twice as coarse). Visibility probes each segment every half
voxel through the occupancy dilated by one voxel, vectorised in numpy.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.spatial import cKDTree

from scan_area_planner.errors import PlannerError

__all__ = ["OccupancyMap", "build_occupancy", "segments_blocked"]

_MAX_VOXELS = 40_000_000
_PROBES_PER_CHUNK = 2_000_000
_COARSE = 2
_PAD_VOXELS = 3


def segments_blocked(
    occupied: npt.NDArray[np.bool_],
    origin_m: npt.NDArray[np.float64],
    voxel_m: float,
    starts_m: npt.NDArray[np.float64],
    ends_m: npt.NDArray[np.float64],
) -> npt.NDArray[np.bool_]:
    """Whether each segment ``starts_m[i] -> ends_m[i]`` passes through an occupied voxel.

    Each segment is probed every half voxel (end points included), vectorised in chunks; on
    the dilated grid this catches every obstacle the segment passes within a voxel of.
    """
    n = len(starts_m)
    out = np.zeros(n, dtype=bool)
    if n == 0:
        return out
    shape = np.asarray(occupied.shape)
    flat = occupied.ravel()
    strides = np.array([occupied.shape[1] * occupied.shape[2], occupied.shape[2], 1], dtype=np.int64)
    delta = ends_m - starts_m
    steps = np.ceil(np.linalg.norm(delta, axis=1) / (0.5 * voxel_m)).astype(np.int64) + 1
    first = 0
    while first < n:
        last = first + max(1, int(np.searchsorted(np.cumsum(steps[first:]), _PROBES_PER_CHUNK)))
        last = min(last, n)
        counts = steps[first:last]
        owner = np.repeat(np.arange(first, last), counts)
        offsets = np.arange(owner.size) - np.repeat(np.cumsum(counts) - counts, counts)
        frac = offsets / np.maximum(np.repeat(counts, counts) - 1, 1)
        probes = starts_m[owner] + delta[owner] * frac[:, None]
        idx = np.floor((probes - origin_m) / voxel_m).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < shape), axis=1)
        hit = np.zeros(owner.size, dtype=bool)
        hit[inside] = flat[idx[inside] @ strides]
        out[first:last] = np.bincount(owner[hit] - first, minlength=last - first) > 0
        first = last
    return out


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
    """Voxel grid over the cloud (index ``floor((p - origin_m) / voxel_m)``) and its free space
    (a grid of ``free_voxel_m`` cells from the same origin)."""

    origin_m: npt.NDArray[np.float64]
    voxel_m: float
    occupied: npt.NDArray[np.bool_]
    thick: npt.NDArray[np.bool_]
    free: npt.NDArray[np.bool_]
    free_voxel_m: float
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
        idx = np.floor((np.atleast_2d(points_m) - self.origin_m) / self.free_voxel_m).astype(np.int64)
        inside = np.all((idx >= 0) & (idx < np.asarray(self.free.shape)), axis=1)
        out = np.zeros(len(idx), dtype=bool)
        ii = idx[inside]
        out[inside] = self.free[ii[:, 0], ii[:, 1], ii[:, 2]]
        return out

    def clearance_m(self, points_m: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Exact distance from each point to the nearest cloud point."""
        dist, _ = self.tree.query(np.atleast_2d(points_m), k=1)
        return np.asarray(dist, dtype=np.float64)

    def too_close(self, points_m: npt.NDArray[np.float64], clearance_m: float) -> npt.NDArray[np.bool_]:
        """Whether some cloud point lies closer than ``clearance_m`` to each point."""
        dist, _ = self.tree.query(np.atleast_2d(points_m), k=1, distance_upper_bound=clearance_m)
        return np.asarray(dist) < clearance_m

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
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise PlannerError(f"the cloud must be N x 3 points, got shape {pts.shape}")
    if not np.isfinite(pts).all():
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
    thick = ndimage.maximum_filter(occupied, size=3)
    coarse_m = _COARSE * voxel_m
    cshape = np.floor((hi - origin) / coarse_m).astype(np.int64) + 1 + _PAD_VOXELS
    coarse = np.zeros(tuple(cshape), dtype=bool)
    cidx = idx // _COARSE
    coarse[cidx[:, 0], cidx[:, 1], cidx[:, 2]] = True
    enclosed = _enclosed_count(coarse) >= min_enclosed_directions
    # (chessboard distance - 1) cells is the least gap between a cell and the nearest occupied
    # one; half the clearance keeps doorways the drone fits through connected
    gap_m = (ndimage.distance_transform_cdt(~coarse, metric="chessboard") - 1) * coarse_m
    cspace = enclosed & ~coarse & (gap_m >= 0.5 * clearance_m)
    labels, count = ndimage.label(cspace)
    free = np.zeros_like(cspace)
    if count:
        chosen = 0
        if seed_m is not None:
            s = np.floor((np.asarray(seed_m) - origin) / coarse_m).astype(np.int64)
            if np.all((s >= 0) & (s < cshape)):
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
        free_voxel_m=float(coarse_m),
        tree=cKDTree(pts, balanced_tree=False, compact_nodes=False),
        centroid_m=pts.mean(axis=0),
    )
