"""Flights against the SITL over real UDP (separate process): both styles and the fault cases."""

from __future__ import annotations

import time
from collections.abc import Callable

import numpy as np
import pytest
from uav_sim_bridge.flight.autopilot import Autopilot, AutopilotConfig, Role
from uav_sim_bridge.flight.errors import AutopilotRejectedError
from uav_sim_bridge.flight.mavlink_link import LinkConfig, MavlinkLink
from uav_sim_bridge.flight.mission import mission_waypoints, to_global
from uav_sim_bridge.flight.mission_executor import (
    ExecutionStyle,
    ExecutorConfig,
    FlightState,
    MissionExecutor,
)
from uav_sim_bridge.flight.path_planner import PathPlanner
from uav_sim_bridge.flight.trajectory import FlightPlan, TrajectoryConfig, plan_flight
from uav_sim_bridge.sitl.frames import GeodeticReference, MapFrame

pytestmark = pytest.mark.slow

SPAWN = (1.0, 1.0, 0.0)
FRAME = MapFrame(SPAWN)
#: The SITL's default home (its --home), the origin of its local NED frame.
HOME = GeodeticReference(47.397742, 8.545594, 488.0)
MISSION_REQUEST_INT = 51
MISSION_REQUEST = 40


@pytest.fixture(scope="module")
def short_plan(room_planner: PathPlanner) -> FlightPlan:
    cfg = TrajectoryConfig(max_speed_xy_mps=2.0, max_accel_xy_mps2=2.0)
    return plan_flight(room_planner, SPAWN, [[2.0, 1.5, 1.5], [3.0, 4.5, 1.2], [2.0, 3.0, 1.8]], [0.0, 1.5, 3.0], cfg)


def _fly(ex: MissionExecutor, timeout_s: float = 90.0) -> None:
    ex.start()
    ex.wait(timeout_s)


def test_pause_holds_position_and_resume_finishes_the_flight(
    sitl_factory: Callable[..., tuple[int, object]], short_plan: FlightPlan
) -> None:
    port, _ = sitl_factory()
    with MavlinkLink(LinkConfig(url=f"udpin:127.0.0.1:{port}")) as link:
        ap = Autopilot(link, FRAME)
        with MissionExecutor(ap, short_plan.trajectory) as ex:
            ex.start()
            deadline = time.monotonic() + 60
            while ex.status().trajectory_time_s < 0.4 * short_plan.trajectory.duration_s:
                assert time.monotonic() < deadline and ex.state is not FlightState.FAILED, ex.status()
                time.sleep(0.05)
            assert ex.pause()[0]
            while ex.state is not FlightState.PAUSED:
                assert time.monotonic() < deadline, ex.status()
                time.sleep(0.05)
            # The vehicle brakes onto the frozen setpoint (on the trajectory), then stays there. A
            # vehicle that overshot passes zero velocity on its way back, so "slow" alone is not "held".
            held_tau = ex.status().trajectory_time_s
            frozen = short_plan.trajectory.sample(held_tau)[0]
            while True:
                tel = ap.telemetry()
                if np.linalg.norm(tel.velocity_map_mps) < 0.05 and np.linalg.norm(tel.position_map_m - frozen) < 0.2:
                    break
                assert time.monotonic() < deadline, (tel, frozen)
                time.sleep(0.05)
            time.sleep(1.0)
            assert ex.status().trajectory_time_s == held_tau
            assert np.linalg.norm(ap.telemetry().position_map_m - frozen) < 0.2
            assert ex.resume()[0]
            status = ex.wait(60)
    assert status.state is FlightState.LANDED, status
    assert status.trajectory_time_s == pytest.approx(short_plan.trajectory.duration_s)


def test_leaving_the_geofence_returns_along_the_trajectory_and_lands(
    sitl_factory: Callable[..., tuple[int, object]], short_plan: FlightPlan
) -> None:
    port, _ = sitl_factory()
    fence = ExecutorConfig(geofence_min_m=(-1.0, -1.0, -1.0), geofence_max_m=(20.0, 20.0, 1.7))
    with MavlinkLink(LinkConfig(url=f"udpin:127.0.0.1:{port}")) as link:
        ap = Autopilot(link, FRAME)
        with MissionExecutor(ap, short_plan.trajectory, fence) as ex:
            _fly(ex)
            status = ex.status()
            final = ap.telemetry().position_map_m
    assert status.state is FlightState.LANDED, status
    assert any("geofence" in f for f in status.faults)
    assert status.trajectory_time_s == 0.0
    assert np.linalg.norm(final[:2] - short_plan.trajectory.positions_m[0][:2]) < 0.5


def test_mission_style_uploads_and_flies_every_item(
    sitl_factory: Callable[..., tuple[int, object]], short_plan: FlightPlan
) -> None:
    port, _ = sitl_factory()
    items = mission_waypoints(short_plan, FRAME)
    with MavlinkLink(LinkConfig(url=f"udpin:127.0.0.1:{port}")) as link:
        ap = Autopilot(link, FRAME)
        with MissionExecutor(ap, short_plan.trajectory, ExecutorConfig(style=ExecutionStyle.MISSION), mission=items) as ex:
            with link.subscribe(["MISSION_ITEM_REACHED"]) as reached:
                _fly(ex)
                seqs = set()
                while not reached.empty():
                    seqs.add(reached.get_nowait().seq)
            status = ex.status()
    assert status.state is FlightState.LANDED, status
    assert seqs == set(range(len(items)))


def test_link_loss_mid_flight_holds_reports_and_resumes(
    sitl_factory: Callable[..., tuple[int, object]],
    relay_factory: Callable[..., object],
    udp_port: Callable[[], int],
    short_plan: FlightPlan,
) -> None:
    vehicle_port, client_port = udp_port(), udp_port()
    # Offboard loss: hold, then after COM_FAIL_ACT_T the SITL switches to AUTO.LOITER on its own.
    sitl_factory("--param", "COM_OBL_RC_ACT=0", "--param", "COM_FAIL_ACT_T=2", port=vehicle_port)
    relay = relay_factory(vehicle_port, client_port)
    with MavlinkLink(LinkConfig(url=f"udpin:127.0.0.1:{client_port}", link_timeout_s=1.0)) as link:
        ap = Autopilot(link, FRAME)
        with MissionExecutor(ap, short_plan.trajectory) as ex:
            ex.start()
            deadline = time.monotonic() + 60
            while ex.status().trajectory_time_s < 0.3 * short_plan.trajectory.duration_s:
                assert time.monotonic() < deadline and ex.state is not FlightState.FAILED, ex.status()
                time.sleep(0.05)
            relay.blackout.set()
            while ex.state is not FlightState.LINK_LOST:
                assert time.monotonic() < deadline, ex.status()
                time.sleep(0.05)
            frozen = ex.status().trajectory_time_s
            time.sleep(1.5)  # 6 s of sim time: the vehicle failed safe into AUTO.LOITER
            assert ex.status().trajectory_time_s == frozen
            relay.blackout.clear()
            status = ex.wait(60)
    assert status.state is FlightState.LANDED, status
    assert status.link_losses == 1
    assert any("link lost" in f for f in status.faults)
    assert any("left offboard" in f for f in status.faults)
    assert status.trajectory_time_s == pytest.approx(short_plan.trajectory.duration_s)


def test_offboard_without_a_setpoint_stream_is_rejected_with_the_reason(
    sitl_factory: Callable[..., tuple[int, object]],
) -> None:
    port, _ = sitl_factory()
    with MavlinkLink(LinkConfig(url=f"udpin:127.0.0.1:{port}")) as link:
        link.wait_heartbeat(15)
        ap = Autopilot(link, FRAME, AutopilotConfig(command_retries=1))
        with pytest.raises(AutopilotRejectedError, match=r"OFFBOARD.*TEMPORARILY_REJECTED"):
            ap.set_mode(Role.OFFBOARD)
        assert ap.in_role(Role.HOLD)


def test_mission_upload_survives_dropped_mission_requests(
    sitl_factory: Callable[..., tuple[int, object]],
    relay_factory: Callable[..., object],
    udp_port: Callable[[], int],
    short_plan: FlightPlan,
) -> None:
    vehicle_port, client_port = udp_port(), udp_port()
    sitl_factory(port=vehicle_port)
    dropped = {"n": 0}

    def drop(direction: str, msgid: int) -> bool:
        # The first three requests never reach us: the vehicle's re-request or our resend recovers.
        if direction == "down" and msgid in (MISSION_REQUEST_INT, MISSION_REQUEST) and dropped["n"] < 3:
            dropped["n"] += 1
            return True
        return False

    relay = relay_factory(vehicle_port, client_port, drop)
    items = to_global(mission_waypoints(short_plan, FRAME), HOME)
    with MavlinkLink(LinkConfig(url=f"udpin:127.0.0.1:{client_port}")) as link:
        link.wait_heartbeat(15)
        ap = Autopilot(link, FRAME, AutopilotConfig(mission_item_timeout_s=0.5))
        ap.upload_mission(items)  # returns on MISSION_ACK accepted, raises otherwise
        with link.subscribe(["MISSION_CURRENT"]) as current:
            deadline = time.monotonic() + 5
            total = -1
            while total != len(items) and time.monotonic() < deadline:
                total = current.get(timeout=5).total
    assert dropped["n"] == 3 and len(relay.dropped) == 3
    assert total == len(items)


def test_low_battery_returns_to_the_take_off_point_and_lands(
    sitl_factory: Callable[..., tuple[int, object]], short_plan: FlightPlan
) -> None:
    port, _ = sitl_factory()
    # the SITL reports 100 %; a threshold above that makes the first airborne reading "low"
    with MavlinkLink(LinkConfig(url=f"udpin:127.0.0.1:{port}")) as link:
        ap = Autopilot(link, FRAME)
        with MissionExecutor(ap, short_plan.trajectory, ExecutorConfig(low_battery_pct=100.5)) as ex:
            _fly(ex)
            status = ex.status()
            final = ap.telemetry().position_map_m
    assert status.state is FlightState.LANDED, status
    assert any("low battery" in f for f in status.faults)
    assert np.linalg.norm(final[:2] - short_plan.trajectory.positions_m[0][:2]) < 0.5
