"""Quadrotor body and cascaded controller, flown without MAVLink."""

from __future__ import annotations

import math

import pytest
from uav_sim_bridge.sitl.params import ParameterSet
from uav_sim_bridge.sitl.vehicle import Setpoint, Vehicle, VehicleConfig

DT_S = 0.004


def _fly(vehicle: Vehicle, setpoint: Setpoint | None, seconds: float, ground_down_m: float = 0.0) -> list[float]:
    impacts = []
    for _ in range(round(seconds / DT_S)):
        impacts.append(vehicle.step(DT_S, setpoint, ground_down_m))
    return impacts


def test_reaches_a_position_and_yaw_setpoint_within_5_cm():
    vehicle = Vehicle(VehicleConfig(), ParameterSet())
    _fly(vehicle, Setpoint(position_m=(4.0, -3.0, -2.0), yaw_rad=1.0), 20.0)
    assert math.dist(vehicle.p, (4.0, -3.0, -2.0)) < 0.05
    assert vehicle.true_state().yaw_rad == pytest.approx(1.0, abs=0.01)


def test_horizontal_and_climb_speed_limits_hold():
    params = ParameterSet(overrides={"MPC_XY_VEL_MAX": 2.0, "MPC_Z_VEL_MAX_UP": 1.0})
    vehicle = Vehicle(VehicleConfig(), params)
    top_xy = top_up = 0.0
    sp = Setpoint(position_m=(50.0, 0.0, -20.0))
    for _ in range(round(10.0 / DT_S)):
        vehicle.step(DT_S, sp, 0.0)
        top_xy = max(top_xy, math.hypot(vehicle.v[0], vehicle.v[1]))
        top_up = max(top_up, -vehicle.v[2])
    assert 1.8 < top_xy < 2.1
    assert 0.9 < top_up < 1.1


def test_yaw_rate_is_limited_by_mpc_yawrauto_max():
    vehicle = Vehicle(VehicleConfig(), ParameterSet(overrides={"MPC_YAWRAUTO_MAX": 30.0}))
    _fly(vehicle, Setpoint(position_m=(0.0, 0.0, -2.0)), 4.0)
    _fly(vehicle, Setpoint(position_m=(0.0, 0.0, -2.0), yaw_rad=math.pi / 2), 1.0)
    assert math.degrees(vehicle.true_state().yaw_rad) == pytest.approx(30.0, abs=4.0)


def test_velocity_setpoint_is_tracked():
    vehicle = Vehicle(VehicleConfig(), ParameterSet())
    _fly(vehicle, Setpoint(position_m=(0.0, 0.0, -3.0)), 5.0)
    _fly(vehicle, Setpoint(position_m=(math.nan, math.nan, -3.0), velocity_mps=(1.5, 0.5, math.nan)), 5.0)
    assert vehicle.v[0] == pytest.approx(1.5, abs=0.05)
    assert vehicle.v[1] == pytest.approx(0.5, abs=0.05)
    assert vehicle.p[2] == pytest.approx(-3.0, abs=0.1)


def test_steady_wind_is_rejected_by_the_integrators():
    vehicle = Vehicle(VehicleConfig(wind_ned_mps=(3.0, 0.0, 0.0), gust_std_mps=0.3), ParameterSet())
    _fly(vehicle, Setpoint(position_m=(0.0, 0.0, -2.0)), 30.0)
    assert math.dist(vehicle.p, (0.0, 0.0, -2.0)) < 0.3


def test_motors_off_in_the_air_falls_and_reports_the_impact():
    vehicle = Vehicle(VehicleConfig(), ParameterSet())
    _fly(vehicle, Setpoint(position_m=(0.0, 0.0, -5.0)), 8.0)
    impacts = _fly(vehicle, None, 3.0)
    assert max(impacts) > 5.0
    assert vehicle.on_ground and vehicle.p[2] == 0.0


def test_rests_on_the_ground_when_disarmed():
    vehicle = Vehicle(VehicleConfig(), ParameterSet())
    impacts = _fly(vehicle, None, 1.0)
    assert max(impacts) == 0.0
    assert vehicle.p == [0.0, 0.0, 0.0]


def test_config_rejects_nonsense():
    with pytest.raises(ValueError):
        VehicleConfig(mass_kg=0.0)
    with pytest.raises(ValueError):
        VehicleConfig(thrust_to_weight=1.0)
