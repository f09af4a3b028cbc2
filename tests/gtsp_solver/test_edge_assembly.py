"""Edge assembly crossover on cluster orders: AB-cycles, children, and the solver's phase."""

from __future__ import annotations

import numpy as np
import pytest
from gtsp_solver.edge_assembly import ab_cycles, assembled_child, assembled_local_search
from gtsp_solver.instance import GtspInstance
from gtsp_solver.local_search import sequence_cost
from gtsp_solver.solver import SolverConfig, _assemble, _Memetic, _prepare, _Workers


def edges(order: np.ndarray) -> set[frozenset[int]]:
    return {frozenset((int(order[i - 1]), int(order[i]))) for i in range(order.size)}


def cycle_edges(cycle: np.ndarray) -> tuple[list[frozenset[int]], list[frozenset[int]]]:
    """The A-edges (even positions) and B-edges (odd) of an AB-cycle."""
    pairs = [frozenset((int(cycle[k]), int(cycle[(k + 1) % cycle.size])))
             for k in range(cycle.size)]
    return pairs[0::2], pairs[1::2]


def components(edge_set: set[frozenset[int]], n: int) -> int:
    parent = list(range(n))

    def find(x: int) -> int:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for e in edge_set:
        a, b = tuple(e)
        parent[find(a)] = find(b)
    return len({find(x) for x in range(n)})


def circle(m: int) -> tuple[GtspInstance, np.ndarray]:
    """m singleton clusters on a circle (optimal tour: around it) and their identity order."""
    angle = 2 * np.pi * np.arange(m) / m
    coords = np.stack([np.cos(angle), np.sin(angle)], axis=1) * 10.0
    instance = GtspInstance(clusters=tuple(np.array([k]) for k in range(m)), coords=coords)
    return instance, np.arange(m, dtype=np.int64)


@pytest.mark.parametrize("seed", range(8))
def test_ab_cycles_alternate_and_partition_the_differing_edges(seed: int) -> None:
    """Every AB-cycle alternates an edge only A has with one only B has, and together the
    cycles use each such edge exactly once (tours with shared stretches and without)."""
    rng = np.random.default_rng(seed)
    m = int(rng.integers(5, 60))
    cluster_of = np.arange(m, dtype=np.int64)
    a = rng.permutation(m).astype(np.int64)
    b = a.copy()
    if seed % 2:
        b = rng.permutation(m).astype(np.int64)
    else:
        for _ in range(3):
            i, j = sorted(rng.choice(m, 2, replace=False))
            b[i:j + 1] = b[i:j + 1][::-1]
    only_a = edges(a) - edges(b)
    only_b = edges(b) - edges(a)
    verts, starts = ab_cycles(a, b, cluster_of, m, rng.random(4 * m))
    used_a: list[frozenset[int]] = []
    used_b: list[frozenset[int]] = []
    for k in range(starts.size - 1):
        cycle = verts[starts[k]:starts[k + 1]]
        assert cycle.size >= 4 and cycle.size % 2 == 0
        cyc_a, cyc_b = cycle_edges(cycle)
        used_a += cyc_a
        used_b += cyc_b
    assert sorted(map(sorted, used_a)) == sorted(map(sorted, only_a))
    assert sorted(map(sorted, used_b)) == sorted(map(sorted, only_b))


def test_identical_tours_have_no_ab_cycles() -> None:
    a = np.array([3, 1, 4, 0, 2], dtype=np.int64)
    verts, starts = ab_cycles(a, np.roll(a[::-1], 2), np.arange(5, dtype=np.int64), 5,
                              np.full(20, 0.3))
    assert verts.size == 0 and starts.tolist() == [0]


@pytest.mark.parametrize("seed", range(6))
def test_child_is_a_tour_of_a_with_one_cycle_exchanged_and_subtours_joined(seed: int) -> None:
    """The child visits every cluster once from A's first, and keeps every edge of A outside
    the cycle and every B-edge of the cycle but for the two each join of a subtour cuts."""
    rng = np.random.default_rng(100 + seed)
    m = 40
    pts = rng.random((m, 2)) * 10.0
    instance = GtspInstance(clusters=tuple(np.array([k]) for k in range(m)), coords=pts)
    model = _prepare(instance)
    near = np.argsort(np.linalg.norm(pts[:, None] - pts[None], axis=2), axis=1)[:, 1:6]
    a = rng.permutation(m).astype(np.int64)
    b = rng.permutation(m).astype(np.int64)
    verts, starts = ab_cycles(a, b, model.cluster_of, m, rng.random(4 * m))
    assert starts.size > 1
    for k in range(starts.size - 1):
        cycle = verts[starts[k]:starts[k + 1]]
        child = assembled_child(model.D, model.X, model.zin, a, b, model.cluster_of,
                                np.ascontiguousarray(near), cycle)
        assert sorted(child.tolist()) == list(range(m)) and child[0] == a[0]
        cyc_a, cyc_b = cycle_edges(cycle)
        exchanged = (edges(a) - set(cyc_a)) | set(cyc_b)
        joins = components(exchanged, m) - 1
        assert len(exchanged - edges(child)) == 2 * joins


def test_child_of_two_tours_each_with_one_defect_can_have_neither() -> None:
    """A and B are the circle tour with a 2-opt defect in different places: one of their two
    AB-cycles carries B's good stretch into A, and that child is the circle tour, with no
    local search."""
    instance, best = circle(24)
    model = _prepare(instance)
    a = best.copy()
    a[3:7] = a[3:7][::-1]
    b = best.copy()
    b[14:19] = b[14:19][::-1]
    verts, starts = ab_cycles(a, b, model.cluster_of, 24, np.full(96, 0.7))
    assert starts.size - 1 == 2
    near = np.ascontiguousarray(np.stack([(np.arange(24) + d) % 24 for d in (1, -1, 2, -2)], 1))
    costs = []
    for k in range(2):
        child = assembled_child(model.D, model.X, model.zin, a, b, model.cluster_of, near,
                                verts[starts[k]:starts[k + 1]])
        costs.append(sequence_cost(model.D, model.X, model.zin, child))
    optimum = sequence_cost(model.D, model.X, model.zin, best)
    assert min(costs) == pytest.approx(optimum)
    assert min(costs) < sequence_cost(model.D, model.X, model.zin, a) - 1.0


def test_child_takes_b_nodes_in_the_cycle_and_its_search_returns_its_cost() -> None:
    """On clusters of several nodes the clusters of the cycle keep B's nodes, the others A's;
    the polished child is a tour of one node per cluster whose cost is returned."""
    rng = np.random.default_rng(7)
    m, size = 12, 4
    centres = rng.random((m, 3)) * 20.0
    pts = (centres[:, None, :] + rng.normal(0.0, 0.5, (m, size, 3))).reshape(-1, 3)
    instance = GtspInstance(clusters=tuple(np.arange(k * size, (k + 1) * size) for k in range(m)),
                            coords=pts)
    model = _prepare(instance)
    run = _Memetic(model, SolverConfig())
    run.focused = True
    order_a = rng.permutation(m)
    order_b = rng.permutation(m)
    a = (order_a * size + rng.integers(0, size, m)).astype(np.int64)
    b = (order_b * size + rng.integers(0, size, m)).astype(np.int64)
    verts, starts = ab_cycles(a, b, model.cluster_of, m, rng.random(4 * m))
    cycle = verts[starts[0]:starts[1]]
    child = assembled_child(model.D, model.X, model.zin, a, b, model.cluster_of, run.nbr, cycle)
    node_a = {int(v) // size: int(v) for v in a}
    node_b = {int(v) // size: int(v) for v in b}
    in_cycle = set(cycle.tolist())
    for v in child:
        c = int(v) // size
        assert v == (node_b[c] if c in in_cycle else node_a[c])
    out, cost = assembled_local_search(
        model.D, model.X, model.XM, model.zin, a, b, cycle, model.members, model.offsets,
        model.cluster_of, run.nbr, model.nearest, run.nbr, model.eps, 1, 3, True)
    assert sorted((out // size).tolist()) == list(range(m))
    assert cost == pytest.approx(sequence_cost(model.D, model.X, model.zin, out))


def test_assembly_phase_keeps_distinct_members_and_reaches_the_circle_tour() -> None:
    """Four circle tours, each with a 2-opt defect of another length somewhere else: the
    phase ends with the circle tour among members of distinct costs, and is the same for the
    same seed."""
    instance, best = circle(30)
    model = _prepare(instance)
    pop = []
    for lo, length in ((2, 3), (9, 4), (16, 5), (23, 6)):
        t = best.copy()
        t[lo:lo + length] = t[lo:lo + length][::-1]
        pop.append(t)
    optimum = sequence_cost(model.D, model.X, model.zin, best)
    results = []
    for _ in range(2):
        run = _Memetic(model, SolverConfig(seed=5))
        run.focused = True
        trace: list[tuple[float, float]] = []
        out, costs = _assemble(_Workers(run), [t.copy() for t in pop], None, 10, -np.inf, 0.0,
                               trace)
        assert min(costs) == pytest.approx(optimum)
        assert trace and trace[-1][1] == pytest.approx(optimum)
        assert len({round(c, 9) for c in costs}) == len(costs)
        results.append([t.tolist() for t in out])
    assert results[0] == results[1]
