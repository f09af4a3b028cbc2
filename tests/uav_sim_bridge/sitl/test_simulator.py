"""The SITL flown by pymavlink over real UDP: offboard, failsafe, missions, commands, crash."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink
from uav_sim_bridge.sitl.frames import GeodeticReference
from uav_sim_bridge.sitl.px4_modes import FlightMode, decode_custom_mode

ARM = mavlink.MAV_CMD_COMPONENT_ARM_DISARM
SET_MODE = mavlink.MAV_CMD_DO_SET_MODE


def _offboard_airborne(client, target=(0.0, 0.0, -2.0)):
    client.stream(0.5, target)
    assert client.command(SET_MODE, 1, 6, 0) == mavlink.MAV_RESULT_ACCEPTED
    assert client.command(ARM, 1) == mavlink.MAV_RESULT_ACCEPTED


def test_heartbeat_is_px4_quadrotor_booting_in_loiter(sitl_factory):
    _, client = sitl_factory()
    hb = client.wait("HEARTBEAT")
    assert hb.autopilot == mavlink.MAV_AUTOPILOT_PX4
    assert hb.type == mavlink.MAV_TYPE_QUADROTOR
    assert hb.base_mode & mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED
    assert not hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED
    assert decode_custom_mode(hb.custom_mode) is FlightMode.AUTO_LOITER
    assert hb.custom_mode == (4 << 16) | (3 << 24)


def test_offboard_reaches_setpoint_then_failsafe_on_stream_loss(sitl_factory):
    sim, client = sitl_factory(param_overrides=(("COM_FAIL_ACT_T", 1.0), ("COM_OBL_RC_ACT", 4)))
    _offboard_airborne(client)
    target = (3.0, -2.0, -2.5)
    client.stream(4.0, target)
    last = client.stream(1.0, target)
    error = math.dist((last.x, last.y, last.z), target)
    assert error < 0.2, f"{error:.3f} m from the setpoint"
    hb = client.wait("HEARTBEAT", predicate=lambda m: m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    assert decode_custom_mode(hb.custom_mode) is FlightMode.OFFBOARD
    # stop streaming: hold first, then the configured action (land)
    client.saw_text("no offboard signal")
    client.wait("HEARTBEAT", 5.0, lambda m: decode_custom_mode(m.custom_mode) is FlightMode.AUTO_LAND)
    landed = client.wait("EXTENDED_SYS_STATE", 15.0, lambda m: m.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND)
    assert landed is not None
    assert not sim.stats.crashed


def test_offboard_refused_without_setpoint_stream(sitl_factory):
    _, client = sitl_factory()
    assert client.command(SET_MODE, 1, 6, 0) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    client.stream(0.3, (0.0, 0.0, -1.0))
    client.stream(0.0, (0.0, 0.0, -1.0))
    client.wait("HEARTBEAT", 3.0)
    client.wait("HEARTBEAT", 3.0)  # > 1 s of sim time without setpoints at speed factor 4
    assert client.command(SET_MODE, 1, 6, 0) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED


def test_bad_and_out_of_range_commands_get_px4_results(sitl_factory):
    _, client = sitl_factory()
    assert client.command(ARM, 3) == mavlink.MAV_RESULT_UNSUPPORTED
    assert client.command(31999) == mavlink.MAV_RESULT_UNSUPPORTED
    assert client.command(SET_MODE, 1, 42, 0) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert client.command(SET_MODE, 1, 4, 4) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED  # no mission
    assert client.command(mavlink.MAV_CMD_MISSION_START, 0) == mavlink.MAV_RESULT_DENIED
    assert client.command(mavlink.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert client.command(mavlink.MAV_CMD_REQUEST_MESSAGE, 60000) == mavlink.MAV_RESULT_DENIED
    assert client.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, 60000, 1000) == mavlink.MAV_RESULT_FAILED
    assert client.command(mavlink.MAV_CMD_REQUEST_MESSAGE, mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION) == 0
    version = client.wait("AUTOPILOT_VERSION")
    assert version.capabilities & mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT


def test_auto_disarm_after_arming_without_takeoff(sitl_factory):
    _, client = sitl_factory(speed_factor=8.0)
    assert client.command(ARM, 1) == mavlink.MAV_RESULT_ACCEPTED
    client.wait("HEARTBEAT", 3.0, lambda m: m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    client.saw_text("auto preflight disarming", 4.0)
    client.wait("HEARTBEAT", 3.0, lambda m: not m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)


def test_arming_refused_in_the_air_and_disarm_refused_in_flight(sitl_factory):
    sim, client = sitl_factory()
    _offboard_airborne(client)
    client.stream(2.0, (0.0, 0.0, -2.0))
    assert client.command(ARM, 0) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    client.stream(0.1, (0.0, 0.0, -2.0))
    assert sim.commander.armed


def _upload(client, items):
    client.mav.mission_count_send(1, 1, len(items), mavlink.MAV_MISSION_TYPE_MISSION)
    for _ in items:
        request = client.wait("MISSION_REQUEST_INT", 5.0)
        client.mav.send(items[request.seq])
    return client.wait("MISSION_ACK", 5.0)


def test_three_waypoint_mission_reports_every_item_reached(sitl_factory):
    sim, client = sitl_factory(speed_factor=6.0)
    geo = GeodeticReference(sim.config.home_lat_deg, sim.config.home_lon_deg, sim.config.home_alt_m)
    legs = [(0.0, 0.0, 2.0), (4.0, 0.0, 2.0), (4.0, 3.0, 3.0)]
    items = []
    for seq, (north, east, up) in enumerate(legs):
        lat, lon, _ = geo.ned_to_geodetic(north, east, 0.0)
        items.append(mavlink.MAVLink_mission_item_int_message(
            1, 1, seq, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, mavlink.MAV_CMD_NAV_WAYPOINT, int(seq == 0), 1,
            0.0, 0.3, 0.0, math.nan, round(lat * 1e7), round(lon * 1e7), up, mavlink.MAV_MISSION_TYPE_MISSION))
    assert _upload(client, items).type == mavlink.MAV_MISSION_ACCEPTED
    assert client.command(SET_MODE, 1, 4, 4) == mavlink.MAV_RESULT_ACCEPTED
    assert client.command(ARM, 1) == mavlink.MAV_RESULT_ACCEPTED
    reached = [client.wait("MISSION_ITEM_REACHED", 25.0).seq for _ in legs]
    assert reached == [0, 1, 2]
    pos = client.wait("LOCAL_POSITION_NED")
    assert math.dist((pos.x, pos.y, pos.z), (4.0, 3.0, -3.0)) < 0.5
    current = client.wait("MISSION_CURRENT", 3.0)
    assert current.total == 3


def test_mission_upload_retries_a_lost_request_and_refuses_unsupported_items(sitl_factory):
    _, client = sitl_factory()
    client.mav.mission_count_send(1, 1, 1, mavlink.MAV_MISSION_TYPE_MISSION)
    first = client.wait("MISSION_REQUEST_INT", 3.0)
    again = client.wait("MISSION_REQUEST_INT", 3.0)  # we never answered: the vehicle asks again
    assert first.seq == again.seq == 0
    bad = mavlink.MAVLink_mission_item_int_message(1, 1, 0, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, 31000, 0, 1,
                                                   0, 0, 0, 0, 0, 0, 5.0, 0)
    client.mav.send(bad)
    assert client.wait("MISSION_ACK", 3.0).type == mavlink.MAV_MISSION_UNSUPPORTED
    client.mav.mission_clear_all_send(1, 1, mavlink.MAV_MISSION_TYPE_MISSION)
    assert client.wait("MISSION_ACK", 3.0).type == mavlink.MAV_MISSION_ACCEPTED


def test_parameters_list_read_and_set(sitl_factory):
    sim, client = sitl_factory()
    client.mav.param_request_list_send(1, 1)
    values = [client.wait("PARAM_VALUE", 3.0) for _ in range(len(sim.params))]
    assert {v.param_id for v in values} == set(sim.params)
    client.mav.param_set_send(1, 1, b"MPC_XY_VEL_MAX", 3.5, mavlink.MAV_PARAM_TYPE_REAL32)
    echo = client.wait("PARAM_VALUE", 3.0, lambda m: m.param_id == "MPC_XY_VEL_MAX")
    assert echo.param_value == pytest.approx(3.5)
    client.mav.param_set_send(1, 1, b"MPC_XY_VEL_MAX", 99.0, mavlink.MAV_PARAM_TYPE_REAL32)
    refused = client.wait("PARAM_VALUE", 3.0, lambda m: m.param_id == "MPC_XY_VEL_MAX")
    assert refused.param_value == pytest.approx(3.5)


def test_speed_limit_parameter_caps_offboard_speed(sitl_factory):
    _, client = sitl_factory(param_overrides=(("MPC_XY_VEL_MAX", 1.0),))
    _offboard_airborne(client)
    client.stream(1.5, (0.0, 0.0, -2.0))
    speeds = []
    for _ in range(60):
        pos = client.stream(0.05, (30.0, 0.0, -2.0))
        if pos is not None:
            speeds.append(math.hypot(pos.vx, pos.vy))
    assert max(speeds) < 1.1
    assert max(speeds) > 0.8


def test_collision_with_the_scene_is_a_crash(sitl_factory, box_world):
    sim, client = sitl_factory(world=box_world)
    _offboard_airborne(client, (0.0, 0.0, -1.5))
    client.stream(2.0, (0.0, 0.0, -1.5))
    assert not sim.stats.crashed
    client.stream(4.0, (10.0, 0.0, -1.5))  # the wall is 4 m north of the spawn
    assert "collided" in client.saw_text("Crash detected")
    assert sim.stats.crashed
    assert "collided with the scene" in sim.stats.crash_reason
    assert client.command(ARM, 1) == mavlink.MAV_RESULT_TEMPORARILY_REJECTED


def test_global_position_follows_the_local_position(sitl_factory):
    _, client = sitl_factory(home_lat_deg=50.0, home_lon_deg=14.4, home_alt_m=300.0)
    _offboard_airborne(client)
    client.stream(4.0, (5.0, -5.0, -3.0))
    local = client.stream(0.5, (5.0, -5.0, -3.0))
    glob = client.wait("GLOBAL_POSITION_INT")
    north, east, down = GeodeticReference(50.0, 14.4, 300.0).geodetic_to_ned(glob.lat / 1e7, glob.lon / 1e7,
                                                                              glob.alt / 1000.0)
    assert math.dist((north, east, down), (local.x, local.y, local.z)) < 0.2
    assert glob.relative_alt == pytest.approx(-local.z * 1000.0, abs=150)
    home = client.wait("HOME_POSITION", 5.0)
    assert home.latitude == round(50.0 * 1e7)


def test_takeoff_then_return_to_launch_lands_and_disarms_at_home(sitl_factory):
    sim, client = sitl_factory(speed_factor=6.0, param_overrides=(("RTL_RETURN_ALT", 3.0),))
    assert client.command(ARM, 1) == mavlink.MAV_RESULT_ACCEPTED
    assert client.command(mavlink.MAV_CMD_NAV_TAKEOFF, *[math.nan] * 7) == mavlink.MAV_RESULT_ACCEPTED
    client.wait("HEARTBEAT", 15.0, lambda m: decode_custom_mode(m.custom_mode) is FlightMode.AUTO_LOITER
                and m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    pos = client.wait("LOCAL_POSITION_NED")
    assert pos.z == pytest.approx(sim.commander.home_ned[2] - 2.5, abs=0.45)  # MIS_TAKEOFF_ALT
    client.stream(0.2, (4.0, 3.0, -2.5))
    assert client.command(SET_MODE, 1, 6, 0) == mavlink.MAV_RESULT_ACCEPTED
    client.stream(3.0, (4.0, 3.0, -2.5))
    assert client.command(mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH) == mavlink.MAV_RESULT_ACCEPTED
    client.wait("HEARTBEAT", 30.0, lambda m: not m.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)
    pos = client.wait("LOCAL_POSITION_NED")
    assert math.hypot(pos.x, pos.y) < 0.5
    assert not sim.stats.crashed


def test_set_message_interval_changes_stream_rates(sitl_factory):
    sim, client = sitl_factory(speed_factor=2.0)
    attitude = mavlink.MAVLINK_MSG_ID_ATTITUDE
    local = mavlink.MAVLINK_MSG_ID_LOCAL_POSITION_NED
    assert client.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, attitude, -1) == mavlink.MAV_RESULT_ACCEPTED
    assert client.command(mavlink.MAV_CMD_SET_MESSAGE_INTERVAL, local, 200_000) == mavlink.MAV_RESULT_ACCEPTED
    client.wait("LOCAL_POSITION_NED", 3.0)
    seen = {"ATTITUDE": 0, "LOCAL_POSITION_NED": 0}
    start = sim.sim_time_s
    while sim.sim_time_s - start < 4.0:
        msg = client.recv(0.05)
        if msg is not None and msg.get_type() in seen:
            seen[msg.get_type()] += 1
    assert seen["ATTITUDE"] == 0
    assert 17 <= seen["LOCAL_POSITION_NED"] <= 23  # 5 Hz of sim time over 4 sim seconds


def test_mission_start_flies_takeoff_waypoint_with_yaw_and_land_then_disarms(sitl_factory):
    sim, client = sitl_factory(speed_factor=8.0)
    geo = GeodeticReference(sim.config.home_lat_deg, sim.config.home_lon_deg, sim.config.home_alt_m)
    lat, lon, _ = geo.ned_to_geodetic(3.0, 2.0, 0.0)
    lat_e7, lon_e7 = round(lat * 1e7), round(lon * 1e7)
    frame = mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT

    def item(seq, command, p1, p2, p4, x, y, z):
        return mavlink.MAVLink_mission_item_int_message(1, 1, seq, frame, command, int(seq == 0), 1, p1, p2, 0.0,
                                                        p4, x, y, z, mavlink.MAV_MISSION_TYPE_MISSION)

    items = [item(0, mavlink.MAV_CMD_NAV_TAKEOFF, 0.0, 0.0, math.nan, 0, 0, 2.0),
             item(1, mavlink.MAV_CMD_NAV_WAYPOINT, 1.0, 0.3, 45.0, lat_e7, lon_e7, 2.0),
             item(2, mavlink.MAV_CMD_NAV_LAND, 0.0, 0.0, math.nan, lat_e7, lon_e7, 0.0)]
    assert _upload(client, items).type == mavlink.MAV_MISSION_ACCEPTED
    assert client.command(mavlink.MAV_CMD_MISSION_START, 0) == mavlink.MAV_RESULT_ACCEPTED  # arms, as PX4
    assert [client.wait("MISSION_ITEM_REACHED", 20.0).seq for _ in items] == [0, 1, 2]
    client.saw_text("Disarmed by auto disarm on land", 10.0)
    n, e, _ = sim.vehicle.p
    assert math.hypot(n - 3.0, e - 2.0) < 0.3
    assert math.degrees(sim.vehicle.true_state().yaw_rad) == pytest.approx(45.0, abs=3.0)
