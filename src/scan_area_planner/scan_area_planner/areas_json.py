"""holes.json in (as the detector writes it) and areas.json out/in (docs/ARCHITECTURE.md).

areas.json: ``{"clusters": [{"id", "hole_id", "rectangle": [[x,y,z] x4], "viewpoints":
[{"position", "yaw", "target", "pitch"}]}], "infeasible": [{"hole_id", "reason"}],
"sensor", "params"}`` in map ENU metres, yaw in radians about +z. Extra keys (``pitch``,
``planes``, ``rejected``...) carry diagnostics; readers of the contract may ignore them.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from holefill.holes_json import read_holes_json
from holefill.params import config_to_dict

from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.errors import AreasFormatError
from scan_area_planner.pipeline import HoleInput, ScanPlan

__all__ = [
    "AreaCluster",
    "AreasFile",
    "plan_to_dict",
    "read_areas",
    "read_holes",
    "write_areas",
]


@dataclass(frozen=True)
class AreaCluster:
    """One cluster as read back from areas.json."""

    cluster_id: int
    hole_id: int
    rectangle_m: npt.NDArray[np.float64]
    positions_m: npt.NDArray[np.float64]
    yaw_rad: npt.NDArray[np.float64]
    pitch_rad: npt.NDArray[np.float64]
    targets_m: npt.NDArray[np.float64]


@dataclass(frozen=True)
class AreasFile:
    """Contents of an areas.json file."""

    clusters: tuple[AreaCluster, ...]
    infeasible: tuple[tuple[int, str], ...]
    sensor: dict[str, Any]
    params: dict[str, Any]


def _load_json(path: str | Path) -> Any:
    file = Path(path)
    try:
        return json.loads(file.read_text(encoding="utf-8"))
    except OSError as exc:
        raise AreasFormatError(f"{file}: cannot read: {exc.strerror or exc}") from exc
    except json.JSONDecodeError as exc:
        raise AreasFormatError(f"{file}: not valid JSON: {exc}") from exc


def _points(value: Any, where: str, *, count: int | None = None) -> npt.NDArray[np.float64]:
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise AreasFormatError(f"{where}: not a list of [x, y, z] numbers") from exc
    if arr.size == 0 and count is None:
        return np.empty((0, 3))
    if arr.ndim != 2 or arr.shape[1] != 3 or (count is not None and len(arr) != count):
        raise AreasFormatError(f"{where}: expected {count or 'N'} x 3 coordinates, got shape {arr.shape}")
    if not np.all(np.isfinite(arr)):
        raise AreasFormatError(f"{where}: coordinates must be finite")
    return arr


def read_holes(path: str | Path) -> list[HoleInput]:
    """The holes of a holes.json file, read by the shared reader (:mod:`holefill.holes_json`)."""
    return [HoleInput(hole_id=h.id, boundary_m=h.boundary_m) for h in read_holes_json(path).holes]


def _vec(v: npt.NDArray[np.float64]) -> list[float]:
    return [round(float(x), 6) for x in v]


def plan_to_dict(plan: ScanPlan, sensor: SensorModel, params: PlannerConfig) -> dict[str, Any]:
    """The areas.json document of a plan."""
    clusters = []
    for c in plan.clusters:
        target = _vec(c.target_m)
        clusters.append(
            {
                "id": c.cluster_id,
                "hole_id": c.hole_id,
                "rectangle": [_vec(p) for p in c.rectangle.corners_m],
                "viewpoints": [
                    {"position": _vec(p), "yaw": round(float(y), 6), "target": target, "pitch": round(float(t), 6)}
                    for p, y, t in zip(c.positions_m, c.yaw_rad, c.pitch_rad, strict=True)
                ],
            }
        )
    infeasible = []
    for f in plan.infeasible:
        entry: dict[str, Any] = {"hole_id": f.hole_id, "reason": f.reason}
        if f.rectangle is not None:
            entry["rectangle"] = [_vec(p) for p in f.rectangle.corners_m]
        infeasible.append(entry)
    planes = [
        {
            "hole_id": r.hole_id,
            "planar": r.planar,
            "best_inlier_ratio": round(r.best_inlier_ratio, 4),
            "n_outliers": r.n_outliers,
            "planes": [
                {"point": _vec(p.point_m), "normal": _vec(p.normal), "n_points": n}
                for p, n in zip(r.planes, r.points_per_plane, strict=True)
            ],
        }
        for r in plan.planes
    ]
    return {
        "clusters": clusters,
        "infeasible": infeasible,
        "sensor": config_to_dict(sensor),
        "params": config_to_dict(params),
        "planes": planes,
        "n_sampled": plan.n_sampled,
        "rejected": dict(plan.rejected),
        "voxel_m": plan.voxel_m,
        "timings_s": {k: round(v, 4) for k, v in plan.timings_s.items()},
    }


def write_areas(path: str | Path, plan: ScanPlan, sensor: SensorModel, params: PlannerConfig) -> None:
    """Write the plan as areas.json (directories created as needed)."""
    file = Path(path)
    try:
        file.parent.mkdir(parents=True, exist_ok=True)
        file.write_text(json.dumps(plan_to_dict(plan, sensor, params), indent=1) + "\n", encoding="utf-8")
    except OSError as exc:
        raise AreasFormatError(f"{file}: cannot write: {exc.strerror or exc}") from exc


def read_areas(path: str | Path) -> AreasFile:
    """Read an areas.json file back, validating the contract's keys."""
    doc = _load_json(path)
    if not isinstance(doc, dict) or not isinstance(doc.get("clusters"), list):
        raise AreasFormatError(f"{path}: expected an object with a 'clusters' list")
    clusters = []
    for k, entry in enumerate(doc["clusters"]):
        where = f"{path}: clusters[{k}]"
        try:
            vps = entry["viewpoints"]
            clusters.append(
                AreaCluster(
                    cluster_id=int(entry["id"]),
                    hole_id=int(entry["hole_id"]),
                    rectangle_m=_points(entry["rectangle"], f"{where}.rectangle", count=4),
                    positions_m=_points([v["position"] for v in vps], f"{where}.viewpoints"),
                    yaw_rad=np.asarray([float(v["yaw"]) for v in vps], dtype=np.float64),
                    pitch_rad=np.asarray([float(v.get("pitch", 0.0)) for v in vps], dtype=np.float64),
                    targets_m=_points([v["target"] for v in vps], f"{where}.viewpoints"),
                )
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise AreasFormatError(f"{where}: missing or invalid field {exc}") from exc
        if not all(math.isfinite(y) for y in clusters[-1].yaw_rad):
            raise AreasFormatError(f"{where}: yaw must be finite")
    infeasible = []
    for k, entry in enumerate(doc.get("infeasible", [])):
        try:
            infeasible.append((int(entry["hole_id"]), str(entry["reason"])))
        except (KeyError, TypeError, ValueError) as exc:
            raise AreasFormatError(f"{path}: infeasible[{k}]: missing or invalid field {exc}") from exc
    return AreasFile(
        clusters=tuple(clusters),
        infeasible=tuple(infeasible),
        sensor=dict(doc.get("sensor", {})),
        params=dict(doc.get("params", {})),
    )
