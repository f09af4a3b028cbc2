"""Candidate viewpoints per rectangle: boundary samples filtered by free space and visibility.

Each rectangle's surviving samples form one GTSP cluster (thesis 4.3.1). A sample of one
cluster that also lies in a neighbour's region and sees that rectangle is copied into the
neighbour's cluster (same position, the neighbour's target), so the tour can serve both
rectangles from one place (thesis Fig. 4.9).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.occupancy import OccupancyMap
from scan_area_planner.rectangles import Rectangle
from scan_area_planner.scan_region import RegionLimits, region_contains, sample_region_boundary
from scan_area_planner.visibility import in_field_of_view, occluded, occluded_targets, pointing

__all__ = [
    "REJECTION_REASONS",
    "CandidateSet",
    "farthest_point_subset",
    "filter_batch",
    "filter_candidates",
    "limits_of",
    "near_unscanned",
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
    near_m: float,
) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.bool_], npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    yaw, pitch = pointing(positions_m, rect.center_m, sensor)
    fov = in_field_of_view(positions_m, yaw, pitch, rect.targets_m, sensor)
    hidden = np.zeros(len(positions_m), dtype=bool)
    if fov.any():
        hidden[fov] = occluded(positions_m[fov], rect, occupancy, slab_m=slab_m, near_m=near_m)
    return fov, hidden, yaw, pitch


def filter_candidates(
    samples_m: npt.NDArray[np.float64],
    rect: Rectangle,
    sensor: SensorModel,
    config: PlannerConfig,
    occupancy: OccupancyMap,
) -> CandidateSet:
    """Apply the checks of :data:`REJECTION_REASONS` in order; return survivors and counts."""
    return filter_batch([samples_m], [rect], sensor, config, occupancy)[0]


def near_unscanned(
    points_m: npt.NDArray[np.float64], unscanned: Sequence[Rectangle], clearance_m: float
) -> npt.NDArray[np.bool_]:
    """Whether each point lies closer than ``clearance_m`` to one of the hole rectangles.

    Holes are surfaces the cloud misses, so the cloud's clearance test cannot see them.
    """
    near = np.zeros(len(points_m), dtype=bool)
    if not len(points_m) or not unscanned:
        return near
    tree = cKDTree(points_m)
    for rect in unscanned:
        reach = float(np.hypot(rect.half_width_m, rect.half_height_m)) + clearance_m
        idx = np.asarray(tree.query_ball_point(rect.center_m, reach), dtype=np.int64)
        if len(idx):
            near[idx[rect.distance_m(points_m[idx]) < clearance_m]] = True
    return near


def filter_batch(
    samples: list[npt.NDArray[np.float64]],
    rects: list[Rectangle],
    sensor: SensorModel,
    config: PlannerConfig,
    occupancy: OccupancyMap,
    unscanned: Sequence[Rectangle] = (),
) -> list[CandidateSet]:
    """:func:`filter_candidates` for many rectangles at once (one vectorised pass per check).

    ``unscanned`` are the rectangles of every hole: the clearance test keeps away from them
    as well as from the cloud.
    """
    n_rects = len(rects)
    counts = np.array([len(s) for s in samples], dtype=np.int64)
    pos = np.vstack(samples) if counts.sum() else np.empty((0, 3))
    owner = np.repeat(np.arange(n_rects), counts)
    rejected = {reason: np.zeros(n_rects, dtype=np.int64) for reason in REJECTION_REASONS}
    keep = np.ones(len(pos), dtype=bool)

    def reject(reason: str, bad_kept: npt.NDArray[np.bool_]) -> None:
        idx = np.flatnonzero(keep)[bad_kept]
        rejected[reason] += np.bincount(owner[idx], minlength=n_rects)
        keep[idx] = False

    centres = np.array([r.center_m for r in rects]).reshape(-1, 3)
    if len(config.geofence_m) == 6 and len(pos):
        fence = np.asarray(config.geofence_m)
        reject("geofence", ~np.all((pos >= fence[:3]) & (pos <= fence[3:]), axis=1))
    if config.obstacle_checks and keep.any():
        reach = config.clearance_m + config.clearance_margin_m
        kept = pos[keep]
        reject("clearance", occupancy.too_close(kept, reach) | near_unscanned(kept, unscanned, config.clearance_m))
    if config.obstacle_checks and keep.any():
        reject("outside_free_space", ~occupancy.in_free_space(pos[keep]))
    yaw, pitch = pointing(pos, centres[owner], sensor)
    if config.obstacle_checks and keep.any():
        idx = np.flatnonzero(keep)
        targets = np.stack([r.targets_m for r in rects])[owner[idx]]
        reject("field_of_view", ~in_field_of_view(pos[idx], yaw[idx], pitch[idx], targets, sensor))
    if config.obstacle_checks and keep.any():
        idx = np.flatnonzero(keep)
        targets = np.stack([r.targets_m for r in rects])[owner[idx]]
        normals = np.array([r.normal for r in rects])[owner[idx]]
        reject("occluded", occluded_targets(pos[idx], targets, normals, occupancy,
                                            slab_m=slab_of(config, occupancy.voxel_m),
                                            near_m=config.ransac_threshold_m))
    out = []
    bounds = np.concatenate([[0], np.cumsum(counts)])
    for i in range(n_rects):
        sel = slice(bounds[i], bounds[i + 1])
        k = keep[sel]
        out.append(
            CandidateSet(
                positions_m=pos[sel][k],
                yaw_rad=yaw[sel][k],
                pitch_rad=pitch[sel][k],
                n_sampled=int(counts[i]),
                rejected={reason: int(rejected[reason][i]) for reason in REJECTION_REASONS},
            )
        )
    return out


def farthest_point_subset(
    points_m: npt.NDArray[np.float64], count: int, first: int = 0
) -> npt.NDArray[np.int64]:
    """Indices of ``count`` well spread points (greedy farthest-point order from ``first``), sorted."""
    if len(points_m) <= count:
        return np.arange(len(points_m))
    chosen = [first]
    dist = np.linalg.norm(points_m - points_m[first], axis=1)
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
            positions_m[inside], rect, sensor, occupancy, slab_of(config, occupancy.voxel_m), config.ransac_threshold_m
        )
        idx = np.flatnonzero(inside)
        ok[idx] = fov & ~hidden
        yaw[idx], pitch[idx] = y, p
    return ok, yaw, pitch
