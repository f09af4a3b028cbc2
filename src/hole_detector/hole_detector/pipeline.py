"""The whole detector: points in, ordered hole boundary loops out (thesis ch. 3, Bendels et al. 2006)."""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field

import numpy as np
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from hole_detector.boundary_loops import close_open_chains, extract_loops
from hole_detector.boundary_probability import BoundaryProbabilities, boundary_probabilities
from hole_detector.coherence import coherent_boundary
from hole_detector.config import DetectorConfig, ResolvedScale
from hole_detector.errors import DetectorError
from hole_detector.local_geometry import LocalGeometry, compute_local_geometry
from hole_detector.neighbourhood import build_neighbourhood, knn_query
from hole_detector.sheet_separation import separate_sheets
from hole_detector.spanning_graph import minimum_spanning_graph

__all__ = ["Hole", "HoleSet", "StageReporter", "detect_holes", "warm_up"]

#: Fewest distinct points the detector works on; below it the result is empty with a warning.
MIN_POINTS = 4


class StageReporter:
    """Anything with ``stage(name)`` returning a context manager, such as ``holefill.progress.Progress``."""

    @contextmanager
    def stage(self, name: str) -> Iterator[None]:
        """Run one named stage (the default reports nothing)."""
        yield


@dataclass(frozen=True)
class Hole:
    """One hole: its boundary loop as an ordered cycle of input points (first not repeated)."""

    id: int
    #: Indices into the input cloud, in loop order.
    indices: np.ndarray
    #: The loop's points in input coordinates, (k, 3) float64.
    boundary_m: np.ndarray
    #: Perimeter of the closed loop.
    length_m: float
    #: Mean of the loop's points.
    centroid_m: np.ndarray


@dataclass(frozen=True)
class HoleSet:
    """Everything the detector found and how: per-point probabilities over the input points."""

    holes: tuple[Hole, ...]
    #: Per input point; NaN for points dropped as non-finite, duplicates share their original's.
    probabilities: BoundaryProbabilities
    #: Input indices above the probability threshold (before coherence).
    candidate_indices: np.ndarray
    #: Input indices left after the coherence iteration (the spanning graph's nodes).
    boundary_indices: np.ndarray
    #: Seconds per stage.
    timings_s: dict[str, float]
    #: The configuration plus the values chosen for this cloud.
    params: dict[str, object]
    warnings: tuple[str, ...] = field(default=())


def detect_holes(
    points: np.ndarray, params: DetectorConfig | None = None, *, progress: StageReporter | None = None
) -> HoleSet:
    """Find the holes of an (N, 3) point cloud: neighbourhood, criteria, coherence, MSG, loops."""
    cfg = params if params is not None else DetectorConfig()
    reporter = progress if progress is not None else StageReporter()
    timings: dict[str, float] = {}
    warnings: list[str] = []

    @contextmanager
    def stage(name: str) -> Iterator[None]:
        began = time.perf_counter()
        with reporter.stage(name):
            yield
        timings[name] = time.perf_counter() - began

    with stage("prepare"):
        cloud = _as_points(points)
        n_input = cloud.shape[0]
        finite = np.flatnonzero(np.isfinite(cloud).all(axis=1))
        if finite.size < n_input:
            warnings.append(f"dropped {n_input - finite.size} non-finite points")
        origin = cloud[finite].mean(axis=0) if finite.size else np.zeros(3)
        centred = cloud[finite] - origin
    with stage("neighbourhood"):
        xyz, tree, knn, unique_pos, rep_of = _distinct_points(centred, cfg.k_neighbours, cfg.duplicate_tolerance_m)
        if unique_pos.size < finite.size:
            warnings.append(f"merged {finite.size - unique_pos.size} duplicate points")
        unique_input = finite[unique_pos]
        n = xyz.shape[0]
        if n < MIN_POINTS or tree is None:
            warnings.append(f"only {n} distinct finite points (need {MIN_POINTS}): no holes")
            return _empty(n_input, cfg, timings, warnings)
        k = cfg.k_neighbours
        if n <= k:
            k = n - 1
            knn = None
            warnings.append(f"k_neighbours lowered from {cfg.k_neighbours} to {k}: only {n} distinct points")
        nbr = build_neighbourhood(
            xyz,
            k,
            epsilon_m=cfg.epsilon_m,
            epsilon_spacing_factor=cfg.epsilon_spacing_factor,
            max_ball_neighbours=cfg.max_ball_neighbours,
            tree=tree,
            knn=knn,
        )
        scale = _resolve_scale(cfg, nbr.spacing_m, nbr.epsilon_m)
        sheet_edges = 0
        if cfg.sheet_normal_neighbours:
            nbr, sheet_edges = separate_sheets(
                xyz,
                nbr,
                normal_neighbours=cfg.sheet_normal_neighbours,
                parallel_cosine=cfg.sheet_parallel_cosine,
                offset_fraction=cfg.sheet_offset_fraction,
            )
    with stage("probability"):
        geometry = compute_local_geometry(xyz, nbr, cfg.gaussian_sigma_factor)
        probs = boundary_probabilities(geometry, (cfg.weight_angle, cfg.weight_halfdisc, cfg.weight_shape))
        candidates = probs.combined >= cfg.probability_threshold
    with stage("coherence"):
        coherence = coherent_boundary(
            xyz,
            nbr,
            geometry.normals,
            candidates,
            neighbours=cfg.coherence_neighbours,
            max_iterations=cfg.max_coherence_iterations,
            rule=cfg.coherence_rule,
        )
        if not coherence.converged:
            warnings.append(f"coherence stopped at the iteration limit ({cfg.max_coherence_iterations})")
    with stage("spanning_graph"):
        graph = minimum_spanning_graph(
            xyz,
            nbr,
            coherence.boundary_mask,
            probs.combined,
            geometry.mean_distance_m,
            max_edge_weight=cfg.max_edge_weight,
            min_hole_radius_m=scale.min_hole_radius_m,
            max_loops_per_component=cfg.max_loops_per_component,
            loop_overlap_fraction=cfg.loop_overlap_fraction,
            bridge_radius_m=cfg.bridge_spacing_factor * scale.spacing_m,
        )
    with stage("loops"):
        loops = extract_loops(graph)
        n_loops = len(loops)
        if cfg.exclude_outer_boundaries:
            loops = [loop for loop in loops if _empty_side_cosine(xyz, geometry, loop) >= cfg.outer_boundary_cosine]
        outward = n_loops - len(loops)
        chains: list[np.ndarray] = []
        if cfg.chain_closure_perimeters > 0.0:
            chains = close_open_chains(
                graph,
                xyz,
                loops,
                min_length_m=cfg.chain_closure_perimeters * 2.0 * math.pi * scale.min_hole_radius_m,
                min_width_m=scale.min_hole_radius_m,
                overlap_fraction=cfg.loop_overlap_fraction,
            )
        n_chains = len(chains)
        if cfg.exclude_outer_boundaries:
            chains = [c for c in chains if _empty_side_cosine(xyz, geometry, c) >= cfg.outer_boundary_cosine]
        outward_chains = n_chains - len(chains)
        loops += chains
        holes = tuple(_hole(i, unique_input[loop], cloud[unique_input[loop]]) for i, loop in enumerate(loops))

    chosen = dataclasses.asdict(cfg)
    chosen.update(
        k_neighbours_used=k,
        spacing_m=scale.spacing_m,
        epsilon_m=scale.epsilon_m,
        epsilon_derived=scale.epsilon_derived,
        min_hole_radius_m=scale.min_hole_radius_m,
        min_hole_radius_derived=scale.min_hole_radius_derived,
        min_hole_width_m=scale.min_hole_width_m,
        min_hole_width_derived=scale.min_hole_width_derived,
        bridge_radius_m=cfg.bridge_spacing_factor * scale.spacing_m,
        sheet_edges_removed=sheet_edges,
        mean_edge_length_m=graph.mean_edge_length_m,
        min_loop_edges=graph.min_loop_edges,
        coherence_iterations=coherence.iterations,
        outer_boundaries_dropped=outward,
        closed_chains=len(chains),
        outer_chains_dropped=outward_chains,
        input_points=n_input,
        distinct_points=n,
    )
    expanded = _expand(probs, rep_of, finite, n_input)
    return HoleSet(
        holes=holes,
        probabilities=expanded,
        candidate_indices=unique_input[np.flatnonzero(candidates)],
        boundary_indices=unique_input[np.flatnonzero(coherence.boundary_mask)],
        timings_s=timings,
        params=chosen,
        warnings=tuple(warnings),
    )


def warm_up() -> None:
    """Compile, or load from numba's cache, every kernel of the detector before the first real cloud.

    A first call otherwise pays for each kernel it reaches (tens of milliseconds apiece, more than
    the whole detection of a small scan). The cloud here reaches them all: a jittered plate with a
    hole, a denser corner (epsilon-ball rows), a parallel sheet under one edge (sheet separation),
    exact and near copies (the duplicate merge).
    """
    rng = np.random.default_rng(0)
    axis = np.arange(0.0, 1.0, 0.02)
    xy = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
    xy = xy + rng.normal(0.0, 0.003, xy.shape)
    xy = np.vstack([xy[np.linalg.norm(xy - 0.5, axis=1) > 0.2], rng.uniform(0.0, 0.15, (600, 2))])
    plate = np.column_stack([xy, np.zeros(len(xy))])
    sheet = plate[plate[:, 0] > 0.85] - [0.0, 0.0, 0.01]
    detect_holes(np.vstack([plate, sheet, plate[:50], plate[50:60] + 1e-9]))


def _as_points(points: np.ndarray) -> np.ndarray:
    arr = np.asarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise DetectorError(f"points must be an (N, 3) array, got shape {arr.shape}")
    return arr


def _distinct_points(
    xyz: np.ndarray, k: int, tolerance_m: float
) -> tuple[np.ndarray, cKDTree | None, tuple[np.ndarray, np.ndarray] | None, np.ndarray, np.ndarray]:
    """Merge points closer than the tolerance before any neighbour query, then query the rest once.

    Only points whose x lies within the tolerance of another point's x can be duplicates (one
    sort finds them). Exact copies among those share their x and are merged within the runs of
    equal x of that sort (scans that store every point twice are common); the remaining suspects
    are grouped by a radius search among themselves. Every group keeps its lowest input position. Returns the distinct points,
    their tree and (k+1)-nearest query, the positions kept, and for every input position the
    distinct point it became.
    """
    n = xyz.shape[0]
    identity = np.arange(n)
    if n == 0:
        return xyz, None, None, identity, identity
    target = identity
    suspects, x_ordered = _x_neighbours(xyz, identity, tolerance_m)
    if suspects.size:
        target = identity.copy()
        _merge_exact_copies(xyz, x_ordered, target)
        near, _ = _x_neighbours(xyz, suspects[target[suspects] == suspects], tolerance_m)
        pairs = cKDTree(xyz[near]).query_pairs(tolerance_m, output_type="ndarray")
        if pairs.size:
            m = near.size
            graph = coo_matrix((np.ones(pairs.shape[0], dtype=np.int8), (pairs[:, 0], pairs[:, 1])), shape=(m, m))
            _, labels = connected_components(graph, directed=False)
            first = np.full(labels.max() + 1, n, dtype=np.int64)
            np.minimum.at(first, labels, near)
            group_of = identity.copy()
            group_of[near] = first[labels]
            target = group_of[target]
    keep = np.flatnonzero(target == identity)
    rep_of, distinct = identity, xyz
    if keep.size < n:
        position = np.empty(n, dtype=np.int64)
        position[keep] = np.arange(keep.size)
        rep_of = position[target]
        distinct = xyz[keep]
    tree = cKDTree(distinct)
    knn = knn_query(tree, distinct, k) if keep.size > k else None
    return distinct, tree, knn, keep, rep_of


def _x_neighbours(xyz: np.ndarray, among: np.ndarray, tolerance_m: float) -> tuple[np.ndarray, np.ndarray]:
    """Positions of ``among`` whose x lies within the tolerance of another one's x: ascending, and
    in x order (ties ascending)."""
    order = among[np.argsort(xyz[among, 0], kind="stable")]
    close = np.flatnonzero(np.diff(xyz[order, 0]) <= tolerance_m)
    marked = np.zeros(xyz.shape[0], dtype=np.bool_)
    marked[order[close]] = True
    marked[order[close + 1]] = True
    return np.flatnonzero(marked), order[marked[order]]


def _merge_exact_copies(xyz: np.ndarray, x_ordered: np.ndarray, target: np.ndarray) -> None:
    """Point each of ``x_ordered`` (positions sorted by x, ties ascending) at the lowest position
    holding exactly the same coordinates: a run of two equal x compares y and z, longer runs sort."""
    xs = xyz[x_ordered, 0]
    starts = np.flatnonzero(np.concatenate([[True], xs[1:] != xs[:-1]]))
    lengths = np.diff(np.append(starts, xs.size))
    pair = starts[lengths == 2]
    first, second = x_ordered[pair], x_ordered[pair + 1]
    same = (xyz[first, 1] == xyz[second, 1]) & (xyz[first, 2] == xyz[second, 2])
    target[second[same]] = first[same]
    longer = lengths > 2
    if longer.any():
        members = np.sort(x_ordered[np.repeat(longer, lengths)])
        target[members] = members[_first_of_exact_copies(xyz[members])]


def _first_of_exact_copies(xyz: np.ndarray) -> np.ndarray:
    """For every point the lowest row holding exactly the same coordinates."""
    order = np.lexsort((xyz[:, 2], xyz[:, 1], xyz[:, 0]))
    ordered = xyz[order]
    starts = np.concatenate([[0], np.flatnonzero((ordered[1:] != ordered[:-1]).any(axis=1)) + 1])
    first = np.minimum.reduceat(order, starts)
    target = np.empty(xyz.shape[0], dtype=np.int64)
    target[order] = np.repeat(first, np.diff(np.append(starts, xyz.shape[0])))
    return target


def _resolve_scale(cfg: DetectorConfig, spacing_m: float, epsilon_m: float) -> ResolvedScale:
    radius = cfg.min_hole_radius_m if cfg.min_hole_radius_m is not None else cfg.min_hole_spacing_factor * spacing_m
    width = cfg.min_hole_width_m if cfg.min_hole_width_m is not None else cfg.min_hole_width_spacing_factor * spacing_m
    return ResolvedScale(
        spacing_m=spacing_m,
        epsilon_m=epsilon_m,
        epsilon_derived=cfg.epsilon_m is None,
        min_hole_radius_m=float(radius),
        min_hole_radius_derived=cfg.min_hole_radius_m is None,
        min_hole_width_m=float(width),
        min_hole_width_derived=cfg.min_hole_width_m is None,
    )


def _empty_side_cosine(xyz: np.ndarray, geometry: LocalGeometry, loop: np.ndarray) -> float:
    """Mean cosine between the loop points' empty side (away from the half-disc mean) and their
    direction to the loop's centroid: near 1 around a hole, near -1 along an outer border."""
    pts = xyz[loop]
    inward = pts.mean(axis=0) - pts
    normal = geometry.normals[loop]
    inward -= (inward * normal).sum(axis=1, keepdims=True) * normal
    empty = -geometry.halfdisc_offset_m[loop]
    norm = np.linalg.norm(inward, axis=1) * np.linalg.norm(empty, axis=1)
    ok = norm > 0.0
    if not ok.any():
        return 1.0
    return float(((inward * empty).sum(axis=1)[ok] / norm[ok]).mean())


def _hole(hole_id: int, indices: np.ndarray, boundary_m: np.ndarray) -> Hole:
    closed = np.vstack([boundary_m, boundary_m[:1]])
    length = float(np.linalg.norm(np.diff(closed, axis=0), axis=1).sum())
    return Hole(
        id=hole_id,
        indices=indices.astype(np.int64),
        boundary_m=boundary_m.copy(),
        length_m=length,
        centroid_m=boundary_m.mean(axis=0),
    )


def _expand(probs: BoundaryProbabilities, rep_of: np.ndarray, finite: np.ndarray, n_input: int) -> BoundaryProbabilities:
    """Per-distinct-point probabilities spread over the input points (duplicates share, non-finite NaN)."""

    def spread(values: np.ndarray) -> np.ndarray:
        out = np.full(n_input, np.nan)
        out[finite] = values[rep_of]
        return out

    return BoundaryProbabilities(
        angle=spread(probs.angle),
        halfdisc=spread(probs.halfdisc),
        shape=spread(probs.shape),
        combined=spread(probs.combined),
    )


def _empty(n_input: int, cfg: DetectorConfig, timings: dict[str, float], warnings: list[str]) -> HoleSet:
    nan = np.full(n_input, np.nan)
    return HoleSet(
        holes=(),
        probabilities=BoundaryProbabilities(angle=nan, halfdisc=nan.copy(), shape=nan.copy(), combined=nan.copy()),
        candidate_indices=np.empty(0, dtype=np.int64),
        boundary_indices=np.empty(0, dtype=np.int64),
        timings_s=timings,
        params=dataclasses.asdict(cfg),
        warnings=tuple(warnings),
    )
