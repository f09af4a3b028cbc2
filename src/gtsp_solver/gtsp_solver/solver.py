"""Memetic GTSP solver in the line of Gutin and Karapetyan (2010): a small population of
locally optimal tours, recombined by a fragment crossover and mutated by segment moves, each
child polished by :func:`gtsp_solver.local_search.local_search`; the population restarts when
it stalls. On large clusters or many of them the search instead grows from a seed tour:
annealed ruin-and-recreate trajectories (GLNS-like), their bests recombined by edge assembly
(:mod:`gtsp_solver.edge_assembly`), and a polish of the best. Anytime with a time limit;
deterministic for a seed and a generation budget.
"""

from __future__ import annotations

import dataclasses
import math
import threading
import time
from collections.abc import Callable, Iterator
from concurrent.futures import ThreadPoolExecutor
from typing import Any

import numpy as np

from gtsp_solver.construction import insertion_tour
from gtsp_solver.edge_assembly import ab_cycles, assembled_local_search
from gtsp_solver.errors import InfeasibleError
from gtsp_solver.focused_search import (
    changed_clusters,
    focused_local_search,
    ruined_local_search,
    swapped_local_search,
)
from gtsp_solver.instance import GtspInstance, Tour
from gtsp_solver.local_search import (
    cluster_distances,
    local_search,
    ruin_recreate,
    sequence_cost,
)

__all__ = ["SEARCHES", "SolveResult", "SolverConfig", "solve", "warm_up"]

#: The search families of :class:`SolverConfig` ``search``.
SEARCHES = ("auto", "population", "seed_tour")


#: Largest ruin by default, whatever the share of the clusters (evidence:
#: docs/gtsp_solver.md, "Ruin and recreate").
_MAX_RUIN_CLUSTERS = 100


@dataclasses.dataclass(frozen=True)
class SolverConfig:
    """Memetic parameters; ``time_limit_s`` and ``max_generations`` bound the run.

    With ``max_generations`` the run is deterministic for ``seed`` (the time limit is then
    ignored); otherwise it is anytime and stops at ``time_limit_s`` or ``target_cost``.
    ``search`` picks the family: ``"population"``, ``"seed_tour"``, or ``"auto"`` (the seed
    tour on clusters of more than 5 nodes on average or on 130 clusters or more).
    docs/gtsp_solver.md gives the design and the measurements behind each default.

    Population: each generation keeps the ``elite_fraction`` best and fills up with crossover
    children (``crossover_fraction``, parents by tournaments of ``tournament_size``) or
    mutants (``mutation``: ``"ruin"``, of 3 up to ``ruin_fraction`` of the clusters and at most
    ``max_ruin_clusters``, or ``"segment"`` moves); it restarts after ``stall_generations``
    without gain, keeping the best if ``keep_best_on_restart``. Local search: ``neighbors``
    candidate clusters, Or-opt segments up to ``max_or_opt_len`` (in the seed-tour search on
    coordinates: none).

    Seed tour, in phases of the time limit (with ``max_generations``: of its budget):
    ``anneal_fraction`` of annealed trajectories (``anneal_temperature`` mean edges, cooled to
    a hundredth; ``swap_fraction`` of the children are swap kicks, the rest ruins; a
    trajectory ends after ``anneal_patience`` children without gain, 0: one trajectory; a
    lineage of crossover restarts after ``lineage_patience`` trajectories without gain, 0:
    never), then ``assembly_fraction`` of edge assembly over their bests (0: none), the
    population on what is left, and ``polish_fraction`` of swap kicks, stretch assemblies and
    regional walks on the best tour (with ``max_generations``: one pass over the clusters; 0:
    none). There the local search runs CO only within ``co_window`` positions of what changed
    (0: everywhere), reinserts a ruined cluster only beside its ``ruin_near`` nearest (0:
    anywhere), and with ``two_opt_repick`` also tries 2-opt moves that re-pick the nodes at
    both ends of the reversed segment.

    ``workers`` threads run side by side (the kernels release the GIL), each with its own
    random stream, so that a generation budget stays deterministic; ``workers=1`` is the
    sequential search.
    """

    time_limit_s: float = 10.0
    seed: int = 0
    population_size: int = 30
    elite_fraction: float = 0.2
    crossover_fraction: float = 0.7
    tournament_size: int = 2
    stall_generations: int = 30
    keep_best_on_restart: bool = True
    max_or_opt_len: int = 3
    neighbors: int = 12
    ruin_fraction: float = 0.25
    max_ruin_clusters: int = _MAX_RUIN_CLUSTERS
    mutation: str = "ruin"
    co_window: int = 3
    ruin_near: int = 12
    anneal_fraction: float = 0.4
    assembly_fraction: float = 0.3
    anneal_temperature: float = 0.04
    anneal_patience: int = 30
    lineage_patience: int = 1
    swap_fraction: float = 0.1
    two_opt_repick: bool = True
    polish_fraction: float = 0.3
    workers: int = 1
    search: str = "auto"
    max_generations: int | None = None
    target_cost: float | None = None

    def __post_init__(self) -> None:
        if not self.time_limit_s > 0:
            raise ValueError(f"time_limit_s must be positive, got {self.time_limit_s}")
        if self.population_size < 2:
            raise ValueError(f"population_size must be >= 2, got {self.population_size}")
        if not 0.0 <= self.elite_fraction < 1.0:
            raise ValueError(f"elite_fraction must be in [0, 1), got {self.elite_fraction}")
        if not 0.0 <= self.crossover_fraction <= 1.0:
            raise ValueError(f"crossover_fraction must be in [0, 1], got "
                             f"{self.crossover_fraction}")
        if self.tournament_size < 1:
            raise ValueError(f"tournament_size must be >= 1, got {self.tournament_size}")
        if self.stall_generations < 1:
            raise ValueError(f"stall_generations must be >= 1, got {self.stall_generations}")
        if self.max_or_opt_len < 1:
            raise ValueError(f"max_or_opt_len must be >= 1, got {self.max_or_opt_len}")
        if self.mutation not in ("ruin", "segment"):
            raise ValueError(f"mutation must be 'ruin' or 'segment', got {self.mutation!r}")
        if not 0.0 < self.ruin_fraction <= 1.0:
            raise ValueError(f"ruin_fraction must be in (0, 1], got {self.ruin_fraction}")
        if self.max_ruin_clusters < 4:
            raise ValueError(f"max_ruin_clusters must be >= 4, got {self.max_ruin_clusters}")
        if self.co_window < 0:
            raise ValueError(f"co_window must be >= 0, got {self.co_window}")
        if self.ruin_near < 0:
            raise ValueError(f"ruin_near must be >= 0, got {self.ruin_near}")
        if self.neighbors < 1:
            raise ValueError(f"neighbors must be >= 1, got {self.neighbors}")
        if not 0.0 <= self.anneal_fraction < 1.0:
            raise ValueError(f"anneal_fraction must be in [0, 1), got {self.anneal_fraction}")
        if not self.anneal_temperature > 0:
            raise ValueError(f"anneal_temperature must be positive, got "
                             f"{self.anneal_temperature}")
        if self.anneal_patience < 0:
            raise ValueError(f"anneal_patience must be >= 0, got {self.anneal_patience}")
        if not 0.0 <= self.swap_fraction <= 1.0:
            raise ValueError(f"swap_fraction must be in [0, 1], got {self.swap_fraction}")
        if self.lineage_patience < 0:
            raise ValueError(f"lineage_patience must be >= 0, got {self.lineage_patience}")
        if not 0.0 <= self.polish_fraction < 1.0:
            raise ValueError(f"polish_fraction must be in [0, 1), got {self.polish_fraction}")
        if not 0.0 <= self.assembly_fraction < 1.0:
            raise ValueError(f"assembly_fraction must be in [0, 1), got "
                             f"{self.assembly_fraction}")
        if self.anneal_fraction + self.assembly_fraction + self.polish_fraction > 1.0 + 1e-9:
            raise ValueError("anneal_fraction + assembly_fraction + polish_fraction must be "
                             f"<= 1, got {self.anneal_fraction} + {self.assembly_fraction} + "
                             f"{self.polish_fraction}")
        if self.workers < 1:
            raise ValueError(f"workers must be >= 1, got {self.workers}")
        if self.search not in SEARCHES:
            raise ValueError(f"search must be one of {', '.join(SEARCHES)}, got {self.search!r}")
        if self.max_generations is not None and self.max_generations < 0:
            raise ValueError(f"max_generations must be >= 0, got {self.max_generations}")


@dataclasses.dataclass(frozen=True)
class SolveResult:
    """Best tour found, its cost, when each improvement happened, and the search family
    that ran (``"population"`` or ``"seed_tour"``)."""

    tour: Tour
    cost: float
    seconds: float
    time_to_best_s: float
    generations: int
    restarts: int
    search: str
    trace: tuple[tuple[float, float], ...] = dataclasses.field(default_factory=tuple)


#: Mean cluster size above which ``"auto"`` grows the tour from a seed tour (GTSP-LIB's
#: clusters average at most 5 nodes; docs/gtsp_solver.md, "Two search families").
_SEED_CLUSTER_SIZE = 5

#: Number of clusters from which ``"auto"`` grows the tour from a seed tour whatever their
#: size: a population of random local optima comes too slowly on many clusters.
_SEED_CLUSTERS = 130


def _grows_from_seed(n_members: int, n_clusters: int) -> bool:
    """Whether ``search="auto"`` takes the seed-tour search: clusters average more than
    ``_SEED_CLUSTER_SIZE`` nodes or number at least ``_SEED_CLUSTERS``."""
    return n_members > _SEED_CLUSTER_SIZE * n_clusters or n_clusters >= _SEED_CLUSTERS


#: A population the time limit affords on large clusters: this many local searches per member.
_SEARCHES_PER_MEMBER = 40.0

#: Largest node-to-cluster distance cache (entries, float32 each) a model keeps per worker.
_NEAREST_ENTRIES = 16_000_000

#: Above this many node pairs, coordinate clusters are ranked by centroid distance.
_EXACT_PAIRS = 4.0e6

#: The polish's regional walks (see ``_polish``): each takes this many children, all
#: ruined from a seed among the centre's ``_REGION_SIZE`` nearest clusters with
#: ``_REGION_RUIN`` clusters, accepted by the Metropolis rule at ``_REGION_TEMPERATURE``
#: mean edges (evidence: docs/gtsp_solver.md, "Polish").
_REGION_CHILDREN = 25
_REGION_SIZE = 15
_REGION_RUIN = range(3, 16)
_REGION_TEMPERATURE = 0.1

#: The polish's stretch assemblies (see ``_polish``): stretches of 2 * ``_STRETCH_HALF`` + 1
#: tour positions around the closest pairs of nodes at least ``_STRETCH_FAR`` and at least
#: ``_STRETCH_NEAR`` positions apart (a pair within ``_STRETCH_SEP`` positions of a closer
#: one is skipped), ``_STRETCH_PAIRS`` pairs; each pair's clusters rebuilt
#: ``_STRETCH_STARTS`` times, each rebuild annealed over ``_STRETCH_CHILDREN`` ruins within
#: them at ``_STRETCH_TEMPERATURE`` mean edges, the ends assembled until
#: ``_STRETCH_PATIENCE`` generations pass without a replacement: many short rebuilds give the
#: assembly more to combine (evidence: docs/gtsp_solver.md, "Polish").
_STRETCH_HALF = 7
_STRETCH_NEAR = 2 * _STRETCH_HALF + 2
_STRETCH_FAR = 24
_STRETCH_SEP = 3
_STRETCH_PAIRS = 4
_STRETCH_STARTS = 12
_STRETCH_CHILDREN = 15
_STRETCH_PATIENCE = 2
_STRETCH_TEMPERATURE = 0.3

#: The EAX phase (see ``_assemble``): children per pair of members (one AB-cycle each), and
#: generations without a replacement after which it ends.
_ASSEMBLY_CHILDREN = 30
_ASSEMBLY_PATIENCE = 5


@dataclasses.dataclass
class _Model:
    """Arrays the numba kernels work on (start cluster reduced, open tours made closed, a
    matrix shifted to costs of at least zero), and ``offset``: how much more every tour
    costs there than in the instance."""

    D: np.ndarray | None
    X: np.ndarray
    XM: np.ndarray
    zin: int
    members: np.ndarray
    offsets: np.ndarray
    cluster_of: np.ndarray
    dummy: int
    big: float
    eps: float
    nearest: np.ndarray
    seed_tour: bool
    offset: float = 0.0

    def private(self) -> _Model:
        """The same model with its own arrays: threads that share an array also share its
        reference count, whose cache line then bounces between the cores."""
        return dataclasses.replace(self, **{f.name: getattr(self, f.name).copy()
                                            for f in dataclasses.fields(self)
                                            if isinstance(getattr(self, f.name), np.ndarray)})


def _prepare(instance: GtspInstance, search: str = "auto") -> _Model:
    """The kernels' arrays for ``instance``, and whether ``search`` (see
    :class:`SolverConfig`) grows the tour from a seed tour."""
    clusters = [np.asarray(c, dtype=np.int64) for c in instance.clusters]
    start = instance.start
    if start is not None:
        clusters[int(instance.cluster_of[start])] = np.array([start], dtype=np.int64)
    n = instance.n_nodes
    dummy = -1
    zin = -1
    big = math.inf
    if instance.cost_matrix is not None:
        D = instance.cost_matrix.copy()
        finite = np.isfinite(D)
        if not finite.all():
            _check_reachable(instance, clusters, finite)
            top = float(np.abs(D[finite]).max()) if finite.any() else 1.0
            big = (top + 1.0) * (len(clusters) + 1) * 4.0
            D[~finite] = big
        if not instance.closed:
            if start is not None:
                D[:, start] = 0.0
            else:
                D = np.pad(D, ((0, 1), (0, 1)))
                dummy = n
        X = np.zeros((0, 2))
        scale = _matrix_scale(D, big)
    else:
        D = None
        # centred: the float32 cluster scans then keep their precision far from the origin
        X = instance.coords - instance.coords.mean(axis=0)  # type: ignore[union-attr]
        if not instance.closed:
            if start is not None:
                zin = start
            else:
                dummy = n
        span = X.max(axis=0) - X.min(axis=0) if X.shape[0] else np.ones(1)
        scale = float(np.linalg.norm(span))
    if dummy >= 0:
        clusters.append(np.array([dummy], dtype=np.int64))
    offset = 0.0
    if D is not None and D.size:
        # a tour has one edge per cluster and none from a node to itself, so a shift of every
        # cost moves all tours alike; the kernels' bounds, neighbour ranks and annealing
        # temperatures want costs >= 0
        np.fill_diagonal(D, 0.0)
        low = float(D.min())
        if low < 0.0:
            D -= low
            offset = -low * len(clusters)
    sizes = np.array([c.size for c in clusters], dtype=np.int64)
    offsets = np.zeros(len(clusters) + 1, dtype=np.int64)
    np.cumsum(sizes, out=offsets[1:])
    members = np.concatenate(clusters)
    cluster_of = np.full(n + (1 if dummy >= 0 else 0), -1, dtype=np.int64)
    for k, c in enumerate(clusters):
        cluster_of[c] = k
    eps = 0.5 if instance.integral else 1e-9 * max(scale, 1e-300)
    X = np.ascontiguousarray(X)
    XM = _member_coords(X, members)
    seed_tour = search == "seed_tour" or (search == "auto"
                                          and _grows_from_seed(members.size, len(clusters)))
    # the insertion bound's cache of node-to-cluster distances (coordinates, seed-tour search)
    cache = D is None and seed_tour
    cache = cache and X.shape[0] * len(clusters) <= _NEAREST_ENTRIES
    nearest = np.full((X.shape[0], len(clusters)) if cache else (0, 0), -1.0, dtype=XM.dtype)
    return _Model(D=None if D is None else np.ascontiguousarray(D), X=X, XM=XM, zin=zin,
                  members=members, offsets=offsets, cluster_of=cluster_of, dummy=dummy, big=big,
                  eps=eps, nearest=nearest, seed_tour=seed_tour, offset=offset)


def _member_coords(X: np.ndarray, members: np.ndarray) -> np.ndarray:
    """Coordinates of ``members`` in that order, one row per dimension (zero for dummies), in
    float32 (the precision of the cluster scans; float64 and unused for a cost matrix)."""
    XM = np.zeros((X.shape[1], members.size), dtype=np.float32 if X.shape[0] else np.float64)
    real = members < X.shape[0]
    XM[:, real] = X[members[real]].T
    return XM


def _check_reachable(instance: GtspInstance, clusters: list[np.ndarray],
                     finite: np.ndarray) -> None:
    """Raise when a cluster has no node with a finite edge in and out of other clusters: the
    finite edges into and out of each node, less those within its own cluster (O(n^2) once,
    not per cluster)."""
    if len(clusters) < 2:
        return
    into = finite.sum(axis=0)
    out = finite.sum(axis=1)
    for k, members in enumerate(clusters):
        own = instance.clusters[k]
        reach_in = into[members] > finite[np.ix_(own, members)].sum(axis=0)
        reach_out = out[members] > finite[np.ix_(members, own)].sum(axis=1)
        if not (reach_in & reach_out).any():
            raise InfeasibleError(f"cluster {k}: no node of it can be reached from and left to "
                                  "another cluster at finite cost")


#: Matrix entries whose median sets a matrix's cost scale; larger matrices are subsampled.
_SCALE_SAMPLES = 1 << 20


def _matrix_scale(D: np.ndarray, big: float) -> float:
    """Median magnitude of the finite costs (below ``big``), from an even subsample of at most
    about ``_SCALE_SAMPLES`` entries: it only scales the tie tolerance, and the full median of
    a 2375-node matrix took a quarter of a 1 s run."""
    values = D.ravel()[::max(1, D.size // _SCALE_SAMPLES)]
    values = np.abs(values[values < big])
    return float(np.median(values)) if values.size else 1.0


def _centroid_distances(model: _Model) -> np.ndarray:
    """m x m distances between cluster centroids (dummy nodes sit at distance 0 of all)."""
    real_node = model.members < model.X.shape[0]
    sizes = np.add.reduceat(real_node.astype(np.float64), model.offsets[:-1])
    pts = np.zeros((model.members.size, model.X.shape[1]))
    pts[real_node] = model.X[model.members[real_node]]
    cents = np.add.reduceat(pts, model.offsets[:-1], axis=0) / np.maximum(sizes, 1.0)[:, None]
    # one coordinate at a time: no m x m x dim temporary (2000 clusters: 0.41 s -> 0.05 s)
    sq = np.zeros((cents.shape[0], cents.shape[0]))
    for k in range(cents.shape[1]):
        diff = cents[:, k, None] - cents[None, :, k]
        sq += diff * diff
    dist = np.sqrt(sq)
    real = sizes > 0
    dist[~real, :] = 0.0
    dist[:, ~real] = 0.0
    return dist


def _nearest_first(dist: np.ndarray, width: int) -> np.ndarray:
    """Per row the columns of the ``width`` smallest ``dist``, smallest first and ties by
    column: the first ``width`` columns of a stable argsort, in O(m^2) instead of
    O(m^2 log m) (2000 clusters: 0.26 s -> 0.03 s)."""
    rows, m = dist.shape
    if width >= m:
        return np.ascontiguousarray(np.argsort(dist, axis=1, kind="stable"))
    edge = np.partition(dist, width - 1, axis=1)[:, width - 1:width]
    below = dist < edge
    ties = dist == edge
    room = width - below.sum(axis=1, keepdims=True)
    cols = np.nonzero(below | (ties & (np.cumsum(ties, axis=1) <= room)))[1].reshape(rows, width)
    ranked = np.argsort(np.take_along_axis(dist, cols, axis=1), axis=1, kind="stable")
    return np.ascontiguousarray(np.take_along_axis(cols, ranked, axis=1))


class _Memetic:
    """One memetic run over a prepared model."""

    def __init__(self, model: _Model, config: SolverConfig) -> None:
        self.model = model
        self.config = config
        self.rng = np.random.default_rng(config.seed)
        self.worker = 0
        self.m = model.offsets.size - 1
        self.focused = False
        # Or-opt in the focused search only on matrices, whose asymmetric costs want its
        # reversals: on coordinates it cost a fifth of the time for no better tours
        self.or_opt_len = config.max_or_opt_len if model.D is not None else 1
        sizes = np.diff(model.offsets)
        if model.D is None and float(sizes.sum()) ** 2 > _EXACT_PAIRS:
            dist = _centroid_distances(model)
        else:
            dist = cluster_distances(model.D, model.X, model.zin, model.members, model.offsets)
        # each cluster its own nearest, below any cost (a matrix may have negative ones): a
        # cluster among its own neighbours would make 2-opt reverse the whole tour, which on
        # asymmetric costs cycles
        np.fill_diagonal(dist, -np.inf)
        self.max_ruin = max(4, min(int(config.ruin_fraction * self.m), config.max_ruin_clusters))
        # each cluster's nearest, itself first: as many as a ruin, a region or the neighbour
        # lists take, and the ruin_near clusters still in the tour that a reinsertion tries
        width = max(self.max_ruin, _REGION_SIZE, config.neighbors + 1) + config.ruin_near + 1
        self.order = _nearest_first(dist, width)
        k = min(config.neighbors, self.m - 1)
        self.nbr = np.ascontiguousarray(self.order[:, 1:k + 1])

    def spawn(self, worker: int) -> _Memetic:
        """The same run with the random stream of ``worker`` (worker 0 keeps the seed's)."""
        other = object.__new__(_Memetic)
        other.__dict__.update(self.__dict__)
        other.rng = np.random.default_rng((self.config.seed, worker)) if worker else self.rng
        other.worker = worker
        if worker:
            other.model = self.model.private()
            other.order = self.order.copy()
            other.nbr = self.nbr.copy()
        return other

    def cost(self, t: np.ndarray) -> float:
        mo = self.model
        return float(sequence_cost(mo.D, mo.X, mo.zin, t))

    def improve(self, t: np.ndarray, *parents: np.ndarray) -> np.ndarray:
        """Local optimum from ``t``; with ``focused``, by the don't-look-bit search, begun
        only where ``t`` differs from every parent (everywhere without parents)."""
        mo = self.model
        if self.focused:
            dirty = np.ones(self.m, dtype=bool)
            for parent in parents:
                dirty &= changed_clusters(t, parent, mo.cluster_of, self.m)
            return focused_local_search(mo.D, mo.X, mo.XM, mo.zin, t, mo.members, mo.offsets,
                                        mo.cluster_of, self.nbr, mo.eps, self.or_opt_len, dirty,
                                        self.config.co_window, self.config.two_opt_repick,
                                        mo.nearest)
        return local_search(mo.D, mo.X, mo.XM, mo.zin, t, mo.members, mo.offsets, mo.cluster_of,
                            self.nbr, mo.eps, self.config.max_or_opt_len)

    def seed_tour(self) -> np.ndarray:
        """A tour by random-order cheapest insertion of whole clusters, each with its best
        node: it follows the geometry of the nodes, where central nodes mislead when
        clusters overlap."""
        mo = self.model
        return insertion_tour(mo.D, mo.X, mo.XM, mo.zin, mo.members, mo.offsets, mo.cluster_of,
                              self.rng.permutation(self.m))

    def random_tour(self) -> np.ndarray:
        mo = self.model
        order = self.rng.permutation(self.m)
        lo = mo.offsets[order]
        hi = mo.offsets[order + 1]
        picks = lo + (self.rng.random(self.m) * (hi - lo)).astype(np.int64)
        return mo.members[picks]

    def crossover(self, p1: np.ndarray, p2: np.ndarray) -> np.ndarray:
        """A fragment of p1, then the other clusters in p2's cyclic order with p2's nodes."""
        m = self.m
        length = int(self.rng.integers(1, m)) if m > 1 else 1
        first = int(self.rng.integers(0, m))
        frag = np.roll(p1, -first)[:length]
        clus = self.model.cluster_of
        taken = np.zeros(m, dtype=bool)
        taken[clus[frag]] = True
        last_pos = int(np.flatnonzero(clus[p2] == clus[frag[-1]])[0])
        rest = np.roll(p2, -(last_pos + 1))
        rest = rest[~taken[clus[rest]]]
        return np.concatenate([frag, rest])

    def mutate(self, p: np.ndarray) -> np.ndarray:
        """Move a random segment to a random place (reversed half the time) and re-pick a node."""
        m = self.m
        child = np.roll(p, -int(self.rng.integers(0, m)))
        if m >= 4:
            length = int(self.rng.integers(1, max(2, m // 4) + 1))
            seg = child[:length]
            if self.rng.random() < 0.5:
                seg = seg[::-1]
            rest = child[length:]
            at = int(self.rng.integers(0, rest.size + 1))
            child = np.concatenate([rest[:at], seg, rest[at:]])
        mo = self.model
        k = int(self.rng.integers(0, m))
        c = mo.cluster_of[child[k]]
        child[k] = mo.members[int(self.rng.integers(mo.offsets[c], mo.offsets[c + 1]))]
        return child

    def ruin(self, p: np.ndarray) -> tuple[np.ndarray, float]:
        """A polished child of ``p`` by :meth:`ruined` at a random cluster with
        3..max(4, min(ruin_fraction * m, max_ruin_clusters)) clusters (a polished segment
        mutant when m < 5), and its cost."""
        if self.m < 5:
            child = self.improve(self.mutate(p), p)
            return child, self.cost(child)
        k = min(int(self.rng.integers(3, self.max_ruin + 1)), self.m - 2)
        return self.ruined(p, int(self.rng.integers(0, self.m)), k)

    def recreate(self, p: np.ndarray, seed: int, k: int) -> np.ndarray:
        """``p`` with ``seed`` and its k - 1 nearest clusters ruined, recreated in a random
        order."""
        mo = self.model
        return ruin_recreate(mo.D, mo.X, mo.XM, mo.zin, p, mo.members, mo.offsets, mo.cluster_of,
                             self.order, self._removed(seed, k),
                             self.config.ruin_near if self.focused else 0, mo.nearest)

    def _removed(self, seed: int, k: int) -> np.ndarray:
        """``seed`` and its k - 1 nearest clusters, in a random order (of their reinsertion)."""
        return self.order[seed, :k][self.rng.permutation(k)]

    def ruined(self, p: np.ndarray, seed: int, k: int) -> tuple[np.ndarray, float]:
        """The local optimum from :meth:`recreate`, searched where it differs from ``p``, and its
        cost; with ``focused`` in one kernel call, so that worker threads take the GIL once per
        child."""
        if not self.focused:
            child = self.improve(self.recreate(p, seed, k), p)
            return child, self.cost(child)
        return self.ruined_set(p, self._removed(seed, k))

    def ruined_set(self, p: np.ndarray, removed: np.ndarray) -> tuple[np.ndarray, float]:
        """The focused :meth:`ruined` of the clusters ``removed``, reinserted in their order,
        in one kernel call."""
        mo = self.model
        child, cost = ruined_local_search(
            mo.D, mo.X, mo.XM, mo.zin, p, mo.members, mo.offsets, mo.cluster_of, self.order,
            np.asarray(removed, dtype=np.int64), self.config.ruin_near, mo.nearest, self.nbr, mo.eps,
            self.or_opt_len, self.config.co_window, self.config.two_opt_repick)
        return child, float(cost)

    def swapped(self, p: np.ndarray, a: int, b: int) -> tuple[np.ndarray, float]:
        """The local optimum after clusters ``a`` and ``b`` of ``p`` swap places (see
        :func:`gtsp_solver.focused_search.swapped_local_search`), and its cost."""
        mo = self.model
        child, cost = swapped_local_search(
            mo.D, mo.X, mo.XM, mo.zin, p, a, b, mo.members, mo.offsets, mo.cluster_of, mo.nearest,
            self.nbr, mo.eps, self.or_opt_len, self.config.co_window, self.config.two_opt_repick)
        return child, float(cost)

    def kick(self, p: np.ndarray) -> tuple[np.ndarray, float]:
        """:meth:`swapped` at a random cluster and one of its ``neighbors`` nearest."""
        a = int(self.rng.integers(0, self.m))
        return self.swapped(p, a, int(self.nbr[a, self.rng.integers(0, self.nbr.shape[1])]))

    def assembled(self, a: np.ndarray, b: np.ndarray, a_cost: float, until: float | None
                  ) -> tuple[np.ndarray, float]:
        """The best of up to ``_ASSEMBLY_CHILDREN`` EAX-single children of ``a`` with ``b``
        (see :mod:`gtsp_solver.edge_assembly`), one per AB-cycle drawn at random, each polished
        by the focused local search (until ``until``), or (a, a_cost) if none is better."""
        mo = self.model
        verts, starts = ab_cycles(a, b, mo.cluster_of, self.m, self.rng.random(4 * self.m))
        best_t, best_c = a, a_cost
        for k in self.rng.permutation(starts.size - 1)[:_ASSEMBLY_CHILDREN]:
            if until is not None and time.perf_counter() >= until:
                break
            child, cost = assembled_local_search(
                mo.D, mo.X, mo.XM, mo.zin, a, b, verts[starts[k]:starts[k + 1]], mo.members,
                mo.offsets, mo.cluster_of, self.nbr, mo.nearest, self.nbr, mo.eps,
                self.or_opt_len, self.config.co_window, self.config.two_opt_repick)
            if cost < best_c - mo.eps:
                best_t, best_c = child, float(cost)
        return best_t, best_c

    def near_pairs(self) -> np.ndarray:
        """Each unordered pair of a cluster and one of its ``neighbors`` nearest, once, in a
        random order (rows of two)."""
        a = np.repeat(np.arange(self.m), self.nbr.shape[1])
        b = self.nbr.ravel()
        keys = np.unique(np.minimum(a, b) * self.m + np.maximum(a, b))
        pairs = np.stack([keys // self.m, keys % self.m], axis=1)
        return pairs[self.rng.permutation(pairs.shape[0])]

    def region_walk(self, t: np.ndarray, c: float, centre: int, until: float | None
                    ) -> tuple[np.ndarray, float]:
        """Best tour of an annealed walk of ``_REGION_CHILDREN`` children from ``t`` whose ruins
        all start near cluster ``centre`` (until ``until``), or (t, c)."""
        region = self.order[centre, :_REGION_SIZE]
        lo = min(_REGION_RUIN.start, self.m - 2)
        hi = min(_REGION_RUIN.stop - 1, self.m - 2)
        temp = _REGION_TEMPERATURE * c / self.m
        eps = self.model.eps
        best_t, best_c = t, c
        for _ in range(_REGION_CHILDREN):
            if until is not None and time.perf_counter() >= until:
                break
            seed = int(region[self.rng.integers(0, region.size)])
            child, cc = self.ruined(t, seed, int(self.rng.integers(lo, hi + 1)))
            if cc < c - eps or self.rng.random() < math.exp(-(cc - c) / temp):
                t, c = child, cc
                if c < best_c - eps:
                    best_t, best_c = t, c
        return best_t, best_c

    def stretch_regions(self, t: np.ndarray) -> list[np.ndarray]:
        """The clusters of up to ``_STRETCH_PAIRS`` pairs of stretches of ``t`` that pass
        closest to each other: the two closest pairs at least ``_STRETCH_FAR`` positions apart,
        then the closest at least ``_STRETCH_NEAR`` apart. Where a tour passes by itself, two
        stretches can trade clusters, which no local move or single ruin does. Nearness is
        the distance between the nodes (ranked by its square), on a matrix the cheaper cost
        either way."""
        mo = self.model
        m = t.size
        if m < 2 * _STRETCH_FAR:
            return []
        if mo.D is not None:
            costs = mo.D[np.ix_(t, t)]
            dist = np.minimum(costs, costs.T)
        else:
            # squared distances by the Gram matrix: the ranking needs no root, and no m x m x
            # dimensions temporary
            P = mo.X[np.minimum(t, mo.X.shape[0] - 1)]
            sq = (P * P).sum(axis=1)
            dist = sq[:, None] + sq[None, :] - 2.0 * (P @ P.T)
        # no pair at a cluster of one node: the start and an open tour's dummy end, whose
        # free edges are no nearness
        single = (np.diff(mo.offsets) == 1)[mo.cluster_of[t]]
        dist[single] = np.inf
        dist[:, single] = np.inf
        i, j = np.triu_indices(m, _STRETCH_NEAR)
        keep = (j - i) <= m - _STRETCH_NEAR
        i, j = i[keep], j[keep]
        closest = np.argsort(dist[i, j], kind="stable")
        far = closest[np.minimum(j - i, m - (j - i))[closest] >= _STRETCH_FAR]
        chosen: list[tuple[int, int]] = []
        for ranked, wanted in ((far, _STRETCH_PAIRS // 2), (closest, _STRETCH_PAIRS)):
            for k in ranked:
                if len(chosen) >= wanted:
                    break
                a, b = int(i[k]), int(j[k])
                if all(min(abs(a - x), m - abs(a - x)) > _STRETCH_SEP
                       or min(abs(b - y), m - abs(b - y)) > _STRETCH_SEP for x, y in chosen):
                    chosen.append((a, b))
        span = np.arange(-_STRETCH_HALF, _STRETCH_HALF + 1)
        return [np.unique(mo.cluster_of[t[np.concatenate([(a + span) % m, (b + span) % m])]])
                for a, b in chosen]

    def stretch_assembly(self, t: np.ndarray, c: float, region: np.ndarray,
                         until: float | None) -> tuple[np.ndarray, float]:
        """Best tour from the clusters ``region`` of ``t`` rebuilt ``_STRETCH_STARTS`` times
        (all ruined, recreated in a random order), each rebuild annealed over ruins within the
        region, and their ends assembled with ``t`` by EAX, whose AB-cycles then all lie in
        the region, until ``_STRETCH_PATIENCE`` generations without a replacement or
        ``until``; or (t, c). The search of a sub-GTSP of the region, restarts and
        recombination included, where a walk from ``t`` stays in its basin."""
        eps = self.model.eps
        inside = np.zeros(self.m, dtype=bool)
        inside[region] = True
        near = {int(x): self.order[x][inside[self.order[x]]] for x in region}
        temp = _STRETCH_TEMPERATURE * c / self.m
        pop = [t]
        costs = [c]
        for _ in range(_STRETCH_STARTS):
            if until is not None and time.perf_counter() >= until:
                break
            cur, cur_c = self.ruined_set(t, region[self.rng.permutation(region.size)])
            best_t, best_c = cur, cur_c
            for _ in range(_STRETCH_CHILDREN):
                seed = int(region[self.rng.integers(0, region.size)])
                k = min(int(self.rng.integers(_REGION_RUIN.start, _REGION_RUIN.stop)),
                        near[seed].size)
                child, cc = self.ruined_set(cur, near[seed][:k][self.rng.permutation(k)])
                if cc < cur_c - eps or self.rng.random() < math.exp(-(cc - cur_c) / temp):
                    cur, cur_c = child, cc
                    if cur_c < best_c - eps:
                        best_t, best_c = cur, cur_c
            if all(abs(best_c - o) > eps for o in costs):
                pop.append(best_t)
                costs.append(best_c)
        idle = 0
        while idle < _STRETCH_PATIENCE and len(pop) > 1 and not (
                until is not None and time.perf_counter() >= until):
            order = self.rng.permutation(len(pop))
            replaced = 0
            for q in range(order.size):
                a, b = int(order[q]), int(order[(q + 1) % order.size])
                child, cc = self.assembled(pop[a], pop[b], costs[a], until)
                if _replaces(cc, costs[a], costs, eps):
                    pop[a], costs[a] = child, cc
                    replaced += 1
            idle = 0 if replaced else idle + 1
        k = int(np.argmin(costs))
        return (pop[k], costs[k]) if costs[k] < c - eps else (t, c)

    def select(self, costs: np.ndarray) -> int:
        cand = self.rng.integers(0, costs.size, size=self.config.tournament_size)
        return int(cand[np.argmin(costs[cand])])

    def child(self, pop: list[np.ndarray], costs: np.ndarray) -> tuple[np.ndarray, float]:
        """A crossover child of two tournament winners or a mutant of one, polished."""
        if self.rng.random() < self.config.crossover_fraction:
            a = self.select(costs)
            b = self.select(costs)
            child = self.improve(self.crossover(pop[a], pop[b]), pop[a], pop[b])
        else:
            parent = pop[self.select(costs)]
            if self.config.mutation == "ruin":
                return self.ruin(parent)
            child = self.improve(self.mutate(parent), parent)
        return child, self.cost(child)


class _Workers:
    """The runs of every worker thread; ``each`` calls a function of the run in all of them
    and returns the results in worker order (directly when there is one worker)."""

    def __init__(self, run: _Memetic, pool: ThreadPoolExecutor | None = None) -> None:
        self.runs = [run.spawn(w) for w in range(run.config.workers)] if pool else [run]
        self.pool = pool

    def each(self, fn: Callable[..., object], *args: object) -> list:
        if self.pool is None:
            return [fn(self.runs[0], *args)]
        return list(self.pool.map(lambda r: fn(r, *args), self.runs))


def _anneal(run: _Memetic, t: np.ndarray | None, t0: float, budget: int | None,
            target: float, trace: list[tuple[float, float]]
            ) -> tuple[np.ndarray, float, list[tuple[np.ndarray, float]]]:
    """Annealed trajectories (GLNS-like, Smith and Imeson 2017): a ruin-and-recreate child of
    the current tour (or a swap kick), polished by local search, replaces it by the Metropolis
    rule at ``anneal_temperature`` mean edges cooled geometrically to a hundredth, for
    ``anneal_fraction`` of the time limit or ``budget`` children.

    A trajectory ends after ``anneal_patience`` children without gain on its own best; the
    next starts from a new insertion tour or, once two of the lineage have ended, from a
    crossover of the lineage's best with another of its tours. After ``lineage_patience``
    trajectories without gain the lineage ends, which keeps the ends apart for the edge
    assembly (docs/gtsp_solver.md, "Annealing"). Without ``t`` it starts from a new insertion
    tour. Returns the best tour and cost and each trajectory's best (the assembly's first
    population); appends the improvements to ``trace``.
    """
    if t is None:
        t = run.improve(run.seed_tour())
    c = run.cost(t)
    cfg = run.config
    eps = run.model.eps
    span = cfg.anneal_fraction * cfg.time_limit_s
    temp0 = cfg.anneal_temperature * c / run.m
    best_t, best_c = t, c
    own_t, own_c = t, c
    ended: list[tuple[np.ndarray, float]] = []
    lineage: list[tuple[np.ndarray, float]] = []
    lineage_c = math.inf
    stale = 0
    idle = 0
    done = 0
    while True:
        if budget is None:
            frac = (time.perf_counter() - t0) / span
        else:
            frac = done / budget if budget else 1.0
        if frac >= 1.0 or best_c <= target:
            ended.append((own_t, own_c))
            return best_t, best_c, ended
        if cfg.anneal_patience and idle >= cfg.anneal_patience:
            ended.append((own_t, own_c))
            lineage.append((own_t, own_c))
            if own_c < lineage_c - eps:
                lineage_c, stale = own_c, 0
            else:
                stale += 1
            if cfg.lineage_patience and stale >= cfg.lineage_patience:
                lineage, lineage_c, stale = [], math.inf, 0
            if len(lineage) >= 2:
                ranked = sorted(lineage, key=lambda e: e[1])
                a = ranked[0][0]
                b = ranked[int(run.rng.integers(1, len(ranked)))][0]
                t = run.improve(run.crossover(a, b), a, b)
            else:
                t = run.improve(run.seed_tour())
            c = run.cost(t)
            own_t, own_c = t, c
            idle = 0
        else:
            swap = cfg.swap_fraction > 0 and run.rng.random() < cfg.swap_fraction
            child, cc = run.kick(t) if swap else run.ruin(t)
            done += 1
            idle += 1
            temp = temp0 * 0.01 ** frac
            if not (cc < c - eps or run.rng.random() < math.exp(-(cc - c) / temp)):
                continue
            t, c = child, cc
            if c < own_c - eps:
                own_t, own_c = t, c
                idle = 0
        if c < best_c - eps:
            best_t, best_c = t, c
            with _TRACE_LOCK:
                trace.append((time.perf_counter() - t0, best_c))


def _replaces(cost: float, own: float, costs: list[float], eps: float) -> bool:
    """Whether an assembly child of ``cost`` replaces the member of cost ``own``: cheaper, and
    of no member's cost, so that the members stay distinct."""
    return cost < own - eps and all(abs(cost - o) > eps for o in costs)


def _assemble(workers: _Workers, pop: list[np.ndarray], until: float | None,
              generations: int | None, target: float, t0: float,
              trace: list[tuple[float, float]]) -> tuple[list[np.ndarray], list[float]]:
    """GA-EAX (Nagata and Kobayashi 2013) over the trajectories' bests, which end in
    near-equal, distant funnels that no local move links: each generation pairs every member
    with the next in a random order and replaces it by its best EAX child (``assembled``) if
    that is cheaper and no other member has its cost; until ``until``, ``generations``,
    ``target`` or ``_ASSEMBLY_PATIENCE`` generations without a replacement. The workers take
    the pairs in turn, each with its own random stream, and a generation is applied when all
    are done, so that a generation budget stays deterministic. Returns the members and their
    costs."""
    run = workers.runs[0]
    eps = run.model.eps
    width = len(workers.runs)
    costs = [run.cost(t) for t in pop]
    best_c = min(costs)
    idle = 0
    done = 0
    while idle < _ASSEMBLY_PATIENCE and best_c > target:
        if (generations is not None and done >= generations) or (
                until is not None and time.perf_counter() >= until):
            break
        order = run.rng.permutation(len(pop)).tolist()
        pairs = [(order[i], order[(i + 1) % len(order)]) for i in range(len(order))]

        def children(r: _Memetic, pairs: list[tuple[int, int]] = pairs
                     ) -> list[tuple[int, np.ndarray, float]]:
            return [(i, *r.assembled(pop[i], pop[j], costs[i], until))
                    for i, j in pairs[r.worker::width]]

        replaced = 0
        for outcome in workers.each(children):
            for i, child, c in outcome:
                if _replaces(c, costs[i], costs, eps):
                    pop[i], costs[i] = child, c
                    replaced += 1
        done += 1
        idle = 0 if replaced else idle + 1
        if min(costs) < best_c - eps:
            best_c = min(costs)
            trace.append((time.perf_counter() - t0, best_c))
    return pop, costs


#: One step of the polish: (run, tour, cost, item) -> the best tour it found and its cost.
_Step = Callable[[_Memetic, np.ndarray, float, Any], tuple[np.ndarray, float]]


def _step_in_round(run: _Memetic, step: _Step, t: np.ndarray, c: float, group: list
                   ) -> tuple[np.ndarray, float]:
    """``step`` at ``run``'s worker's item of ``group``, or (t, c) if it has none."""
    if run.worker >= len(group):
        return t, c
    return step(run, t, c, group[run.worker])


def _in_rounds(workers: _Workers, step: _Step, items: list, t: np.ndarray, c: float,
               target: float, t0: float, trace: list[tuple[float, float]]
               ) -> tuple[np.ndarray, float]:
    """``step`` over ``items`` in rounds of one per worker, each round from the best tour so
    far and its best taken if it gains, until ``target``: deterministic for a generation
    budget."""
    eps = workers.runs[0].model.eps
    width = len(workers.runs)
    for at in range(0, len(items), width):
        if c <= target:
            break
        best_t, best_c = min(workers.each(_step_in_round, step, t, c, items[at:at + width]),
                             key=lambda o: o[1])
        if best_c < c - eps:
            t, c = best_t, best_c
            trace.append((time.perf_counter() - t0, c))
    return t, c


def _side_by_side(workers: _Workers, step: _Step, items_of: Callable[[_Memetic], Iterator],
                  t: np.ndarray, c: float, until: float, target: float, t0: float,
                  trace: list[tuple[float, float]]) -> tuple[np.ndarray, float]:
    """Each worker applies ``step`` to the items ``items_of`` gives it, each from the best tour
    so far (shared under a lock, which also guards the items), and shares what gains; until
    ``until`` (a perf_counter time), ``target`` or the end of the items. Unlike rounds in
    lockstep, no worker waits for a slower step."""
    eps = workers.runs[0].model.eps
    best = [t, c]
    lock = threading.Lock()

    def work(r: _Memetic) -> None:
        items = items_of(r)
        while True:
            with lock:
                item = next(items, None)
                start_t, start_c = best
            if item is None or start_c <= target or time.perf_counter() >= until:
                return
            out_t, out_c = step(r, start_t, start_c, item)
            with lock:
                if out_c < best[1] - eps:
                    best[:] = [out_t, out_c]
                    trace.append((time.perf_counter() - t0, out_c))

    workers.each(work)
    return best[0], best[1]


def _swap_sweep(workers: _Workers, t: np.ndarray, c: float, until: float | None,
                target: float, t0: float, trace: list[tuple[float, float]]
                ) -> tuple[np.ndarray, float]:
    """One pass of swap kicks (``swapped``) over every pair of near clusters, each from the
    best tour so far, taken if it gains: the first step of the polish. Until ``until`` or
    ``target``, the workers take the pairs in turn; without ``until`` in rounds of one kick
    per worker, so that a generation budget stays deterministic."""
    pairs = workers.runs[0].near_pairs().tolist()

    def swap_pair(r: _Memetic, t: np.ndarray, c: float, pair: list[int]
                  ) -> tuple[np.ndarray, float]:
        return r.swapped(t, pair[0], pair[1])

    if until is None:
        return _in_rounds(workers, swap_pair, pairs, t, c, target, t0, trace)
    shared = iter(pairs)
    return _side_by_side(workers, swap_pair, lambda r: shared, t, c, until, target, t0, trace)


def _polish(workers: _Workers, t: np.ndarray, c: float, until: float | None, target: float,
            t0: float, trace: list[tuple[float, float]]) -> tuple[np.ndarray, float]:
    """Endgame on the best tour (large clusters), which a run often leaves at a deep local
    optimum a few clusters off the best known, where no single ruin leads down: a pass of swap
    kicks (``_swap_sweep``), stretch assemblies (``stretch_assembly``) over the pairs of
    stretches that pass closest (``stretch_regions``), then regional annealed walks
    (``region_walk``) centred on the clusters in a random order, each step from the best tour
    so far, taken if it gains. Until ``until`` (a perf_counter time) or ``target``, each
    worker on its own and sharing the best tour; without ``until`` in rounds of one step per
    worker (one pass over the clusters of walks), so that a generation budget stays
    deterministic."""
    run = workers.runs[0]
    if run.m < 5:
        return t, c
    t, c = _swap_sweep(workers, t, c, until, target, t0, trace)

    def stretch(r: _Memetic, t: np.ndarray, c: float, region: np.ndarray
                ) -> tuple[np.ndarray, float]:
        return r.stretch_assembly(t, c, region, until)

    regions = run.stretch_regions(t)
    if until is None:
        t, c = _in_rounds(workers, stretch, regions, t, c, target, t0, trace)
    else:
        shared = iter(regions)
        t, c = _side_by_side(workers, stretch, lambda r: shared, t, c, until, target, t0,
                             trace)

    def walk(r: _Memetic, t: np.ndarray, c: float, centre: int) -> tuple[np.ndarray, float]:
        return r.region_walk(t, c, centre, until)

    if until is None:
        return _in_rounds(workers, walk, run.rng.permutation(run.m).tolist(), t, c, target, t0,
                          trace)

    def centres(r: _Memetic) -> Iterator[int]:
        while True:
            yield from r.rng.permutation(r.m).tolist()

    return _side_by_side(workers, walk, centres, t, c, until, target, t0, trace)


#: Guards the shared trace when several workers anneal at once.
_TRACE_LOCK = threading.Lock()


def _monotone(trace: list[tuple[float, float]]) -> list[tuple[float, float]]:
    """The improvements of the overall best in time order (workers append their own)."""
    out: list[tuple[float, float]] = []
    for when, cost in sorted(trace):
        if not out or cost < out[-1][1]:
            out.append((when, cost))
    return out


def _finish(instance: GtspInstance, model: _Model, t: np.ndarray) -> Tour:
    """Map a kernel tour back to the instance: drop the dummy, begin at the start node."""
    seq = [int(v) for v in t]
    if model.dummy >= 0:
        k = seq.index(model.dummy)
        seq = seq[k + 1:] + seq[:k]
    elif instance.start is not None:
        k = seq.index(instance.start)
        seq = seq[k:] + seq[:k]
    return instance.make_tour(seq)


def solve(instance: GtspInstance, config: SolverConfig | None = None) -> SolveResult:
    """Best tour the memetic finds within the time limit or generation budget."""
    cfg = config if config is not None else SolverConfig()
    t0 = time.perf_counter()
    model = _prepare(instance, cfg.search)
    run = _Memetic(model, cfg)
    if run.m == 1:
        tour = _finish(instance, model, model.members[:1].copy())
        return SolveResult(tour=tour, cost=tour.cost, seconds=time.perf_counter() - t0,
                           time_to_best_s=0.0, generations=0, restarts=0,
                           search=_search_name(model), trace=((0.0, tour.cost),))
    if cfg.workers == 1:
        return _search(instance, model, _Workers(run), t0)
    with ThreadPoolExecutor(max_workers=cfg.workers, thread_name_prefix="gtsp") as pool:
        return _search(instance, model, _Workers(run, pool), t0)


def _search(instance: GtspInstance, model: _Model, workers: _Workers, t0: float) -> SolveResult:
    """The memetic of :func:`solve` over its prepared model, with the runs of ``workers``."""
    run = workers.runs[0]
    cfg = run.config
    # the kernels' costs are at least zero, so a tour of cost zero is optimal (and leaves the
    # annealing no temperature)
    target = 0.0 if cfg.target_cost is None else max(0.0, cfg.target_cost + model.offset)
    # the seed-tour search (by default on large or many clusters, where local search from
    # scratch is dear): the population grows from a seed tour by ruin and recreate, not from
    # random tours
    grow_from_seed = model.seed_tour
    polish = grow_from_seed and cfg.polish_fraction > 0
    assemble = grow_from_seed and cfg.assembly_fraction > 0 and run.m >= 5
    deadline = t0 + cfg.time_limit_s * (1.0 - cfg.polish_fraction if polish else 1.0)
    for r in workers.runs:
        r.focused = grow_from_seed
    t_ls = time.perf_counter()
    best_t = run.improve(run.seed_tour() if grow_from_seed else run.random_tour())
    best_c = run.cost(best_t)
    trace = [(time.perf_counter() - t0, best_c)]
    generations = 0
    restarts = 0
    pop_size = cfg.population_size
    if cfg.max_generations is None and grow_from_seed:
        t_ls = max(trace[0][0] - (t_ls - t0), 1e-6)
        pop_size = int(np.clip(cfg.time_limit_s * cfg.workers / (_SEARCHES_PER_MEMBER * t_ls),
                               4, cfg.population_size))
    n_elite = max(1, round(cfg.elite_fraction * pop_size))
    others: list[np.ndarray] = []
    if grow_from_seed and cfg.anneal_fraction > 0:
        budget = (None if cfg.max_generations is None
                  else round(cfg.anneal_fraction * cfg.max_generations * pop_size))
        first = best_t
        outcomes = workers.each(lambda r: _anneal(r, first if r is run else None, t0, budget,
                                                  target, trace))
        best_t, best_c, _ = min(outcomes, key=lambda o: o[1])
        # the trajectories' bests of distinct costs, cheapest first: a first population
        # across basins
        kept = [best_c]
        for other_t, other_c in sorted((e for o in outcomes for e in o[2]), key=lambda e: e[1]):
            if all(abs(other_c - k) > model.eps for k in kept):
                others.append(other_t)
                kept.append(other_c)
        if assemble and others:
            until = (None if cfg.max_generations is not None else
                     t0 + cfg.time_limit_s * (cfg.anneal_fraction + cfg.assembly_fraction))
            gens = (None if cfg.max_generations is None
                    else round(cfg.assembly_fraction * cfg.max_generations))
            pop, costs = _assemble(workers, [best_t, *others[:cfg.population_size - 1]], until,
                                   gens, target, t0, trace)
            ranked = np.argsort(costs, kind="stable")
            best_t, best_c = pop[ranked[0]], costs[ranked[0]]
            others = [pop[i] for i in ranked[1:]]

    def out_of_budget() -> bool:
        if cfg.max_generations is not None:
            return generations >= cfg.max_generations
        return time.perf_counter() >= deadline or best_c <= target

    def member(r: _Memetic, parent: np.ndarray) -> np.ndarray:
        if grow_from_seed and restarts == 0:
            return r.ruin(parent)[0]
        return r.improve(r.random_tour())

    while not out_of_budget():
        pop = [best_t] if restarts == 0 or cfg.keep_best_on_restart else []
        if restarts == 0:
            pop.extend(others[:pop_size - 1])
        while len(pop) < pop_size and not (
                cfg.max_generations is None and time.perf_counter() >= deadline):
            pop.extend(workers.each(member, best_t)[:pop_size - len(pop)])
        costs = np.array([run.cost(t) for t in pop])
        stall = 0
        pop_best = float(costs.min())
        while stall < cfg.stall_generations and not out_of_budget():
            order = np.argsort(costs, kind="stable")
            new = [pop[i] for i in order[:n_elite]]
            new_costs = [float(costs[i]) for i in order[:n_elite]]
            tries = 0
            while len(new) < pop_size and tries < 4 * pop_size:
                for child, c in workers.each(_Memetic.child, pop, costs):
                    tries += 1
                    if len(new) == pop_size or any(abs(c - o) <= model.eps for o in new_costs):
                        continue
                    new.append(child)
                    new_costs.append(c)
            pop = new
            costs = np.array(new_costs)
            generations += 1
            k = int(np.argmin(costs))
            if costs[k] < pop_best - model.eps:
                pop_best = float(costs[k])
                stall = 0
            else:
                stall += 1
            if costs[k] < best_c - model.eps:
                best_c = float(costs[k])
                best_t = pop[k].copy()
                trace.append((time.perf_counter() - t0, best_c))
        restarts += 1
    if polish:
        best_t, best_c = _polish(workers, best_t, best_c,
                                 None if cfg.max_generations is not None
                                 else t0 + cfg.time_limit_s, target, t0, trace)
    tour = _finish(instance, model, best_t)
    if not math.isfinite(tour.cost) or (math.isfinite(model.big) and tour.cost >= model.big):
        raise InfeasibleError("no tour of finite cost found: some clusters cannot be linked")
    seconds = time.perf_counter() - t0
    trace = [(when, cost - model.offset) for when, cost in _monotone(trace)]
    return SolveResult(tour=tour, cost=tour.cost, seconds=seconds, time_to_best_s=trace[-1][0],
                       generations=generations, restarts=restarts - 1 if restarts else 0,
                       search=_search_name(model), trace=tuple(trace))


def _search_name(model: _Model) -> str:
    """The search family that ``model`` was prepared for."""
    return "seed_tour" if model.seed_tour else "population"


def warm_up() -> None:
    """Compile (or load from cache) the numba kernels on tiny instances: the population search
    over a matrix and over coordinates, the seed-tour search over a matrix, and over 3D
    clusters large enough for the don't-look-bit search, with a fixed start; and the edge
    assembly of both seed-tour searches, which budgets this small may not reach."""
    rng = np.random.default_rng(0)
    pts = rng.random((16, 2))
    clusters = tuple(np.arange(2 * k, 2 * k + 2) for k in range(8))
    matrix = np.floor(100.0 * np.linalg.norm(pts[:, None] - pts[None], axis=2))
    cfg = SolverConfig(max_generations=2, population_size=4)
    solve(GtspInstance(clusters=clusters, coords=pts), cfg)
    on_matrix = GtspInstance(clusters=clusters, cost_matrix=matrix, integral=True)
    for search in ("population", "seed_tour"):
        solve(on_matrix, dataclasses.replace(cfg, search=search))
    views = rng.random((6 * _SEED_CLUSTER_SIZE * 2 + 1, 3))
    big = tuple(np.arange(2 * _SEED_CLUSTER_SIZE * k, 2 * _SEED_CLUSTER_SIZE * (k + 1))
                for k in range(6))
    seeded = GtspInstance(clusters=(*big, np.array([views.shape[0] - 1])), coords=views,
                          start=views.shape[0] - 1)
    solve(seeded, cfg)
    for instance, search in ((on_matrix, "seed_tour"), (seeded, "auto")):
        run = _Memetic(_prepare(instance, search), cfg)
        run.focused = True
        a = run.improve(run.seed_tour())
        b = a.copy()
        b[[1, 3]] = b[[3, 1]]
        run.assembled(a, b, run.cost(a), None)
