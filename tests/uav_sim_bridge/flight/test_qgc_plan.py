"""QGroundControl .plan export round trip and mission corners."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from uav_sim_bridge.flight.errors import FlightError
from uav_sim_bridge.flight.mission import mission_waypoints, to_global
from uav_sim_bridge.flight.path_planner import PathPlanner
from uav_sim_bridge.flight.qgc_plan import plan_document, read_plan, write_plan
from uav_sim_bridge.flight.trajectory import plan_flight
from uav_sim_bridge.sitl.frames import GeodeticReference, MapFrame

HOME = GeodeticReference(47.397742, 8.545594, 488.0)


def test_plan_round_trips_with_takeoff_waypoints_and_land(room_planner: PathPlanner, tmp_path: Path) -> None:
    spawn = (1.0, 1.0, 0.0)
    plan = plan_flight(room_planner, spawn, [[8.0, 1.5, 1.2], [2.0, 4.5, 1.0]], [0.0, 1.0])
    items = mission_waypoints(plan, MapFrame(spawn), dwell_s=2.0)
    assert sum(it.is_viewpoint for it in items) == 2
    assert len(items) >= 2 + 2  # take-off point, the door corners, the viewpoints, back
    doc = plan_document(to_global(items, HOME), (HOME.lat_deg, HOME.lon_deg, HOME.alt_m), cruise_speed_mps=1.0)
    out = read_plan(write_plan(tmp_path / "tour.plan", doc))
    mission = out["mission"]
    assert [i["command"] for i in mission["items"]][:1] == [22] and mission["items"][-1]["command"] == 21
    assert mission["firmwareType"] == 12
    vp = [i for i in mission["items"] if i["command"] == 16 and i["params"][0] == 2.0]
    assert len(vp) == 2
    # The first viewpoint, [8, 1.5, 1.2] in map, is 7 m east and 0.5 m north of the spawn.
    lat, lon = vp[0]["params"][4], vp[0]["params"][5]
    north, east, _ = HOME.geodetic_to_ned(lat, lon, HOME.alt_m)
    assert north == pytest.approx(0.5, abs=0.01) and east == pytest.approx(7.0, abs=0.01)
    assert vp[0]["params"][6] == pytest.approx(1.2)
    assert math.isclose(vp[0]["params"][3], 90.0, abs_tol=0.01)  # ENU yaw 0 (east) is NED 90 deg


def test_reading_a_non_plan_is_refused(tmp_path: Path) -> None:
    p = tmp_path / "x.plan"
    p.write_text('{"fileType": "Mission"}')
    with pytest.raises(FlightError, match="not a QGroundControl plan"):
        read_plan(p)


def test_empty_plan_is_refused() -> None:
    with pytest.raises(FlightError):
        plan_document([], (0.0, 0.0, 0.0), cruise_speed_mps=np.float64(1.0))
