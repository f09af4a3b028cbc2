"""``tour.json``: the chosen viewpoints in flight order (``waypoints``), ``cost`` and ``start``."""

from __future__ import annotations

import json
import os
from pathlib import Path
from typing import Any

from gtsp_solver.errors import GtspError
from gtsp_solver.viewpoints import ViewpointTour, Waypoint

__all__ = ["read_tour_json", "tour_to_dict", "write_tour_json"]


def tour_to_dict(tour: ViewpointTour) -> dict[str, Any]:
    """The ``tour.json`` document of ``tour``."""
    doc: dict[str, Any] = {
        "waypoints": [{"cluster_id": w.cluster_id, "position": list(w.position_m),
                       "yaw": w.yaw_rad, "target": list(w.target_m)} for w in tour.waypoints],
        "cost": tour.cost,
        "start": list(tour.start_m) if tour.start_m is not None else None,
        "closed": tour.closed,
        "skipped_clusters": list(tour.skipped_clusters),
    }
    if tour.result is not None:
        doc["solver"] = {"seconds": tour.result.seconds,
                         "time_to_best_s": tour.result.time_to_best_s,
                         "generations": tour.result.generations}
    return doc


def write_tour_json(path: str | os.PathLike[str], tour: ViewpointTour) -> None:
    """Write ``tour`` as ``tour.json``."""
    Path(path).write_text(json.dumps(tour_to_dict(tour), indent=2) + "\n", encoding="utf-8")


def read_tour_json(path: str | os.PathLike[str]) -> ViewpointTour:
    """Read a ``tour.json`` file back (without the solver statistics)."""
    file = Path(path)
    try:
        doc = json.loads(file.read_text(encoding="utf-8"))
        waypoints = tuple(
            Waypoint(cluster_id=int(w["cluster_id"]),
                     position_m=tuple(float(c) for c in w["position"]),  # type: ignore[arg-type]
                     yaw_rad=float(w["yaw"]),
                     target_m=tuple(float(c) for c in w["target"]))  # type: ignore[arg-type]
            for w in doc["waypoints"])
        start = doc.get("start")
        return ViewpointTour(
            waypoints=waypoints, cost=float(doc["cost"]),
            start_m=tuple(float(c) for c in start) if start is not None else None,  # type: ignore[arg-type]
            closed=bool(doc.get("closed", True)),
            skipped_clusters=tuple(int(c) for c in doc.get("skipped_clusters", ())))
    except OSError as exc:
        raise GtspError(f"{file}: cannot read: {exc.strerror}") from exc
    except (json.JSONDecodeError, KeyError, TypeError, ValueError) as exc:
        raise GtspError(f"{file}: not a tour.json document: {exc}") from exc
