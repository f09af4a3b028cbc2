"""The missing surface of a hole: where on its plane it lies, which side it faces, what to aim at.

A hole's plane and bounding rectangle say little about where the unscanned surface is: the
loop of a cornice top runs along the lip and up the wall behind it, so its rectangle (and
its centroid) lie mostly in open air. The missing surface is the part of the plane inside
the boundary loop projected onto it: :func:`surface_points` grids it. The plane's open side
(:func:`orient_open_side`) is the side from which the building's free space sees those
points; the points a viewpoint must see (:func:`tile_targets`) are taken from them too, so
the visibility checks test the surface that is missing rather than the rectangle's corners.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from scan_area_planner.config import PlannerConfig
from scan_area_planner.occupancy import OccupancyMap
from scan_area_planner.rectangles import Rectangle, inside_polygon, plane_basis
from scan_area_planner.region_sampling import farthest_point_subset
from scan_area_planner.scan_region import fibonacci_hemisphere
from scan_area_planner.visibility import sight_blocked

__all__ = [
    "TARGETS_PER_TILE",
    "orient_open_side",
    "surface_points",
    "tile_targets",
]

#: Points each footprint tile asks a viewpoint to see (as many as a rectangle's corners and centre).
TARGETS_PER_TILE = 5
_MAX_GRID_POINTS = 20_000
_MIN_GRID_POINTS = 20
_CHUNK_ENTRIES = 4_000_000
_SIDE_POINTS = 16
_SIDE_DIRECTIONS = 64
_SIDE_DISTANCES = 3


def surface_points(
    loop_m: npt.NDArray[np.float64],
    plane_point_m: npt.NDArray[np.float64],
    normal: npt.NDArray[np.float64],
    *,
    spacing_m: float,
) -> npt.NDArray[np.float64]:
    """Grid points (M x 3, map ENU) of the plane inside the ordered loop projected onto it.

    The grid is ``spacing_m`` apart (coarser when the loop's extent would need more than
    20 000 points, finer, down to a quarter, while fewer than 20 fall inside a thin loop).
    Points whose four grid neighbours are inside too are preferred: they keep off the rim.
    A loop thinner than every grid gives the loop itself projected onto the plane.
    """
    u, v = plane_basis(normal)
    rel = loop_m - plane_point_m
    uv = np.stack([rel @ u, rel @ v], axis=1)
    lo, hi = uv.min(axis=0), uv.max(axis=0)
    extent = np.maximum(hi - lo, 1e-9)
    step = max(spacing_m, math.sqrt(float(extent[0] * extent[1]) / _MAX_GRID_POINTS))
    chosen = uv
    for _ in range(3):
        grid, inside = _grid_inside(uv, lo, extent, step)
        interior = inside.copy()
        interior[1:, :] &= inside[:-1, :]
        interior[:-1, :] &= inside[1:, :]
        interior[:, 1:] &= inside[:, :-1]
        interior[:, :-1] &= inside[:, 1:]
        interior[[0, -1], :] = False
        interior[:, [0, -1]] = False
        keep = interior if interior.any() else inside
        if keep.any():
            chosen = grid[keep.ravel()]
        if keep.sum() >= _MIN_GRID_POINTS or np.prod(extent / step) * 4 > _MAX_GRID_POINTS:
            break
        step /= 2.0
    return np.asarray(plane_point_m + chosen[:, :1] * u + chosen[:, 1:] * v, dtype=np.float64)


def _grid_inside(
    uv: npt.NDArray[np.float64], lo: npt.NDArray[np.float64], extent: npt.NDArray[np.float64], step: float
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """A grid ``step`` apart centred on the box ``lo + [0, extent]`` (P x 2) and which of it the polygon holds (nu x nv)."""
    nu, nv = (np.floor(extent / step).astype(np.int64) + 1).tolist()
    gu = lo[0] + 0.5 * (extent[0] - (nu - 1) * step) + np.arange(nu) * step
    gv = lo[1] + 0.5 * (extent[1] - (nv - 1) * step) + np.arange(nv) * step
    grid = np.stack(np.meshgrid(gu, gv, indexing="ij"), axis=-1).reshape(-1, 2)
    rows = max(1, _CHUNK_ENTRIES // max(len(uv), 1))
    inside = np.concatenate([inside_polygon(grid[i:i + rows], uv) for i in range(0, len(grid), rows)])
    return grid, inside.reshape(nu, nv)


def tile_targets(
    tile: Rectangle, surface_m: npt.NDArray[np.float64], rim_m: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64] | None:
    """The :data:`TARGETS_PER_TILE` points of the missing surface a viewpoint of ``tile`` must see.

    The surface points inside the tile, spread from the one nearest its centre outwards; a
    tile holding fewer takes the rim points inside it (projected onto the plane) too. ``None``
    when the tile holds neither (its corners and centre stay the targets).
    """
    found = []
    for points in (surface_m, rim_m):
        if len(points):
            local = tile.to_local(points)[:, :2]
            found.append(local[(np.abs(local[:, 0]) <= tile.half_width_m) & (np.abs(local[:, 1]) <= tile.half_height_m)])
        if sum(len(f) for f in found) >= TARGETS_PER_TILE:
            break
    flat = np.vstack(found) if found else np.empty((0, 2))
    if not len(flat):
        return None
    first = int(np.argmin(np.einsum("ij,ij->i", flat, flat)))
    chosen = flat[np.resize(farthest_point_subset(flat, TARGETS_PER_TILE, first), TARGETS_PER_TILE)]
    return np.asarray(tile.center_m + chosen[:, :1] * tile.u_axis + chosen[:, 1:] * tile.v_axis, dtype=np.float64)


def _side_scores(
    surface_m: npt.NDArray[np.float64],
    normal: npt.NDArray[np.float64],
    occupancy: OccupancyMap,
    config: PlannerConfig,
    slab_m: float,
) -> tuple[int, int]:
    """Free probes in front of ``normal`` that see the surface points, and the free probes.

    Probes lie in the directions a viewpoint may see the surface from: at least the
    incidence limit above the plane.
    """
    directions = fibonacci_hemisphere(_SIDE_DIRECTIONS)
    directions = directions[directions[:, 2] >= math.sin(math.radians(config.min_incidence_deg))]
    distances = np.linspace(config.d_min_m, config.d_max_m, _SIDE_DISTANCES)
    u, v = plane_basis(normal)
    offsets = ((directions @ np.stack([u, v, normal]))[None, :, :] * distances[:, None, None]).reshape(-1, 3)
    probes = (surface_m[:, None, :] + offsets[None, :, :]).reshape(-1, 3)
    owner = np.repeat(np.arange(len(surface_m)), len(offsets))
    in_free = occupancy.in_free_space(probes)
    seen = 0
    if in_free.any():
        blocked = sight_blocked(
            probes[in_free], surface_m[owner[in_free]], np.broadcast_to(normal, (int(in_free.sum()), 3)),
            occupancy, slab_m=slab_m, near_m=config.ransac_threshold_m,
        )
        seen = int((~blocked).sum())
    return seen, int(in_free.sum())


def orient_open_side(
    surface_m: npt.NDArray[np.float64],
    normal: npt.NDArray[np.float64],
    occupancy: OccupancyMap,
    config: PlannerConfig,
    slab_m: float,
) -> npt.NDArray[np.float64]:
    """The plane normal turned towards the open side: the side the missing surface faces.

    For up to 16 spread points of the missing surface (``surface_m``) and each side, probes
    between d_min and d_max at no less than the incidence limit count when they lie in the building's free space and their line
    of sight to the point is clear (:func:`~scan_area_planner.visibility.sight_blocked`: a
    ledge's front face or a slab's far face blocks the side behind the surface). The side
    with more wins; ties fall back to free probes alone, then to the side facing the cloud's
    centroid.
    """
    pick = farthest_point_subset(surface_m, _SIDE_POINTS)
    points = surface_m[pick]
    seen, free = [], []
    for sign in (1.0, -1.0):
        s, f = _side_scores(points, sign * normal, occupancy, config, slab_m)
        seen.append(s)
        free.append(f)
    for scores in (seen, free):
        if scores[0] != scores[1]:
            return normal if scores[0] > scores[1] else -normal
    towards = float((occupancy.centroid_m - points.mean(axis=0)) @ normal)
    return normal if towards >= 0.0 else -normal
