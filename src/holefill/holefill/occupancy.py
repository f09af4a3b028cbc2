"""Voxel occupancy of a scan with one clearance model, shared by viewpoint planning and flight.

Clearance is the distance from the vehicle centre to the nearest cloud point, in metres. A
cell of :class:`OccupancyGrid` is *free* only when every point inside it keeps at least
``clearance_m`` from every cloud point (the distance from its centre to the nearest point is
at least ``clearance_m`` plus half the cell diagonal, computed exactly near obstacles), so a
segment that crosses only free cells (exact voxel traversal) is collision-free along its
whole length. Cells outside the grid (the scan's bounding box plus a margin) are blocked.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.spatial import cKDTree

from holefill.errors import OccupancyError

__all__ = ["GridConfig", "OccupancyGrid", "segment_free"]


@dataclass(frozen=True)
class GridConfig:
    """Cell size, the vehicle's clearance (centre to nearest cloud point) and the padding around the scan."""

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
def _next_crossing(a: float, d: float, cell: int) -> float:
    """Segment parameter (from its start, in cell units) where it next leaves ``cell`` along one axis."""
    if d > 0.0:
        return (cell + 1.0 - a) / d
    if d < 0.0:
        return (a - cell) / -d
    return np.inf


@numba.njit(cache=True, nogil=True)
def _cube_exit(a: float, d: float, low: float, high: float) -> float:
    """Segment parameter where the coordinate ``a + t d`` leaves [low, high) (inf: never)."""
    if d > 0.0:
        return (high - a) / d
    if d < 0.0:
        return (a - low) / -d
    return np.inf


@numba.njit(cache=True, nogil=True)
def segment_free(skip: np.ndarray, origin: np.ndarray, inv_res: float, a: np.ndarray, b: np.ndarray) -> bool:
    """Whether every cell the segment a-b crosses is free: Amanatides-Woo traversal that jumps through open space.

    ``skip`` holds each cell's chessboard distance to the nearest blocked cell (0: blocked). In a
    cell at distance r >= 3 every cell of the cube of half-size r - 1 around it is free, so the
    walk jumps to where the segment leaves the cube one cell smaller (landing inside the free
    cube despite round-off) and restarts there. Both end cells must lie inside the grid; the
    cells between them then do too (the grid is convex). The walk always runs from the
    lexicographically smaller end, so a segment gets the same answer in both directions even
    where it passes exactly through cell edges or corners.
    """
    if a[0] > b[0] or (a[0] == b[0] and (a[1] > b[1] or (a[1] == b[1] and a[2] > b[2]))):
        a, b = b, a
    nx, ny, nz = skip.shape
    ax = (a[0] - origin[0]) * inv_res
    ay = (a[1] - origin[1]) * inv_res
    az = (a[2] - origin[2]) * inv_res
    dx = (b[0] - origin[0]) * inv_res - ax
    dy = (b[1] - origin[1]) * inv_res - ay
    dz = (b[2] - origin[2]) * inv_res - az
    i, j, k = int(np.floor(ax)), int(np.floor(ay)), int(np.floor(az))
    ie, je, ke = int(np.floor(ax + dx)), int(np.floor(ay + dy)), int(np.floor(az + dz))
    if i < 0 or j < 0 or k < 0 or i >= nx or j >= ny or k >= nz:
        return False
    if ie < 0 or je < 0 or ke < 0 or ie >= nx or je >= ny or ke >= nz:
        return False
    flat = skip.ravel()
    sxy = ny * nz
    if flat[ie * sxy + je * nz + ke] == 0:
        return False
    sx = 1 if dx > 0.0 else -1
    sy = 1 if dy > 0.0 else -1
    sz = 1 if dz > 0.0 else -1
    dtx = np.inf if dx == 0.0 else 1.0 / abs(dx)
    dty = np.inf if dy == 0.0 else 1.0 / abs(dy)
    dtz = np.inf if dz == 0.0 else 1.0 / abs(dz)
    while True:
        cell = i * sxy + j * nz + k
        tx, ty, tz = _next_crossing(ax, dx, i), _next_crossing(ay, dy, j), _next_crossing(az, dz, k)
        left_x, left_y, left_z = max(0, (ie - i) * sx), max(0, (je - j) * sy), max(0, (ke - k) * sz)
        jumped = False
        while True:
            r = flat[cell]
            if r == 0:
                return False
            if left_x + left_y + left_z == 0:
                return True
            if r >= 3:
                q = r - 2
                t = min(
                    _cube_exit(ax, dx, i - q, i + q + 1.0),
                    _cube_exit(ay, dy, j - q, j + q + 1.0),
                    _cube_exit(az, dz, k - q, k + q + 1.0),
                )
                if t >= 1.0:
                    return True
                i = min(max(int(np.floor(ax + t * dx)), 0), nx - 1)
                j = min(max(int(np.floor(ay + t * dy)), 0), ny - 1)
                k = min(max(int(np.floor(az + t * dz)), 0), nz - 1)
                jumped = True
                break
            # An axis whose index already reached the end cell never steps again (guards against
            # round-off in the crossing parameters at the segment's far end).
            if left_x > 0 and (tx <= ty or left_y == 0) and (tx <= tz or left_z == 0):
                i += sx
                cell += sx * sxy
                tx += dtx
                left_x -= 1
            elif left_y > 0 and (ty <= tz or left_z == 0):
                j += sy
                cell += sy * nz
                ty += dty
                left_y -= 1
            else:
                k += sz
                cell += sz
                tz += dtz
                left_z -= 1
        if not jumped:
            return True


@numba.njit(cache=True, nogil=True)
def _segments_free(skip: np.ndarray, origin: np.ndarray, inv_res: float, a: np.ndarray, b: np.ndarray) -> np.ndarray:
    out = np.empty(a.shape[0], dtype=np.bool_)
    for k in range(a.shape[0]):
        out[k] = segment_free(skip, origin, inv_res, a[k], b[k])
    return out


@numba.njit(cache=True, nogil=True)
def _pairwise_free(skip: np.ndarray, origin: np.ndarray, inv_res: float, p: np.ndarray) -> np.ndarray:
    n = p.shape[0]
    out = np.zeros((n, n), dtype=np.bool_)
    for i in range(n):
        out[i, i] = True
        for j in range(i + 1, n):
            free = segment_free(skip, origin, inv_res, p[i], p[j])
            out[i, j] = free
            out[j, i] = free
    return out


def _occupied_cells(pts: npt.NDArray[np.float64], cfg: GridConfig) -> tuple[npt.NDArray[np.bool_], npt.NDArray[np.float64]]:
    """Cells holding at least ``min_points_per_cell`` points, over the padded bounding box, and its origin."""
    lo = pts.min(axis=0) - cfg.margin_m
    hi = pts.max(axis=0) + cfg.margin_m
    shape = np.maximum(np.ceil((hi - lo) / cfg.resolution_m).astype(np.int64), 1)
    if int(np.prod(shape)) > cfg.max_cells:
        raise OccupancyError(f"grid of {tuple(shape)} cells exceeds max_cells={cfg.max_cells}; raise resolution_m")
    idx = np.minimum(np.floor((pts - lo) / cfg.resolution_m).astype(np.int64), shape - 1)
    counts = np.bincount(np.ravel_multi_index(idx.T, tuple(shape)), minlength=int(np.prod(shape)))
    return (counts >= cfg.min_points_per_cell).reshape(tuple(shape)), lo


class OccupancyGrid:
    """Blocked/free cells over the flight volume (map ENU, metres), built once per cloud.

    ``distance_m`` (when built from points) is the distance from each cell centre to the
    nearest occupied cell centre: a clearance score, not the clearance itself.
    """

    def __init__(
        self,
        blocked: npt.NDArray[np.bool_],
        origin_m: npt.ArrayLike,
        resolution_m: float,
        distance_m: npt.NDArray[np.float32] | None = None,
    ) -> None:
        self.blocked = np.ascontiguousarray(blocked, dtype=np.bool_)
        if self.blocked.ndim != 3:
            raise OccupancyError(f"occupancy needs a 3-D array, got shape {self.blocked.shape}")
        self.origin_m = np.asarray(origin_m, dtype=np.float64).reshape(3)
        self.resolution_m = float(resolution_m)
        self.inv_resolution = 1.0 / self.resolution_m
        self.distance_m = distance_m
        self._skip: npt.NDArray[np.uint8] | None = None

    @property
    def skip(self) -> npt.NDArray[np.uint8]:
        """Chessboard distance (cells, capped at 255) from each cell to the nearest blocked one; 0 = blocked."""
        if self._skip is None:
            distance = ndimage.distance_transform_cdt(~self.blocked, metric="chessboard")
            distance[distance < 0] = 255  # no blocked cell at all
            self._skip = np.minimum(distance, 255).astype(np.uint8)
        return self._skip

    @classmethod
    def from_points(
        cls, points_m: npt.ArrayLike, config: GridConfig | None = None, tree: cKDTree | None = None
    ) -> OccupancyGrid:
        """Voxelise a cloud (N x 3, map) and free the cells whose every point keeps ``clearance_m``.

        The centre-to-nearest-occupied-centre distance ``e`` bounds the exact centre clearance
        within half a diagonal ``h`` either way: ``e >= clearance + 2h`` is free, ``e < clearance``
        blocked, and the band between is decided by the exact nearest cloud point (``tree``: a
        KD-tree of the same finite points, to reuse one already built).
        """
        cfg = config or GridConfig()
        pts = np.asarray(points_m, dtype=np.float64).reshape(-1, 3)
        pts = pts[np.all(np.isfinite(pts), axis=1)]
        if len(pts) == 0:
            raise OccupancyError("cannot build an occupancy grid from an empty cloud")
        occupied, lo = _occupied_cells(pts, cfg)
        distance = ndimage.distance_transform_edt(~occupied, sampling=cfg.resolution_m).astype(np.float32)
        half_diagonal = 0.5 * cfg.resolution_m * np.sqrt(3.0)
        need = cfg.clearance_m + half_diagonal
        # The 10 um slack keeps float32 round-off of the distances on the exact side.
        blocked = distance < cfg.clearance_m + 2.0 * half_diagonal + 1e-5
        band = np.argwhere(blocked & (distance >= cfg.clearance_m - 1e-5))
        if len(band):
            centres = lo + (band + 0.5) * cfg.resolution_m
            search = tree if tree is not None else cKDTree(pts, balanced_tree=False, compact_nodes=False)
            exact, _ = search.query(centres, k=1, distance_upper_bound=need + 1e-6)
            clear = band[exact >= need]
            blocked[clear[:, 0], clear[:, 1], clear[:, 2]] = False
        return cls(blocked, lo, cfg.resolution_m, distance)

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
        return np.floor((pts - self.origin_m) * self.inv_resolution).astype(np.int64)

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
            raise OccupancyError(f"{len(a)} segment starts for {len(b)} ends")
        return _segments_free(self.skip, self.origin_m, self.inv_resolution, a, b)

    def segment_free(self, start_m: npt.ArrayLike, end_m: npt.ArrayLike) -> bool:
        """Line of sight between two points."""
        return bool(self.segments_free(start_m, end_m)[0])

    def pairwise_free(self, points_m: npt.ArrayLike) -> npt.NDArray[np.bool_]:
        """Line of sight between every pair of points (N x N, symmetric)."""
        p = np.ascontiguousarray(np.asarray(points_m, dtype=np.float64).reshape(-1, 3))
        return _pairwise_free(self.skip, self.origin_m, self.inv_resolution, p)

    def nearest_free(self, point_m: npt.ArrayLike, max_distance_m: float = 2.0) -> npt.NDArray[np.float64]:
        """Centre of the free cell nearest to a point, searched within ``max_distance_m``."""
        p = np.asarray(point_m, dtype=np.float64).reshape(3)
        if self.is_free(p)[0]:
            return p.copy()
        r = int(np.ceil(max_distance_m * self.inv_resolution))
        c = self.index_of(p)[0]
        lo = np.maximum(c - r, 0)
        hi = np.minimum(c + r + 1, np.asarray(self.shape))
        if np.any(hi <= lo):
            raise OccupancyError(f"point {p.tolist()} lies outside the flight volume")
        sub = self.blocked[lo[0] : hi[0], lo[1] : hi[1], lo[2] : hi[2]]
        free = np.argwhere(~sub) + lo
        if len(free) == 0:
            raise OccupancyError(f"no free cell within {max_distance_m} m of {p.tolist()}")
        centres = self.center_of(free)
        return centres[int(np.argmin(np.linalg.norm(centres - p, axis=1)))]
