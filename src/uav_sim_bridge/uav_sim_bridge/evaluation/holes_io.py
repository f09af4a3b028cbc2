"""Detected holes in and out of the evaluation: ``holes.json``, boundary clouds, the detector."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_sim_bridge.evaluation.errors import EvaluationError
from uav_sim_bridge.evaluation.evaluator import DetectedLoop

__all__ = ["detect_loops", "holes_summary", "loops_from_boundary_arrays", "read_holes_json"]


def read_holes_json(path: str | Path) -> list[DetectedLoop]:
    """The ``(id, boundary)`` loops of a ``holes.json`` file (ARCHITECTURE.md format)."""
    file = Path(path)
    try:
        doc = json.loads(file.read_text())
    except FileNotFoundError:
        raise EvaluationError(f"{file}: holes file does not exist") from None
    except (OSError, ValueError) as exc:
        raise EvaluationError(f"{file}: not a readable holes.json ({exc})") from None
    holes = doc.get("holes") if isinstance(doc, Mapping) else None
    if not isinstance(holes, list):
        raise EvaluationError(f"{file}: has no 'holes' list")
    loops: list[DetectedLoop] = []
    for k, hole in enumerate(holes):
        try:
            boundary = np.asarray(hole["boundary"], dtype=np.float64).reshape(-1, 3)
        except (KeyError, TypeError, ValueError) as exc:
            raise EvaluationError(f"{file}: hole {k} has no usable 'boundary' ({exc})") from None
        if len(boundary) >= 3:
            loops.append((int(hole.get("id", k)), boundary))
    return loops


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
        closed = np.vstack([loop, loop[:1]])
        rows.append(
            {
                "id": int(hid),
                "boundary": loop.tolist(),
                "length_m": float(np.linalg.norm(np.diff(closed, axis=0), axis=1).sum()),
                "centroid": loop.mean(axis=0).tolist(),
            }
        )
    return rows
