"""TOPP-RA trajectories: limits, collision freedom, viewpoint yaw, stop/dwell vs pass-through."""

from __future__ import annotations

import numpy as np
import pytest
from holefill.occupancy import OccupancyGrid
from uav_sim_bridge.flight.path_planner import PathPlanner
from uav_sim_bridge.flight.trajectory import FlightPlan, TrajectoryConfig, plan_flight

VIEWPOINTS = np.array([[2.0, 1.5, 1.5], [8.0, 1.5, 1.2], [8.0, 4.5, 2.0], [2.0, 4.5, 1.0]])
YAWS = np.array([0.0, 1.5, 3.0, -3.0])
START = np.array([1.0, 1.0, 0.0])


@pytest.fixture(scope="module")
def stop_plan(room_planner: PathPlanner) -> FlightPlan:
    cfg = TrajectoryConfig(stop_at_viewpoints=True, dwell_s=2.0)
    return plan_flight(room_planner, START, VIEWPOINTS, YAWS, cfg)


def test_trajectory_stays_in_free_space(stop_plan: FlightPlan, room_grid: OccupancyGrid) -> None:
    tr = stop_plan.trajectory
    assert room_grid.is_free(tr.positions_m).all()
    assert room_grid.segments_free(tr.positions_m[:-1], tr.positions_m[1:]).all()


def test_speed_and_acceleration_limits_hold(stop_plan: FlightPlan) -> None:
    tr, cfg = stop_plan.trajectory, TrajectoryConfig()
    assert np.hypot(tr.velocities_mps[:, 0], tr.velocities_mps[:, 1]).max() <= cfg.max_speed_xy_mps * 1.02
    assert np.abs(tr.velocities_mps[:, 2]).max() <= cfg.max_speed_z_mps * 1.02
    assert np.abs(tr.accelerations_mps2[:, 2]).max() <= cfg.max_accel_z_mps2 * 1.05
    assert np.abs(tr.yaw_rates_radps).max() <= cfg.max_yaw_rate_radps * 1.02
    # Time-optimal: at the speed limit somewhere on the long legs.
    assert np.hypot(tr.velocities_mps[:, 0], tr.velocities_mps[:, 1]).max() >= 0.95 * cfg.max_speed_xy_mps


def test_each_viewpoint_is_reached_with_its_yaw_and_held_for_the_dwell(stop_plan: FlightPlan) -> None:
    tr = stop_plan.trajectory
    assert len(tr.viewpoint_times_s) == len(VIEWPOINTS)
    for t, p, yaw in zip(tr.viewpoint_times_s, VIEWPOINTS, YAWS, strict=True):
        for dt in (0.0, 1.0, 2.0):
            pos, vel, yaw_at = tr.sample(t + dt)
            assert np.linalg.norm(pos - p) < 1e-6
            assert np.linalg.norm(vel) < 1e-6
            assert np.cos(yaw_at - yaw) > np.cos(0.01)


def test_flight_starts_above_the_start_and_returns(stop_plan: FlightPlan) -> None:
    tr = stop_plan.trajectory
    assert np.allclose(tr.positions_m[0], tr.positions_m[-1])
    assert np.allclose(tr.positions_m[0][:2], START[:2], atol=0.3)
    assert tr.positions_m[0][2] > START[2] + 0.5


def test_times_increase_and_the_sampled_length_follows_the_legs(stop_plan: FlightPlan) -> None:
    tr = stop_plan.trajectory
    assert np.all(np.diff(tr.times_s) > 0)
    assert stop_plan.path_length_m <= tr.length_m <= 1.05 * stop_plan.path_length_m


def test_pass_through_is_faster_than_stopping(room_planner: PathPlanner, stop_plan: FlightPlan) -> None:
    fly_by = plan_flight(room_planner, START, VIEWPOINTS, YAWS, TrajectoryConfig(stop_at_viewpoints=False))
    stopping = stop_plan.trajectory.duration_s - 2.0 * len(VIEWPOINTS)
    assert fly_by.trajectory.duration_s < stopping
    assert room_planner.grid.is_free(fly_by.trajectory.positions_m).all()
    speed_at_vps = [np.linalg.norm(fly_by.trajectory.sample(t)[1]) for t in fly_by.trajectory.viewpoint_times_s[1:-1]]
    assert max(speed_at_vps) > 0.1


def test_config_rejects_a_negative_dwell() -> None:
    with pytest.raises(ValueError, match="dwell_s"):
        TrajectoryConfig(dwell_s=-1.0)
