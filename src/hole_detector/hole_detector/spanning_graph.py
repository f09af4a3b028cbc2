"""Minimum spanning graph of the boundary points by modified Kruskal (thesis eq. 3.11-3.14).

Kruskal's rule for tree edges is unchanged by the modification, so the tree part is the minimum
spanning forest, and a tree path never changes once its two ends are connected. An edge closing
a loop is kept when its loop (in edges) is at least e and longer than the component's current
loop; merging keeps the longer loop. The surviving loop of a final component is therefore its
longest admissible loop (earliest edge on ties), which is what :func:`minimum_spanning_graph`
computes: forest first, then every loop length from depths and lowest common ancestors.
Beyond the paper, further loops of a component can be kept, longest first, while they share
little with the loops already kept (several holes whose boundary bands touch), and boundary
points closer than a bridge radius are joined by an edge too, so that a boundary band broken by
a short run of missed points (where a hole meets a crease) still closes its loop.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numba as nb
import numpy as np
from scipy.spatial import cKDTree

from hole_detector.neighbourhood import Neighbourhood

__all__ = [
    "BRIDGE_NEIGHBOURS",
    "SpanningGraph",
    "adjacency",
    "candidate_edges",
    "edge_weights",
    "min_loop_edges",
    "minimum_spanning_graph",
]

#: Bridge edges per boundary point: its nearest other boundary points within the bridge radius.
BRIDGE_NEIGHBOURS = 8


@dataclass(frozen=True)
class SpanningGraph:
    """The MSG over the boundary points: a spanning forest plus its kept loop-closing edges."""

    #: Point indices of the graph nodes (the boundary points), ascending.
    nodes: np.ndarray
    #: Component label of each node, (len(nodes),).
    component: np.ndarray
    #: Forest edges as point-index pairs, (m, 2).
    tree_edges: np.ndarray
    #: The kept loop-closing edges (one per component in the paper) as point-index pairs, (c, 2).
    loop_edges: np.ndarray
    #: Edges in each of those loops (tree path + the closing edge), (c,).
    loop_lengths: np.ndarray
    #: d of eq. 3.14: mean Euclidean length of the forest edges.
    mean_edge_length_m: float
    #: e of eq. 3.14: the fewest edges a loop may have.
    min_loop_edges: int
    #: Candidate edges considered (both ends boundary points, weight under the limit).
    edge_count: int


def edge_weights(
    points_m: np.ndarray, probability: np.ndarray, mean_distance_m: np.ndarray, edges: np.ndarray
) -> np.ndarray:
    """w = (2 - Pi_i - Pi_j) + 2 ||p_i - p_j|| / (r_i + r_j) (eq. 3.11-3.13)."""
    i = edges[:, 0]
    j = edges[:, 1]
    length = np.linalg.norm(points_m[i] - points_m[j], axis=1)
    denom = mean_distance_m[i] + mean_distance_m[j]
    density = np.where(denom > 0.0, 2.0 * length / np.where(denom > 0.0, denom, 1.0), 0.0)
    return (2.0 - probability[i] - probability[j]) + density


def candidate_edges(
    nbr: Neighbourhood,
    boundary_mask: np.ndarray,
    points_m: np.ndarray | None = None,
    bridge_radius_m: float = 0.0,
    bridge_neighbours: int = BRIDGE_NEIGHBOURS,
) -> np.ndarray:
    """Edges (i, j), i < j, with both ends boundary points, (m, 2), each once.

    The neighbourhood graph's edges (sec. 3.3.2), united with the edges from every boundary
    point of ``points_m`` to its ``bridge_neighbours`` nearest other boundary points closer than
    ``bridge_radius_m`` (0: none, the paper's graph).
    """
    mask = np.asarray(boundary_mask, dtype=np.bool_)
    edges = _candidate_edges(nbr.indptr, nbr.indices, mask)
    nodes = np.flatnonzero(mask)
    if bridge_radius_m <= 0.0 or points_m is None or nodes.size < 2:
        return edges
    k = min(bridge_neighbours + 1, nodes.size)
    _, near = cKDTree(points_m[nodes]).query(points_m[nodes], k=k, distance_upper_bound=bridge_radius_m, workers=-1)
    near = np.asarray(near).reshape(nodes.size, k)
    rows = np.repeat(np.arange(nodes.size), k)
    cols = near.reshape(-1)
    ok = (cols < nodes.size) & (cols != rows)
    a = nodes[rows[ok]]
    b = nodes[cols[ok]]
    n = np.int64(points_m.shape[0])
    keys = np.sort(np.concatenate([edges[:, 0] * n + edges[:, 1], np.minimum(a, b) * n + np.maximum(a, b)]))
    keys = keys[np.concatenate([[True], keys[1:] != keys[:-1]])]
    return np.column_stack([keys // n, keys % n])


def min_loop_edges(min_hole_radius_m: float, mean_edge_length_m: float) -> int:
    """e = 2 pi r / d (eq. 3.14, with r the smallest hole radius wanted), at least 3."""
    if mean_edge_length_m <= 0.0:
        return 3
    return max(3, math.ceil(2.0 * math.pi * min_hole_radius_m / mean_edge_length_m))


def minimum_spanning_graph(
    points_m: np.ndarray,
    nbr: Neighbourhood,
    boundary_mask: np.ndarray,
    probability: np.ndarray,
    mean_distance_m: np.ndarray,
    *,
    max_edge_weight: float,
    min_hole_radius_m: float,
    max_loops_per_component: int = 1,
    loop_overlap_fraction: float = 0.2,
    bridge_radius_m: float = 0.0,
    bridge_neighbours: int = BRIDGE_NEIGHBOURS,
) -> SpanningGraph:
    """Modified Kruskal over the boundary points' neighbourhood edges (sec. 3.3.2).

    ``max_loops_per_component=1`` is the paper's MSG; 0 keeps every admissible loop that shares
    at most ``loop_overlap_fraction`` of its points with longer kept loops. ``bridge_radius_m``
    and ``bridge_neighbours`` add edges between close boundary points (see :func:`candidate_edges`).
    """
    nodes = np.flatnonzero(boundary_mask).astype(np.int64)
    edges = candidate_edges(nbr, boundary_mask, points_m, bridge_radius_m, bridge_neighbours)
    weights = edge_weights(points_m, probability, mean_distance_m, edges)
    keep = weights <= max_edge_weight
    edges = edges[keep]
    order = np.argsort(weights[keep], kind="stable")
    edges = edges[order]
    local = np.full(points_m.shape[0], -1, dtype=np.int64)
    local[nodes] = np.arange(nodes.size)
    le = local[edges] if edges.size else np.empty((0, 2), dtype=np.int64)
    in_tree = _kruskal(nodes.size, le)
    tree = le[in_tree]
    comp, depth, up = _root_forest(nodes.size, tree)
    if tree.shape[0]:
        lengths = np.linalg.norm(points_m[nodes[tree[:, 0]]] - points_m[nodes[tree[:, 1]]], axis=1)
        mean_len = float(lengths.mean())
    else:
        mean_len = 0.0
    e_min = min_loop_edges(min_hole_radius_m, mean_len)
    closing = le[~in_tree]
    loop_len = _loop_lengths(closing, depth, up)
    admissible = np.flatnonzero(loop_len >= e_min)
    order = admissible[np.lexsort((admissible, -loop_len[admissible]))]
    chosen = _select_loops(closing, order, comp, depth, up[0], int(max_loops_per_component), float(loop_overlap_fraction))
    loop_edges = closing[chosen] if chosen.size else np.empty((0, 2), dtype=np.int64)
    return SpanningGraph(
        nodes=nodes,
        component=comp,
        tree_edges=nodes[tree] if tree.size else np.empty((0, 2), dtype=np.int64),
        loop_edges=nodes[loop_edges] if loop_edges.size else np.empty((0, 2), dtype=np.int64),
        loop_lengths=loop_len[chosen],
        mean_edge_length_m=mean_len,
        min_loop_edges=e_min,
        edge_count=int(edges.shape[0]),
    )


@nb.njit(cache=True)
def _candidate_edges(indptr: np.ndarray, indices: np.ndarray, mask: np.ndarray) -> np.ndarray:
    n = indptr.shape[0] - 1
    count = 0
    for i in range(n):
        if mask[i]:
            for t in range(indptr[i], indptr[i + 1]):
                j = indices[t]
                if j > i and mask[j]:
                    count += 1
    out = np.empty((count, 2), dtype=np.int64)
    w = 0
    for i in range(n):
        if mask[i]:
            for t in range(indptr[i], indptr[i + 1]):
                j = indices[t]
                if j > i and mask[j]:
                    out[w, 0] = i
                    out[w, 1] = j
                    w += 1
    return out


@nb.njit(cache=True, inline="always")
def _find(parent: np.ndarray, x: int) -> int:
    while parent[x] != x:
        parent[x] = parent[parent[x]]
        x = parent[x]
    return x


@nb.njit(cache=True)
def _kruskal(n: int, edges: np.ndarray) -> np.ndarray:
    """Kruskal on weight-sorted edges (union by size, path halving): mask of the forest edges."""
    parent = np.arange(n)
    size = np.ones(n, dtype=np.int64)
    in_tree = np.zeros(edges.shape[0], dtype=np.bool_)
    for t in range(edges.shape[0]):
        a = _find(parent, edges[t, 0])
        b = _find(parent, edges[t, 1])
        if a == b:
            continue
        if size[a] < size[b]:
            a, b = b, a
        parent[b] = a
        size[a] += size[b]
        in_tree[t] = True
    return in_tree


@nb.njit(cache=True)
def adjacency(n: int, edges: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Undirected edges (m, 2) of n nodes as CSR: offsets (n + 1), neighbours and their edge rows (2m)."""
    deg = np.zeros(n + 1, dtype=np.int64)
    for t in range(edges.shape[0]):
        deg[edges[t, 0] + 1] += 1
        deg[edges[t, 1] + 1] += 1
    ptr = np.cumsum(deg)
    fill = ptr[:-1].copy()
    adj = np.empty(2 * edges.shape[0], dtype=np.int64)
    row = np.empty(2 * edges.shape[0], dtype=np.int64)
    for t in range(edges.shape[0]):
        a = edges[t, 0]
        b = edges[t, 1]
        adj[fill[a]] = b
        row[fill[a]] = t
        fill[a] += 1
        adj[fill[b]] = a
        row[fill[b]] = t
        fill[b] += 1
    return ptr, adj, row


@nb.njit(cache=True)
def _root_forest(n: int, tree: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """BFS-root every tree: component labels, depths and the binary-lifting ancestor table."""
    ptr, adj, _ = adjacency(n, tree)
    comp = np.full(n, -1, dtype=np.int64)
    depth = np.zeros(n, dtype=np.int64)
    parent = np.arange(n)
    queue = np.empty(n, dtype=np.int64)
    label = 0
    max_depth = 0
    for s in range(n):
        if comp[s] >= 0:
            continue
        comp[s] = label
        head = 0
        tail = 0
        queue[tail] = s
        tail += 1
        while head < tail:
            u = queue[head]
            head += 1
            for t in range(ptr[u], ptr[u + 1]):
                v = adj[t]
                if comp[v] < 0:
                    comp[v] = label
                    parent[v] = u
                    depth[v] = depth[u] + 1
                    if depth[v] > max_depth:
                        max_depth = depth[v]
                    queue[tail] = v
                    tail += 1
        label += 1
    levels = 1
    while (1 << levels) <= max_depth:
        levels += 1
    up = np.empty((levels, n), dtype=np.int64)
    up[0] = parent
    for k in range(1, levels):
        for v in range(n):
            up[k, v] = up[k - 1, up[k - 1, v]]
    return comp, depth, up


@nb.njit(cache=True, parallel=True)
def _loop_lengths(closing: np.ndarray, depth: np.ndarray, up: np.ndarray) -> np.ndarray:
    """Edges of the loop each closing edge would make: tree path between its ends plus one."""
    out = np.empty(closing.shape[0], dtype=np.int64)
    levels = up.shape[0]
    for t in nb.prange(closing.shape[0]):
        a = closing[t, 0]
        b = closing[t, 1]
        da = depth[a]
        db = depth[b]
        if da < db:
            a, b = b, a
            da, db = db, da
        diff = da - db
        k = 0
        while diff > 0:
            if diff & 1:
                a = up[k, a]
            diff >>= 1
            k += 1
        if a != b:
            for k in range(levels - 1, -1, -1):
                if up[k, a] != up[k, b]:
                    a = up[k, a]
                    b = up[k, b]
            a = up[0, a]
        out[t] = depth[closing[t, 0]] + depth[closing[t, 1]] - 2 * depth[a] + 1
    return out


@nb.njit(cache=True)
def _select_loops(
    closing: np.ndarray,
    order: np.ndarray,
    comp: np.ndarray,
    depth: np.ndarray,
    parent: np.ndarray,
    max_per_component: int,
    overlap: float,
) -> np.ndarray:
    """Closing edges kept, taken longest loop first: per-component cap, little overlap with kept loops."""
    n = depth.shape[0]
    used = np.zeros(n, dtype=np.bool_)
    kept = np.zeros(n, dtype=np.int64) if n else np.zeros(1, dtype=np.int64)
    out = np.empty(order.shape[0], dtype=np.int64)
    w = 0
    for t in order:
        a = closing[t, 0]
        b = closing[t, 1]
        c = comp[a]
        if max_per_component > 0 and kept[c] >= max_per_component:
            continue
        total = 0
        shared = 0
        x = a
        y = b
        while depth[x] > depth[y]:
            total += 1
            shared += used[x]
            x = parent[x]
        while depth[y] > depth[x]:
            total += 1
            shared += used[y]
            y = parent[y]
        while x != y:
            total += 2
            shared += used[x] + used[y]
            x = parent[x]
            y = parent[y]
        total += 1
        shared += used[x]
        if shared > overlap * total:
            continue
        x = a
        y = b
        while depth[x] > depth[y]:
            used[x] = True
            x = parent[x]
        while depth[y] > depth[x]:
            used[y] = True
            y = parent[y]
        while x != y:
            used[x] = True
            used[y] = True
            x = parent[x]
            y = parent[y]
        used[x] = True
        kept[c] += 1
        out[w] = t
        w += 1
    return out[:w].copy()
