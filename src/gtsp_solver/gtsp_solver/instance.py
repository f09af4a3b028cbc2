"""The GTSP data model: clusters of nodes, a cost (matrix or Euclidean coordinates), an
optional fixed start node and an open or closed tour."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from gtsp_solver.errors import GtspError, InfeasibleError

__all__ = ["GtspInstance", "Tour"]


@dataclass(frozen=True)
class Tour:
    """A solution: ``nodes[k]`` is the node visited k-th (one per cluster), ``cost`` its length.

    For an instance with a fixed start the tour begins at the start node; for an open tour
    ``cost`` omits the return edge.
    """

    nodes: tuple[int, ...]
    cost: float


@dataclass(frozen=True, eq=False)
class GtspInstance:
    """Clusters of node indices (0-based) with either a cost matrix or coordinates.

    ``cost_matrix[i, j]`` is the cost of travelling from node i to node j (asymmetric and
    negative allowed, ``inf`` means unreachable). Without a matrix, costs are Euclidean
    distances between rows of ``coords`` (2D or 3D, computed on the fly so large viewpoint
    sets need no n x n matrix).
    ``start`` is a node that the tour must begin at (its cluster is then reduced to it);
    ``closed=False`` drops the return edge to the first node.
    """

    clusters: tuple[np.ndarray, ...]
    cost_matrix: np.ndarray | None = None
    coords: np.ndarray | None = None
    start: int | None = None
    closed: bool = True
    name: str = ""
    integral: bool = False
    cluster_of: np.ndarray = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if (self.cost_matrix is None) == (self.coords is None):
            raise GtspError("give exactly one of cost_matrix or coords")
        if self.cost_matrix is not None:
            matrix = np.ascontiguousarray(self.cost_matrix, dtype=np.float64)
            if matrix.ndim != 2 or matrix.shape[0] != matrix.shape[1]:
                raise GtspError(f"cost_matrix must be square, got shape {matrix.shape}")
            if np.isnan(matrix).any():
                raise GtspError("cost_matrix contains NaN")
            object.__setattr__(self, "cost_matrix", matrix)
            n = matrix.shape[0]
        else:
            coords = np.ascontiguousarray(self.coords, dtype=np.float64)
            if coords.ndim != 2 or coords.shape[1] not in (2, 3):
                raise GtspError(f"coords must be (n, 2) or (n, 3), got shape {coords.shape}")
            if not np.isfinite(coords).all():
                raise GtspError("coords contain NaN or inf")
            object.__setattr__(self, "coords", coords)
            n = coords.shape[0]
        if not self.clusters:
            raise InfeasibleError("the instance has no cluster")
        cluster_of = np.full(n, -1, dtype=np.int64)
        clusters = []
        for k, members in enumerate(self.clusters):
            arr = np.asarray(members, dtype=np.int64).reshape(-1)
            if arr.size == 0:
                raise InfeasibleError(f"cluster {k} is empty")
            if arr.min() < 0 or arr.max() >= n:
                raise GtspError(f"cluster {k} names a node outside 0..{n - 1}")
            if (cluster_of[arr] >= 0).any() or np.unique(arr).size != arr.size:
                raise GtspError(f"cluster {k} repeats a node or shares one with another cluster")
            cluster_of[arr] = k
            clusters.append(arr)
        object.__setattr__(self, "clusters", tuple(clusters))
        object.__setattr__(self, "cluster_of", cluster_of)
        if self.start is not None and not 0 <= self.start < n:
            raise GtspError(f"start node {self.start} outside 0..{n - 1}")
        if self.start is not None and cluster_of[self.start] < 0:
            raise GtspError(f"start node {self.start} belongs to no cluster")

    @property
    def n_nodes(self) -> int:
        """Number of nodes (matrix rows or coordinate rows)."""
        matrix = self.cost_matrix
        return int(matrix.shape[0]) if matrix is not None else int(self.coords.shape[0])  # type: ignore[union-attr]

    @property
    def n_clusters(self) -> int:
        """Number of clusters, i.e. the number of nodes every tour visits."""
        return len(self.clusters)

    @property
    def symmetric(self) -> bool:
        """Whether the cost of i -> j always equals j -> i."""
        if self.cost_matrix is None:
            return True
        matrix = self.cost_matrix
        return bool(np.array_equal(matrix, matrix.T))

    def cost(self, i: int, j: int) -> float:
        """Cost of the edge from node i to node j."""
        if self.cost_matrix is not None:
            return float(self.cost_matrix[i, j])
        return float(np.linalg.norm(self.coords[i] - self.coords[j]))  # type: ignore[index]

    def tour_cost(self, nodes: tuple[int, ...] | list[int] | np.ndarray) -> float:
        """Length of a node sequence, with the return edge when the tour is closed."""
        seq = np.asarray(nodes, dtype=np.int64)
        if seq.size == 0:
            return 0.0
        if self.cost_matrix is not None:
            total = float(self.cost_matrix[seq[:-1], seq[1:]].sum())
            if self.closed:
                total += float(self.cost_matrix[seq[-1], seq[0]])
        else:
            pts = self.coords[seq]  # type: ignore[index]
            total = float(np.linalg.norm(np.diff(pts, axis=0), axis=1).sum())
            if self.closed:
                total += float(np.linalg.norm(pts[-1] - pts[0]))
        if self.integral and math.isfinite(total):
            return float(round(total))
        return total

    def check_tour(self, nodes: tuple[int, ...] | list[int] | np.ndarray) -> None:
        """Raise :class:`GtspError` unless ``nodes`` visits every cluster exactly once."""
        seq = np.asarray(nodes, dtype=np.int64)
        if seq.size != self.n_clusters:
            raise GtspError(f"tour has {seq.size} nodes for {self.n_clusters} clusters")
        if seq.min() < 0 or seq.max() >= self.n_nodes:
            raise GtspError("tour names a node outside the instance")
        seen = np.sort(self.cluster_of[seq])
        if not np.array_equal(seen, np.arange(self.n_clusters)):
            raise GtspError("tour does not visit every cluster exactly once")
        if self.start is not None and int(seq[0]) != self.start:
            raise GtspError(f"tour does not begin at the start node {self.start}")

    def make_tour(self, nodes: tuple[int, ...] | list[int] | np.ndarray) -> Tour:
        """Validate a node sequence and wrap it with its cost."""
        self.check_tour(nodes)
        seq = tuple(int(v) for v in nodes)
        return Tour(nodes=seq, cost=self.tour_cost(seq))
