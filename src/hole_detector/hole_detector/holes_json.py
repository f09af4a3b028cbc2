"""holes.json, the detector's file for the planner: write and read (docs/ARCHITECTURE.md).

``{"holes": [{"id", "boundary": [[x, y, z], ...], "indices": [...], "length_m", "centroid"}],
"params": {...}, "timings_s": {...}}``; coordinates in the cloud's frame (map), metres.
"""

from __future__ import annotations

import json
import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from hole_detector.errors import DetectorError
from hole_detector.pipeline import Hole, HoleSet

__all__ = ["HolesFile", "holes_to_dict", "read_holes_json", "write_holes_json"]


@dataclass(frozen=True)
class HolesFile:
    """The contents of a holes.json file."""

    holes: tuple[Hole, ...]
    params: dict[str, Any]
    timings_s: dict[str, float]


def _plain(value: Any) -> Any:
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, np.ndarray):
        return _plain(value.tolist())
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def holes_to_dict(holes: HoleSet | HolesFile) -> dict[str, Any]:
    """The JSON document of a detection result."""
    return {
        "holes": [
            {
                "id": int(h.id),
                "boundary": h.boundary_m.tolist(),
                "indices": [int(i) for i in h.indices],
                "length_m": float(h.length_m),
                "centroid": [float(c) for c in h.centroid_m],
            }
            for h in holes.holes
        ],
        "params": _plain(holes.params),
        "timings_s": {str(k): float(v) for k, v in holes.timings_s.items()},
    }


def write_holes_json(path: str | Path, holes: HoleSet | HolesFile) -> None:
    """Write ``holes`` to ``path`` as holes.json."""
    file = Path(path)
    try:
        file.write_text(json.dumps(holes_to_dict(holes), indent=1) + "\n", encoding="utf-8")
    except OSError as exc:
        raise DetectorError(f"{file}: cannot write holes: {exc.strerror or exc}") from exc


def read_holes_json(path: str | Path) -> HolesFile:
    """Read and validate a holes.json file; errors name the file and the offending hole."""
    file = Path(path)
    try:
        document = json.loads(file.read_text(encoding="utf-8"))
    except OSError as exc:
        raise DetectorError(f"{file}: cannot read holes: {exc.strerror or exc}") from exc
    except json.JSONDecodeError as exc:
        raise DetectorError(f"{file}: not valid JSON: {exc}") from exc
    if not isinstance(document, dict) or not isinstance(document.get("holes"), list):
        raise DetectorError(f"{file}: expected an object with a 'holes' list")
    holes = []
    for n, entry in enumerate(document["holes"]):
        try:
            boundary = np.asarray(entry["boundary"], dtype=np.float64).reshape(-1, 3)
            indices = np.asarray(entry["indices"], dtype=np.int64).reshape(-1)
            centroid = np.asarray(entry["centroid"], dtype=np.float64).reshape(3)
            hole = Hole(
                id=int(entry["id"]),
                indices=indices,
                boundary_m=boundary,
                length_m=float(entry["length_m"]),
                centroid_m=centroid,
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise DetectorError(f"{file}: hole #{n} is malformed: {type(exc).__name__}: {exc}") from exc
        if indices.size and indices.size != boundary.shape[0]:
            raise DetectorError(
                f"{file}: hole #{n} has {boundary.shape[0]} boundary points but {indices.size} indices"
            )
        holes.append(hole)
    params = document.get("params", {})
    timings = document.get("timings_s", {})
    if not isinstance(params, dict) or not isinstance(timings, dict):
        raise DetectorError(f"{file}: 'params' and 'timings_s' must be objects")
    return HolesFile(holes=tuple(holes), params=params, timings_s={str(k): float(v) for k, v in timings.items()})
