"""Collision-free paths through the occupancy grid: a clearance-seeking roadmap plus string pulling.

The roadmap keeps one node per coarse block of free cells (the cell farthest from any
obstacle, so nodes sit in the middle of corridors and doors), one per wholly free block twice
as wide in open space, and links nodes that see each other within a radius (wider between
open-space nodes). A leg between two points is the straight segment where it is free;
otherwise Dijkstra runs from the roadmap nodes the leg's canonical end (the lexicographically
smaller point) sees, to those the other end sees, and the node chain is string-pulled greedily
from that end (any-angle, like theta*'s result). The pull of a chain depends only on its
prefix, so one search per viewpoint pulls along its shortest-path tree and prices every leg
from it: the GTSP cost matrix holds exactly the length of the leg that is flown.
"""

from __future__ import annotations

from dataclasses import dataclass

import numba
import numpy as np
import numpy.typing as npt
from holefill.occupancy import OccupancyGrid, segment_free
from scipy.spatial import cKDTree

from uav_sim_bridge.flight.errors import PlanningError

__all__ = ["PathPlanner", "PlannedPath", "PlannerConfig", "pairwise_path_lengths"]


@dataclass(frozen=True)
class PlannerConfig:
    """Roadmap density, how far nodes connect, and the cost of a pair that cannot be joined."""

    roadmap_spacing_m: float = 0.8
    connect_radius_m: float = 1.6
    unreachable_cost_m: float = 1.0e6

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


@dataclass(frozen=True)
class PlannedPath:
    """A collision-free polyline (K x 3, map) from start to goal and its length."""

    points_m: npt.NDArray[np.float64]
    length_m: float


@numba.njit(cache=True, nogil=True)
def _heap_push(keys: np.ndarray, vals: np.ndarray, size: int, key: float, val: int) -> int:
    """Push onto a binary min-heap ordered by (key, val); returns the new size."""
    pos = size
    while pos > 0:
        parent = (pos - 1) >> 1
        if keys[parent] < key or (keys[parent] == key and vals[parent] <= val):
            break
        keys[pos] = keys[parent]
        vals[pos] = vals[parent]
        pos = parent
    keys[pos] = key
    vals[pos] = val
    return size + 1


@numba.njit(cache=True, nogil=True)
def _heap_pop(keys: np.ndarray, vals: np.ndarray, size: int) -> int:
    """Remove the heap's top (read it from keys[0], vals[0] first); returns the new size."""
    size -= 1
    key, val = keys[size], vals[size]
    pos = 0
    while True:
        child = 2 * pos + 1
        if child >= size:
            break
        if child + 1 < size and (keys[child + 1] < keys[child] or (keys[child + 1] == keys[child] and vals[child + 1] < vals[child])):
            child += 1
        if key < keys[child] or (key == keys[child] and val <= vals[child]):
            break
        keys[pos] = keys[child]
        vals[pos] = vals[child]
        pos = child
    keys[pos] = key
    vals[pos] = val
    return size


@numba.njit(cache=True, nogil=True)
def _dist(a: np.ndarray, b: np.ndarray) -> float:
    dx, dy, dz = a[0] - b[0], a[1] - b[1], a[2] - b[2]
    return np.sqrt(dx * dx + dy * dy + dz * dz)


@numba.njit(cache=True, nogil=True)
def _search(
    skip: np.ndarray,
    origin: np.ndarray,
    inv_res: float,
    nodes: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
    weights: np.ndarray,
    points: np.ndarray,
    att_ptr: np.ndarray,
    att_nodes: np.ndarray,
    att_d: np.ndarray,
    source: int,
    targets: np.ndarray,
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Pulled path length from ``points[source]`` to each ``points[targets]`` over the roadmap.

    Dijkstra (ties broken by node index, so the tree depends on the source alone) stops once
    every node a target attaches to is settled; the chains to the targets are then pulled
    along the tree. Returns the lengths (inf: unreachable), each target's last anchor (a node,
    or -1 for the source) and every node's anchor (-2: not on a chain): the kept points.
    """
    n = nodes.shape[0]
    dist = np.full(n, np.inf)
    pred = np.full(n, -2, dtype=np.int64)
    settled = np.zeros(n, dtype=np.bool_)
    need = np.zeros(n, dtype=np.bool_)
    remaining = 0
    for q in range(targets.shape[0]):
        t = targets[q]
        for e in range(att_ptr[t], att_ptr[t + 1]):
            m = att_nodes[e]
            if not need[m]:
                need[m] = True
                remaining += 1
    keys = np.empty(indices.shape[0] + att_ptr[source + 1] - att_ptr[source] + 1)
    vals = np.empty(keys.shape[0], dtype=np.int64)
    size = 0
    for e in range(att_ptr[source], att_ptr[source + 1]):
        m = att_nodes[e]
        dist[m] = att_d[e]
        pred[m] = -1
        size = _heap_push(keys, vals, size, att_d[e], m)
    order = np.empty(n, dtype=np.int64)
    count = 0
    while size > 0 and remaining > 0:
        d, v = keys[0], vals[0]
        size = _heap_pop(keys, vals, size)
        if settled[v] or d > dist[v]:
            continue
        settled[v] = True
        order[count] = v
        count += 1
        if need[v]:
            remaining -= 1
        for e in range(indptr[v], indptr[v + 1]):
            u = indices[e]
            nd = d + weights[e]
            if nd < dist[u]:
                dist[u] = nd
                pred[u] = v
                size = _heap_push(keys, vals, size, nd, u)
    best_node = np.full(targets.shape[0], -1, dtype=np.int64)
    on_chain = np.zeros(n, dtype=np.bool_)
    for q in range(targets.shape[0]):
        t = targets[q]
        best = np.inf
        for e in range(att_ptr[t], att_ptr[t + 1]):
            m = att_nodes[e]
            if settled[m] and dist[m] + att_d[e] < best:
                best = dist[m] + att_d[e]
                best_node[q] = m
        v = best_node[q]
        while v >= 0 and not on_chain[v]:
            on_chain[v] = True
            v = pred[v]
    src = points[source]
    anchor = np.full(n, -2, dtype=np.int64)
    pulled = np.zeros(n)
    for k in range(count):
        v = order[k]
        if not on_chain[v]:
            continue
        p = pred[v]
        if p == -1:
            anchor[v] = -1
            pulled[v] = _dist(src, nodes[v])
            continue
        a = anchor[p]
        a_pt = src if a == -1 else nodes[a]
        if segment_free(skip, origin, inv_res, a_pt, nodes[v]):
            anchor[v] = a
            pulled[v] = (0.0 if a == -1 else pulled[a]) + _dist(a_pt, nodes[v])
        else:
            anchor[v] = p
            pulled[v] = pulled[p] + _dist(nodes[p], nodes[v])
    lengths = np.full(targets.shape[0], np.inf)
    last = np.full(targets.shape[0], -2, dtype=np.int64)
    for q in range(targets.shape[0]):
        m = best_node[q]
        if m < 0:
            continue
        tgt = points[targets[q]]
        a = anchor[m]
        a_pt = src if a == -1 else nodes[a]
        if segment_free(skip, origin, inv_res, a_pt, tgt):
            last[q] = a
            lengths[q] = (0.0 if a == -1 else pulled[a]) + _dist(a_pt, tgt)
        else:
            last[q] = m
            lengths[q] = pulled[m] + _dist(nodes[m], tgt)
    return lengths, last, anchor


@numba.njit(cache=True, nogil=True)
def _blocked_lengths(
    skip: np.ndarray,
    origin: np.ndarray,
    inv_res: float,
    nodes: np.ndarray,
    indptr: np.ndarray,
    indices: np.ndarray,
    weights: np.ndarray,
    points: np.ndarray,
    att_ptr: np.ndarray,
    att_nodes: np.ndarray,
    att_d: np.ndarray,
    sources: np.ndarray,
    target_ptr: np.ndarray,
    target_ids: np.ndarray,
) -> np.ndarray:
    """:func:`_search` from each source to its targets (CSR ``target_ptr``/``target_ids``), lengths flat."""
    out = np.empty(target_ids.shape[0])
    for s in range(sources.shape[0]):
        lo, hi = target_ptr[s], target_ptr[s + 1]
        lengths, _, _ = _search(
            skip, origin, inv_res, nodes, indptr, indices, weights,
            points, att_ptr, att_nodes, att_d, sources[s], target_ids[lo:hi],
        )
        out[lo:hi] = lengths
    return out


@numba.njit(cache=True, nogil=True)
def _blocked_pairs(
    skip: np.ndarray, origin: np.ndarray, inv_res: float, points: np.ndarray, rank: np.ndarray, usable: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Usable pairs (i, j) with rank[i] < rank[j] whose straight segment is blocked, grouped by i."""
    n = points.shape[0]
    src = np.empty(0, dtype=np.int64)
    dst = np.empty(0, dtype=np.int64)
    count = 0
    for i in range(n):
        if not usable[i]:
            continue
        for j in range(n):
            if rank[j] <= rank[i] or not usable[j]:
                continue
            if segment_free(skip, origin, inv_res, points[i], points[j]):
                continue
            if count == src.shape[0]:
                grow = max(1024, 2 * count)
                src = np.concatenate((src, np.empty(grow, dtype=np.int64)))
                dst = np.concatenate((dst, np.empty(grow, dtype=np.int64)))
            src[count] = i
            dst[count] = j
            count += 1
    return src[:count], dst[:count]


def _lexicographic_rank(points_m: npt.NDArray[np.float64]) -> npt.NDArray[np.int64]:
    """Rank of each point in (x, y, z) lexicographic order: the lower end of a leg is its canonical start."""
    order = np.lexsort((points_m[:, 2], points_m[:, 1], points_m[:, 0]))
    rank = np.empty(len(points_m), dtype=np.int64)
    rank[order] = np.arange(len(points_m))
    return rank


class PathPlanner:
    """Roadmap over the free space of one grid, built once and queried many times."""

    def __init__(self, grid: OccupancyGrid, config: PlannerConfig | None = None) -> None:
        self.grid = grid
        self.config = config or PlannerConfig()
        self.nodes_m, self._radius_m = self._sample_nodes()
        self._tree = cKDTree(self.nodes_m)
        self._indptr, self._indices, self._weights = self._node_edges()

    def _sample_nodes(self) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
        """One node per block of free cells (its clearest cell); a wholly free block twice as wide gets one node.

        Returns the nodes and each node's link radius (twice the connect radius for the wide blocks).
        """
        blocked = self.grid.blocked
        free = np.argwhere(~blocked)
        if len(free) == 0:
            raise PlanningError("the occupancy grid has no free cell: nothing to fly through")
        block = max(1, round(self.config.roadmap_spacing_m / self.grid.resolution_m))
        wide = 2 * block
        padded_shape = -(-np.asarray(blocked.shape) // wide) * wide
        padded = np.ones(tuple(padded_shape), dtype=bool)
        padded[: blocked.shape[0], : blocked.shape[1], : blocked.shape[2]] = blocked
        sx, sy, sz = padded_shape // wide
        open_wide = ~padded.reshape(sx, wide, sy, wide, sz, wide).any(axis=(1, 3, 5))
        w = free // wide
        in_open = open_wide[w[:, 0], w[:, 1], w[:, 2]]
        fine = free // block
        key = np.where(
            in_open,
            np.ravel_multi_index(w.T, (sx, sy, sz)),
            sx * sy * sz + np.ravel_multi_index(fine.T, tuple(fine.max(axis=0) + 1)),
        )
        if self.grid.distance_m is not None:
            score = self.grid.distance_m[free[:, 0], free[:, 1], free[:, 2]]
        else:
            score = np.zeros(len(free), dtype=np.float32)
        order = np.lexsort((-score, key))
        _, first = np.unique(key[order], return_index=True)
        chosen = order[first]
        radius = np.where(in_open[chosen], 2.0, 1.0) * self.config.connect_radius_m
        return self.grid.center_of(free[chosen]), radius

    def _node_edges(self) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]]:
        """Roadmap adjacency as CSR (both directions, neighbours in index order)."""
        pairs = self._tree.query_pairs(2.0 * self.config.connect_radius_m, output_type="ndarray").astype(np.int64)
        pairs = pairs.reshape(-1, 2)
        reach = 0.5 * (self._radius_m[pairs[:, 0]] + self._radius_m[pairs[:, 1]])
        pairs = pairs[np.linalg.norm(self.nodes_m[pairs[:, 0]] - self.nodes_m[pairs[:, 1]], axis=1) <= reach]
        pairs = pairs[self.grid.segments_free(self.nodes_m[pairs[:, 0]], self.nodes_m[pairs[:, 1]])]
        a = np.concatenate([pairs[:, 0], pairs[:, 1]])
        b = np.concatenate([pairs[:, 1], pairs[:, 0]])
        order = np.lexsort((b, a))
        a, b = a[order], b[order]
        indptr = np.zeros(len(self.nodes_m) + 1, dtype=np.int64)
        np.cumsum(np.bincount(a, minlength=len(self.nodes_m)), out=indptr[1:])
        weights = np.maximum(np.linalg.norm(self.nodes_m[a] - self.nodes_m[b], axis=1), 1e-9)
        return indptr, b, weights

    def _attachments(
        self, points_m: npt.NDArray[np.float64]
    ) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64], npt.NDArray[np.float64]]:
        """Per point, the roadmap nodes it sees within their link radius (CSR, node order) and their distances."""
        neighbours = self._tree.query_ball_point(points_m, 2.0 * self.config.connect_radius_m)
        qi = np.repeat(np.arange(len(points_m)), [len(x) for x in neighbours])
        ni = np.fromiter((j for x in neighbours for j in x), dtype=np.int64, count=len(qi))
        near = np.linalg.norm(points_m[qi] - self.nodes_m[ni], axis=1) <= self._radius_m[ni]
        qi, ni = qi[near], ni[near]
        ok = self.grid.segments_free(points_m[qi], self.nodes_m[ni]) if len(qi) else np.zeros(0, dtype=bool)
        qi, ni = qi[ok], ni[ok]
        order = np.lexsort((ni, qi))
        qi, ni = qi[order], ni[order]
        ptr = np.zeros(len(points_m) + 1, dtype=np.int64)
        np.cumsum(np.bincount(qi, minlength=len(points_m)), out=ptr[1:])
        return ptr, ni, np.linalg.norm(points_m[qi] - self.nodes_m[ni], axis=1)

    def _kernel_args(self) -> tuple[object, ...]:
        g = self.grid
        return (g.skip, g.origin_m, g.inv_resolution, self.nodes_m, self._indptr, self._indices, self._weights)

    def plan(self, start_m: npt.ArrayLike, goal_m: npt.ArrayLike) -> PlannedPath:
        """Collision-free polyline from start to goal (both must lie in free cells): the leg the cost matrix prices."""
        a = np.asarray(start_m, dtype=np.float64).reshape(3)
        b = np.asarray(goal_m, dtype=np.float64).reshape(3)
        for name, p in (("start", a), ("goal", b)):
            if not self.grid.is_free(p)[0]:
                raise PlanningError(f"{name} {np.round(p, 3).tolist()} lies inside the clearance of an obstacle")
        if self.grid.segment_free(a, b):
            return PlannedPath(np.vstack([a, b]), float(np.sqrt(((b - a) ** 2).sum())))
        ends = np.vstack([a, b])
        source = int(_lexicographic_rank(ends)[1] == 0)
        lengths, last, anchor = _search(
            *self._kernel_args(), ends, *self._attachments(ends), source, np.array([1 - source], dtype=np.int64)
        )
        if not np.isfinite(lengths[0]):
            raise PlanningError(
                f"no collision-free path from {np.round(a, 3).tolist()} to {np.round(b, 3).tolist()}"
            )
        kept = [ends[1 - source]]
        node = int(last[0])
        while node >= 0:
            kept.append(self.nodes_m[node])
            node = int(anchor[node])
        kept.append(ends[source])
        pts = np.vstack(kept[::-1] if source == 0 else kept)
        return PlannedPath(pts, float(lengths[0]))

    def pairwise_lengths(self, points_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Length of the leg :meth:`plan` flies between every pair of points (N x N, metres, symmetric).

        Straight-line length where the segment is free, the pulled roadmap length otherwise
        (one search per canonical start), ``unreachable_cost_m`` where no path exists or a
        point is blocked.
        """
        pts = np.ascontiguousarray(np.asarray(points_m, dtype=np.float64).reshape(-1, 3))
        n = len(pts)
        cost = np.sqrt(((pts[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2))
        free = self.grid.is_free(pts)
        g = self.grid
        src, dst = _blocked_pairs(g.skip, g.origin_m, g.inv_resolution, pts, _lexicographic_rank(pts), free)
        if len(src):
            sources, starts = np.unique(src, return_index=True)
            target_ptr = np.append(starts, len(src)).astype(np.int64)
            lengths = _blocked_lengths(*self._kernel_args(), pts, *self._attachments(pts), sources, target_ptr, dst)
            cost[src, dst] = lengths
            cost[dst, src] = lengths
        cost[~free, :] = np.inf
        cost[:, ~free] = np.inf
        cost[~np.isfinite(cost)] = self.config.unreachable_cost_m
        cost[np.arange(n), np.arange(n)] = 0.0
        return cost


def pairwise_path_lengths(
    grid: OccupancyGrid, points_m: npt.ArrayLike, config: PlannerConfig | None = None
) -> npt.NDArray[np.float64]:
    """GTSP cost matrix (N x N, metres): the flown collision-free leg length between viewpoints."""
    return PathPlanner(grid, config).pairwise_lengths(points_m)
