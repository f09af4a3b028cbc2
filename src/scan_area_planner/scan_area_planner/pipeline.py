"""``plan_scan_areas``: holes + cloud -> planes, rectangles and viewpoint clusters (thesis ch. 4)."""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass, field, replace

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.errors import PlannerError
from scan_area_planner.hole_surface import orient_open_side, surface_points, tile_targets
from scan_area_planner.occupancy import OccupancyMap, build_occupancy
from scan_area_planner.plane_fit import Plane, fit_hole_planes
from scan_area_planner.rectangles import Rectangle, bounding_rectangle, split_rectangle
from scan_area_planner.region_sampling import (
    REJECTION_REASONS,
    farthest_point_subset,
    filter_batch,
    sample_candidates,
    share_between,
    slab_of,
)

__all__ = [
    "Cluster",
    "HoleInput",
    "HolePlaneReport",
    "Infeasible",
    "PlannedRectangle",
    "ScanPlan",
    "Viewpoint",
    "occupancy_for",
    "plan_scan_areas",
]


@dataclass(frozen=True)
class HoleInput:
    """One hole: its id and ordered boundary loop (N x 3, map ENU metres)."""

    hole_id: int
    boundary_m: npt.NDArray[np.float64]


@dataclass(frozen=True)
class Viewpoint:
    """A place to scan from: position (ENU m), yaw about +z and gimbal pitch (rad), view target."""

    position_m: npt.NDArray[np.float64]
    yaw_rad: float
    pitch_rad: float
    target_m: npt.NDArray[np.float64]


@dataclass(frozen=True)
class Cluster:
    """One GTSP cluster: the viewpoints that scan one rectangle of one hole.

    ``shared[i]`` marks viewpoints copied in from a neighbouring cluster whose region overlaps.
    """

    cluster_id: int
    hole_id: int
    rectangle: Rectangle
    positions_m: npt.NDArray[np.float64]
    yaw_rad: npt.NDArray[np.float64]
    pitch_rad: npt.NDArray[np.float64]
    shared: npt.NDArray[np.bool_]

    @property
    def target_m(self) -> npt.NDArray[np.float64]:
        """The view target of every viewpoint: the rectangle centre."""
        return self.rectangle.center_m

    @property
    def viewpoints(self) -> tuple[Viewpoint, ...]:
        """The viewpoints as records."""
        return tuple(
            Viewpoint(p, float(y), float(t), self.rectangle.center_m)
            for p, y, t in zip(self.positions_m, self.yaw_rad, self.pitch_rad, strict=True)
        )


@dataclass(frozen=True)
class HolePlaneReport:
    """The planes found for one hole; ``planar`` False means it was split into several."""

    hole_id: int
    planes: tuple[Plane, ...]
    points_per_plane: tuple[int, ...]
    planar: bool
    best_inlier_ratio: float
    n_outliers: int


@dataclass(frozen=True)
class PlannedRectangle:
    """A footprint rectangle of a hole plane and the cluster it became (None: infeasible)."""

    hole_id: int
    plane_index: int
    rectangle: Rectangle
    cluster_id: int | None
    n_sampled: int
    rejected: dict[str, int]


@dataclass(frozen=True)
class Infeasible:
    """A hole, or one rectangle of it, that no viewpoint can scan, and why."""

    hole_id: int
    reason: str
    rectangle: Rectangle | None = None


@dataclass(frozen=True)
class ScanPlan:
    """Everything :func:`plan_scan_areas` found, including what it rejected and why.

    ``rejected`` counts, per check, every sample drawn (also those of rectangles that were
    later halved); ``n_sampled`` is their total.
    """

    planes: tuple[HolePlaneReport, ...]
    rectangles: tuple[PlannedRectangle, ...]
    clusters: tuple[Cluster, ...]
    infeasible: tuple[Infeasible, ...]
    rejected: dict[str, int]
    n_sampled: int
    voxel_m: float
    timings_s: dict[str, float] = field(default_factory=dict)

    @property
    def n_viewpoints(self) -> int:
        """Total viewpoints over all clusters (shared copies included)."""
        return sum(len(c.positions_m) for c in self.clusters)


def occupancy_for(cloud: object, params: PlannerConfig) -> OccupancyMap:
    """The occupancy map ``plan_scan_areas`` builds from a cloud; build it once to re-plan fast.

    ``cloud`` is an N x 3 array (map ENU metres) or an object with ``points_m``.
    """
    points = np.asarray(getattr(cloud, "points_m", cloud), dtype=np.float64)
    return build_occupancy(
        points,
        voxel_m=params.voxel_size_m,
        clearance_m=params.clearance_m,
        min_enclosed_directions=params.min_enclosed_directions,
        seed_m=np.asarray(params.free_space_seed_m) if params.free_space_seed_m else None,
    )


@dataclass(frozen=True)
class _PlaneSurface:
    """One plane of a hole: the boundary points that bound its tiles (``loop``, None: keep
    every tile), its missing surface's grid points and its rim projected onto the plane."""

    loop_m: npt.NDArray[np.float64] | None
    surface_m: npt.NDArray[np.float64]
    rim_m: npt.NDArray[np.float64]

    def tiles(self, rect: Rectangle, width_m: float, height_m: float) -> list[Rectangle]:
        """``rect`` split to tiles of at most ``width_m`` x ``height_m``, each aimed at its part of
        the surface; a tile holding none of the surface or its rim has nothing to scan and is dropped."""
        out = []
        for tile in split_rectangle(rect, width_m, height_m, self.loop_m):
            targets = tile_targets(tile, self.surface_m, self.rim_m)
            if targets is not None:
                out.append(replace(tile, surface_m=targets))
        return out


def _halve(rect: Rectangle, plane: _PlaneSurface, params: PlannerConfig, depth: int) -> list[Rectangle]:
    """Split a rectangle no viewpoint can frame in two along each side long enough, or []."""
    if depth >= params.max_split_depth:
        return []
    width, height = 2.0 * rect.half_width_m, 2.0 * rect.half_height_m
    split_w = width / 2.0 if width >= 2.0 * params.min_split_m else width
    split_h = height / 2.0 if height >= 2.0 * params.min_split_m else height
    if split_w == width and split_h == height:
        return []
    return plane.tiles(rect, split_w * (1 + 1e-9), split_h * (1 + 1e-9))


def _reason_text(n_sampled: int, rejected: dict[str, int]) -> str:
    if n_sampled == 0:
        return "empty scanning region: no point satisfies d_min, d_max and the incidence limit"
    parts = ", ".join(f"{k} {v}" for k, v in rejected.items() if v)
    return f"no feasible viewpoint: all {n_sampled} samples rejected ({parts})"


def plan_scan_areas(
    holes: Sequence[HoleInput],
    cloud: object,
    sensor: SensorModel,
    params: PlannerConfig,
) -> ScanPlan:
    """Plan the viewpoint clusters that scan every hole (thesis 4.1-4.3.2 plus visibility).

    ``cloud`` is an N x 3 array (map ENU metres), an object with ``points_m``, or an
    :class:`OccupancyMap` from :func:`occupancy_for` with the same ``params`` (re-planning).
    Holes that cannot be scanned are listed in ``ScanPlan.infeasible`` with the reason.
    """
    if params.d_max_m > sensor.max_range_m:
        raise PlannerError(f"d_max_m ({params.d_max_m}) exceeds the sensor range ({sensor.max_range_m} m)")
    timings: dict[str, float] = {}
    t0 = time.perf_counter()
    occupancy = cloud if isinstance(cloud, OccupancyMap) else occupancy_for(cloud, params)
    timings["occupancy"] = time.perf_counter() - t0
    footprint_w, footprint_h = params.footprint_m(sensor)

    t0 = time.perf_counter()
    reports: list[HolePlaneReport] = []
    infeasible: list[Infeasible] = []
    pending: list[tuple[int, int, Rectangle, _PlaneSurface, int]] = []
    slab = slab_of(params, occupancy.voxel_m)
    unscanned: list[Rectangle] = []
    for hole in holes:
        boundary = np.asarray(hole.boundary_m, dtype=np.float64)
        if boundary.ndim != 2 or boundary.shape[1] != 3 or not np.all(np.isfinite(boundary)):
            infeasible.append(Infeasible(hole.hole_id, f"malformed boundary of shape {boundary.shape}"))
            continue
        rng = np.random.default_rng([params.seed, int(hole.hole_id) & 0xFFFFFFFF])
        fitted = fit_hole_planes(
            boundary,
            iterations=params.ransac_iterations,
            threshold_m=params.ransac_threshold_m,
            planar_inlier_ratio=params.planar_inlier_ratio,
            max_planes=params.max_planes_per_hole,
            min_plane_points=params.min_plane_points,
            rng=rng,
        )
        if fitted is None or not fitted.segments:
            infeasible.append(
                Infeasible(hole.hole_id, f"degenerate boundary: {len(boundary)} points are collinear or too few for a plane")
            )
            continue
        planes = []
        for index, segment in enumerate(fitted.segments):
            plane = segment.plane
            outline = boundary if fitted.planar else segment.points_m
            surface = surface_points(outline, plane.point_m, plane.normal, spacing_m=params.voxel_size_m)
            normal = orient_open_side(surface, plane.normal, occupancy, params, slab)
            planes.append(Plane(point_m=plane.point_m, normal=normal))
            rect = bounding_rectangle(segment.points_m, plane.point_m, normal, min_size_m=params.min_rectangle_m)
            unscanned.append(rect)
            rim = outline - np.outer((outline - plane.point_m) @ normal, normal)
            surf = _PlaneSurface(segment.points_m if fitted.planar else None, surface, rim)
            for tile in surf.tiles(rect, footprint_w, footprint_h):
                pending.append((hole.hole_id, index, tile, surf, 0))
        reports.append(
            HolePlaneReport(
                hole_id=hole.hole_id,
                planes=tuple(planes),
                points_per_plane=tuple(len(s.points_m) for s in fitted.segments),
                planar=fitted.planar,
                best_inlier_ratio=fitted.best_inlier_ratio,
                n_outliers=fitted.n_outliers,
            )
        )
    timings["planes_rectangles"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    total_rejected = dict.fromkeys(REJECTION_REASONS, 0)
    n_sampled = 0
    kept: list[tuple[int, Rectangle, npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]] = []
    records: list[tuple[int, int, Rectangle, int, dict[str, int], int | None]] = []
    while pending:
        batch, pending = pending, []
        found_all = filter_batch(
            [sample_candidates(item[2], params) for item in batch], [item[2] for item in batch],
            sensor, params, occupancy, unscanned,
        )
        for (hole_id, plane_index, rect, surf, depth), found in zip(batch, found_all, strict=True):
            n_sampled += found.n_sampled
            for k, v in found.rejected.items():
                total_rejected[k] += v
            if not len(found.positions_m) and (found.n_sampled == 0 or found.rejected["field_of_view"]):
                halves = _halve(rect, surf, params, depth)
                if halves:
                    pending.extend((hole_id, plane_index, tile, surf, depth + 1) for tile in halves)
                    continue
            slot: int | None = None
            if len(found.positions_m):
                pick = farthest_point_subset(found.positions_m, params.max_samples_per_cluster)
                slot = len(kept)
                kept.append((hole_id, rect, found.positions_m[pick], found.yaw_rad[pick], found.pitch_rad[pick]))
            else:
                infeasible.append(Infeasible(hole_id, _reason_text(found.n_sampled, found.rejected), rect))
            records.append((hole_id, plane_index, rect, found.n_sampled, found.rejected, slot))
    timings["sampling_visibility"] = time.perf_counter() - t0

    t0 = time.perf_counter()
    extra: list[list[tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.float64]]]] = [[] for _ in kept]
    if params.share_viewpoints and len(kept) > 1:
        centres = np.array([k[1].center_m for k in kept])
        neighbours = cKDTree(centres).query_ball_point(centres, 2.0 * params.d_max_m)
        for dst, near in enumerate(neighbours):
            sources = [src for src in near if src != dst]
            if not sources:
                continue
            candidates = np.vstack([kept[src][2] for src in sources])
            ok, yaw, pitch = share_between(candidates, kept[dst][1], sensor, params, occupancy)
            if ok.any():
                pick = farthest_point_subset(candidates[ok], params.max_samples_per_cluster)
                extra[dst].append((candidates[ok][pick], yaw[ok][pick], pitch[ok][pick]))
    clusters = []
    for slot, (hole_id, rect, pos, yaw, pitch) in enumerate(kept):
        parts_p, parts_y, parts_t = [pos], [yaw], [pitch]
        for p, y, t in extra[slot]:
            parts_p.append(p)
            parts_y.append(y)
            parts_t.append(t)
        shared = np.zeros(sum(len(p) for p in parts_p), dtype=bool)
        shared[len(pos):] = True
        clusters.append(
            Cluster(
                cluster_id=slot,
                hole_id=hole_id,
                rectangle=rect,
                positions_m=np.vstack(parts_p),
                yaw_rad=np.concatenate(parts_y),
                pitch_rad=np.concatenate(parts_t),
                shared=shared,
            )
        )
    timings["sharing"] = time.perf_counter() - t0

    rectangles = tuple(
        PlannedRectangle(h, p, r, slot, n, rej) for h, p, r, n, rej, slot in records
    )
    covered = {c.hole_id for c in clusters}
    for report in reports:
        if report.hole_id not in covered and not any(
            f.hole_id == report.hole_id and f.rectangle is None for f in infeasible
        ):
            infeasible.append(Infeasible(report.hole_id, "no rectangle of this hole has a feasible viewpoint"))
    return ScanPlan(
        planes=tuple(reports),
        rectangles=rectangles,
        clusters=tuple(clusters),
        infeasible=tuple(infeasible),
        rejected=total_rejected,
        n_sampled=n_sampled,
        voxel_m=occupancy.voxel_m,
        timings_s=timings,
    )
