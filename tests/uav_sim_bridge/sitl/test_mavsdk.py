"""MAVSDK (strict about PX4 behaviour) flies the SITL: health, arm, offboard, mission, land."""

from __future__ import annotations

import math
import time

import pytest

pytest.importorskip("mavsdk")

from mavsdk.component_type import ComponentType
from mavsdk.connection_result import ConnectionResult
from mavsdk.mavsdk import Configuration, Mavsdk
from mavsdk.plugins.action.action import Action
from mavsdk.plugins.mission.mission import Mission, MissionItem, MissionPlan
from mavsdk.plugins.offboard.offboard import Offboard, PositionNedYaw
from mavsdk.plugins.telemetry.telemetry import Telemetry
from uav_sim_bridge.sitl.frames import GeodeticReference


def _until(predicate, timeout_s):
    deadline = time.monotonic() + timeout_s
    while time.monotonic() < deadline:
        if predicate():
            return True
        time.sleep(0.05)
    return False


def test_mavsdk_offboard_flight_then_mission_then_land(sitl_factory):
    sim, client = sitl_factory(speed_factor=3.0)
    client.close()  # MAVSDK takes the port over
    mavsdk = Mavsdk(Configuration.create_with_component_type(ComponentType.GROUND_STATION))
    port = sim.config.links[0].remote_port
    assert mavsdk.add_any_connection(f"udpin://127.0.0.1:{port}") == ConnectionResult.SUCCESS
    system = mavsdk.first_autopilot(10.0)
    assert system is not None
    telemetry, action, offboard, mission = Telemetry(system), Action(system), Offboard(system), Mission(system)
    assert _until(lambda: telemetry.health_all_ok() and telemetry.health().is_armable, 10.0)
    action.arm()
    offboard.set_position_ned(PositionNedYaw(0.0, 0.0, -2.0, 0.0))
    offboard.start()
    offboard.set_position_ned(PositionNedYaw(2.0, 1.0, -2.5, 90.0))

    def at_setpoint():
        p = telemetry.position_velocity_ned().position
        return math.dist((p.north_m, p.east_m, p.down_m), (2.0, 1.0, -2.5)) < 0.2

    assert _until(at_setpoint, 15.0)
    assert abs(telemetry.attitude_euler().yaw_deg - 90.0) < 3.0
    offboard.stop()

    geo = GeodeticReference(sim.config.home_lat_deg, sim.config.home_lon_deg, sim.config.home_alt_m)
    items = []
    for north, east in ((4.0, 1.0), (4.0, -2.0), (0.0, 0.0)):
        lat, lon, _ = geo.ned_to_geodetic(north, east, 0.0)
        items.append(MissionItem(latitude_deg=lat, longitude_deg=lon, relative_altitude_m=2.5, speed_m_s=2.0,
                                 is_fly_through=False, acceptance_radius_m=0.3, yaw_deg=math.nan,
                                 loiter_time_s=math.nan, gimbal_pitch_deg=math.nan, gimbal_yaw_deg=math.nan,
                                 camera_photo_interval_s=1.0, camera_photo_distance_m=math.nan))
    mission.upload_mission(MissionPlan(items))
    mission.start_mission()
    assert _until(mission.is_mission_finished, 40.0), sim.commander.mode
    p = telemetry.position_velocity_ned().position
    home_down = sim.commander.home_ned[2]
    assert math.dist((p.north_m, p.east_m, p.down_m), (0.0, 0.0, home_down - 2.5)) < 0.5
    action.land()
    assert _until(lambda: not telemetry.armed(), 30.0)
    assert not sim.stats.crashed
