"""Loop extraction by BFS (sec. 3.3.3)."""

from __future__ import annotations

import itertools

import numpy as np
from hole_detector.boundary_loops import find_cycle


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
