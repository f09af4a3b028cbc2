"""Boundary loop extraction: breadth-first search for the one cycle of each MSG component (sec. 3.3.3).

Beyond the paper, :func:`close_open_chains` turns a long open chain of the spanning forest (a ring
whose band has gaps, so no closing edge exists) into a loop closed by the segment between its ends.
"""

from __future__ import annotations

import numba as nb
import numpy as np

from hole_detector.spanning_graph import SpanningGraph, adjacency

__all__ = ["close_open_chains", "extract_loops", "find_cycle"]

_UNTOUCHED = 0
_QUEUED = 1
_PROCESSED = 2


def extract_loops(graph: SpanningGraph) -> list[np.ndarray]:
    """Each kept loop as an ordered cycle of point indices (first point not repeated).

    Every loop is found by its own BFS over the component's tree plus that loop's closing edge,
    a graph with exactly one cycle, as sec. 3.3.3 describes.
    """
    if graph.loop_edges.shape[0] == 0:
        return []
    tree = np.searchsorted(graph.nodes, graph.tree_edges).astype(np.int64).reshape(-1, 2)
    loops = np.searchsorted(graph.nodes, graph.loop_edges).astype(np.int64).reshape(-1, 2)
    flat, ptr = _bfs_cycles(graph.nodes.size, tree, loops)
    return [graph.nodes[flat[ptr[c] : ptr[c + 1]]] for c in range(loops.shape[0])]


def close_open_chains(
    graph: SpanningGraph,
    points_m: np.ndarray,
    kept_loops: list[np.ndarray],
    *,
    min_length_m: float,
    min_width_m: float,
    overlap_fraction: float,
) -> list[np.ndarray]:
    """The longest path of each forest component, as a loop closed by the segment between its ends.

    A component's path is kept when it is at least ``min_length_m`` long, some point of it lies at
    least ``min_width_m`` from its chord (a straight chain encloses nothing), and at most
    ``overlap_fraction`` of its points lie on ``kept_loops`` (the paper's loops take precedence).
    Paths are returned as ordered point indices (first point not repeated), longest first.
    """
    if graph.nodes.size == 0 or graph.tree_edges.shape[0] == 0:
        return []
    tree = np.searchsorted(graph.nodes, graph.tree_edges).astype(np.int64).reshape(-1, 2)
    xyz = points_m[graph.nodes]
    length = np.linalg.norm(xyz[tree[:, 0]] - xyz[tree[:, 1]], axis=1)
    flat, ptr, path_m = _longest_paths(graph.nodes.size, tree, length, graph.component)
    on_loop = np.zeros(graph.nodes.size, dtype=np.bool_)
    for loop in kept_loops:
        on_loop[np.searchsorted(graph.nodes, loop)] = True
    chains = []
    for c in np.flatnonzero(path_m >= min_length_m):
        path = flat[ptr[c] : ptr[c + 1]]
        if on_loop[path].mean() > overlap_fraction or _chord_offset_m(xyz[path]) < min_width_m:
            continue
        chains.append((path_m[c], graph.nodes[path]))
    chains.sort(key=lambda chain: -chain[0])
    return [chain for _, chain in chains]


def _chord_offset_m(chain_m: np.ndarray) -> float:
    """Largest distance of a chain's points from the line through its two ends."""
    rel = chain_m - chain_m[0]
    chord = chain_m[-1] - chain_m[0]
    norm = float(np.linalg.norm(chord))
    if norm == 0.0:
        return float(np.linalg.norm(rel, axis=1).max())
    along = rel @ (chord / norm)
    return float(np.sqrt(np.maximum((rel * rel).sum(axis=1) - along * along, 0.0)).max())


def find_cycle(n: int, edges: np.ndarray, start: int) -> np.ndarray:
    """The cycle reached by BFS from ``start`` in a graph of n nodes with ``edges`` (m, 2); empty if none."""
    e = np.asarray(edges, dtype=np.int64).reshape(-1, 2)
    flat, ptr = _bfs_cycles(n, e, np.array([[start, -1]], dtype=np.int64))
    return flat[ptr[0] : ptr[1]]


@nb.njit(cache=True)
def _bfs_cycles(n: int, edges: np.ndarray, extra: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One BFS per row (start a, extra edge a-b or b = -1) with untouched / queued / processed states.

    Meeting a queued neighbour that is not the parent closes the cycle (fig. 3.9); it is read back
    by walking both BFS parent chains up to their common ancestor.
    """
    ptr, adj, _ = adjacency(n, edges)
    state = np.zeros(n, dtype=np.int8)
    parent = np.full(n, -1, dtype=np.int64)
    depth = np.zeros(n, dtype=np.int64)
    queue = np.empty(n, dtype=np.int64)
    out = np.empty(max(n, 16), dtype=np.int64)
    out_ptr = np.zeros(extra.shape[0] + 1, dtype=np.int64)
    path_b = np.empty(n, dtype=np.int64)
    w = 0
    for c in range(extra.shape[0]):
        s = extra[c, 0]
        e = extra[c, 1]
        head = 0
        tail = 0
        queue[tail] = s
        tail += 1
        state[s] = _QUEUED
        parent[s] = -1
        depth[s] = 0
        found_u = -1
        found_v = -1
        while head < tail and found_u < 0:
            u = queue[head]
            head += 1
            state[u] = _PROCESSED
            other = e if u == s else (s if u == e else -1)
            deg_u = ptr[u + 1] - ptr[u]
            for t in range(deg_u + (1 if other >= 0 else 0)):
                v = adj[ptr[u] + t] if t < deg_u else other
                if v == parent[u] or state[v] == _PROCESSED:
                    continue
                if state[v] == _QUEUED:
                    found_u = u
                    found_v = v
                    break
                state[v] = _QUEUED
                parent[v] = u
                depth[v] = depth[u] + 1
                queue[tail] = v
                tail += 1
        for t in range(tail):
            state[queue[t]] = _UNTOUCHED
        if found_u >= 0:
            if w + n > out.shape[0]:
                grown = np.empty(2 * out.shape[0] + n, dtype=np.int64)
                grown[:w] = out[:w]
                out = grown
            a = found_u
            b = found_v
            nb_ = 0
            while depth[a] > depth[b]:
                out[w] = a
                w += 1
                a = parent[a]
            while depth[b] > depth[a]:
                path_b[nb_] = b
                nb_ += 1
                b = parent[b]
            while a != b:
                out[w] = a
                w += 1
                a = parent[a]
                path_b[nb_] = b
                nb_ += 1
                b = parent[b]
            out[w] = a
            w += 1
            for t in range(nb_ - 1, -1, -1):
                out[w] = path_b[t]
                w += 1
        out_ptr[c + 1] = w
    return out[:w].copy(), out_ptr


@nb.njit(cache=True)
def _longest_paths(
    n: int, tree: np.ndarray, length_m: np.ndarray, component: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Longest path (in metres) of every tree of a forest by two farthest-point sweeps.

    Returns the paths' node indices concatenated in component order, their offsets, and lengths.
    """
    ptr, adj, row = adjacency(n, tree)
    n_comp = component.max() + 1 if n else 0
    first = np.full(n_comp, -1, dtype=np.int64)
    for v in range(n):
        if first[component[v]] < 0:
            first[component[v]] = v
    dist = np.full(n, -1.0)
    parent = np.full(n, -1, dtype=np.int64)
    stack = np.empty(n, dtype=np.int64)
    out = np.empty(n, dtype=np.int64)
    out_ptr = np.zeros(n_comp + 1, dtype=np.int64)
    path_m = np.zeros(n_comp)
    pos = 0
    for c in range(n_comp):
        start = first[c]
        for sweep in range(2):
            top = 0
            stack[top] = start
            top += 1
            dist[start] = 0.0
            parent[start] = -1
            far = start
            visited = 0
            while top > 0:
                top -= 1
                u = stack[top]
                out[pos + visited] = u
                visited += 1
                if dist[u] > dist[far]:
                    far = u
                for t in range(ptr[u], ptr[u + 1]):
                    v = adj[t]
                    if v != parent[u]:
                        parent[v] = u
                        dist[v] = dist[u] + length_m[row[t]]
                        stack[top] = v
                        top += 1
            if sweep == 0:
                start = far
            else:
                path_m[c] = dist[far]
            for t in range(visited):
                dist[out[pos + t]] = -1.0
        k = 0
        x = far
        while x >= 0:
            out[pos + k] = x
            k += 1
            x = parent[x]
        pos += k
        out_ptr[c + 1] = pos
    return out[:pos].copy(), out_ptr, path_m
