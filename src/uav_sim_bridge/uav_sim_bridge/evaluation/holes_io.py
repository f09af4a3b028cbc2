"""Detected holes in and out of the evaluation: ``holes.json``, boundary clouds, the detector."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from holefill import holes_json
from uav_sim_bridge.evaluation.errors import EvaluationError
from uav_sim_bridge.evaluation.evaluator import DetectedLoop

__all__ = ["detect_loops", "holes_summary", "loops_from_boundary_arrays", "read_holes_json"]


def read_holes_json(path: str | Path) -> list[DetectedLoop]:
    """The ``(id, boundary)`` loops of a ``holes.json`` file, read by :mod:`holefill.holes_json`."""
    return [(h.id, h.boundary_m) for h in holes_json.read_holes_json(path).holes]


def loops_from_boundary_arrays(
    points_m: npt.NDArray[np.float64], hole_id: npt.ArrayLike, order: npt.ArrayLike
) -> list[DetectedLoop]:
    """Loops from a ``holes/boundaries`` cloud: points grouped by ``hole_id``, sorted by ``order``."""
    ids = np.asarray(hole_id).astype(np.int64)
    rank = np.asarray(order).astype(np.int64)
    loops: list[DetectedLoop] = []
    for hid in np.unique(ids):
        sel = np.flatnonzero(ids == hid)
        sel = sel[np.argsort(rank[sel], kind="stable")]
        if len(sel) >= 3:
            loops.append((int(hid), np.asarray(points_m, dtype=np.float64)[sel]))
    return loops


def _loops_of(result: Any) -> list[DetectedLoop]:
    """Loops of a detector ``HoleSet``: each hole's id and ordered ``boundary_m``."""
    holes = getattr(result, "holes", None)
    if holes is None:
        raise EvaluationError(f"detector returned {type(result).__name__} without 'holes'")
    out: list[DetectedLoop] = []
    for hole in holes:
        boundary = np.asarray(hole.boundary_m, dtype=np.float64).reshape(-1, 3)
        if len(boundary) >= 3:
            out.append((int(hole.id), boundary))
    return out


def detect_loops(points_m: npt.NDArray[np.float64], overrides: Sequence[str] = ()) -> list[DetectedLoop]:
    """Run the hole detector (``hole_detector.detect_holes``) and return its loops."""
    try:
        from hole_detector.config import DetectorConfig
        from hole_detector.pipeline import detect_holes
    except ImportError as exc:
        raise EvaluationError(f"the hole detector is not available ({exc})") from None
    from holefill.params import load_config

    config = load_config(DetectorConfig, overrides=tuple(overrides))
    return _loops_of(detect_holes(points_m, config))


def holes_summary(loops: Sequence[DetectedLoop]) -> list[dict[str, Any]]:
    """``holes.json``-style entries for loops (id, boundary, length, centroid)."""
    rows = []
    for hid, loop in loops:
        rows.append(
            {
                "id": int(hid),
                "boundary": loop.tolist(),
                "length_m": holes_json.loop_length_m(loop),
                "centroid": loop.mean(axis=0).tolist(),
            }
        )
    return rows
