"""Sensor model and planner parameters: frozen, validated dataclasses (units in the names)."""

from __future__ import annotations

import math
from dataclasses import dataclass

__all__ = ["PlannerConfig", "SensorModel"]


@dataclass(frozen=True)
class SensorModel:
    """Field of view of the scanning sensor; defaults describe an Ouster OS0-64 class LiDAR.

    ``horizontal_fov_deg`` spans azimuth about the sensor's up axis (360 = spinning LiDAR),
    ``vertical_fov_deg`` spans elevation; ``max_pitch_deg`` is the gimbal's reach (0 = the
    sensor is rigidly mounted level and only the drone's yaw points it).
    """

    name: str = "ouster_os0_64"
    horizontal_fov_deg: float = 360.0
    vertical_fov_deg: float = 90.0
    max_pitch_deg: float = 0.0
    max_range_m: float = 50.0

    def __post_init__(self) -> None:
        if not 0.0 < self.horizontal_fov_deg <= 360.0:
            raise ValueError(f"horizontal_fov_deg must be in (0, 360], got {self.horizontal_fov_deg}")
        if not 0.0 < self.vertical_fov_deg < 180.0:
            raise ValueError(f"vertical_fov_deg must be in (0, 180), got {self.vertical_fov_deg}")
        if not 0.0 <= self.max_pitch_deg <= 90.0:
            raise ValueError(f"max_pitch_deg must be in [0, 90], got {self.max_pitch_deg}")
        if not self.max_range_m > 0.0:
            raise ValueError(f"max_range_m must be positive, got {self.max_range_m}")

    @classmethod
    def ouster_os0_64(cls) -> SensorModel:
        """Spinning LiDAR: 360 deg azimuth, 90 deg vertical, level mount."""
        return cls()

    @classmethod
    def camera(
        cls, horizontal_fov_deg: float = 70.0, vertical_fov_deg: float = 50.0, max_pitch_deg: float = 90.0
    ) -> SensorModel:
        """Camera-like sensor (default 70 x 50 deg) on a pitching gimbal."""
        return cls(
            name="camera",
            horizontal_fov_deg=horizontal_fov_deg,
            vertical_fov_deg=vertical_fov_deg,
            max_pitch_deg=max_pitch_deg,
            max_range_m=20.0,
        )

    @property
    def spinning(self) -> bool:
        """True when the sensor sees all azimuths at once."""
        return self.horizontal_fov_deg >= 360.0

    def footprint_m(self, distance_m: float, min_incidence_deg: float) -> tuple[float, float]:
        """Width and height of the patch a plane at ``distance_m`` shows to one scan (thesis 4.2.3).

        Each half-angle is the FOV half-angle capped at ``90 - phi``: beyond that the surface is
        seen at less than the minimum incidence angle, which bounds a 360 deg LiDAR's footprint.
        """
        cap_deg = 90.0 - min_incidence_deg
        half_w = math.radians(min(self.horizontal_fov_deg / 2.0, cap_deg))
        half_h = math.radians(min(self.vertical_fov_deg / 2.0, cap_deg))
        return 2.0 * distance_m * math.tan(half_w), 2.0 * distance_m * math.tan(half_h)


def _check_positive(name: str, value: float) -> None:
    if not value > 0.0:
        raise ValueError(f"{name} must be positive, got {value}")


@dataclass(frozen=True)
class PlannerConfig:
    """Parameters of :func:`scan_area_planner.pipeline.plan_scan_areas` (metres, degrees).

    ``geofence_m`` is empty (no fence) or ``(xmin, ymin, zmin, xmax, ymax, zmax)`` in map ENU.
    A footprint rectangle none of whose samples the sensor can frame (e.g. a floor patch under
    a level LiDAR) or whose region is empty is halved along each side longer than
    ``2 * min_split_m``, at most ``max_split_depth`` times.
    A viewpoint keeps ``clearance_m + clearance_margin_m`` from every cloud point: the margin
    covers range noise and the gaps between points, where the true surface may lie closer.
    ``obstacle_checks=False`` reproduces the thesis, which assumed no obstacles: samples are
    then filtered by the geofence only (no clearance, free-space, FOV or occlusion checks).
    ``free_space_seed_m`` is empty (take the largest free component) or a point inside the
    space the drone flies in (e.g. the spawn); viewpoints outside its component are dropped.
    """

    d_min_m: float = 1.0
    d_max_m: float = 3.0
    min_incidence_deg: float = 30.0
    clearance_m: float = 0.5
    clearance_margin_m: float = 0.05
    sample_spacing_m: float = 0.75
    interior_layers: int = 1
    boundary_margin_m: float = 0.05
    max_samples_per_cluster: int = 60
    ransac_iterations: int = 1000
    ransac_threshold_m: float = 0.05
    planar_inlier_ratio: float = 0.85
    max_planes_per_hole: int = 3
    min_plane_points: int = 6
    min_rectangle_m: float = 0.1
    min_split_m: float = 0.3
    max_split_depth: int = 3
    seed: int = 0
    voxel_size_m: float = 0.1
    min_enclosed_directions: int = 5
    geofence_m: tuple[float, ...] = ()
    free_space_seed_m: tuple[float, ...] = ()
    share_viewpoints: bool = True
    obstacle_checks: bool = True

    def __post_init__(self) -> None:
        for name in ("d_min_m", "d_max_m", "sample_spacing_m", "ransac_threshold_m",
                     "min_rectangle_m", "min_split_m", "voxel_size_m"):
            _check_positive(name, getattr(self, name))
        if not self.d_max_m > self.d_min_m:
            raise ValueError(f"d_max_m ({self.d_max_m}) must exceed d_min_m ({self.d_min_m})")
        if not 0.0 < self.min_incidence_deg < 90.0:
            raise ValueError(f"min_incidence_deg must be in (0, 90), got {self.min_incidence_deg}")
        if self.clearance_m < 0.0:
            raise ValueError(f"clearance_m must be >= 0, got {self.clearance_m}")
        if self.clearance_margin_m < 0.0:
            raise ValueError(f"clearance_margin_m must be >= 0, got {self.clearance_margin_m}")
        if self.boundary_margin_m < 0.0:
            raise ValueError(f"boundary_margin_m must be >= 0, got {self.boundary_margin_m}")
        if self.interior_layers < 0:
            raise ValueError(f"interior_layers must be >= 0, got {self.interior_layers}")
        if self.max_samples_per_cluster < 1:
            raise ValueError(f"max_samples_per_cluster must be >= 1, got {self.max_samples_per_cluster}")
        if self.ransac_iterations < 1:
            raise ValueError(f"ransac_iterations must be >= 1, got {self.ransac_iterations}")
        if not 0.0 < self.planar_inlier_ratio <= 1.0:
            raise ValueError(f"planar_inlier_ratio must be in (0, 1], got {self.planar_inlier_ratio}")
        if self.max_planes_per_hole < 1:
            raise ValueError(f"max_planes_per_hole must be >= 1, got {self.max_planes_per_hole}")
        if self.max_split_depth < 0:
            raise ValueError(f"max_split_depth must be >= 0, got {self.max_split_depth}")
        if self.min_plane_points < 3:
            raise ValueError(f"min_plane_points must be >= 3, got {self.min_plane_points}")
        if not 0 <= self.min_enclosed_directions <= 6:
            raise ValueError(f"min_enclosed_directions must be in [0, 6], got {self.min_enclosed_directions}")
        if len(self.geofence_m) not in (0, 6):
            raise ValueError(f"geofence_m must be empty or 6 numbers, got {self.geofence_m}")
        if len(self.geofence_m) == 6 and any(
            self.geofence_m[i] >= self.geofence_m[i + 3] for i in range(3)
        ):
            raise ValueError(f"geofence_m minimum must be below maximum, got {self.geofence_m}")
        if len(self.free_space_seed_m) not in (0, 3):
            raise ValueError(f"free_space_seed_m must be empty or 3 numbers, got {self.free_space_seed_m}")

    def footprint_m(self, sensor: SensorModel) -> tuple[float, float]:
        """Sensor footprint (width along the plane's horizontal axis, height) at d_min."""
        return sensor.footprint_m(self.d_min_m, self.min_incidence_deg)
