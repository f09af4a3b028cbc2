"""Score predicted hole boundary loops against the truth holes of a scene.

Definitions (``tolerance_m`` = t, distances in 3D, a loop is its closed polyline densified to
t/4 so that distance to the loop means distance to its segments):

* eligible truth hole: area >= ``min_area_m2``, inscribed width >= ``min_width_m`` (and
  reachable, with ``reachable_only``) with a non-empty boundary (the seen samples next to it);
* inscribed width of a hole: the diameter of the widest disc inside it, 2 D - s, with D the
  largest distance from one of its unseen samples to its boundary samples and s the truth
  sample spacing (median nearest-neighbour distance of the unseen samples): the hole's edge
  lies half a spacing beyond its outermost unseen samples, so a strip one sample wide is s wide;
* hole coverage by a loop: the fraction of the hole's boundary samples within t of the loop;
  a hole is *found* when its best loop covers at least ``majority`` of its boundary;
* hole recall = found eligible holes / eligible holes;
* a loop is *correct* when at least ``majority`` of its points lie within t of a truth hole
  (any of its unseen samples or boundary samples, whatever its area);
  loop precision = correct loops / loops; F1 = 2 P R / (P + R) (0 when both are 0);
* boundary-point precision = loop points within t of a truth boundary sample / loop points;
  boundary-point recall = eligible boundary samples within t of any loop / eligible boundary samples.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from uav_sim_bridge.scene.errors import SceneError
from uav_sim_bridge.scene.truth import Truth

__all__ = ["HoleMatch", "HoleScores", "inscribed_widths_m", "score_holes"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class HoleMatch:
    """Best loop of one eligible truth hole (``loop = -1`` when no loop comes near)."""

    hole_id: int
    area_m2: float
    width_m: float
    loop: int
    coverage: float
    found: bool


@dataclass(frozen=True)
class HoleScores:
    """Hole recall, loop precision, F1 and boundary-point precision/recall (see module doc)."""

    recall: float
    precision: float
    f1: float
    boundary_precision: float
    boundary_recall: float
    eligible_holes: int
    found_holes: int
    loops: int
    correct_loops: int
    tolerance_m: float
    min_area_m2: float
    min_width_m: float
    matches: tuple[HoleMatch, ...]

    def as_dict(self) -> dict[str, object]:
        """JSON-ready values."""
        return {
            "recall": self.recall, "precision": self.precision, "f1": self.f1,
            "boundary_precision": self.boundary_precision, "boundary_recall": self.boundary_recall,
            "eligible_holes": self.eligible_holes, "found_holes": self.found_holes,
            "loops": self.loops, "correct_loops": self.correct_loops,
            "tolerance_m": self.tolerance_m, "min_area_m2": self.min_area_m2, "min_width_m": self.min_width_m,
            "matches": [m.__dict__ for m in self.matches],
        }


def _densify(loop: FloatArray, step_m: float) -> FloatArray:
    if len(loop) < 2:
        return loop
    a = loop
    b = np.roll(loop, -1, axis=0)
    length = np.linalg.norm(b - a, axis=1)
    count = np.maximum(np.ceil(length / step_m).astype(np.int64), 1)
    owner = np.repeat(np.arange(len(a)), count)
    frac = (np.arange(count.sum()) - np.repeat(np.cumsum(count) - count, count)) / count[owner]
    return a[owner] + frac[:, None] * (b - a)[owner]


def inscribed_widths_m(truth: Truth) -> dict[int, float]:
    """Inscribed width of every truth hole with a boundary (see module doc), metres."""
    unseen = truth.samples_m
    if len(unseen) < 2:
        return {}
    spacing = float(np.median(cKDTree(unseen).query(unseen, k=2)[0][:, 1]))
    widths = {}
    for h in truth.holes:
        boundary = truth.hole_boundary(h.id)
        samples = truth.hole_samples(h.id)
        if len(boundary) and len(samples):
            deepest = float(cKDTree(boundary).query(samples, k=1)[0].max())
            widths[h.id] = max(2.0 * deepest - spacing, 0.0)
    return widths


def _ratio(num: float, den: float) -> float:
    return float(num / den) if den > 0 else 0.0


def score_holes(
    truth: Truth,
    loops_m: Sequence[npt.ArrayLike],
    *,
    tolerance_m: float = 0.1,
    min_area_m2: float = 0.01,
    min_width_m: float = 0.0,
    majority: float = 0.5,
    reachable_only: bool = False,
) -> HoleScores:
    """Score predicted loops (each K x 3, map frame) against ``truth``.

    ``min_width_m``: the smallest inscribed width a hole needs to be eligible, such as the
    ``min_hole_width_m`` a detector reports for its cloud (0: eligibility by area only).
    """
    if tolerance_m <= 0:
        raise SceneError(f"tolerance_m must be > 0, got {tolerance_m}")
    if not 0 < majority <= 1:
        raise SceneError(f"majority must be in (0, 1], got {majority}")
    if not min_width_m >= 0:
        raise SceneError(f"min_width_m must be >= 0, got {min_width_m}")
    loops = [np.asarray(lp, dtype=np.float64).reshape(-1, 3) for lp in loops_m]
    dense = [_densify(lp, tolerance_m / 4) for lp in loops]
    widths = inscribed_widths_m(truth)
    eligible = [h for h in truth.holes
                if h.area_m2 >= min_area_m2 and h.boundary_count > 0 and widths.get(h.id, 0.0) >= min_width_m
                and (h.reachable or not reachable_only)]
    eligible_ids = np.array([h.id for h in eligible], dtype=np.int64)

    matches = []
    loop_trees = [cKDTree(d) for d in dense if len(d)]
    loop_index = [k for k, d in enumerate(dense) if len(d)]
    for h in eligible:
        boundary = truth.hole_boundary(h.id)
        best, best_cov = -1, 0.0
        for k, tree in zip(loop_index, loop_trees, strict=True):
            d, _ = tree.query(boundary, k=1, distance_upper_bound=tolerance_m)
            cov = float(np.mean(np.isfinite(d)))
            if cov > best_cov:
                best, best_cov = k, cov
        matches.append(HoleMatch(h.id, h.area_m2, widths.get(h.id, 0.0), best, best_cov, best_cov >= majority and best >= 0))
    found = sum(m.found for m in matches)

    near_truth = np.vstack([truth.samples_m, truth.boundary_m])
    correct = 0
    loop_points_near_boundary = 0
    total_loop_points = 0
    if len(near_truth):
        truth_tree = cKDTree(near_truth)
        boundary_tree = cKDTree(truth.boundary_m) if len(truth.boundary_m) else None
        for lp in loops:
            if len(lp) == 0:
                continue
            d, _ = truth_tree.query(lp, k=1, distance_upper_bound=tolerance_m)
            correct += int(np.mean(np.isfinite(d)) >= majority)
            total_loop_points += len(lp)
            if boundary_tree is not None:
                db, _ = boundary_tree.query(lp, k=1, distance_upper_bound=tolerance_m)
                loop_points_near_boundary += int(np.sum(np.isfinite(db)))
    else:
        total_loop_points = sum(len(lp) for lp in loops)

    eligible_boundary = truth.boundary_m[np.isin(truth.boundary_hole, eligible_ids)]
    covered = 0
    if len(eligible_boundary) and any(len(d) for d in dense):
        d, _ = cKDTree(np.vstack([d for d in dense if len(d)])).query(
            eligible_boundary, k=1, distance_upper_bound=tolerance_m)
        covered = int(np.sum(np.isfinite(d)))

    recall = _ratio(found, len(eligible))
    precision = _ratio(correct, len(loops))
    f1 = 2 * precision * recall / (precision + recall) if precision + recall > 0 else 0.0
    return HoleScores(
        recall=recall, precision=precision, f1=f1,
        boundary_precision=_ratio(loop_points_near_boundary, total_loop_points),
        boundary_recall=_ratio(covered, len(eligible_boundary)),
        eligible_holes=len(eligible), found_holes=found, loops=len(loops), correct_loops=correct,
        tolerance_m=tolerance_m, min_area_m2=min_area_m2, min_width_m=min_width_m, matches=tuple(matches),
    )
