"""Bring recorded scans into the map frame and merge them with the original cloud.

A scan point p in the sensor frame maps to R_wb (R_bs p + t_bs) + t_wb, with the body pose
(R_wb, t_wb) interpolated at the scan stamp and the fixed LiDAR mount (R_bs, t_bs).
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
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


_GRID_SHIFT_VOXELS = 0.37

#: Voxels per axis on either side of a voxel set's origin (21-bit packed keys).
_HALF_VOXELS = 2**20
_EMPTY = np.int64(-1)
#: Fibonacci hashing: the top bits of key * 2^64 / golden ratio (as a wrapping int64) pick the slot.
_GOLDEN = -7046029254386353131


@numba.njit(cache=True, nogil=True)
def _slot(key: int, shift: int, mask: int) -> int:  # pragma: no cover - compiled
    """Home slot of a voxel key in a table of ``mask + 1`` = 2^(64 - shift) slots."""
    return ((key * _GOLDEN) >> shift) & mask


@numba.njit(cache=True, nogil=True)
def _first_in_voxel(
    points: npt.NDArray[np.float64], origin: npt.NDArray[np.float64], inv_voxel: float,
    table: npt.NDArray[np.int64], fresh: npt.NDArray[np.bool_],
) -> tuple[int, int]:  # pragma: no cover - compiled
    """Insert each point's voxel key into the open-addressing ``table``; ``fresh[i]`` when it was new.

    Returns (keys inserted, points outside the key range).
    """
    mask = table.size - 1
    shift = 64 - int(np.log2(table.size))
    inserted = 0
    outside = 0
    limit = 2 * _HALF_VOXELS
    for i in range(points.shape[0]):
        cx = int(np.floor((points[i, 0] - origin[0]) * inv_voxel))
        cy = int(np.floor((points[i, 1] - origin[1]) * inv_voxel))
        cz = int(np.floor((points[i, 2] - origin[2]) * inv_voxel))
        if cx < 0 or cy < 0 or cz < 0 or cx >= limit or cy >= limit or cz >= limit:
            outside += 1
            continue
        key = (cx << 42) | (cy << 21) | cz
        slot = _slot(key, shift, mask)
        while True:
            held = table[slot]
            if held == -1:
                table[slot] = key
                fresh[i] = True
                inserted += 1
                break
            if held == key:
                break
            slot = (slot + 1) & mask
    return inserted, outside


class _VoxelSet:
    """The voxels (edge ``voxel_m``, grid fixed at ``origin_m``) that points have fallen in so far.

    :meth:`add` tells, per point, whether it is the first in its voxel: one hash-set pass, no
    sort; the set grows as needed and spans 2^20 voxels on either side of the origin.
    """

    def __init__(self, voxel_m: float, origin_m: npt.NDArray[np.float64]) -> None:
        self.inv_voxel = 1.0 / voxel_m
        self.origin_m = np.asarray(origin_m, dtype=np.float64) - _HALF_VOXELS * voxel_m
        self.table = np.full(1 << 16, _EMPTY, dtype=np.int64)
        self.count = 0
        self.outside = 0

    def add(self, points_m: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
        """Mark the points that are the first in their voxel; their voxels join the set."""
        pts = np.ascontiguousarray(points_m, dtype=np.float64).reshape(-1, 3)
        if 2 * (self.count + len(pts)) > self.table.size:
            self._grow(2 * (self.count + len(pts)))
        fresh = np.zeros(len(pts), dtype=np.bool_)
        inserted, outside = _first_in_voxel(pts, self.origin_m, self.inv_voxel, self.table, fresh)
        self.count += inserted
        self.outside += outside
        return fresh

    def _grow(self, needed: int) -> None:
        keys = self.table[self.table != _EMPTY]
        size = 1 << int(np.ceil(np.log2(max(needed, 2))))
        self.table = np.full(size, _EMPTY, dtype=np.int64)
        if len(keys):
            _reinsert(keys, self.table)


@numba.njit(cache=True, nogil=True)
def _reinsert(keys: npt.NDArray[np.int64], table: npt.NDArray[np.int64]) -> None:  # pragma: no cover - compiled
    mask = table.size - 1
    shift = 64 - int(np.log2(table.size))
    for key in keys:
        slot = _slot(key, shift, mask)
        while table[slot] != -1:
            slot = (slot + 1) & mask
        table[slot] = key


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
    # grid shifted off the first sensor position: walls and floors often lie at round
    # coordinates (a drone at rest is 0.1 m above the floor), and noisy points on a voxel
    # face would fill two layers
    anchor = sensors[0] if len(sensors) else np.zeros(3)
    grid = _VoxelSet(config.voxel_m, anchor - _GRID_SHIFT_VOXELS * config.voxel_m)
    kept: list[npt.NDArray[np.float64]] = []
    kept_scan: list[npt.NDArray[np.int64]] = []
    for i in used:
        pts = np.asarray(scans[i].points_sensor, dtype=np.float64)
        if config.min_range_m > 0 and len(pts):
            pts = pts[np.einsum("ij,ij->i", pts, pts) >= config.min_range_m**2]
        if len(pts):
            rot = body[i] @ mount
            placed = pts @ rot.T + (body[i] @ mount_t + positions[i])
            if config.thin_scans:
                placed = placed[grid.add(placed)]
            kept.append(placed)
            kept_scan.append(np.full(len(placed), i, dtype=np.int64))
    kept_points = np.concatenate(kept) if kept else np.zeros((0, 3))
    kept_index = np.concatenate(kept_scan) if kept_scan else np.zeros(0, np.int64)
    if grid.outside:
        issues.append(
            f"{grid.outside} scan points lie over {_HALF_VOXELS * config.voxel_m / 1000:.0f} km from the first scan; left out"
        )
    return MappedScans(
        points_map=kept_points.reshape(-1, 3),
        scan_index=kept_index,
        sensor_positions_m=sensors.reshape(-1, 3),
        scans_used=int(valid.sum()),
        scans_without_pose=missing,
        issues=tuple(issues),
    )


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
    return np.flatnonzero(_VoxelSet(voxel_m, points.min(axis=0)).add(points)).astype(np.int64)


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
    voxels = _VoxelSet(voxel_m, np.minimum(original_m.min(axis=0, initial=np.inf), added_m.min(axis=0)))
    voxels.add(original_m)
    points = np.concatenate([original_m, added_m[voxels.add(added_m)]])
    mask = np.zeros(len(points), dtype=bool)
    mask[len(original_m):] = True
    return MergedCloud(points, mask)
