"""Pointing and visibility of a rectangle from candidate viewpoints.

Yaw turns the sensor towards the rectangle centre (radians about +z, ENU, 0 = +x); pitch
is the gimbal elevation of the line of sight (positive up), clipped to the sensor's reach.
A viewpoint sees the rectangle when its targets (the points of the missing surface it holds,
else its corners and centre) fall inside the field of view so pointed and the line of sight
to each is clear: through the occupancy voxels up to the slab ``slab_m`` in front of the
plane (the voxels there hold the wall around the hole itself), and within the slab past
every scanned point farther than ``near_m`` from the plane (a cornice's front face below
its missing top, the far face of a thin slab), which the voxels cannot resolve.
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from scan_area_planner.config import SensorModel
from scan_area_planner.occupancy import OccupancyMap
from scan_area_planner.rectangles import Rectangle

__all__ = ["in_field_of_view", "near_field_blocked", "occluded", "occluded_targets", "pointing", "sight_blocked"]


def pointing(
    positions_m: npt.NDArray[np.float64], target_m: npt.NDArray[np.float64], sensor: SensorModel
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Yaw and gimbal pitch (radians) that aim the sensor from each position at ``target_m``."""
    d = target_m - positions_m
    yaw = np.arctan2(d[:, 1], d[:, 0])
    elevation = np.arctan2(d[:, 2], np.hypot(d[:, 0], d[:, 1]))
    reach = math.radians(sensor.max_pitch_deg)
    return yaw, np.clip(elevation, -reach, reach)


def in_field_of_view(
    positions_m: npt.NDArray[np.float64],
    yaw_rad: npt.NDArray[np.float64],
    pitch_rad: npt.NDArray[np.float64],
    points_m: npt.NDArray[np.float64],
    sensor: SensorModel,
) -> npt.NDArray[np.bool_]:
    """Whether all ``points_m`` (K x 3, or M x K x 3 per position) lie in each pointed FOV."""
    cy, sy = np.cos(yaw_rad)[:, None], np.sin(yaw_rad)[:, None]
    cp, sp = np.cos(pitch_rad)[:, None], np.sin(pitch_rad)[:, None]
    pts = points_m if points_m.ndim == 3 else points_m[None, :, :]
    d = pts - positions_m[:, None, :]
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    forward = cp * (cy * dx + sy * dy) + sp * dz
    left = -sy * dx + cy * dy
    up = -sp * (cy * dx + sy * dy) + cp * dz
    elevation = np.degrees(np.arctan2(up, np.hypot(forward, left)))
    ok = np.abs(elevation) <= sensor.vertical_fov_deg / 2.0 + 1e-9
    if not sensor.spinning:
        azimuth = np.degrees(np.arctan2(left, forward))
        ok &= np.abs(azimuth) <= sensor.horizontal_fov_deg / 2.0 + 1e-9
    return np.asarray(ok.all(axis=1), dtype=bool)


def occluded(
    positions_m: npt.NDArray[np.float64],
    rect: Rectangle,
    occupancy: OccupancyMap,
    *,
    slab_m: float,
    near_m: float,
) -> npt.NDArray[np.bool_]:
    """Whether the line of sight from a position to one of the rectangle's targets is blocked."""
    m = len(positions_m)
    targets = np.broadcast_to(rect.targets_m, (m, len(rect.targets_m), 3))
    normals = np.broadcast_to(rect.normal, (m, 3))
    return occluded_targets(positions_m, targets, normals, occupancy, slab_m=slab_m, near_m=near_m)


def occluded_targets(
    positions_m: npt.NDArray[np.float64],
    targets_m: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    occupancy: OccupancyMap,
    *,
    slab_m: float,
    near_m: float,
) -> npt.NDArray[np.bool_]:
    """Per position (M x 3): is the line of sight to one of its targets (M x K x 3) blocked?

    ``normals`` (M x 3) are the target planes' open-side normals that place the slab.
    """
    m, k = targets_m.shape[:2]
    if m == 0:
        return np.zeros(0, dtype=bool)
    blocked = sight_blocked(
        np.repeat(positions_m, k, axis=0), targets_m.reshape(-1, 3), np.repeat(normals, k, axis=0),
        occupancy, slab_m=slab_m, near_m=near_m,
    )
    return np.asarray(blocked.reshape(m, k).any(axis=1), dtype=bool)


def sight_blocked(
    starts_m: npt.NDArray[np.float64],
    targets_m: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    occupancy: OccupancyMap,
    *,
    slab_m: float,
    near_m: float,
) -> npt.NDArray[np.bool_]:
    """Whether each line of sight start -> target (N x 3 each) is blocked (module docstring).

    The voxel walk stops where the line enters the slab; :func:`near_field_blocked` checks the
    rest against the cloud points, with half a voxel as the points' reach.
    """
    height = np.einsum("ij,ij->i", starts_m - targets_m, normals)
    keep = np.clip(1.0 - slab_m / np.maximum(height, 1e-9), 0.0, 1.0)
    blocked = occupancy.blocked(starts_m, starts_m + (targets_m - starts_m) * keep[:, None])
    clear = np.flatnonzero(~blocked)
    if len(clear):
        blocked[clear] = near_field_blocked(
            starts_m[clear], targets_m[clear], normals[clear], occupancy.tree,
            near_m=near_m, slab_m=slab_m, radius_m=0.5 * occupancy.voxel_m,
        )
    return np.asarray(blocked, dtype=bool)


def near_field_blocked(
    starts_m: npt.NDArray[np.float64],
    targets_m: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    points: cKDTree,
    *,
    near_m: float,
    slab_m: float,
    radius_m: float,
    max_stretch_m: float = 1.0,
) -> npt.NDArray[np.bool_]:
    """Whether a cloud point lies within ``radius_m`` of the stretch of each line of sight that
    runs less than ``slab_m`` in front of its target's plane (at most ``max_stretch_m`` long).

    Points less than ``near_m`` in front of the plane (the hole's rim, the plane fit's
    scatter) or behind it never block.
    """
    out = np.zeros(len(starts_m), dtype=bool)
    if not len(starts_m):
        return out
    delta = starts_m - targets_m
    length = np.linalg.norm(delta, axis=1)
    ways = delta / np.maximum(length, 1e-12)[:, None]
    rise = np.einsum("ij,ij->i", ways, normals)
    stretch = np.minimum(np.minimum(slab_m / np.maximum(rise, 1e-9), length), max_stretch_m)
    keys, group = np.unique(np.hstack([targets_m, normals]), axis=0, return_inverse=True)
    group = group.ravel()
    order = np.argsort(group, kind="stable")
    bounds = np.searchsorted(group[order], np.arange(len(keys) + 1))
    # one ball per target around the middle of the slab in front of it holds every stretch
    centres = keys[:, :3] + 0.5 * slab_m * keys[:, 3:]
    ends = targets_m + ways * stretch[:, None]
    reach = np.zeros(len(keys))
    np.maximum.at(reach, group, np.linalg.norm(ends - centres[group], axis=1))
    for g, idx in enumerate(points.query_ball_point(centres, reach + radius_m)):
        if not idx:
            continue
        rel = points.data[idx] - keys[g, :3]
        height = rel @ keys[g, 3:]
        rel = rel[(height > near_m) & (height <= slab_m + radius_m)]
        if not len(rel):
            continue
        lines = order[bounds[g]:bounds[g + 1]]
        along = rel @ ways[lines].T
        gap2 = np.einsum("ij,ij->i", rel, rel)[:, None] - along**2
        hit = (along > 0.0) & (along <= stretch[lines][None, :]) & (gap2 <= radius_m**2)
        out[lines] = hit.any(axis=0)
    return out
