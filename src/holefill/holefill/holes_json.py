"""holes.json: the detector's boundary loops as every later stage reads them (docs/ARCHITECTURE.md).

``{"holes": [{"id", "boundary": [[x, y, z], ...], "indices": [...], "length_m", "centroid"}],
"params": {...}, "timings_s": {...}}``; coordinates in the cloud's frame (map), metres. The
detector writes every key; a hand-made file needs only ``id`` and ``boundary`` per hole, and the
reader derives the rest, so the planner, the evaluator and the scorer all read one format one way.
"""

from __future__ import annotations

import json
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import numpy as np
import numpy.typing as npt

from holefill.errors import HolesFormatError
from holefill.jsonable import to_jsonable

__all__ = [
    "HoleLike",
    "HoleRecord",
    "HolesDocument",
    "holes_to_dict",
    "loop_length_m",
    "read_holes_json",
    "write_holes_json",
]

FloatArray = npt.NDArray[np.float64]


class HoleLike(Protocol):
    """What the writer needs of a hole: the detector's ``Hole`` and :class:`HoleRecord` both fit."""

    @property
    def id(self) -> int: ...
    @property
    def indices(self) -> npt.NDArray[np.int64]: ...
    @property
    def boundary_m(self) -> FloatArray: ...
    @property
    def length_m(self) -> float: ...
    @property
    def centroid_m(self) -> FloatArray: ...


@dataclass(frozen=True)
class HoleRecord:
    """One hole of a holes.json: its boundary loop in order (first point not repeated)."""

    id: int
    #: (k, 3) loop points, metres.
    boundary_m: FloatArray
    #: Indices of the loop points in the detector's input cloud; empty when the file has none.
    indices: npt.NDArray[np.int64]
    #: Perimeter of the closed loop.
    length_m: float
    #: Mean of the loop points.
    centroid_m: FloatArray


@dataclass(frozen=True)
class HolesDocument:
    """The contents of a holes.json file."""

    holes: tuple[HoleRecord, ...]
    params: dict[str, Any] = field(default_factory=dict)
    timings_s: dict[str, float] = field(default_factory=dict)


def holes_to_dict(
    holes: Iterable[HoleLike], params: Mapping[str, Any] | None = None, timings_s: Mapping[str, float] | None = None
) -> dict[str, Any]:
    """The JSON document of ``holes`` with the parameters and stage timings that produced them."""
    return {
        "holes": [
            {
                "id": int(h.id),
                "boundary": np.asarray(h.boundary_m, dtype=np.float64).tolist(),
                "indices": [int(i) for i in h.indices],
                "length_m": float(h.length_m),
                "centroid": [float(c) for c in h.centroid_m],
            }
            for h in holes
        ],
        "params": to_jsonable(dict(params or {})),
        "timings_s": {str(k): float(v) for k, v in (timings_s or {}).items()},
    }


def write_holes_json(
    path: str | Path,
    holes: Iterable[HoleLike],
    params: Mapping[str, Any] | None = None,
    timings_s: Mapping[str, float] | None = None,
) -> None:
    """Write ``holes`` to ``path`` as holes.json."""
    file = Path(path)
    try:
        file.write_text(json.dumps(holes_to_dict(holes, params, timings_s), indent=1) + "\n", encoding="utf-8")
    except OSError as exc:
        raise HolesFormatError(f"{file}: cannot write holes: {exc.strerror or exc}") from exc


def loop_length_m(boundary_m: FloatArray) -> float:
    """Perimeter of the closed loop through ``boundary_m`` in order."""
    return float(np.linalg.norm(np.roll(boundary_m, -1, axis=0) - boundary_m, axis=1).sum())


def _hole(entry: Any, where: str) -> HoleRecord:
    if not isinstance(entry, Mapping) or "id" not in entry or "boundary" not in entry:
        raise HolesFormatError(f"{where}: each hole needs 'id' and 'boundary'")
    hole_id = entry["id"]
    if isinstance(hole_id, bool) or not isinstance(hole_id, int):
        raise HolesFormatError(f"{where}: id must be an integer, got {hole_id!r}")
    try:
        boundary = np.asarray(entry["boundary"], dtype=np.float64)
        indices = np.asarray(entry.get("indices", []), dtype=np.int64).reshape(-1)
    except (TypeError, ValueError) as exc:
        raise HolesFormatError(f"{where}: not a list of [x, y, z] numbers ({exc})") from None
    if boundary.ndim != 2 or boundary.shape[1] != 3 or len(boundary) < 3:
        raise HolesFormatError(f"{where}: boundary must be N x 3 coordinates with N >= 3, got shape {boundary.shape}")
    if not np.all(np.isfinite(boundary)):
        raise HolesFormatError(f"{where}: boundary coordinates must be finite")
    if indices.size and (indices.size != len(boundary) or indices.min() < 0):
        raise HolesFormatError(f"{where}: {indices.size} indices for {len(boundary)} boundary points")
    try:
        length = float(entry["length_m"]) if "length_m" in entry else loop_length_m(boundary)
        centroid = (
            np.asarray(entry["centroid"], dtype=np.float64).reshape(3) if "centroid" in entry else boundary.mean(axis=0)
        )
    except (TypeError, ValueError) as exc:
        raise HolesFormatError(f"{where}: length_m or centroid is malformed ({exc})") from None
    return HoleRecord(id=hole_id, boundary_m=boundary, indices=indices, length_m=length, centroid_m=centroid)


def read_holes_json(path: str | Path) -> HolesDocument:
    """Read and validate a holes.json file; errors name the file and the offending hole."""
    file = Path(path)
    try:
        document = json.loads(file.read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise HolesFormatError(f"{file}: holes file does not exist") from None
    except OSError as exc:
        raise HolesFormatError(f"{file}: cannot read holes: {exc.strerror or exc}") from exc
    except (UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise HolesFormatError(f"{file}: not valid JSON: {exc}") from exc
    if not isinstance(document, dict) or not isinstance(document.get("holes"), list):
        raise HolesFormatError(f"{file}: expected an object with a 'holes' list")
    holes = tuple(_hole(entry, f"{file}: holes[{n}]") for n, entry in enumerate(document["holes"]))
    ids = [h.id for h in holes]
    if len(set(ids)) != len(ids):
        duplicate = next(i for i in ids if ids.count(i) > 1)
        raise HolesFormatError(f"{file}: duplicate hole id {duplicate}")
    params = document.get("params", {})
    timings = document.get("timings_s", {})
    if not isinstance(params, dict) or not isinstance(timings, dict):
        raise HolesFormatError(f"{file}: 'params' and 'timings_s' must be objects")
    try:
        timings_s = {str(k): float(v) for k, v in timings.items()}
    except (TypeError, ValueError) as exc:
        raise HolesFormatError(f"{file}: timings_s values must be numbers ({exc})") from None
    return HolesDocument(holes=holes, params=params, timings_s=timings_s)
