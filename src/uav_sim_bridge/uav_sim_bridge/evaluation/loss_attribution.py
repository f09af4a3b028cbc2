"""Where the unfilled reachable truth-hole area goes: per truth hole and by cause, area-weighted.

Every reachable truth sample left unfilled gets the first cause that applies, in this order:

* ``beyond_sensor``: no point the drone can occupy (``clearance_m`` from the mesh, in the free
  space the flight flew in) sees it within the flight LiDAR's range, vertical field of view
  (level mount) and incidence limit: the truth calls it reachable under its own, looser
  sensor model (only with a mesh; an evaluation artefact, not a loss of the pipeline);
* ``not_detected``: no detected loop holds it (its polygon on the loop's best-fit plane,
  within ``depth_window_m`` of that plane, and no other loop's plane much nearer);
* ``not_planned``: only loops the planner gave no viewpoint cluster hold it;
* ``out_of_range``: no scan was taken within the LiDAR's range of it;
* ``outside_fov``: scans in range, but it lies outside the vertical field of view of each
  (level mount);
* ``grazing``: in range and view, but only beyond the incidence limit;
* ``occluded``: in range, view and incidence, but the mesh blocks every line of sight, or the
  scans saw the surface from behind (only with a mesh; without one this check is skipped);
* ``sparse``: some scan saw it, yet no return landed within the truth radius: beam spacing
  at that range and angle versus the required density, or a scan taken while moving.

``not_detected`` and ``not_planned`` are losses of detection and planning; the next four of
where the flight scanned from; ``sparse`` is mostly the density threshold against the LiDAR's
resolution at range.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt
from matplotlib.path import Path as PolygonPath
from scipy import ndimage
from scipy.spatial import cKDTree

from uav_sim_bridge.evaluation.coverage import TruthSamples, plane_frame
from uav_sim_bridge.evaluation.merge import voxel_thin

if TYPE_CHECKING:
    from uav_sim_bridge.raycast import MeshRaycaster

__all__ = ["CAUSES", "HoleLoss", "LossAttribution", "SensorReach", "attribute_losses", "inside_loops"]

#: The causes, in the order they are tested (see the module docstring).
CAUSES: tuple[str, ...] = (
    "beyond_sensor", "not_detected", "not_planned", "out_of_range", "outside_fov", "grazing", "occluded", "sparse",
)


@dataclass(frozen=True)
class SensorReach:
    """What the flight's LiDAR sees from a scan position: range, vertical FOV (level), incidence.

    Scan positions are thinned to one per ``position_voxel_m`` voxel; each sample is checked
    against its ``max_positions`` nearest ones within range. ``clearance_m`` (the truth's
    drone radius) and ``free_voxel_m`` define where the drone could have scanned from.
    """

    min_range_m: float = 0.3
    max_range_m: float = 4.0
    vertical_fov_deg: float = 90.0
    max_incidence_deg: float = 80.0
    position_voxel_m: float = 0.25
    max_positions: int = 24
    clearance_m: float = 0.35
    free_voxel_m: float = 0.25

    def __post_init__(self) -> None:
        if not 0.0 <= self.min_range_m < self.max_range_m:
            raise ValueError(f"need 0 <= min_range_m < max_range_m, got {self.min_range_m}, {self.max_range_m}")
        if not 0.0 < self.vertical_fov_deg <= 180.0:
            raise ValueError(f"vertical_fov_deg must be in (0, 180], got {self.vertical_fov_deg}")
        if not 0.0 < self.max_incidence_deg <= 90.0:
            raise ValueError(f"max_incidence_deg must be in (0, 90], got {self.max_incidence_deg}")
        if self.clearance_m < 0 or self.free_voxel_m <= 0:
            raise ValueError(f"clearance_m must be >= 0 and free_voxel_m positive, got {self.clearance_m}, {self.free_voxel_m}")
        if self.position_voxel_m <= 0 or self.max_positions < 1:
            raise ValueError(
                f"position_voxel_m must be positive and max_positions >= 1, got {self.position_voxel_m}, {self.max_positions}"
            )


@dataclass(frozen=True)
class HoleLoss:
    """One truth hole: reachable area, what got filled, detected and planned, and the lost area per cause."""

    hole_id: int
    reachable_area_m2: float
    filled_area_m2: float
    detected_area_m2: float
    planned_area_m2: float
    lost_m2: dict[str, float]

    @property
    def main_cause(self) -> str | None:
        """The cause that lost the most area (None when nothing reachable is lost)."""
        worst = max(self.lost_m2.items(), key=lambda kv: kv[1], default=("", 0.0))
        return worst[0] if worst[1] > 0 else None


@dataclass(frozen=True)
class LossAttribution:
    """Unfilled reachable truth area by cause, overall and per hole; ``sample_cause`` indexes :data:`CAUSES` (-1: filled or unreachable)."""

    reachable_area_m2: float
    filled_area_m2: float
    lost_m2: dict[str, float]
    holes: tuple[HoleLoss, ...]
    sample_cause: npt.NDArray[np.int8]
    occlusion_checked: bool

    def to_dict(self) -> dict[str, Any]:
        """The ``loss_attribution`` part of ``report.json``."""
        lost = sum(self.lost_m2.values())
        return {
            "reachable_area_m2": self.reachable_area_m2,
            "filled_area_m2": self.filled_area_m2,
            "lost_area_m2": lost,
            "lost_m2": dict(self.lost_m2),
            "lost_fraction_of_reachable": {
                k: (v / self.reachable_area_m2 if self.reachable_area_m2 > 0 else 0.0) for k, v in self.lost_m2.items()
            },
            "occlusion_checked": self.occlusion_checked,
            "holes": [
                {
                    "id": h.hole_id, "reachable_area_m2": h.reachable_area_m2, "filled_area_m2": h.filled_area_m2,
                    "detected_area_m2": h.detected_area_m2, "planned_area_m2": h.planned_area_m2,
                    "lost_m2": {k: v for k, v in h.lost_m2.items() if v > 0}, "main_cause": h.main_cause,
                }
                for h in self.holes
            ],
        }


def inside_loops(
    points_m: npt.NDArray[np.float64],
    loops: Sequence[npt.NDArray[np.float64]],
    depth_window_m: float,
    *,
    shared_depth_m: float = 0.1,
) -> npt.NDArray[np.bool_]:
    """Per point and loop (N x L): does the loop hold the point?

    A loop holds a point whose projection on the loop's best-fit plane lies in its polygon within
    ``depth_window_m`` of the plane, and no other such loop's plane is nearer by more than
    ``shared_depth_m``: the top and the underside of a ledge each own their own surface (the
    same hole found again in a later round shares it).
    """
    out = np.zeros((len(points_m), len(loops)), dtype=bool)
    if not len(points_m):
        return out
    tree = cKDTree(points_m)
    hits, owners, depths = [], [], []
    for k, loop in enumerate(loops):
        if len(loop) < 3:
            continue
        centroid, basis, _ = plane_frame(loop)
        reach = float(np.max(np.linalg.norm(loop - centroid, axis=1))) + depth_window_m
        idx = np.asarray(tree.query_ball_point(centroid, reach), dtype=np.int64)
        if not len(idx):
            continue
        uvd = (points_m[idx] - centroid) @ basis.T
        near = np.abs(uvd[:, 2]) <= depth_window_m
        loop_uv = (loop - centroid) @ basis[:2].T
        held = PolygonPath(loop_uv).contains_points(uvd[near, :2])
        hits.append(idx[near][held])
        owners.append(np.full(int(held.sum()), k, dtype=np.int64))
        depths.append(np.abs(uvd[near, 2][held]))
    if not hits:
        return out
    hit, owner, depth = np.concatenate(hits), np.concatenate(owners), np.concatenate(depths)
    nearest = np.full(len(points_m), np.inf)
    np.minimum.at(nearest, hit, depth)
    keep = depth <= nearest[hit] + shared_depth_m
    out[hit[keep], owner[keep]] = True
    return out


def _pair_stage(
    samples_m: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64] | None,
    rows: npt.NDArray[np.int64],
    sensor: npt.NDArray[np.float64],
    reach: SensorReach,
    raycaster: MeshRaycaster | None,
) -> npt.NDArray[np.int8]:
    """Per sample, how far down the chain range -> FOV -> incidence -> line of sight its best sensor got (0..4).

    ``rows[j]`` is the sample that candidate sensor position ``sensor[j]`` (within range) serves.
    """
    stage = np.zeros(len(samples_m), dtype=np.int8)
    if not len(rows):
        return stage
    delta = sensor - samples_m[rows]
    length = np.maximum(np.linalg.norm(delta, axis=1), 1e-12)
    elevation = np.degrees(np.arcsin(np.clip(-delta[:, 2] / length, -1.0, 1.0)))
    fov = np.abs(elevation) <= reach.vertical_fov_deg / 2.0
    level = np.ones(len(rows), dtype=np.int8) + fov
    if normals is not None:
        cos_inc = np.abs(np.einsum("ij,ij->i", normals[rows], delta)) / length
        incidence_ok = fov & (cos_inc >= np.cos(np.radians(reach.max_incidence_deg)))
    else:
        incidence_ok = fov
    level = level + incidence_ok
    if raycaster is not None and incidence_ok.any():
        sel = np.flatnonzero(incidence_ok)
        seen = raycaster.visible(sensor[sel], samples_m[rows[sel]], tolerance_m=0.02)
        level[sel] += seen.astype(np.int8)
    else:
        level = level + incidence_ok
    np.maximum.at(stage, rows, level)
    return stage


def _view_stage(
    samples_m: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64] | None,
    positions_m: npt.NDArray[np.float64],
    reach: SensorReach,
    raycaster: MeshRaycaster | None,
) -> npt.NDArray[np.int8]:
    """:func:`_pair_stage` over the nearest scan positions within range of each sample."""
    if not len(samples_m) or not len(positions_m):
        return np.zeros(len(samples_m), dtype=np.int8)
    k = min(reach.max_positions, len(positions_m))
    dist, idx = cKDTree(positions_m).query(samples_m, k=k, distance_upper_bound=reach.max_range_m)
    dist, idx = dist.reshape(len(samples_m), k), idx.reshape(len(samples_m), k)
    rows, cols = np.nonzero(np.isfinite(dist) & (dist >= reach.min_range_m))
    return _pair_stage(samples_m, normals, rows, positions_m[idx[rows, cols]], reach, raycaster)


def _free_space(
    raycaster: MeshRaycaster, lo_m: npt.NDArray[np.float64], hi_m: npt.NDArray[np.float64],
    seeds_m: npt.NDArray[np.float64], reach: SensorReach,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """Grid origin and mask of the voxels at least ``clearance_m`` from the mesh, connected to a seed."""
    voxel = reach.free_voxel_m
    shape = np.maximum(np.ceil((hi_m - lo_m) / voxel).astype(np.int64), 1)
    centres = lo_m + (np.indices(tuple(shape)).reshape(3, -1).T + 0.5) * voxel
    clear = (raycaster.distance(centres) >= reach.clearance_m).reshape(tuple(shape))
    labels, _ = ndimage.label(clear)
    cells = np.floor((seeds_m - lo_m) / voxel).astype(np.int64)
    inside = np.all((cells >= 0) & (cells < shape), axis=1)
    seeds = np.unique(labels[tuple(cells[inside].T)])
    return lo_m, np.isin(labels, seeds[seeds > 0])


def _sensor_can_see(
    samples_m: npt.NDArray[np.float64],
    normals: npt.NDArray[np.float64] | None,
    raycaster: MeshRaycaster,
    seeds_m: npt.NDArray[np.float64],
    reach: SensorReach,
    *,
    chunk: int = 2000,
) -> npt.NDArray[np.bool_]:
    """Whether some free point the drone can reach sees each sample under the flight LiDAR's limits."""
    out = np.zeros(len(samples_m), dtype=bool)
    if not len(samples_m) or not len(seeds_m):
        return out
    margin = reach.max_range_m + reach.free_voxel_m
    lo = np.minimum(samples_m.min(axis=0), seeds_m.min(axis=0)) - margin
    hi = np.maximum(samples_m.max(axis=0), seeds_m.max(axis=0)) + margin
    origin, free = _free_space(raycaster, lo, hi, seeds_m, reach)
    k = np.arange(256) + 0.5
    z = 1.0 - 2.0 * k / 256
    theta = k * np.pi * (3.0 - np.sqrt(5.0))
    directions = np.stack([np.sqrt(1 - z * z) * np.cos(theta), np.sqrt(1 - z * z) * np.sin(theta), z], axis=1)
    directions = directions[np.abs(np.degrees(np.arcsin(z))) <= reach.vertical_fov_deg / 2.0]
    ranges = np.linspace(max(reach.min_range_m, 0.5), reach.max_range_m, 4)
    offsets = (directions[None, :, :] * ranges[:, None, None]).reshape(-1, 3)
    for start in range(0, len(samples_m), chunk):
        pts = samples_m[start:start + chunk]
        cand = (pts[:, None, :] - offsets[None, :, :]).reshape(-1, 3)
        rows = np.repeat(np.arange(len(pts)), len(offsets))
        cells = np.floor((cand - origin) / reach.free_voxel_m).astype(np.int64)
        ok = np.all((cells >= 0) & (cells < free.shape), axis=1)
        ok[ok] = free[tuple(cells[ok].T)]
        rows, cand = rows[ok], cand[ok]
        keep = np.zeros(len(rows), dtype=bool)
        if len(rows):
            first = np.r_[0, np.flatnonzero(np.diff(rows)) + 1]
            rank = np.arange(len(rows)) - np.repeat(first, np.diff(np.r_[first, len(rows)]))
            keep = rank < reach.max_positions * 2
        stage = _pair_stage(pts, None if normals is None else normals[start:start + chunk], rows[keep], cand[keep], reach, raycaster)
        out[start:start + chunk] = stage >= 4
    return out


def attribute_losses(
    truth: TruthSamples,
    filled: npt.NDArray[np.bool_],
    detected_loops: Sequence[npt.NDArray[np.float64]],
    planned: Sequence[bool],
    scan_positions_m: npt.NDArray[np.float64],
    reach: SensorReach,
    *,
    depth_window_m: float = 1.0,
    raycaster: MeshRaycaster | None = None,
) -> LossAttribution:
    """Give every unfilled reachable truth sample its cause (module docstring) and sum the areas.

    ``detected_loops`` are the loops of every round so far (K x 3 each), ``planned[i]`` whether
    loop i got a viewpoint cluster, ``scan_positions_m`` the sensor origins of all placed
    scans; ``raycaster`` over the building mesh enables the occlusion and sensor-reach checks.
    """
    lost_mask = truth.reachable & ~filled
    cause = np.full(len(truth.points_m), -1, dtype=np.int8)
    open_idx = np.flatnonzero(lost_mask)
    pts = truth.points_m[open_idx]
    if len(planned) != len(detected_loops):
        raise ValueError(f"{len(planned)} planned flags for {len(detected_loops)} loops")
    inside = inside_loops(pts, detected_loops, depth_window_m)
    detected = np.asarray(inside.any(axis=1), dtype=bool)
    in_planned = np.asarray(inside[:, np.asarray(planned, dtype=bool)].any(axis=1), dtype=bool)
    positions = scan_positions_m[voxel_thin(scan_positions_m, reach.position_voxel_m)] if len(scan_positions_m) else scan_positions_m
    normals = truth.normals[open_idx] if truth.normals is not None else None
    seeable = (
        _sensor_can_see(pts, normals, raycaster, positions, reach)
        if raycaster is not None else np.ones(len(pts), dtype=bool)
    )
    stage = np.zeros(len(pts), dtype=np.int8)
    if in_planned.any():
        stage[in_planned] = _view_stage(
            pts[in_planned], None if normals is None else normals[in_planned], positions, reach, raycaster
        )
    # stage 0..4 -> out_of_range, outside_fov, grazing, occluded, sparse (CAUSES[3:])
    local = np.where(~seeable, 0, np.where(~detected, 1, np.where(~in_planned, 2, 3 + stage))).astype(np.int8)
    cause[open_idx] = local
    return _summarise(truth, filled, cause, open_idx, detected, in_planned, raycaster is not None)


def _summarise(
    truth: TruthSamples,
    filled: npt.NDArray[np.bool_],
    cause: npt.NDArray[np.int8],
    open_idx: npt.NDArray[np.int64],
    detected: npt.NDArray[np.bool_],
    planned: npt.NDArray[np.bool_],
    occlusion_checked: bool,
) -> LossAttribution:
    reach_area = truth.area_m2 * truth.reachable
    ids, slot = np.unique(truth.hole_id, return_inverse=True)
    n = len(ids)
    det_area = np.zeros(len(truth.points_m))
    plan_area = np.zeros(len(truth.points_m))
    det_area[open_idx] = reach_area[open_idx] * detected
    plan_area[open_idx] = reach_area[open_idx] * planned
    filled_area = reach_area * filled
    per_cause = np.zeros((len(CAUSES), n))
    for c in range(len(CAUSES)):
        per_cause[c] = np.bincount(slot, weights=reach_area * (cause == c), minlength=n)
    reach_hole = np.bincount(slot, weights=reach_area, minlength=n)
    filled_hole = np.bincount(slot, weights=filled_area, minlength=n)
    detected_hole = filled_hole + np.bincount(slot, weights=det_area, minlength=n)
    planned_hole = filled_hole + np.bincount(slot, weights=plan_area, minlength=n)
    holes = tuple(
        HoleLoss(
            hole_id=int(h), reachable_area_m2=float(reach_hole[i]), filled_area_m2=float(filled_hole[i]),
            detected_area_m2=float(detected_hole[i]), planned_area_m2=float(planned_hole[i]),
            lost_m2={name: float(per_cause[c, i]) for c, name in enumerate(CAUSES)},
        )
        for i, h in enumerate(ids.tolist())
        if reach_hole[i] > 0
    )
    return LossAttribution(
        reachable_area_m2=float(reach_area.sum()),
        filled_area_m2=float(filled_area.sum()),
        lost_m2={name: float(per_cause[c].sum()) for c, name in enumerate(CAUSES)},
        holes=holes,
        sample_cause=cause,
        occlusion_checked=occlusion_checked,
    )
