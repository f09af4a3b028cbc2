"""3D occupancy grid of a building scan, inflated by a clearance radius, with line-of-sight tests.

A cell is *blocked* when a scan point lies within ``clearance_m`` of its centre (Euclidean
distance transform of the raw occupancy), or when it lies outside the grid: the flight volume
is the scan's bounding box plus a margin, so a path can never leave the building's extent.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt
from scipy import ndimage

from uav_sim_bridge.flight.errors import PlanningError

__all__ = ["GridConfig", "OccupancyGrid"]


@dataclass(frozen=True)
class GridConfig:
    """How the grid is built: cell size, the drone's clearance and the padding around the scan."""

    resolution_m: float = 0.2
    clearance_m: float = 0.5
    margin_m: float = 0.6
    min_points_per_cell: int = 1
    max_cells: int = 40_000_000

    def __post_init__(self) -> None:
        if not self.resolution_m > 0.0:
            raise ValueError(f"resolution_m must be > 0, got {self.resolution_m}")
        if self.clearance_m < 0.0:
            raise ValueError(f"clearance_m must be >= 0, got {self.clearance_m}")
        if self.margin_m < 0.0:
            raise ValueError(f"margin_m must be >= 0, got {self.margin_m}")
        if self.min_points_per_cell < 1:
            raise ValueError(f"min_points_per_cell must be >= 1, got {self.min_points_per_cell}")
        if self.max_cells < 1:
            raise ValueError(f"max_cells must be >= 1, got {self.max_cells}")


@numba.njit(cache=True, nogil=True)
def _axis_setup(a: float, b: float, cell: int) -> tuple[int, float, float]:
    """DDA step direction, parameter of the first boundary crossing and per-cell increment."""
    d = b - a
    if d > 0.0:
        return 1, (cell + 1.0 - a) / d, 1.0 / d
    if d < 0.0:
        return -1, (a - cell) / -d, -1.0 / d
    return 0, np.inf, np.inf


@numba.njit(cache=True, nogil=True)
def _segment_free(blocked: np.ndarray, origin: np.ndarray, inv_res: float, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether every cell the segment a-b crosses is free (Amanatides-Woo voxel traversal)."""
    nx, ny, nz = blocked.shape
    ax = (a[0] - origin[0]) * inv_res
    ay = (a[1] - origin[1]) * inv_res
    az = (a[2] - origin[2]) * inv_res
    bx = (b[0] - origin[0]) * inv_res
    by = (b[1] - origin[1]) * inv_res
    bz = (b[2] - origin[2]) * inv_res
    i, j, k = int(np.floor(ax)), int(np.floor(ay)), int(np.floor(az))
    ie, je, ke = int(np.floor(bx)), int(np.floor(by)), int(np.floor(bz))
    if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
        return False
    if ie < 0 or je < 0 or ke < 0 or ie >= nx or je >= ny or ke >= nz:
        return False
    if blocked[i, j, k]:
        return False
    sx, tx, dtx = _axis_setup(ax, bx, i)
    sy, ty, dty = _axis_setup(ay, by, j)
    sz, tz, dtz = _axis_setup(az, bz, k)
    for _ in range(abs(ie - i) + abs(je - j) + abs(ke - k)):
        if tx <= ty and tx <= tz:
            i += sx
            tx += dtx
        elif ty <= tz:
            j += sy
            ty += dty
        else:
            k += sz
            tz += dtz
        if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
            return False
        if blocked[i, j, k]:
            return False
    return not blocked[ie, je, ke]


@numba.njit(cache=True, nogil=True)
def _segments_free(blocked: np.ndarray, origin: np.ndarray, inv_res: float, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(a.shape[0], dtype=np.bool_)
    for k in range(a.shape[0]):
        out[k] = _segment_free(blocked, origin, inv_res, a[k], b[k])
    return out


@numba.njit(cache=True, nogil=True)
def _pairwise_free(blocked: np.ndarray, origin: np.ndarray, inv_res: float, p: np.ndarray) -> np.ndarray:
    n = p.shape[0]
    out = np.zeros((n, n), dtype=np.bool_)
    for i in range(n):
        out[i, i] = True
        for j in range(i + 1, n):
            free = _segment_free(blocked, origin, inv_res, p[i], p[j])
            out[i, j] = free
            out[j, i] = free
    return out


class OccupancyGrid:
    """Blocked/free voxels over the flight volume (map ENU, metres), built once per cloud."""

    def __init__(
        self,
        blocked: npt.NDArray[np.bool_],
        origin_m: npt.ArrayLike,
        resolution_m: float,
        clearance_cells_m: npt.NDArray[np.float32] | None = None,
    ) -> None:
        self.blocked = np.ascontiguousarray(blocked, dtype=np.bool_)
        if self.blocked.ndim != 3:
            raise PlanningError(f"occupancy needs a 3-D array, got shape {self.blocked.shape}")
        self.origin_m = np.asarray(origin_m, dtype=np.float64).reshape(3)
        self.resolution_m = float(resolution_m)
        self._inv_res = 1.0 / self.resolution_m
        self.distance_m = clearance_cells_m

    @classmethod
    def from_points(cls, points_m: npt.ArrayLike, config: GridConfig | None = None) -> OccupancyGrid:
        """Voxelise a cloud (N x 3, map) and block every cell within the clearance of a point."""
        cfg = config or GridConfig()
        pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts) == 0:
            raise PlanningError("cannot build an occupancy grid from an empty cloud")
        lo = pts.min(axis=0) - cfg.margin_m
        hi = pts.max(axis=0) + cfg.margin_m
        shape = np.maximum(np.ceil((hi - lo) / cfg.resolution_m).astype(np.int64), 1)
        if int(np.prod(shape)) > cfg.max_cells:
            raise PlanningError(
                f"grid of {tuple(shape)} cells exceeds max_cells={cfg.max_cells}; raise resolution_m"
            )
        idx = np.floor((pts - lo) / cfg.resolution_m).astype(np.int64)
        idx = np.minimum(idx, shape - 1)
        flat = np.ravel_multi_index(idx.T, tuple(shape))
        counts = np.bincount(flat, minlength=int(np.prod(shape)))
        occupied = (counts >= cfg.min_points_per_cell).reshape(tuple(shape))
        distance_m = ndimage.distance_transform_edt(~occupied, sampling=cfg.resolution_m).astype(np.float32)
        # A cell centre within clearance of an occupied cell's centre, padded by half a cell so
        # the points anywhere inside that occupied cell are covered.
        blocked = distance_m <= cfg.clearance_m + 0.5 * cfg.resolution_m * np.sqrt(3.0)
        return cls(blocked, lo, cfg.resolution_m, distance_m)

    @property
    def shape(self) -> tuple[int, int, int]:
        """Cells along x, y, z."""
        nx, ny, nz = self.blocked.shape
        return int(nx), int(ny), int(nz)

    @property
    def bounds_m(self) -> npt.NDArray[np.float64]:
        """Lower and upper corner of the grid (2 x 3, map)."""
        return np.vstack([self.origin_m, self.origin_m + np.asarray(self.shape) * self.resolution_m])

    def index_of(self, points_m: npt.ArrayLike) -> npt.NDArray[np.int64]:
        """Integer cell index of each point (N x 3); may lie outside the grid."""
        pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
        return np.floor((pts - self.origin_m) * self._inv_res).astype(np.int64)

    def center_of(self, index: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Centre (map, metres) of each cell index (N x 3)."""
        return self.origin_m + (np.asarray(index, dtype=np.float64).reshape(-1, 3) + 0.5) * self.resolution_m

    def inside(self, index: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Whether each cell index lies inside the grid."""
        idx = np.asarray(index, dtype=np.int64).reshape(-1, 3)
        return np.all((idx >= 0) & (idx < np.asarray(self.shape)), axis=1)

    def is_free(self, points_m: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Whether each point (N x 3, map) lies in a free cell inside the grid."""
        idx = self.index_of(points_m)
        ok = self.inside(idx)
        out = np.zeros(len(idx), dtype=np.bool_)
        out[ok] = ~self.blocked[idx[ok, 0], idx[ok, 1], idx[ok, 2]]
        return out

    def segments_free(self, starts_m: npt.ArrayLike, ends_m: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Line of sight: whether each segment start->end (N x 3 each) crosses only free cells."""
        a = np.ascontiguousarray(np.asarray(starts_m, dtype=np.float64).reshape(-1, 3))
        b = np.ascontiguousarray(np.asarray(ends_m, dtype=np.float64).reshape(-1, 3))
        if a.shape != b.shape:
            raise PlanningError(f"{len(a)} segment starts for {len(b)} ends")
        return _segments_free(self.blocked, self.origin_m, self._inv_res, a, b)

    def segment_free(self, start_m: npt.ArrayLike, end_m: npt.ArrayLike) -> bool:
        """Line of sight between two points."""
        return bool(self.segments_free(start_m, end_m)[0])

    def pairwise_free(self, points_m: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Line of sight between every pair of points (N x N, symmetric)."""
        p = np.ascontiguousarray(np.asarray(points_m, dtype=np.float64).reshape(-1, 3))
        return _pairwise_free(self.blocked, self.origin_m, self._inv_res, p)

    def nearest_free(self, point_m: npt.ArrayLike, max_distance_m: float = 2.0) -> npt.NDArray[np.float64]:
        """Centre of the free cell nearest to a point, searched within ``max_distance_m``."""
        p = np.asarray(point_m, dtype=np.float64).reshape(3)
        if self.is_free(p)[0]:
            return p.copy()
        r = int(np.ceil(max_distance_m * self._inv_res))
        c = self.index_of(p)[0]
        lo = np.maximum(c - r, 0)
        hi = np.minimum(c + r + 1, np.asarray(self.shape))
        if np.any(hi <= lo):
            raise PlanningError(f"point {p.tolist()} lies outside the flight volume")
        sub = self.blocked[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
        free = np.argwhere(~sub) + lo
        if len(free) == 0:
            raise PlanningError(f"no free cell within {max_distance_m} m of {p.tolist()}")
        centres = self.center_of(free)
        return centres[int(np.argmin(np.linalg.norm(centres - p, axis=1)))]
