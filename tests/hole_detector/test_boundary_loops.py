"""Loop extraction by BFS (sec. 3.3.3)."""

from __future__ import annotations

import itertools

import numpy as np
from hole_detector.boundary_loops import close_open_chains, find_cycle
from hole_detector.spanning_graph import SpanningGraph


def is_cycle(order: np.ndarray, edges: set[frozenset[int]]) -> bool:
    closed = np.append(order, order[0])
    return len(set(order.tolist())) == len(order) and all(
        frozenset((int(a), int(b))) in edges for a, b in itertools.pairwise(closed)
    )


def test_cycle_with_tails_is_found_in_order_from_a_tail() -> None:
    ring = [(i, (i + 1) % 8) for i in range(8)]
    tails = [(0, 8), (8, 9), (9, 10), (4, 11), (11, 12)]
    edges = np.array(ring + tails)
    order = find_cycle(13, edges, 10)
    assert sorted(order.tolist()) == list(range(8))
    assert is_cycle(order, {frozenset(e) for e in ring})


def test_odd_cycle_is_found() -> None:
    ring = [(i, (i + 1) % 7) for i in range(7)]
    order = find_cycle(7, np.array(ring), 3)
    assert is_cycle(order, {frozenset(e) for e in ring}) and len(order) == 7


def test_tree_has_no_cycle() -> None:
    assert find_cycle(4, np.array([(0, 1), (1, 2), (1, 3)]), 0).size == 0


def path_graph(n: int, chained: int, tails: tuple[tuple[int, int], ...] = ()) -> SpanningGraph:
    """A one-component spanning tree of n points: the first ``chained`` in order, plus tail edges."""
    tree = np.array([(i, i + 1) for i in range(chained - 1)] + list(tails), dtype=np.int64)
    return SpanningGraph(
        nodes=np.arange(n),
        component=np.zeros(n, dtype=np.int64),
        tree_edges=tree,
        loop_edges=np.empty((0, 2), dtype=np.int64),
        loop_lengths=np.empty(0, dtype=np.int64),
        mean_edge_length_m=0.01,
        min_loop_edges=3,
        edge_count=len(tree),
    )


def arc(radius_m: float, degrees: float, step_m: float = 0.01) -> np.ndarray:
    """Points every ``step_m`` along a circular arc in the z = 0 plane, (N, 3)."""
    angle = np.arange(0.0, np.radians(degrees), step_m / radius_m)
    return np.column_stack([radius_m * np.cos(angle), radius_m * np.sin(angle), np.zeros(angle.size)])


CLOSE = {"min_length_m": 0.5, "min_width_m": 0.05, "overlap_fraction": 0.2}


def test_ring_with_a_gap_is_closed_along_its_chain() -> None:
    points = arc(0.15, 300.0)
    spur = np.array([[0.15 * np.cos(2.0) * 1.2, 0.15 * np.sin(2.0) * 1.2, 0.0]])
    cloud = np.vstack([points, spur])
    near = int(np.argmin(np.linalg.norm(points - spur, axis=1)))
    chains = close_open_chains(path_graph(len(cloud), len(points), ((near, len(points)),)), cloud, [], **CLOSE)
    assert len(chains) == 1
    assert chains[0].tolist() in (list(range(len(points))), list(range(len(points)))[::-1])


def test_straight_chain_is_not_closed() -> None:
    line = np.column_stack([np.arange(0.0, 1.0, 0.01), np.zeros(100), np.zeros(100)])
    assert close_open_chains(path_graph(100, 100), line, [], **CLOSE) == []


def test_short_chain_is_not_closed() -> None:
    points = arc(0.05, 300.0)
    assert close_open_chains(path_graph(len(points), len(points)), points, [], **CLOSE) == []


def test_chain_on_a_kept_loop_is_not_closed() -> None:
    points = arc(0.15, 300.0)
    half = np.arange(len(points) // 2)
    assert close_open_chains(path_graph(len(points), len(points)), points, [half], **CLOSE) == []
    assert len(close_open_chains(path_graph(len(points), len(points)), points, [half[:5]], **CLOSE)) == 1
