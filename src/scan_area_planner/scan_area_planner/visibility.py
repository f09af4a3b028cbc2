"""Pointing and visibility of a rectangle from candidate viewpoints.

Yaw turns the sensor towards the rectangle centre (radians about +z, ENU, 0 = +x); pitch
is the gimbal elevation of the line of sight (positive up), clipped to the sensor's reach.
A viewpoint sees the rectangle when its corners and centre fall inside the field of view so
pointed and the segments to them cross no occupied voxel before the slab of ``slab_m`` in
front of the plane (where the wall around the hole itself lives).
"""

from __future__ import annotations

import math

import numpy as np
import numpy.typing as npt

from scan_area_planner.config import SensorModel
from scan_area_planner.occupancy import OccupancyMap
from scan_area_planner.rectangles import Rectangle

__all__ = ["in_field_of_view", "occluded", "occluded_targets", "pointing"]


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
) -> npt.NDArray[np.bool_]:
    """Whether any segment from a position to the rectangle's corners or centre is blocked.

    Each segment is cut where it enters the slab ``slab_m`` thick in front of the plane.
    """
    m = len(positions_m)
    targets = np.broadcast_to(rect.targets_m, (m, 5, 3))
    normals = np.broadcast_to(rect.normal, (m, 3))
    return occluded_targets(positions_m, targets, normals, occupancy, slab_m=slab_m)


def occluded_targets(
    positions_m: npt.NDArray[np.float64],
    targets_m: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64],
    occupancy: OccupancyMap,
    *,
    slab_m: float,
) -> npt.NDArray[np.bool_]:
    """Per position (M x 3): is a segment to one of its targets (M x K x 3) blocked?

    ``normals`` (M x 3) are the target planes' open-side normals that place the slab.
    """
    m, k = targets_m.shape[:2]
    if m == 0:
        return np.zeros(0, dtype=bool)
    starts = np.repeat(positions_m, k, axis=0)
    ends = targets_m.reshape(-1, 3)
    height = np.einsum("ij,ij->i", starts - ends, np.repeat(normals, k, axis=0))
    keep = np.clip(1.0 - slab_m / np.maximum(height, 1e-9), 0.0, 1.0)
    cut_ends = starts + (ends - starts) * keep[:, None]
    return np.asarray(occupancy.blocked(starts, cut_ends).reshape(m, k).any(axis=1), dtype=bool)
