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

__all__ = ["in_field_of_view", "occluded", "pointing"]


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
    """Whether all ``points_m`` (K x 3) lie in the FOV of every pointed sensor (M positions)."""
    cy, sy = np.cos(yaw_rad)[:, None], np.sin(yaw_rad)[:, None]
    cp, sp = np.cos(pitch_rad)[:, None], np.sin(pitch_rad)[:, None]
    d = points_m[None, :, :] - positions_m[:, None, :]
    dx, dy, dz = d[..., 0], d[..., 1], d[..., 2]
    forward = cp * (cy * dx + sy * dy) + sp * dz
    left = -sy * dx + cy * dy
    up = -sp * (cy * dx + sy * dy) + cp * dz
    elevation = np.degrees(np.arctan2(up, np.hypot(forward, left)))
    ok = np.abs(elevation) <= sensor.vertical_fov_deg / 2.0 + 1e-9
    if not sensor.spinning:
        azimuth = np.degrees(np.arctan2(left, forward))
        ok &= np.abs(azimuth) <= sensor.horizontal_fov_deg / 2.0 + 1e-9
    return ok.all(axis=1)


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
    targets = rect.targets_m
    m, k = len(positions_m), len(targets)
    if m == 0:
        return np.zeros(0, dtype=bool)
    starts = np.repeat(positions_m, k, axis=0)
    ends = np.tile(targets, (m, 1))
    height = (starts - ends) @ rect.normal
    keep = np.clip(1.0 - slab_m / np.maximum(height, 1e-9), 0.0, 1.0)
    cut_ends = starts + (ends - starts) * keep[:, None]
    blocked = occupancy.blocked(starts, cut_ends)
    return blocked.reshape(m, k).any(axis=1)
