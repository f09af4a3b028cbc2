"""Commander state machine driven with synthetic vehicle states (no physics, no sockets)."""

from __future__ import annotations

import math

import pytest
from pymavlink.dialects.v20 import common as mavlink
from uav_sim_bridge.sitl.commander import Commander, LandedState, OffboardSetpoint
from uav_sim_bridge.sitl.frames import GeodeticReference
from uav_sim_bridge.sitl.mission import MissionStore
from uav_sim_bridge.sitl.params import ParameterSet
from uav_sim_bridge.sitl.px4_modes import FlightMode
from uav_sim_bridge.sitl.vehicle import VehicleState


def _state(position=(0.0, 0.0, 0.0), on_ground=True):
    return VehicleState(position, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0), (0.0, 0.0, 0.0), (0.0, 0.0, 0.0),
                        on_ground, 0.0)


def _setpoint_msg(frame=mavlink.MAV_FRAME_LOCAL_NED, mask=0, **values):
    fields = {k: 0.0 for k in ("x", "y", "z", "vx", "vy", "vz", "afx", "afy", "afz", "yaw", "yaw_rate")}
    fields.update(values)
    return mavlink.MAVLink_set_position_target_local_ned_message(0, 1, 1, frame, mask, *fields.values())


def _commander(**overrides):
    return Commander(ParameterSet(overrides=overrides), GeodeticReference(47.0, 8.0, 400.0), MissionStore())


def test_type_mask_selects_velocity_control_and_body_frame_rotates_it():
    vel_only = 1 | 2 | 4 | 64 | 128 | 256 | 1024
    sp = OffboardSetpoint.from_local_ned(_setpoint_msg(mask=vel_only, vx=1.0, vy=2.0, vz=-0.5, yaw_rate=0.3), 0.0, 0.0)
    assert all(math.isnan(v) for v in sp.position_m)
    assert sp.velocity_mps == (1.0, 2.0, -0.5)
    assert math.isnan(sp.yaw_rad) and sp.yaw_rate_radps == pytest.approx(0.3)
    body = OffboardSetpoint.from_local_ned(_setpoint_msg(mavlink.MAV_FRAME_BODY_NED, vel_only, vx=1.0), 0.0,
                                           math.pi / 2)
    assert body.velocity_mps[0] == pytest.approx(0.0, abs=1e-12) and body.velocity_mps[1] == pytest.approx(1.0)
    assert OffboardSetpoint.from_local_ned(_setpoint_msg(mavlink.MAV_FRAME_GLOBAL_INT), 0.0, 0.0) is None


def test_offboard_loss_holds_then_returns_to_launch_when_configured():
    cmd = _commander(COM_OBL_RC_ACT=3, COM_FAIL_ACT_T=2.0)
    cmd.update(0.0, _state())
    cmd.set_offboard(OffboardSetpoint.from_local_ned(_setpoint_msg(x=5.0, z=-3.0), 0.0, 0.0))
    assert cmd.set_mode(FlightMode.OFFBOARD) and cmd.arm()
    cmd.update(0.5, _state((4.0, 0.0, -3.0), on_ground=False))
    held = cmd.update(1.6, _state((5.0, 0.0, -3.0), on_ground=False))  # 1.6 s after the last setpoint
    assert held.position_m == (5.0, 0.0, -3.0)
    assert cmd.mode is FlightMode.OFFBOARD
    cmd.update(3.7, _state((5.0, 0.0, -3.0), on_ground=False))
    assert cmd.mode is FlightMode.AUTO_RTL


def test_land_descends_at_land_speed_and_disarms_after_touchdown():
    cmd = _commander(COM_DISARM_LAND=1.0)
    cmd.update(0.0, _state())
    assert cmd.arm()
    cmd.update(0.5, _state((1.0, 2.0, -2.0), on_ground=False))  # took off (in LOITER)
    assert cmd.landed_state is not LandedState.ON_GROUND
    assert cmd.set_mode(FlightMode.AUTO_LAND)
    sp = cmd.update(1.0, _state((1.0, 2.0, -2.0), on_ground=False))
    assert sp.velocity_mps[2] == pytest.approx(0.7)
    assert (sp.position_m[0], sp.position_m[1]) == (1.0, 2.0)
    for k in range(40):
        cmd.update(2.0 + 0.05 * k, _state((1.0, 2.0, 0.0), on_ground=True))
    assert cmd.landed_state is LandedState.ON_GROUND
    assert not cmd.armed


def test_rtl_and_land_modes_refuse_arming():
    cmd = _commander()
    cmd.update(0.0, _state())
    assert cmd.set_mode(FlightMode.AUTO_RTL)
    assert cmd.handle_command(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, (1.0, 0, 0, 0, 0, 0, 0)) == \
        mavlink.MAV_RESULT_TEMPORARILY_REJECTED
    assert cmd.handle_command(mavlink.MAV_CMD_DO_SET_MODE, (0.0, 4, 3, 0, 0, 0, 0)) == mavlink.MAV_RESULT_UNSUPPORTED
