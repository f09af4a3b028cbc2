"""Message conversions: trajectory <-> nav_msgs/Path, cost matrix <-> Float64MultiArray, missions from a Path."""

from __future__ import annotations

import numpy as np
import pytest
from nav_msgs.msg import Path as PathMsg
from rclpy.serialization import deserialize_message, serialize_message
from std_msgs.msg import Float64MultiArray
from uav_sim_bridge.flight.errors import FlightError
from uav_sim_bridge.flight.messages import (
    matrix_to_multiarray,
    multiarray_to_matrix,
    path_to_trajectory,
    trajectory_to_path,
)
from uav_sim_bridge.flight.mission import mission_from_trajectory
from uav_sim_bridge.flight.path_planner import PathPlanner
from uav_sim_bridge.flight.trajectory import TrajectoryConfig, plan_flight
from uav_sim_bridge.sitl.frames import MapFrame


def test_trajectory_survives_a_path_round_trip(room_planner: PathPlanner) -> None:
    plan = plan_flight(room_planner, [1.0, 1.0, 0.0], [[2.0, 1.5, 1.5], [3.0, 4.5, 1.2]], [0.5, 2.5], TrajectoryConfig(dwell_s=1.0))
    msg = deserialize_message(serialize_message(trajectory_to_path(plan.trajectory, start_ns=5 * 10**9)), PathMsg)
    back = path_to_trajectory(msg)
    tr = plan.trajectory
    assert np.allclose(back.times_s, tr.times_s - tr.times_s[0], atol=1e-9)
    assert np.allclose(back.positions_m, tr.positions_m)
    assert np.allclose(np.cos(back.yaws_rad - tr.yaws_rad), 1.0)
    assert np.abs(back.velocities_mps - tr.velocities_mps).max() < 0.1
    assert len(back.viewpoint_times_s) >= 2


def test_mission_from_a_received_trajectory_keeps_every_viewpoint(room_planner: PathPlanner) -> None:
    vps = np.array([[2.0, 1.5, 1.5], [8.0, 1.5, 1.2]])
    plan = plan_flight(room_planner, [1.0, 1.0, 0.0], vps, [0.5, 2.5])
    back = path_to_trajectory(trajectory_to_path(plan.trajectory))
    frame = MapFrame((1.0, 1.0, 0.0))
    items = mission_from_trajectory(back, frame, spacing_m=1.0, dwell_s=2.0)
    ned = np.array([[i.north_m, i.east_m, i.down_m] for i in items])
    for vp in vps:
        assert np.linalg.norm(frame.ned_to_map(ned) - vp, axis=1).min() < 1e-6
    gaps = np.linalg.norm(np.diff(ned, axis=0), axis=1)
    assert gaps.max() <= 1.0 + 0.2
    assert all(i.hold_s == 2.0 for i in items if i.is_viewpoint)


def test_cost_matrix_round_trips_and_bad_layouts_are_refused() -> None:
    m = np.arange(12.0).reshape(3, 4)
    msg = deserialize_message(serialize_message(matrix_to_multiarray(m)), Float64MultiArray)
    assert np.array_equal(multiarray_to_matrix(msg), m)
    msg.data = msg.data[:-1]
    with pytest.raises(FlightError, match="does not match"):
        multiarray_to_matrix(msg)
