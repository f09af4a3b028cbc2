"""Reading ``tour.json`` (the GTSP stage's ordered viewpoints, map ENU) into typed waypoints."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from uav_sim_bridge.flight.errors import FlightError

__all__ = ["Tour", "TourWaypoint", "read_tour", "tour_from_dict"]


@dataclass(frozen=True)
class TourWaypoint:
    """One viewpoint to visit: position (map, m), heading (rad, ENU) and the hole point it looks at."""

    cluster_id: int
    position_m: tuple[float, float, float]
    yaw_rad: float
    target_m: tuple[float, float, float] | None = None


@dataclass(frozen=True)
class Tour:
    """The ordered viewpoints, the solver's cost and the start point (map, m) if it gave one."""

    waypoints: tuple[TourWaypoint, ...]
    cost_m: float
    start_m: tuple[float, float, float] | None

    @property
    def positions_m(self) -> npt.NDArray[np.float64]:
        """Viewpoint positions (N x 3, map)."""
        return np.array([w.position_m for w in self.waypoints], dtype=np.float64).reshape(-1, 3)

    @property
    def yaws_rad(self) -> npt.NDArray[np.float64]:
        """Viewpoint headings (N, rad ENU)."""
        return np.array([w.yaw_rad for w in self.waypoints], dtype=np.float64)


def _vec3(value: object, what: str) -> tuple[float, float, float]:
    if not isinstance(value, Sequence) or len(value) != 3:
        raise FlightError(f"{what} must be [x, y, z], got {value!r}")
    out = tuple(float(v) for v in value)
    if not all(np.isfinite(out)):
        raise FlightError(f"{what} must be finite, got {value!r}")
    return out[0], out[1], out[2]


def tour_from_dict(data: object) -> Tour:
    """Validate a parsed ``tour.json`` document."""
    if not isinstance(data, dict) or not isinstance(data.get("waypoints"), list):
        raise FlightError("tour.json needs a 'waypoints' list")
    wps = []
    for k, w in enumerate(data["waypoints"]):
        if not isinstance(w, dict) or "position" not in w:
            raise FlightError(f"waypoint {k} needs a 'position'")
        yaw = float(w.get("yaw", 0.0))
        target = w.get("target")
        wps.append(
            TourWaypoint(
                cluster_id=int(w.get("cluster_id", k)),
                position_m=_vec3(w["position"], f"waypoint {k} position"),
                yaw_rad=yaw,
                target_m=None if target is None else _vec3(target, f"waypoint {k} target"),
            )
        )
    start = data.get("start")
    start_m = None
    if isinstance(start, Sequence) and not isinstance(start, str) and len(start) == 3:
        start_m = _vec3(start, "start")
    cost = data.get("cost", float("nan"))
    return Tour(tuple(wps), float(cost) if isinstance(cost, int | float) else float("nan"), start_m)


def read_tour(path: str | Path) -> Tour:
    """Read and validate a ``tour.json`` file."""
    p = Path(path)
    try:
        data = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise FlightError(f"cannot read tour {p}: {exc}") from exc
    return tour_from_dict(data)
