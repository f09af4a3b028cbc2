"""Collision-free paths through the occupancy grid: a clearance-seeking roadmap plus string pulling.

The roadmap keeps one node per coarse block of free cells (the cell farthest from any
obstacle, so nodes sit in the middle of corridors and doors) and links nodes that see each
other within a radius. A query connects its end points to the nodes they see, runs Dijkstra
and shortens the node chain greedily by line of sight (any-angle, like theta*'s result). The
same machinery gives the GTSP cost matrix: the straight-line length where a segment is free,
the shortened roadmap length otherwise, so the tour is optimal for what is actually flown.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt
from scipy import sparse
from scipy.sparse import csgraph
from scipy.spatial import cKDTree

from uav_sim_bridge.flight.errors import PlanningError
from uav_sim_bridge.flight.occupancy_grid import OccupancyGrid, _segment_free

__all__ = ["PathPlanner", "PlannedPath", "PlannerConfig", "pairwise_path_lengths"]


@dataclass(frozen=True)
class PlannerConfig:
    """Roadmap density, how far nodes connect, and the cost of a pair that cannot be joined."""

    roadmap_spacing_m: float = 0.8
    connect_radius_m: float = 1.6
    shorten_costs: bool = True
    shorten_max_points: int = 1500
    refine_passes: int = 2
    unreachable_cost_m: float = 1.0e6
    batch_size: int = 256

    def __post_init__(self) -> None:
        if not self.roadmap_spacing_m > 0.0:
            raise ValueError(f"roadmap_spacing_m must be > 0, got {self.roadmap_spacing_m}")
        if not self.connect_radius_m > self.roadmap_spacing_m:
            raise ValueError(
                f"connect_radius_m ({self.connect_radius_m}) must exceed roadmap_spacing_m "
                f"({self.roadmap_spacing_m})"
            )
        if not self.unreachable_cost_m > 0.0:
            raise ValueError(f"unreachable_cost_m must be > 0, got {self.unreachable_cost_m}")
        if self.shorten_max_points < 0:
            raise ValueError(f"shorten_max_points must be >= 0, got {self.shorten_max_points}")
        if self.refine_passes < 0:
            raise ValueError(f"refine_passes must be >= 0, got {self.refine_passes}")
        if self.batch_size < 1:
            raise ValueError(f"batch_size must be >= 1, got {self.batch_size}")


@dataclass(frozen=True)
class PlannedPath:
    """A collision-free polyline (K x 3, map) from start to goal and its length."""

    points_m: npt.NDArray[np.float64]
    length_m: float


@numba.njit(cache=True, nogil=True)
def _chain(pred: np.ndarray, source: int, target: int) -> np.ndarray:
    """Node chain source..target from one Dijkstra predecessor row (empty when unreachable)."""
    count = 1
    node = target
    while node != source:
        node = pred[node]
        if node < 0:
            return np.empty(0, dtype=np.int64)
        count += 1
    out = np.empty(count, dtype=np.int64)
    node = target
    for k in range(count - 1, -1, -1):
        out[k] = node
        if k > 0:
            node = pred[node]
    return out


@numba.njit(cache=True, nogil=True)
def _pull(blocked: np.ndarray, origin: np.ndarray, inv_res: float, pts: np.ndarray) -> np.ndarray:
    """Greedy string pulling: indices of the polyline points kept after line-of-sight shortcuts."""
    n = pts.shape[0]
    keep = np.empty(n, dtype=np.int64)
    keep[0] = 0
    count = 1
    anchor = 0
    k = 1
    while k < n - 1:
        if not _segment_free(blocked, origin, inv_res, pts[anchor], pts[k + 1]):
            keep[count] = k
            count += 1
            anchor = k
        k += 1
    keep[count] = n - 1
    return keep[: count + 1]


@numba.njit(cache=True, nogil=True)
def _shortened_lengths(
    blocked: np.ndarray,
    origin: np.ndarray,
    inv_res: float,
    coords: np.ndarray,
    pred: np.ndarray,
    source: int,
    targets: np.ndarray,
) -> np.ndarray:
    out = np.full(targets.shape[0], np.inf)
    for t in range(targets.shape[0]):
        chain = _chain(pred, source, targets[t])
        if chain.shape[0] == 0:
            continue
        pts = coords[chain]
        keep = _pull(blocked, origin, inv_res, pts)
        total = 0.0
        for k in range(keep.shape[0] - 1):
            d = pts[keep[k + 1]] - pts[keep[k]]
            total += np.sqrt(d[0] * d[0] + d[1] * d[1] + d[2] * d[2])
        out[t] = total
    return out


def _densify(points: npt.NDArray[np.float64], spacing_m: float) -> npt.NDArray[np.float64]:
    """The polyline with extra points every ``spacing_m`` along each segment."""
    out = [points[:1]]
    for a, b in itertools.pairwise(points):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing_m)))
        out.append(a + np.linspace(0.0, 1.0, n + 1)[1:, None] * (b - a))
    return np.vstack(out)


class PathPlanner:
    """Roadmap over the free space of one grid, built once and queried many times."""

    def __init__(self, grid: OccupancyGrid, config: PlannerConfig | None = None) -> None:
        self.grid = grid
        self.config = config or PlannerConfig()
        self.nodes_m = self._sample_nodes()
        self._tree = cKDTree(self.nodes_m) if len(self.nodes_m) else None
        self._edges = self._node_edges()

    def _sample_nodes(self) -> npt.NDArray[np.float64]:
        free = np.argwhere(~self.grid.blocked)
        if len(free) == 0:
            raise PlanningError("the occupancy grid has no free cell: nothing to fly through")
        block = max(1, round(self.config.roadmap_spacing_m / self.grid.resolution_m))
        coarse = free // block
        key = np.ravel_multi_index(coarse.T, tuple(coarse.max(axis=0) + 1))
        if self.grid.distance_m is not None:
            score = self.grid.distance_m[free[:, 0], free[:, 1], free[:, 2]]
        else:
            score = np.zeros(len(free), dtype=np.float32)
        order = np.lexsort((-score, key))
        _, first = np.unique(key[order], return_index=True)
        return self.grid.center_of(free[order[first]])

    def _node_edges(self) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]]:
        if self._tree is None:
            empty = np.empty(0, dtype=np.int64)
            return empty, empty, np.empty(0)
        pairs = self._tree.query_pairs(self.config.connect_radius_m, output_type="ndarray").astype(np.int64)
        if len(pairs) == 0:
            empty = np.empty(0, dtype=np.int64)
            return empty, empty, np.empty(0)
        a, b = self.nodes_m[pairs[:, 0]], self.nodes_m[pairs[:, 1]]
        ok = self.grid.segments_free(a, b)
        pairs = pairs[ok]
        weight = np.linalg.norm(self.nodes_m[pairs[:, 0]] - self.nodes_m[pairs[:, 1]], axis=1)
        return pairs[:, 0], pairs[:, 1], weight

    def _attach(self, points_m: npt.NDArray[np.float64]) -> tuple[sparse.csr_matrix, npt.NDArray[np.float64]]:
        """Roadmap graph with the query points appended as extra nodes, linked to what they see."""
        n_nodes = len(self.nodes_m)
        rows, cols, weights = [self._edges[0]], [self._edges[1]], [self._edges[2]]
        if self._tree is not None:
            neighbours = self._tree.query_ball_point(points_m, self.config.connect_radius_m)
            qi = np.repeat(np.arange(len(points_m)), [len(x) for x in neighbours])
            ni = np.fromiter((j for x in neighbours for j in x), dtype=np.int64, count=len(qi))
            if len(qi):
                ok = self.grid.segments_free(points_m[qi], self.nodes_m[ni])
                qi, ni = qi[ok], ni[ok]
                rows.append(n_nodes + qi)
                cols.append(ni)
                weights.append(np.linalg.norm(points_m[qi] - self.nodes_m[ni], axis=1))
        size = n_nodes + len(points_m)
        r = np.concatenate(rows)
        c = np.concatenate(cols)
        w = np.maximum(np.concatenate(weights), 1e-9)
        graph = sparse.coo_matrix((w, (r, c)), shape=(size, size)).tocsr()
        return graph, np.vstack([self.nodes_m, points_m])

    def plan(self, start_m: npt.ArrayLike, goal_m: npt.ArrayLike) -> PlannedPath:
        """Shortest collision-free polyline from start to goal (both must lie in free cells)."""
        a = np.asarray(start_m, dtype=np.float64).reshape(3)
        b = np.asarray(goal_m, dtype=np.float64).reshape(3)
        for name, p in (("start", a), ("goal", b)):
            if not self.grid.is_free(p)[0]:
                raise PlanningError(f"{name} {np.round(p, 3).tolist()} lies inside the clearance of an obstacle")
        if self.grid.segment_free(a, b):
            return PlannedPath(np.vstack([a, b]), float(np.linalg.norm(b - a)))
        ends = np.vstack([a, b])
        graph, coords = self._attach(ends)
        source = len(self.nodes_m)
        _, pred = csgraph.dijkstra(graph, directed=False, indices=source, return_predecessors=True)
        chain = _chain(pred.astype(np.int64), source, source + 1)
        if len(chain) == 0:
            raise PlanningError(
                f"no collision-free path from {np.round(a, 3).tolist()} to {np.round(b, 3).tolist()}"
            )
        inv_res = 1.0 / self.grid.resolution_m
        pts = coords[chain]
        pts = pts[_pull(self.grid.blocked, self.grid.origin_m, inv_res, pts)]
        # Pulling the densified result again lets corners slide along the obstacles' clearance.
        for _ in range(self.config.refine_passes):
            dense = _densify(pts, self.grid.resolution_m)
            pts = dense[_pull(self.grid.blocked, self.grid.origin_m, inv_res, dense)]
        return PlannedPath(pts, float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum()))

    def pairwise_lengths(self, points_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Collision-free path length between every pair of points (N x N, metres, symmetric).

        Straight-line length where the segment is free, the roadmap length otherwise (string
        pulled when ``shorten_costs`` and at most ``shorten_max_points`` points: the pull costs
        O(N^2) line-of-sight walks), ``unreachable_cost_m`` where no path exists or a point is
        blocked.
        """
        pts = np.ascontiguousarray(np.asarray(points_m, dtype=np.float64).reshape(-1, 3))
        n = len(pts)
        euclid = np.linalg.norm(pts[:, None, :] - pts[None, :, :], axis=2)
        visible = self.grid.pairwise_free(pts)
        cost = np.where(visible, euclid, np.inf)
        free = self.grid.is_free(pts)
        need = np.flatnonzero(free & ~visible.all(axis=1))
        shorten = self.config.shorten_costs and n <= self.config.shorten_max_points
        if len(need):
            graph, coords = self._attach(pts)
            n_nodes = len(self.nodes_m)
            inv_res = 1.0 / self.grid.resolution_m
            for lo in range(0, len(need), self.config.batch_size):
                batch = need[lo : lo + self.config.batch_size]
                dist, pred = csgraph.dijkstra(
                    graph, directed=False, indices=n_nodes + batch, return_predecessors=True
                )
                for row, i in enumerate(batch):
                    targets = np.flatnonzero(~visible[i] & free)
                    targets = targets[targets > i] if shorten else targets
                    if len(targets) == 0:
                        continue
                    if shorten:
                        lengths = _shortened_lengths(
                            self.grid.blocked,
                            self.grid.origin_m,
                            inv_res,
                            coords,
                            pred[row].astype(np.int64),
                            int(n_nodes + i),
                            (n_nodes + targets).astype(np.int64),
                        )
                    else:
                        lengths = dist[row, n_nodes + targets]
                    cost[i, targets] = np.minimum(cost[i, targets], lengths)
                    cost[targets, i] = np.minimum(cost[targets, i], lengths)
        cost[~np.isfinite(cost)] = self.config.unreachable_cost_m
        cost[np.arange(n), np.arange(n)] = 0.0
        return cost


def pairwise_path_lengths(
    grid: OccupancyGrid, points_m: npt.ArrayLike, config: PlannerConfig | None = None
) -> npt.NDArray[np.float64]:
    """GTSP cost matrix (N x N, metres): collision-free path length between viewpoints."""
    return PathPlanner(grid, config).pairwise_lengths(points_m)
