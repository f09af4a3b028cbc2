"""QGroundControl ``.plan`` export (JSON, version 1) of a flight plan's mission, for flying it from QGC."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

from uav_sim_bridge.flight.errors import FlightError
from uav_sim_bridge.flight.mission import GlobalWaypoint

__all__ = ["FIRMWARE_ARDUPILOT", "FIRMWARE_PX4", "plan_document", "read_plan", "write_plan"]

#: MAV_AUTOPILOT values QGC stores as ``firmwareType``.
FIRMWARE_PX4 = 12
FIRMWARE_ARDUPILOT = 3
_MAV_CMD_NAV_WAYPOINT = 16
_MAV_CMD_NAV_LAND = 21
_MAV_CMD_NAV_TAKEOFF = 22
_MAV_FRAME_GLOBAL_RELATIVE_ALT = 3
_MAV_TYPE_QUADROTOR = 2


def _item(seq: int, wp: GlobalWaypoint, command: int = _MAV_CMD_NAV_WAYPOINT) -> dict[str, Any]:
    yaw = None if math.isnan(wp.yaw_deg) else wp.yaw_deg
    params: list[float | None] = [wp.hold_s, wp.acceptance_m, 0, yaw, wp.lat_deg, wp.lon_deg, wp.rel_alt_m]
    if command != _MAV_CMD_NAV_WAYPOINT:
        params[:3] = [0, 0, 0]
    return {
        "AMSLAltAboveTerrain": None,
        "Altitude": wp.rel_alt_m,
        "AltitudeMode": 1,
        "autoContinue": True,
        "command": command,
        "doJumpId": seq + 1,
        "frame": _MAV_FRAME_GLOBAL_RELATIVE_ALT,
        "params": params,
        "type": "SimpleItem",
    }


def plan_document(
    waypoints: list[GlobalWaypoint],
    home_lat_lon_alt: tuple[float, float, float],
    *,
    cruise_speed_mps: float,
    firmware_type: int = FIRMWARE_PX4,
) -> dict[str, Any]:
    """The ``.plan`` JSON document: take-off, the waypoints, land; planned home, no fence or rally points."""
    if not waypoints:
        raise FlightError("a QGC plan needs at least one waypoint")
    items = [_item(0, waypoints[0], _MAV_CMD_NAV_TAKEOFF)]
    items += [_item(k + 1, wp) for k, wp in enumerate(waypoints[1:])]
    items.append(_item(len(items), waypoints[-1], _MAV_CMD_NAV_LAND))
    return {
        "fileType": "Plan",
        "version": 1,
        "groundStation": "QGroundControl",
        "geoFence": {"circles": [], "polygons": [], "version": 2},
        "mission": {
            "cruiseSpeed": cruise_speed_mps,
            "firmwareType": firmware_type,
            "globalPlanAltitudeMode": 1,
            "hoverSpeed": cruise_speed_mps,
            "items": items,
            "plannedHomePosition": list(home_lat_lon_alt),
            "vehicleType": _MAV_TYPE_QUADROTOR,
            "version": 2,
        },
        "rallyPoints": {"points": [], "version": 2},
    }


def write_plan(path: str | Path, document: dict[str, Any]) -> Path:
    """Write a ``.plan`` document (indented JSON, NaN-free)."""
    p = Path(path)
    p.write_text(json.dumps(document, indent=4, allow_nan=False) + "\n")
    return p


def read_plan(path: str | Path) -> dict[str, Any]:
    """Read a ``.plan`` file back and check it is a QGC mission plan."""
    p = Path(path)
    try:
        doc = json.loads(p.read_text())
    except (OSError, json.JSONDecodeError) as exc:
        raise FlightError(f"cannot read QGC plan {p}: {exc}") from exc
    if not isinstance(doc, dict) or doc.get("fileType") != "Plan" or "mission" not in doc:
        raise FlightError(f"{p} is not a QGroundControl plan")
    return doc
