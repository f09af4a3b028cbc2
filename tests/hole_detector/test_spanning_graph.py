"""Modified Kruskal (eq. 3.11-3.14) against a literal incremental implementation."""

from __future__ import annotations

import math
from collections import deque

import numpy as np
import pytest
from hole_detector.neighbourhood import Neighbourhood
from hole_detector.spanning_graph import candidate_edges, edge_weights, min_loop_edges, minimum_spanning_graph


def test_edge_weight_is_probability_plus_density_term() -> None:
    points = np.array([[0.0, 0.0, 0.0], [0.3, 0.4, 0.0]])
    w = edge_weights(points, np.array([0.9, 0.7]), np.array([0.2, 0.3]), np.array([[0, 1]]))
    assert w[0] == pytest.approx((2 - 0.9 - 0.7) + 2 * 0.5 / 0.5)


def test_min_loop_length_is_two_pi_r_over_d() -> None:
    assert min_loop_edges(0.1, 0.01) == math.ceil(2 * math.pi * 10)
    assert min_loop_edges(0.001, 0.01) == 3


def tree_path_edges(adj: dict[int, set[int]], a: int, b: int) -> int:
    seen = {a: 0}
    queue = deque([a])
    while queue:
        u = queue.popleft()
        for v in adj[u]:
            if v not in seen:
                seen[v] = seen[u] + 1
                queue.append(v)
    return seen[b]


def literal_modified_kruskal(n: int, edges: list[tuple[int, int]], e_min: int) -> dict[int, tuple[int, int, int]]:
    """Sec. 3.3.2 step by step: per component root, its (loop length, edge) after every insertion."""
    comp = list(range(n))
    adj: dict[int, set[int]] = {i: set() for i in range(n)}
    loops: dict[int, tuple[int, int, int]] = {}

    def root(x: int) -> int:
        while comp[x] != x:
            x = comp[x]
        return x

    for a, b in edges:
        ra, rb = root(a), root(b)
        if ra != rb:
            comp[rb] = ra
            adj[a].add(b)
            adj[b].add(a)
            candidates = [loops.pop(r) for r in (ra, rb) if r in loops]
            if candidates:
                loops[ra] = max(candidates, key=lambda t: t[0])
            continue
        length = tree_path_edges(adj, a, b) + 1
        if length >= e_min and length > loops.get(ra, (0, -1, -1))[0]:
            loops[ra] = (length, a, b)
    return {r: v for r, v in loops.items()}


def graph_from_edges(n: int, edges: np.ndarray) -> Neighbourhood:
    rows = [[] for _ in range(n)]
    for a, b in edges:
        rows[a].append(b)
        rows[b].append(a)
    indptr = np.cumsum([0] + [len(r) for r in rows]).astype(np.int64)
    indices = np.array([j for r in rows for j in r], dtype=np.int32)
    return Neighbourhood(indptr=indptr, indices=indices, spacing_m=1.0, epsilon_m=1.0)


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_loops_equal_the_literal_incremental_algorithm(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 60
    points = np.column_stack([rng.uniform(0, 10, n), rng.uniform(0, 10, n), np.zeros(n)])
    d = np.linalg.norm(points[:, None] - points[None], axis=2)
    pairs = np.array([(i, j) for i in range(n) for j in range(i + 1, n) if d[i, j] < 2.2])
    prob = rng.uniform(0.5, 1.0, n)
    r = np.full(n, 1.0)
    graph = minimum_spanning_graph(
        points, graph_from_edges(n, pairs), np.ones(n, bool), prob, r, max_edge_weight=10.0, min_hole_radius_m=2.0
    )
    w = edge_weights(points, prob, r, pairs)
    ordered = [tuple(int(v) for v in pairs[t]) for t in np.argsort(w, kind="stable")]
    reference = literal_modified_kruskal(n, ordered, graph.min_loop_edges)
    ours = sorted((int(length), tuple(sorted(e))) for length, e in zip(graph.loop_lengths, graph.loop_edges.tolist(), strict=True))
    ref = sorted((length, tuple(sorted((a, b)))) for length, a, b in reference.values())
    assert [x[0] for x in ours] == [x[0] for x in ref]
    assert ours == ref
    assert graph.tree_edges.shape[0] == n - len(set(graph.component.tolist()))


def test_heavy_edges_are_left_out() -> None:
    points = np.array([[0.0, 0, 0], [1, 0, 0], [2, 0, 0]])
    nbr = graph_from_edges(3, np.array([[0, 1], [1, 2]]))
    graph = minimum_spanning_graph(
        points, nbr, np.ones(3, bool), np.array([1.0, 1.0, 0.0]), np.ones(3), max_edge_weight=1.5, min_hole_radius_m=1.0
    )
    assert graph.tree_edges.tolist() == [[0, 1]]


def broken_ring(n: int = 60, radius_m: float = 1.0, missing: int = 3) -> tuple[np.ndarray, Neighbourhood]:
    """Points on a circle with ``missing`` consecutive points left out, each linked to its ring neighbours."""
    angle = 2 * np.pi * np.arange(n - missing) / n
    points = np.column_stack([radius_m * np.cos(angle), radius_m * np.sin(angle), np.zeros(angle.size)])
    pairs = np.array([(i, i + 1) for i in range(angle.size - 1)])
    return points, graph_from_edges(angle.size, pairs)


def test_bridge_edges_are_the_close_boundary_pairs_added_once() -> None:
    points, nbr = broken_ring()
    mask = np.ones(len(points), bool)
    mask[10] = False
    step = 2 * np.pi / 60
    edges = candidate_edges(nbr, mask, points, bridge_radius_m=2.5 * step)
    d = np.linalg.norm(points[:, None] - points[None], axis=2)
    expected = {(i, j) for i in range(len(points)) for j in range(i + 1, len(points)) if mask[i] and mask[j] and d[i, j] < 2.5 * step}
    assert {tuple(e) for e in edges.tolist()} == expected
    assert len(edges) == len(expected)


def test_bridge_radius_closes_a_ring_broken_by_missed_points() -> None:
    points, nbr = broken_ring(missing=3)
    mask = np.ones(len(points), bool)
    prob = np.ones(len(points))
    r = np.full(len(points), 2 * np.pi / 60)
    common = {"max_edge_weight": 10.0, "min_hole_radius_m": 0.5, "max_loops_per_component": 1}
    assert minimum_spanning_graph(points, nbr, mask, prob, r, **common).loop_edges.shape[0] == 0
    bridged = minimum_spanning_graph(points, nbr, mask, prob, r, bridge_radius_m=5 * 2 * np.pi / 60, **common)
    assert bridged.loop_lengths.tolist() == [len(points)]
