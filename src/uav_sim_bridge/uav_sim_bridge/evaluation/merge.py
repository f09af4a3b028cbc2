"""Bring recorded scans into the map frame and merge them with the original cloud.

A scan point p in the sensor frame maps to R_wb (R_bs p + t_bs) + t_wb, with the body pose
(R_wb, t_wb) interpolated at the scan stamp and the fixed LiDAR mount (R_bs, t_bs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial.transform import Rotation

from uav_sim_bridge.evaluation.recording import Recording

__all__ = [
    "MappedScans",
    "MergeConfig",
    "MergedCloud",
    "cloud_spacing_m",
    "merge_with_cloud",
    "scans_to_map",
    "voxel_thin",
]


@dataclass(frozen=True)
class MergeConfig:
    """How scans are placed and thinned; the LiDAR mount is given in the body frame (FLU).

    With ``thin_scans`` the placed scan points are kept one per ``voxel_m`` voxel (streamed, so
    long recordings fit in memory); the first point of a voxel wins. The merged cloud (what the
    detector sees next) adds scan points at ``merge_voxel_m``, by default the original cloud's
    own spacing, so its density stays uniform.
    """

    mount_xyz_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    mount_rpy_deg: tuple[float, float, float] = (0.0, 0.0, 0.0)
    min_range_m: float = 0.05
    max_pose_gap_s: float = 0.5
    pose_tolerance_s: float = 0.1
    voxel_m: float = 0.02
    thin_scans: bool = True
    merge_voxel_m: float | None = None

    def __post_init__(self) -> None:
        if len(self.mount_xyz_m) != 3 or len(self.mount_rpy_deg) != 3:
            raise ValueError(f"mount needs 3 values each, got {self.mount_xyz_m}, {self.mount_rpy_deg}")
        if self.min_range_m < 0:
            raise ValueError(f"min_range_m must be >= 0, got {self.min_range_m}")
        if self.max_pose_gap_s <= 0 or self.pose_tolerance_s < 0:
            raise ValueError(f"pose gaps must be positive, got {self.max_pose_gap_s}, {self.pose_tolerance_s}")
        if self.voxel_m <= 0:
            raise ValueError(f"voxel_m must be positive, got {self.voxel_m}")
        if self.merge_voxel_m is not None and self.merge_voxel_m <= 0:
            raise ValueError(f"merge_voxel_m must be positive, got {self.merge_voxel_m}")


@dataclass(frozen=True)
class MappedScans:
    """Scan points in the map frame (N x 3, voxel-thinned unless told not to), their scan index, the scans left out."""

    points_map: npt.NDArray[np.float64]
    scan_index: npt.NDArray[np.int64]
    sensor_positions_m: npt.NDArray[np.float64]
    scans_used: int
    scans_without_pose: int
    issues: tuple[str, ...]


#: Voxels of the scan grid per axis on either side of its origin (21-bit packed keys).
_GRID_HALF_M_PER_VOXEL = 2**20
_GRID_SHIFT_VOXELS = 0.37
_CHUNK_POINTS = 2_000_000


class _ScanGrid:
    """Placed scan points thinned to one per voxel of a grid fixed at the first scan (first point wins).

    The grid is shifted off the first sensor position by a fraction of a voxel: walls and
    floors often lie at round coordinates (a drone at rest is 0.1 m above the floor), and
    noisy points on a voxel face would fill two layers.
    Points are thinned per chunk of about two million and once more at the end, so memory
    follows the thinned size and each point is sorted about twice.
    """

    def __init__(self, voxel_m: float, anchor_m: npt.NDArray[np.float64], thin: bool) -> None:
        self.voxel_m = voxel_m
        self.origin_m = anchor_m - (_GRID_HALF_M_PER_VOXEL + _GRID_SHIFT_VOXELS) * voxel_m
        self.thin = thin
        self.points: list[npt.NDArray[np.float64]] = []
        self.index: list[npt.NDArray[np.int64]] = []
        self.keys: list[npt.NDArray[np.int64]] = []
        self.pending: list[tuple[npt.NDArray[np.float64], int]] = []
        self.pending_count = 0
        self.outside = 0

    def add(self, points_m: npt.NDArray[np.float64], scan: int) -> None:
        """Queue one scan's map points; thin when a chunk is full."""
        self.pending.append((points_m, scan))
        self.pending_count += len(points_m)
        if self.pending_count >= _CHUNK_POINTS:
            self._flush()

    def _flush(self) -> None:
        if not self.pending:
            return
        pts = np.concatenate([p for p, _ in self.pending])
        idx = np.concatenate([np.full(len(p), s, dtype=np.int64) for p, s in self.pending])
        self.pending, self.pending_count = [], 0
        cells = np.floor((pts - self.origin_m) / self.voxel_m).astype(np.int64)
        inside = np.all((cells >= 0) & (cells < 2 * _GRID_HALF_M_PER_VOXEL), axis=1)
        self.outside += int((~inside).sum())
        pts, idx, cells = pts[inside], idx[inside], cells[inside]
        keys = (cells[:, 0] << 42) | (cells[:, 1] << 21) | cells[:, 2]
        if self.thin:
            _, first = np.unique(keys, return_index=True)
            first.sort()
            pts, idx, keys = pts[first], idx[first], keys[first]
        self.points.append(pts)
        self.index.append(idx)
        self.keys.append(keys)

    def result(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64], int]:
        """Thinned points (M x 3), the scan each came from, and how many fell outside the grid."""
        self._flush()
        if not self.points:
            return np.zeros((0, 3)), np.zeros(0, np.int64), self.outside
        pts, idx = np.concatenate(self.points), np.concatenate(self.index)
        if self.thin and len(self.points) > 1:
            _, first = np.unique(np.concatenate(self.keys), return_index=True)
            first.sort()
            pts, idx = pts[first], idx[first]
        return pts, idx, self.outside


def scans_to_map(recording: Recording, config: MergeConfig) -> MappedScans:
    """Transform every scan with a pose into the map frame; scans without one are counted."""
    issues: list[str] = []
    scans = recording.scans
    if not scans or recording.poses is None:
        return MappedScans(np.zeros((0, 3)), np.zeros(0, np.int64), np.zeros((0, 3)), 0, len(scans), ())
    stamps = np.array([s.stamp_ns for s in scans], dtype=np.int64)
    positions, quats, valid = recording.poses.interpolate(
        stamps, max_gap_s=config.max_pose_gap_s, tolerance_s=config.pose_tolerance_s
    )
    missing = int((~valid).sum())
    if missing:
        first = int(np.flatnonzero(~valid)[0])
        issues.append(
            f"{missing} of {len(scans)} scans have no pose on {recording.poses.topic!r} within "
            f"{config.max_pose_gap_s} s (first at stamp {scans[first].stamp_ns} ns; poses cover "
            f"{recording.poses.stamps_ns[0]}..{recording.poses.stamps_ns[-1]} ns); left out"
        )
    mount = Rotation.from_euler("xyz", config.mount_rpy_deg, degrees=True).as_matrix()
    mount_t = np.asarray(config.mount_xyz_m, dtype=np.float64)
    body = Rotation.from_quat(quats).as_matrix()
    used = np.flatnonzero(valid)
    sensors = np.einsum("nij,j->ni", body[used], mount_t) + positions[used]
    grid = _ScanGrid(config.voxel_m, sensors[0] if len(sensors) else np.zeros(3), config.thin_scans)
    for i in used:
        pts = np.asarray(scans[i].points_sensor, dtype=np.float64)
        if config.min_range_m > 0 and len(pts):
            pts = pts[np.einsum("ij,ij->i", pts, pts) >= config.min_range_m**2]
        if len(pts):
            rot = body[i] @ mount
            grid.add(pts @ rot.T + (body[i] @ mount_t + positions[i]), int(i))
    kept_points, kept_index, outside = grid.result()
    if outside:
        issues.append(f"{outside} scan points lie over {_GRID_HALF_M_PER_VOXEL * config.voxel_m / 1000:.0f} km from the first scan; left out")
    return MappedScans(
        points_map=kept_points.reshape(-1, 3),
        scan_index=kept_index,
        sensor_positions_m=sensors.reshape(-1, 3),
        scans_used=int(valid.sum()),
        scans_without_pose=missing,
        issues=tuple(issues),
    )


def _voxel_keys(points: npt.NDArray[np.float64], voxel_m: float, origin: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """One integer key per voxel; ``origin`` is at or below every point on each axis."""
    cells = ((points - origin) * (1.0 / voxel_m)).astype(np.int64)
    dims = cells.max(axis=0) + 1 if len(cells) else np.ones(3, np.int64)
    return (cells[:, 0] * dims[1] + cells[:, 1]) * dims[2] + cells[:, 2]


def cloud_spacing_m(points_m: npt.NDArray[np.float64], sample: int = 20_000, seed: int = 0) -> float:
    """Median nearest-neighbour distance of a cloud (on a random sample of its points)."""
    from scipy.spatial import cKDTree

    if len(points_m) < 2:
        return 0.0
    rng = np.random.default_rng(seed)
    probe = points_m[rng.choice(len(points_m), min(sample, len(points_m)), replace=False)]
    distance, _ = cKDTree(points_m).query(probe, k=2)
    return float(np.median(distance[:, 1]))


def voxel_thin(points: npt.NDArray[np.float64], voxel_m: float) -> npt.NDArray[np.int64]:
    """Indices of the first point in each occupied voxel of edge ``voxel_m`` (sorted)."""
    if len(points) == 0:
        return np.zeros(0, np.int64)
    keys = _voxel_keys(points, voxel_m, points.min(axis=0))
    _, first = np.unique(keys, return_index=True)
    return np.sort(first).astype(np.int64)


@dataclass(frozen=True)
class MergedCloud:
    """The original cloud plus the new scan points that fall in voxels it left empty."""

    points_m: npt.NDArray[np.float64]
    added_mask: npt.NDArray[np.bool_]

    @property
    def added_count(self) -> int:
        """How many points the scans added."""
        return int(self.added_mask.sum())


def merge_with_cloud(
    original_m: npt.NDArray[np.float64], added_m: npt.NDArray[np.float64], voxel_m: float
) -> MergedCloud:
    """Keep every original point; add one scan point per voxel the original leaves empty."""
    original_m = np.asarray(original_m, dtype=np.float64).reshape(-1, 3)
    added_m = np.asarray(added_m, dtype=np.float64).reshape(-1, 3)
    if len(added_m) == 0:
        return MergedCloud(original_m.copy(), np.zeros(len(original_m), dtype=bool))
    both = np.concatenate([original_m, added_m])
    keys = _voxel_keys(both, voxel_m, both.min(axis=0))
    occupied = np.unique(keys[: len(original_m)])
    added_keys = keys[len(original_m):]
    fresh = ~np.isin(added_keys, occupied, assume_unique=False)
    candidates = np.flatnonzero(fresh)
    _, first = np.unique(added_keys[candidates], return_index=True)
    keep = np.sort(candidates[first])
    points = np.concatenate([original_m, added_m[keep]])
    mask = np.zeros(len(points), dtype=bool)
    mask[len(original_m):] = True
    return MergedCloud(points, mask)
