"""Planes through hole boundaries: seeded, vectorised RANSAC (thesis 4.1) and sequential splitting.

A hole whose boundary is far from one plane (a missing room corner) is split into the planes
sequential RANSAC finds, each carrying its own boundary points, instead of being flattened.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "HolePlanes",
    "Plane",
    "PlaneSegment",
    "fit_hole_planes",
    "is_degenerate",
    "ransac_plane",
    "refine_plane",
]

_MERGE_ANGLE_DEG = 15.0
_MAX_DISTANCE_ENTRIES = 4_000_000
_MAX_SCORING_POINTS = 400
_CHUNK_HYPOTHESES = 64
_CONFIDENCE = 0.9999


@dataclass(frozen=True)
class Plane:
    """Plane ``normal . (p - point_m) = 0``; ``normal`` is unit length, its sign arbitrary."""

    point_m: npt.NDArray[np.float64]
    normal: npt.NDArray[np.float64]

    def distance_m(self, points_m: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Unsigned distance of each point to the plane."""
        return np.abs((points_m - self.point_m) @ self.normal)


@dataclass(frozen=True)
class PlaneSegment:
    """One plane of a hole and the boundary points assigned to it."""

    plane: Plane
    points_m: npt.NDArray[np.float64]
    inlier_ratio: float
    rms_m: float


@dataclass(frozen=True)
class HolePlanes:
    """The planes of one hole: ``planar`` when a single plane holds enough of the boundary."""

    segments: tuple[PlaneSegment, ...]
    planar: bool
    best_inlier_ratio: float
    n_outliers: int


def is_degenerate(points_m: npt.NDArray[np.float64]) -> bool:
    """True when the points cannot define a plane: fewer than three, or (nearly) collinear."""
    if len(points_m) < 3:
        return True
    centred = points_m - points_m.mean(axis=0)
    singular = np.linalg.svd(centred, compute_uv=False)
    return bool(singular[1] <= 1e-3 * singular[0] + 1e-12)


def refine_plane(points_m: npt.NDArray[np.float64]) -> Plane:
    """Least-squares plane (total least squares via SVD) through at least three points."""
    centroid = points_m.mean(axis=0)
    _, _, vt = np.linalg.svd(points_m - centroid, full_matrices=False)
    normal = vt[2] / np.linalg.norm(vt[2])
    return Plane(point_m=centroid, normal=normal)


def _needed_hypotheses(inlier_ratio: float) -> float:
    """Hypotheses after which an all-inlier triple was drawn with 99.99 % confidence."""
    w3 = min(max(inlier_ratio, 1e-6), 1.0) ** 3
    if w3 >= 1.0:
        return 0.0
    return float(np.log(1.0 - _CONFIDENCE) / np.log(1.0 - w3))


def ransac_plane(
    points_m: npt.NDArray[np.float64],
    iterations: int,
    threshold_m: float,
    rng: np.random.Generator,
) -> tuple[Plane, npt.NDArray[np.bool_]] | None:
    """Best plane by inlier count over ``iterations`` random triples, refined on its inliers.

    Ties in the inlier count go to the smaller summed inlier distance; hypotheses are scored
    on at most 400 of the points (a seeded subset) and drawing stops early once the best
    inlier ratio makes an all-inlier triple 99.99 % certain to have been drawn. Returns ``None`` when no triple spans a
    plane (collinear input).
    """
    n = len(points_m)
    if n < 3:
        return None
    triples = rng.integers(0, n, size=(iterations, 3))
    scoring = points_m if n <= _MAX_SCORING_POINTS else points_m[rng.choice(n, _MAX_SCORING_POINTS, replace=False)]
    a, b, c = points_m[triples[:, 0]], points_m[triples[:, 1]], points_m[triples[:, 2]]
    normals = np.cross(b - a, c - a)
    norms = np.linalg.norm(normals, axis=1)
    scale = max(float(np.ptp(points_m, axis=0).max()), 1e-12)
    valid = norms > 1e-9 * scale * scale
    if not valid.any():
        return None
    normals = normals[valid] / norms[valid, None]
    anchors = a[valid]
    offsets = np.einsum("ij,ij->i", normals, anchors)
    best_count, best_cost, best = -1, np.inf, 0
    chunk = max(_CHUNK_HYPOTHESES, _MAX_DISTANCE_ENTRIES // len(scoring) // _CHUNK_HYPOTHESES * _CHUNK_HYPOTHESES)
    chunk = min(chunk, _CHUNK_HYPOTHESES * 4)
    for start in range(0, len(normals), chunk):
        dist = np.abs(scoring @ normals[start:start + chunk].T - offsets[start:start + chunk])
        inliers = dist <= threshold_m
        counts = inliers.sum(axis=0)
        costs = np.where(inliers, dist, 0.0).sum(axis=0)
        order = np.lexsort((costs, -counts))
        top = int(order[0])
        if counts[top] > best_count or (counts[top] == best_count and costs[top] < best_cost):
            best_count, best_cost, best = int(counts[top]), float(costs[top]), start + top
        if start + chunk >= _needed_hypotheses(best_count / len(scoring)):
            break
    plane = Plane(point_m=anchors[best], normal=normals[best])
    inliers = plane.distance_m(points_m) <= threshold_m
    if inliers.sum() >= 3 and not is_degenerate(points_m[inliers]):
        refined = refine_plane(points_m[inliers])
        refined_inliers = refined.distance_m(points_m) <= threshold_m
        if refined_inliers.sum() >= inliers.sum():
            plane, inliers = refined, refined_inliers
    return plane, inliers


def _segment(points_m: npt.NDArray[np.float64], plane: Plane, total: int) -> PlaneSegment:
    rms = float(np.sqrt(np.mean(plane.distance_m(points_m) ** 2)))
    return PlaneSegment(plane=plane, points_m=points_m, inlier_ratio=len(points_m) / total, rms_m=rms)


def fit_hole_planes(
    points_m: npt.NDArray[np.float64],
    *,
    iterations: int,
    threshold_m: float,
    planar_inlier_ratio: float,
    max_planes: int,
    min_plane_points: int,
    rng: np.random.Generator,
) -> HolePlanes | None:
    """Planes of one hole boundary, or ``None`` for a degenerate (collinear) boundary.

    A single RANSAC plane holding at least ``planar_inlier_ratio`` of the points makes the hole
    planar. Otherwise planes are peeled off one by one (sequential RANSAC); a plane nearly
    parallel to an earlier one (< 15 deg) is merged into it; left-over points join the nearest
    plane within three thresholds or count as outliers.
    """
    if is_degenerate(points_m):
        return None
    total = len(points_m)
    first = ransac_plane(points_m, iterations, threshold_m, rng)
    if first is None:
        return None
    plane, inliers = first
    ratio = float(inliers.mean())
    if ratio >= planar_inlier_ratio or max_planes == 1:
        return HolePlanes(
            segments=(_segment(points_m[inliers], plane, total),),
            planar=ratio >= planar_inlier_ratio,
            best_inlier_ratio=ratio,
            n_outliers=int((~inliers).sum()),
        )
    groups: list[list[int]] = [list(np.flatnonzero(inliers))]
    planes = [plane]
    remaining = np.flatnonzero(~inliers)
    cos_merge = np.cos(np.radians(_MERGE_ANGLE_DEG))
    while len(remaining) >= min_plane_points and len(planes) < max_planes:
        found = ransac_plane(points_m[remaining], iterations, threshold_m, rng)
        if found is None:
            break
        candidate, local = found
        if local.sum() < min_plane_points:
            break
        members = remaining[local]
        parallel = [i for i, p in enumerate(planes) if abs(float(p.normal @ candidate.normal)) >= cos_merge]
        if parallel:
            target = parallel[0]
            groups[target].extend(members.tolist())
            planes[target] = refine_plane(points_m[groups[target]])
        else:
            groups.append(members.tolist())
            planes.append(candidate)
        remaining = remaining[~local]
    n_outliers = 0
    if len(remaining):
        dist = np.stack([p.distance_m(points_m[remaining]) for p in planes], axis=1)
        nearest = dist.argmin(axis=1)
        close = dist[np.arange(len(remaining)), nearest] <= 3.0 * threshold_m
        for idx, plane_index in zip(remaining[close], nearest[close], strict=True):
            groups[int(plane_index)].append(int(idx))
        n_outliers = int((~close).sum())
    segments = []
    for group, p in zip(groups, planes, strict=True):
        chosen = points_m[np.sort(np.asarray(group, dtype=np.int64))]
        if len(chosen) >= 3 and not is_degenerate(chosen):
            segments.append(_segment(chosen, p, total))
        else:
            n_outliers += len(chosen)
    return HolePlanes(
        segments=tuple(segments),
        planar=len(segments) == 1,
        best_inlier_ratio=ratio,
        n_outliers=n_outliers,
    )
