"""Ouster OS0-64 class spinning LiDAR and the world it scans (a mesh, or flat ground at z = 0).

A scan is taken at one instant (the header stamp) from the body pose at that instant; the
sensor frame ``lidar`` coincides with the body FLU frame (``base_link``) of the ground-truth
odometry, so ``p_map = R(q_odom) p_lidar + t_odom`` with the odometry of the same stamp.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Protocol

import numpy as np
import numpy.typing as npt

from uav_sim_bridge.raycast import MeshRaycaster, RayHits

__all__ = ["GroundPlane", "LidarConfig", "LidarScan", "LidarScanner", "RayCaster"]


class RayCaster(Protocol):
    """Anything that casts rays in the map frame like :class:`MeshRaycaster`."""

    def cast(self, origins: npt.ArrayLike, directions: npt.ArrayLike, max_range_m: float = np.inf) -> RayHits:
        """First hits of unit-direction rays (map ENU)."""


class GroundPlane:
    """Open space: the infinite plane z = ``height_m`` (map ENU), as PX4 SIH flies over."""

    def __init__(self, height_m: float = 0.0) -> None:
        self.height_m = height_m

    def cast(self, origins: npt.ArrayLike, directions: npt.ArrayLike, max_range_m: float = np.inf) -> RayHits:
        """Analytic ray/plane intersection (rays from below the plane or pointing up miss)."""
        d = np.asarray(directions, dtype=np.float64).reshape(-1, 3)
        o = np.broadcast_to(np.asarray(origins, dtype=np.float64).reshape(-1, 3), d.shape)
        dz = d[:, 2]
        height = o[:, 2] - self.height_m
        with np.errstate(divide="ignore", invalid="ignore"):
            t = np.where((dz < -1e-12) & (height >= 0.0), height / -dz, np.inf)
        t[t > max_range_m] = np.inf
        hit = np.isfinite(t)
        normal = np.zeros_like(d)
        normal[hit, 2] = 1.0
        return RayHits(distance_m=t, normal=normal, triangle_id=np.where(hit, 0, -1).astype(np.int64))


@dataclass(frozen=True)
class LidarConfig:
    """Ouster OS0-64 class sensor: 64 beams over 90 deg, 512/1024/2048 columns, 10 Hz."""

    channels: int = 64
    columns: int = 1024
    vertical_fov_deg: float = 90.0
    rate_hz: float = 10.0
    max_range_m: float = 2.0
    min_range_m: float = 0.3
    range_noise_std_m: float = 0.01
    seed: int = 0

    def __post_init__(self) -> None:
        if not 1 <= self.channels <= 256:
            raise ValueError(f"channels must be 1..256, got {self.channels}")
        if self.columns not in (512, 1024, 2048):
            raise ValueError(f"columns must be 512, 1024 or 2048 (Ouster modes), got {self.columns}")
        if not 0.0 < self.vertical_fov_deg <= 180.0:
            raise ValueError(f"vertical_fov_deg must be in (0, 180], got {self.vertical_fov_deg}")
        if not 0.0 < self.rate_hz <= 20.0:
            raise ValueError(f"rate_hz must be in (0, 20], got {self.rate_hz}")
        if not 0.0 <= self.min_range_m < self.max_range_m:
            raise ValueError(f"need 0 <= min_range_m < max_range_m, got {self.min_range_m}, {self.max_range_m}")
        if not (math.isfinite(self.range_noise_std_m) and self.range_noise_std_m >= 0.0):
            raise ValueError(f"range_noise_std_m must be >= 0, got {self.range_noise_std_m}")

    @property
    def rays_per_scan(self) -> int:
        """Beams times columns."""
        return self.channels * self.columns


@dataclass(frozen=True)
class LidarScan:
    """The returns of one scan in the sensor frame (FLU, metres), with ring and intensity."""

    stamp_ns: int
    points_sensor_m: npt.NDArray[np.float32]
    ring: npt.NDArray[np.uint16]
    intensity: npt.NDArray[np.float32]
    rays_cast: int


class LidarScanner:
    """Casts one scan from a pose against a :class:`RayCaster`."""

    def __init__(self, config: LidarConfig, world: RayCaster | MeshRaycaster) -> None:
        self.config = config
        self.world = world
        self._rng = np.random.default_rng(config.seed)
        half = math.radians(config.vertical_fov_deg) / 2.0
        elevation = np.linspace(half, -half, config.channels)  # ring 0 is the top beam, as Ouster
        azimuth = np.linspace(0.0, 2.0 * math.pi, config.columns, endpoint=False)
        el, az = np.meshgrid(elevation, azimuth, indexing="ij")
        self._dirs_sensor = np.stack(
            [np.cos(el) * np.cos(az), np.cos(el) * np.sin(az), np.sin(el)], axis=-1
        ).reshape(-1, 3)
        self._rings = np.repeat(np.arange(config.channels, dtype=np.uint16), config.columns)

    def scan(self, stamp_ns: int, position_map_m: npt.ArrayLike, rotation_map_sensor: npt.ArrayLike) -> LidarScan:
        """Scan from ``position_map_m`` with the sensor-to-map rotation matrix (3 x 3)."""
        cfg = self.config
        rotation = np.asarray(rotation_map_sensor, dtype=np.float64)
        directions_map = self._dirs_sensor @ np.ascontiguousarray(rotation.T)
        hits = self.world.cast(np.asarray(position_map_m, dtype=np.float64).reshape(1, 3), directions_map,
                               cfg.max_range_m)
        distance = hits.distance_m
        keep = np.isfinite(distance) & (distance >= cfg.min_range_m)
        idx = np.flatnonzero(keep)
        rng = distance[idx]
        if cfg.range_noise_std_m > 0.0:
            rng = rng + self._rng.normal(0.0, cfg.range_noise_std_m, size=len(idx))
        dirs = self._dirs_sensor[idx]
        points = (dirs * rng[:, None]).astype(np.float32)
        cos_incidence = np.abs(np.einsum("ij,ij->i", hits.normal[idx], directions_map[idx]))
        intensity = (100.0 * cos_incidence).astype(np.float32)
        return LidarScan(stamp_ns, points, self._rings[idx], intensity, len(distance))
