"""Candidate viewpoints per rectangle: boundary samples filtered by free space and visibility.

Each rectangle's surviving samples form one GTSP cluster (thesis 4.3.1). A sample of one
cluster that also lies in a neighbour's region and sees that rectangle is copied into the
neighbour's cluster (same position, the neighbour's target), so the tour can serve both
rectangles from one place (thesis Fig. 4.9).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.occupancy import OccupancyMap
from scan_area_planner.rectangles import Rectangle
from scan_area_planner.scan_region import RegionLimits, region_contains, sample_region_boundary
from scan_area_planner.visibility import in_field_of_view, occluded, pointing

__all__ = [
    "REJECTION_REASONS",
    "CandidateSet",
    "farthest_point_subset",
    "filter_candidates",
    "limits_of",
    "sample_candidates",
    "share_between",
    "slab_of",
]

#: Checks in the order they are applied; a rejected sample counts under the first that fails.
REJECTION_REASONS: tuple[str, ...] = ("geofence", "clearance", "outside_free_space", "field_of_view", "occluded")


@dataclass(frozen=True)
class CandidateSet:
    """Kept viewpoints of one rectangle and the count of samples each check rejected."""

    positions_m: npt.NDArray[np.float64]
    yaw_rad: npt.NDArray[np.float64]
    pitch_rad: npt.NDArray[np.float64]
    n_sampled: int
    rejected: dict[str, int]


def limits_of(config: PlannerConfig) -> RegionLimits:
    """The region limits of a planner configuration."""
    return RegionLimits(config.d_min_m, config.d_max_m, config.min_incidence_deg)


def slab_of(config: PlannerConfig, voxel_m: float) -> float:
    """Thickness in front of a plane the visibility walk ignores: the wall around the hole."""
    return 2.0 * voxel_m + config.ransac_threshold_m


def sample_candidates(rect: Rectangle, config: PlannerConfig) -> npt.NDArray[np.float64]:
    """Boundary samples of the rectangle's scanning region (thesis 4.3.2)."""
    return sample_region_boundary(
        rect,
        limits_of(config),
        spacing_m=config.sample_spacing_m,
        interior_layers=config.interior_layers,
        margin_m=config.boundary_margin_m,
    )


def _visible_mask(
    positions_m: npt.NDArray[np.float64],
    rect: Rectangle,
    sensor: SensorModel,
    occupancy: OccupancyMap,
    slab_m: float,
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    yaw, pitch = pointing(positions_m, rect.center_m, sensor)
    fov = in_field_of_view(positions_m, yaw, pitch, rect.targets_m, sensor)
    hidden = np.zeros(len(positions_m), dtype=bool)
    if fov.any():
        hidden[fov] = occluded(positions_m[fov], rect, occupancy, slab_m=slab_m)
    return fov, hidden, yaw, pitch


def filter_candidates(
    samples_m: npt.NDArray[np.float64],
    rect: Rectangle,
    sensor: SensorModel,
    config: PlannerConfig,
    occupancy: OccupancyMap,
) -> CandidateSet:
    """Apply the checks of :data:`REJECTION_REASONS` in order; return survivors and counts."""
    rejected = dict.fromkeys(REJECTION_REASONS, 0)
    keep = np.ones(len(samples_m), dtype=bool)

    def reject(reason: str, bad: npt.NDArray[np.bool_]) -> None:
        hit = keep & bad
        rejected[reason] += int(hit.sum())
        keep[hit] = False

    if len(config.geofence_m) == 6:
        fence = np.asarray(config.geofence_m)
        reject("geofence", ~np.all((samples_m >= fence[:3]) & (samples_m <= fence[3:]), axis=1))
    if not config.obstacle_checks:
        yaw, pitch = pointing(samples_m, rect.center_m, sensor)
        return CandidateSet(samples_m[keep], yaw[keep], pitch[keep], len(samples_m), rejected)
    if keep.any():
        too_close = np.zeros(len(samples_m), dtype=bool)
        too_close[keep] = occupancy.clearance_m(samples_m[keep]) < config.clearance_m
        reject("clearance", too_close)
    reject("outside_free_space", ~occupancy.in_free_space(samples_m))
    yaw = np.zeros(len(samples_m))
    pitch = np.zeros(len(samples_m))
    if keep.any():
        fov, hidden, yaw_k, pitch_k = _visible_mask(
            samples_m[keep], rect, sensor, occupancy, slab_of(config, occupancy.voxel_m)
        )
        idx = np.flatnonzero(keep)
        yaw[idx], pitch[idx] = yaw_k, pitch_k
        bad_fov = np.zeros(len(samples_m), dtype=bool)
        bad_fov[idx[~fov]] = True
        reject("field_of_view", bad_fov)
        bad_hidden = np.zeros(len(samples_m), dtype=bool)
        bad_hidden[idx[hidden]] = True
        reject("occluded", bad_hidden)
    return CandidateSet(
        positions_m=samples_m[keep],
        yaw_rad=yaw[keep],
        pitch_rad=pitch[keep],
        n_sampled=len(samples_m),
        rejected=rejected,
    )


def farthest_point_subset(points_m: npt.NDArray[np.float64], count: int) -> npt.NDArray[np.int64]:
    """Indices of ``count`` well spread points (greedy farthest-point order from the first)."""
    if len(points_m) <= count:
        return np.arange(len(points_m))
    chosen = [0]
    dist = np.linalg.norm(points_m - points_m[0], axis=1)
    for _ in range(count - 1):
        nxt = int(dist.argmax())
        chosen.append(nxt)
        dist = np.minimum(dist, np.linalg.norm(points_m - points_m[nxt], axis=1))
    return np.sort(np.asarray(chosen, dtype=np.int64))


def share_between(
    positions_m: npt.NDArray[np.float64],
    rect: Rectangle,
    sensor: SensorModel,
    config: PlannerConfig,
    occupancy: OccupancyMap,
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """Which of another cluster's viewpoints also scan ``rect``, with the yaw/pitch to do so."""
    inside = region_contains(rect, positions_m, limits_of(config))
    ok = np.zeros(len(positions_m), dtype=bool)
    yaw = np.zeros(len(positions_m))
    pitch = np.zeros(len(positions_m))
    if not config.obstacle_checks:
        yaw, pitch = pointing(positions_m, rect.center_m, sensor)
        return inside, yaw, pitch
    if inside.any():
        fov, hidden, y, p = _visible_mask(
            positions_m[inside], rect, sensor, occupancy, slab_of(config, occupancy.voxel_m)
        )
        idx = np.flatnonzero(inside)
        ok[idx] = fov & ~hidden
        yaw[idx], pitch[idx] = y, p
    return ok, yaw, pitch
