"""Boundary loop extraction: breadth-first search for the one cycle of each MSG component (sec. 3.3.3)."""

from __future__ import annotations

import numba as nb
import numpy as np

from hole_detector.spanning_graph import SpanningGraph

__all__ = ["extract_loops", "find_cycle"]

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
    deg = np.zeros(n + 1, dtype=np.int64)
    for t in range(edges.shape[0]):
        deg[edges[t, 0] + 1] += 1
        deg[edges[t, 1] + 1] += 1
    ptr = np.cumsum(deg)
    fill = ptr[:-1].copy()
    adj = np.empty(2 * edges.shape[0], dtype=np.int64)
    for t in range(edges.shape[0]):
        a = edges[t, 0]
        b = edges[t, 1]
        adj[fill[a]] = b
        fill[a] += 1
        adj[fill[b]] = a
        fill[b] += 1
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
