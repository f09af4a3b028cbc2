"""The planner's view of the shared occupancy model: flight clearance, building free space, sensor sight.

Clearance is :mod:`holefill.occupancy`'s, the one the flight planner flies with: a viewpoint
is clear when its cell of the flight grid (default cell size and margin, the planner's
``clearance_m``) is free, and it also keeps an exact distance to every cloud point. The
building's free space is the connected component of free flight cells (the seed's, or the
largest) among cells enclosed by obstacles along at least ``min_enclosed_directions`` of the
six axis directions (indoors every axis line meets a wall, floor or ceiling; outside at least
two escape), so the inside of furniture or a closed-off void is not free space and every
viewpoint in it can be reached from the seed through free cells. Sensor sight walks the same
exact voxel traversal through the cloud's occupied voxels dilated by one voxel.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from holefill.errors import OccupancyError
from holefill.occupancy import GridConfig, OccupancyGrid
from scipy import ndimage
from scipy.spatial import cKDTree

from scan_area_planner.errors import PlannerError

__all__ = ["OccupancyMap", "build_occupancy"]

_MAX_VOXELS = 40_000_000
_PAD_VOXELS = 3


def _enclosed_count(occ: npt.NDArray[np.bool_]) -> npt.NDArray[np.uint8]:
    """Per cell, how many of the six axis directions meet an occupied cell."""
    count = np.zeros(occ.shape, dtype=np.uint8)
    for axis in range(3):
        fwd = np.maximum.accumulate(occ, axis=axis)
        bwd = np.flip(np.maximum.accumulate(np.flip(occ, axis=axis), axis=axis), axis=axis)
        count += fwd.astype(np.uint8)
        count += bwd.astype(np.uint8)
    return count


@dataclass(frozen=True)
class OccupancyMap:
    """Sensor-sight voxels (``voxel_m``), the flight clearance grid and the building's free cells on it."""

    voxel_m: float
    sight: OccupancyGrid
    flight: OccupancyGrid
    free: npt.NDArray[np.bool_]
    tree: cKDTree
    centroid_m: npt.NDArray[np.float64]

    def in_free_space(self, points_m: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """Whether each point lies in the building's free space (see the module docstring)."""
        idx = self.flight.index_of(points_m)
        inside = self.flight.inside(idx)
        out = np.zeros(len(idx), dtype=bool)
        ii = idx[inside]
        out[inside] = self.free[ii[:, 0], ii[:, 1], ii[:, 2]]
        return out

    def clearance_m(self, points_m: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Exact distance from each point to the nearest cloud point."""
        dist, _ = self.tree.query(np.atleast_2d(points_m), k=1)
        return np.asarray(dist, dtype=np.float64)

    def too_close(self, points_m: npt.NDArray[np.float64], clearance_m: float) -> npt.NDArray[np.bool_]:
        """Whether each point lies outside the flight grid's free cells or within ``clearance_m`` of a cloud point."""
        pts = np.atleast_2d(points_m)
        dist, _ = self.tree.query(pts, k=1, distance_upper_bound=clearance_m)
        return np.asarray((np.asarray(dist) < clearance_m) | ~self.flight.is_free(pts), dtype=bool)

    def blocked(self, starts_m: npt.NDArray[np.float64], ends_m: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """Whether each segment crosses an occupied voxel of the dilated sight grid (or leaves it)."""
        if len(starts_m) == 0:
            return np.zeros(0, dtype=bool)
        return ~self.sight.segments_free(starts_m, ends_m)


def _sight_grid(pts: npt.NDArray[np.float64], voxel_m: float) -> OccupancyGrid:
    """Occupied voxels dilated by one voxel over the cloud's box padded by a few voxels; the voxel grows past 40 M."""
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    volume = float(np.prod(hi - lo + 2 * _PAD_VOXELS * voxel_m))
    if volume / voxel_m**3 > _MAX_VOXELS:
        voxel_m = (volume / _MAX_VOXELS) ** (1.0 / 3.0) * 1.01
    origin = lo - _PAD_VOXELS * voxel_m
    shape = np.floor((hi - origin) / voxel_m).astype(np.int64) + 1 + _PAD_VOXELS
    occupied = np.zeros(tuple(shape), dtype=bool)
    idx = np.floor((pts - origin) / voxel_m).astype(np.int64)
    occupied[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    return OccupancyGrid(ndimage.maximum_filter(occupied, size=3), origin, voxel_m)


def _free_component(
    flight: OccupancyGrid, min_enclosed_directions: int, seed_m: npt.NDArray[np.float64] | None
) -> npt.NDArray[np.bool_]:
    """Free flight cells enclosed by obstacles, restricted to the seed's (its nearest free cell's) or the largest component."""
    cspace = (_enclosed_count(flight.blocked) >= min_enclosed_directions) & ~flight.blocked
    labels, count = ndimage.label(cspace)
    if seed_m is not None:
        try:
            s = flight.index_of(flight.nearest_free(seed_m))[0]
        except OccupancyError as exc:
            raise PlannerError(f"free_space_seed_m {tuple(seed_m)}: {exc}") from exc
        chosen = int(labels[s[0], s[1], s[2]])
        if chosen == 0:
            raise PlannerError(f"free_space_seed_m {tuple(seed_m)} is not in the cloud's free space")
        return np.asarray(labels == chosen)
    if count == 0:
        return np.zeros_like(cspace)
    sizes = np.bincount(labels.ravel())
    sizes[0] = 0
    return np.asarray(labels == int(sizes.argmax()))


def build_occupancy(
    points_m: npt.NDArray[np.float64],
    *,
    voxel_m: float,
    clearance_m: float,
    min_enclosed_directions: int = 5,
    seed_m: npt.NDArray[np.float64] | None = None,
) -> OccupancyMap:
    """Occupancy map of the cloud: sight voxels of ``voxel_m``, flight grid with ``clearance_m``."""
    pts = np.asarray(points_m, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise PlannerError(f"the cloud must be N x 3 points, got shape {pts.shape}")
    if not np.isfinite(pts).all():
        pts = pts[np.all(np.isfinite(pts), axis=1)]
    if len(pts) < 3:
        raise PlannerError(f"the cloud has {len(pts)} finite points; at least 3 are needed")
    sight = _sight_grid(pts, voxel_m)
    tree = cKDTree(pts, balanced_tree=False, compact_nodes=False)
    try:
        flight = OccupancyGrid.from_points(pts, GridConfig(clearance_m=clearance_m), tree)
    except OccupancyError as exc:
        raise PlannerError(str(exc)) from exc
    return OccupancyMap(
        voxel_m=sight.resolution_m,
        sight=sight,
        flight=flight,
        free=_free_component(flight, min_enclosed_directions, seed_m),
        tree=tree,
        centroid_m=pts.mean(axis=0),
    )
