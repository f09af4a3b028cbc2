"""Load the unseen surface samples of the truth holes written by ``holefill scene``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uav_sim_bridge.evaluation.coverage import TruthSamples
from uav_sim_bridge.evaluation.errors import EvaluationError

__all__ = ["load_truth"]


def _first(data: np.lib.npyio.NpzFile, names: tuple[str, ...], file: Path) -> np.ndarray:
    for name in names:
        if name in data.files:
            return np.asarray(data[name])
    raise EvaluationError(f"{file}: truth file has none of the arrays {list(names)} (has {data.files})")


def load_truth(path: str | Path) -> TruthSamples:
    """Truth samples from ``truth.npz`` (or a scene folder holding one).

    Needs per-sample positions, seen flags and hole labels (-1 = none), per-hole areas and
    reachability; the sample area is the hole area shared equally over its samples.
    """
    file = Path(path)
    if file.is_dir():
        file = file / "truth.npz"
    if not file.is_file():
        raise EvaluationError(f"{file}: truth file does not exist")
    try:
        data = np.load(file, allow_pickle=False)
    except (OSError, ValueError) as exc:
        raise EvaluationError(f"{file}: not a readable truth.npz ({exc})") from None
    with data:
        points = _first(data, ("samples", "sample_points", "points"), file).astype(np.float64).reshape(-1, 3)
        label = _first(data, ("sample_hole", "hole_of_sample", "hole_id", "labels"), file).astype(np.int64)
        if len(label) != len(points):
            raise EvaluationError(f"{file}: {len(points)} samples but {len(label)} hole labels")
        ids = _first(data, ("hole_ids", "hole_id_list", "ids"), file).astype(np.int64)
        areas = _first(data, ("hole_area_m2", "hole_areas_m2", "area_m2"), file).astype(np.float64)
        reachable = _first(data, ("hole_reachable", "reachable"), file).astype(bool)
    if not (len(ids) == len(areas) == len(reachable)):
        raise EvaluationError(f"{file}: {len(ids)} hole ids, {len(areas)} areas, {len(reachable)} reachability flags")
    unseen = label >= 0
    points, label = points[unseen], label[unseen]
    counts = np.bincount(np.searchsorted(ids, label), minlength=len(ids)) if len(ids) else np.zeros(0)
    order = np.argsort(ids)
    ids, areas, reachable, counts = ids[order], areas[order], reachable[order], counts
    counts = np.bincount(np.searchsorted(ids, label), minlength=len(ids))
    per_sample = np.where(counts > 0, areas / np.maximum(counts, 1), 0.0)
    sample_area = per_sample[np.searchsorted(ids, label)] if len(label) else np.zeros(0)
    return TruthSamples(
        points_m=points,
        hole_id=label,
        area_m2=sample_area,
        reachable_holes=frozenset(int(i) for i in ids[reachable]),
        hole_area_m2={int(i): float(a) for i, a in zip(ids, areas, strict=True)},
    )
