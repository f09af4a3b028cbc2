"""How much of every hole is covered: detected holes (from their loops) and truth holes.

Detected hole: its boundary loop is projected on its best-fit plane (PCA); the enclosed
polygon is sampled on a square grid of ``sample_spacing_m``; a sample is covered when some
point, projected along the plane normal from at most ``depth_window_m`` in front of or behind
the plane (niches, vault pockets), lies within ``coverage_radius_m`` of it in the plane.
Truth hole: each unseen surface sample counts as covered when a recorded scan point lies
within ``truth_radius_m`` of it in 3D; the covered area is the sum of its samples' areas.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from matplotlib.path import Path as PolygonPath
from scipy.spatial import cKDTree

__all__ = [
    "CoverageConfig",
    "HoleCoverage",
    "TruthCoverage",
    "TruthHoleCoverage",
    "TruthSamples",
    "hole_coverage",
    "plane_frame",
    "truth_coverage",
]


@dataclass(frozen=True)
class CoverageConfig:
    """Required density and the tolerances of the coverage measures (metres)."""

    sample_spacing_m: float = 0.05
    coverage_radius_m: float = 0.05
    depth_window_m: float = 1.0
    closed_fraction: float = 0.95
    truth_radius_m: float = 0.05
    max_samples_per_hole: int = 200_000

    def __post_init__(self) -> None:
        for name in ("sample_spacing_m", "coverage_radius_m", "depth_window_m", "truth_radius_m"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")
        if not 0.0 < self.closed_fraction <= 1.0:
            raise ValueError(f"closed_fraction must be in (0, 1], got {self.closed_fraction}")
        if self.max_samples_per_hole < 1:
            raise ValueError(f"max_samples_per_hole must be >= 1, got {self.max_samples_per_hole}")


@dataclass(frozen=True)
class HoleCoverage:
    """Coverage of one detected hole, before the flight and after merging the scans."""

    hole_id: int
    area_m2: float
    samples: int
    fraction_before: float
    fraction_covered: float
    points_added: int
    closed: bool
    planarity_rms_m: float
    centroid_m: tuple[float, float, float]
    sample_points_m: npt.NDArray[np.float64]
    sample_covered: npt.NDArray[np.bool_]


def plane_frame(loop_m: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]:
    """Centroid and rows (u, v, n) of the loop's PCA frame; the RMS distance to the plane."""
    centroid = loop_m.mean(axis=0)
    centered = loop_m - centroid
    _, s, vt = np.linalg.svd(centered, full_matrices=False)
    if len(s) < 3 or s[1] < 1e-9:
        basis = np.eye(3)
        return centroid, basis, 0.0
    basis = vt[:3] if vt.shape[0] == 3 else np.vstack([vt, np.cross(vt[0], vt[1])])
    rms = float(np.sqrt(np.mean((centered @ basis[2]) ** 2)))
    return centroid, basis, rms


def _polygon_samples(
    loop_uv: npt.NDArray[np.float64], spacing_m: float, max_samples: int
) -> tuple[npt.NDArray[np.float64], float]:
    """Grid samples inside the polygon (shoelace area, m^2); at least the centroid."""
    x, y = loop_uv[:, 0], loop_uv[:, 1]
    area = 0.5 * abs(float(np.dot(x, np.roll(y, -1)) - np.dot(y, np.roll(x, -1))))
    lo, hi = loop_uv.min(axis=0), loop_uv.max(axis=0)
    cells = np.prod(np.maximum((hi - lo) / spacing_m, 1.0))
    step = spacing_m * max(1.0, float(np.sqrt(cells / max_samples)))
    gx = np.arange(lo[0] + step / 2, hi[0], step)
    gy = np.arange(lo[1] + step / 2, hi[1], step)
    grid = np.stack(np.meshgrid(gx, gy, indexing="ij"), axis=-1).reshape(-1, 2)
    inside = grid[PolygonPath(loop_uv).contains_points(grid)] if len(grid) else grid
    if len(inside) == 0:
        inside = loop_uv.mean(axis=0, keepdims=True)
    return inside, area


def _covered(
    samples_uv: npt.NDArray[np.float64], points_uvd: npt.NDArray[np.float64], config: CoverageConfig
) -> npt.NDArray[np.bool_]:
    near = points_uvd[np.abs(points_uvd[:, 2]) <= config.depth_window_m]
    if len(near) == 0:
        return np.zeros(len(samples_uv), dtype=bool)
    distance, _ = cKDTree(near[:, :2]).query(samples_uv, k=1, distance_upper_bound=config.coverage_radius_m)
    return np.isfinite(distance)


def hole_coverage(
    loops_m: Sequence[npt.ArrayLike],
    original_m: npt.NDArray[np.float64],
    added_m: npt.NDArray[np.float64],
    config: CoverageConfig,
    *,
    hole_ids: Sequence[int] | None = None,
) -> list[HoleCoverage]:
    """Per detected hole: area, covered fraction before/after, points added, closed or not."""
    original_tree = cKDTree(original_m) if len(original_m) else None
    added_tree = cKDTree(added_m) if len(added_m) else None
    results: list[HoleCoverage] = []
    for k, loop_like in enumerate(loops_m):
        loop = np.asarray(loop_like, dtype=np.float64).reshape(-1, 3)
        hole_id = int(hole_ids[k]) if hole_ids is not None else k
        centroid, basis, rms = plane_frame(loop)
        loop_uv = (loop - centroid) @ basis[:2].T
        samples_uv, area = _polygon_samples(loop_uv, config.sample_spacing_m, config.max_samples_per_hole)
        reach = float(np.max(np.linalg.norm(loop - centroid, axis=1))) + config.depth_window_m
        covered_before = np.zeros(len(samples_uv), dtype=bool)
        covered_after = np.zeros(len(samples_uv), dtype=bool)
        added_inside = 0
        if original_tree is not None:
            local = original_m[original_tree.query_ball_point(centroid, reach)]
            covered_before = _covered(samples_uv, (local - centroid) @ basis.T, config)
        covered_after = covered_before.copy()
        if added_tree is not None:
            local_uvd = (added_m[added_tree.query_ball_point(centroid, reach)] - centroid) @ basis.T
            covered_after |= _covered(samples_uv, local_uvd, config)
            in_depth = local_uvd[np.abs(local_uvd[:, 2]) <= config.depth_window_m]
            if len(in_depth) and len(loop_uv) >= 3:
                added_inside = int(PolygonPath(loop_uv).contains_points(in_depth[:, :2]).sum())
        fraction_after = float(covered_after.mean())
        samples_m = centroid + samples_uv @ basis[:2]
        results.append(
            HoleCoverage(
                hole_id=hole_id,
                area_m2=area,
                samples=len(samples_uv),
                fraction_before=float(covered_before.mean()),
                fraction_covered=fraction_after,
                points_added=added_inside,
                closed=fraction_after >= config.closed_fraction,
                planarity_rms_m=rms,
                centroid_m=(float(centroid[0]), float(centroid[1]), float(centroid[2])),
                sample_points_m=samples_m,
                sample_covered=covered_after,
            )
        )
    return results


@dataclass(frozen=True)
class TruthSamples:
    """Unseen surface samples of the truth holes: positions, hole id, area and reachability each.

    ``normals`` (N x 3 unit surface normals, when known) let the loss attribution test incidence.
    """

    points_m: npt.NDArray[np.float64]
    hole_id: npt.NDArray[np.int64]
    area_m2: npt.NDArray[np.float64]
    reachable: npt.NDArray[np.bool_]
    normals: npt.NDArray[np.float64] | None = None

    def __post_init__(self) -> None:
        n = len(self.points_m)
        if self.points_m.shape != (n, 3) or not (len(self.hole_id) == len(self.area_m2) == len(self.reachable) == n):
            raise ValueError(
                f"truth samples need N x 3 points with N ids, areas and reachability flags, got {self.points_m.shape}, "
                f"{len(self.hole_id)}, {len(self.area_m2)}, {len(self.reachable)}"
            )
        if self.normals is not None and self.normals.shape != (n, 3):
            raise ValueError(f"truth normals must be N x 3 like the points, got {self.normals.shape}")


@dataclass(frozen=True)
class TruthHoleCoverage:
    """One truth hole: its area, the part a drone can reach, and how much of that is now covered."""

    hole_id: int
    area_m2: float
    reachable_area_m2: float
    filled_area_m2: float
    fill_fraction: float


@dataclass(frozen=True)
class TruthCoverage:
    """Truly unseen, reachable surface now covered: overall and per truth hole."""

    reachable_area_m2: float
    filled_area_m2: float
    fill_fraction: float
    unreachable_area_m2: float
    holes: tuple[TruthHoleCoverage, ...]
    sample_filled: npt.NDArray[np.bool_]


def truth_coverage(truth: TruthSamples, scan_points_m: npt.NDArray[np.float64], radius_m: float) -> TruthCoverage:
    """Which unseen truth samples a scan point now lies within ``radius_m`` of, and the areas.

    Only reachable samples count toward the fill fraction: filled reachable area / reachable area.
    """
    filled = np.zeros(len(truth.points_m), dtype=bool)
    if len(scan_points_m) and len(truth.points_m):
        distance, _ = cKDTree(scan_points_m).query(truth.points_m, k=1, distance_upper_bound=radius_m)
        filled = np.isfinite(distance)
    ids, slot = np.unique(truth.hole_id, return_inverse=True)
    reach_area = truth.area_m2 * truth.reachable
    total = np.bincount(slot, weights=truth.area_m2, minlength=len(ids))
    reach = np.bincount(slot, weights=reach_area, minlength=len(ids))
    got = np.bincount(slot, weights=reach_area * filled, minlength=len(ids))
    holes = tuple(
        TruthHoleCoverage(int(h), float(total[i]), float(reach[i]), float(got[i]), float(got[i] / reach[i]) if reach[i] > 0 else 0.0)
        for i, h in enumerate(ids.tolist())
    )
    reachable_area = float(reach_area.sum())
    filled_area = float((reach_area * filled).sum())
    return TruthCoverage(
        reachable_area_m2=reachable_area,
        filled_area_m2=filled_area,
        fill_fraction=filled_area / reachable_area if reachable_area > 0 else 1.0,
        unreachable_area_m2=float(truth.area_m2.sum()) - reachable_area,
        holes=holes,
        sample_filled=filled,
    )
