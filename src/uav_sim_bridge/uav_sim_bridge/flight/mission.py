"""A flight plan as an autopilot mission: NAV_WAYPOINT items in local NED and in global coordinates."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from uav_sim_bridge.flight.trajectory import FlightPlan, Trajectory
from uav_sim_bridge.sitl.frames import GeodeticReference, MapFrame, yaw_enu_to_ned

__all__ = ["GlobalWaypoint", "MissionWaypoint", "mission_from_trajectory", "mission_waypoints", "to_global"]


@dataclass(frozen=True)
class MissionWaypoint:
    """One NAV_WAYPOINT: local NED position (m), NED yaw (rad, NaN = keep heading), hold (s), radius (m)."""

    north_m: float
    east_m: float
    down_m: float
    yaw_ned_rad: float
    hold_s: float
    acceptance_m: float
    is_viewpoint: bool


@dataclass(frozen=True)
class GlobalWaypoint:
    """A NAV_WAYPOINT in MAV_FRAME_GLOBAL_RELATIVE_ALT: degrees and metres above home."""

    lat_deg: float
    lon_deg: float
    rel_alt_m: float
    yaw_deg: float
    hold_s: float
    acceptance_m: float
    is_viewpoint: bool


def mission_waypoints(
    plan: FlightPlan, frame: MapFrame, *, dwell_s: float = 0.0, acceptance_m: float = 0.3
) -> list[MissionWaypoint]:
    """Every corner of every collision-free leg, in order; viewpoints carry their yaw and the dwell.

    Straight segments between the corners are free in the grid, so a mission flown corner to
    corner stays clear of the building without the trajectory's timing.
    """
    corners: list[tuple[np.ndarray, float, bool]] = [(plan.anchors_m[0], float(plan.anchor_yaws_rad[0]), False)]
    for k, leg in enumerate(plan.legs):
        for p in leg.points_m[1:-1]:
            corners.append((p, math.nan, False))
        corners.append((leg.points_m[-1], float(plan.anchor_yaws_rad[k + 1]), k + 1 <= plan.viewpoint_count))
    items: list[MissionWaypoint] = []
    for p, yaw, is_vp in corners:
        ned = frame.map_to_ned(p)
        items.append(
            MissionWaypoint(
                north_m=float(ned[0]),
                east_m=float(ned[1]),
                down_m=float(ned[2]),
                yaw_ned_rad=math.nan if math.isnan(yaw) else yaw_enu_to_ned(float(yaw)),
                hold_s=dwell_s if is_vp else 0.0,
                acceptance_m=acceptance_m,
                is_viewpoint=bool(is_vp),
            )
        )
    return items


def to_global(items: list[MissionWaypoint], home: GeodeticReference) -> list[GlobalWaypoint]:
    """Convert local NED items to latitude/longitude around the home point (origin of local NED)."""
    out = []
    for it in items:
        lat, lon, _ = home.ned_to_geodetic(it.north_m, it.east_m, it.down_m)
        out.append(
            GlobalWaypoint(
                lat_deg=lat,
                lon_deg=lon,
                rel_alt_m=-it.down_m,
                yaw_deg=math.nan if math.isnan(it.yaw_ned_rad) else float(np.degrees(it.yaw_ned_rad)),
                hold_s=it.hold_s,
                acceptance_m=it.acceptance_m,
                is_viewpoint=it.is_viewpoint,
            )
        )
    return out


def mission_from_trajectory(
    trajectory: Trajectory, frame: MapFrame, *, spacing_m: float = 1.0, dwell_s: float = 0.0, acceptance_m: float = 0.3
) -> list[MissionWaypoint]:
    """Waypoints along a received trajectory: every stop (a viewpoint, with its yaw) and a point every ``spacing_m``.

    Consecutive samples of a collision-checked trajectory are close, so the chords between
    waypoints ``spacing_m`` apart stay within the trajectory's clearance on gentle curves.
    """
    pos, yaws = trajectory.positions_m, trajectory.yaws_rad
    stops = np.zeros(len(pos), dtype=bool)
    for t in trajectory.viewpoint_times_s:
        stops[int(np.argmin(np.abs(trajectory.times_s - t)))] = True
    keep = [0]
    travelled = 0.0
    for k in range(1, len(pos)):
        travelled += float(np.linalg.norm(pos[k] - pos[k - 1]))
        if stops[k] or travelled >= spacing_m or k == len(pos) - 1:
            if np.linalg.norm(pos[k] - pos[keep[-1]]) > 1e-3 or stops[k]:
                keep.append(k)
                travelled = 0.0
    items = []
    for k in keep:
        ned = frame.map_to_ned(pos[k])
        is_vp = bool(stops[k])
        items.append(
            MissionWaypoint(
                north_m=float(ned[0]),
                east_m=float(ned[1]),
                down_m=float(ned[2]),
                yaw_ned_rad=yaw_enu_to_ned(float(yaws[k])),
                hold_s=dwell_s if is_vp else 0.0,
                acceptance_m=acceptance_m,
                is_viewpoint=is_vp,
            )
        )
    return items
