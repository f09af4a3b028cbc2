"""The ArduPilot dialect of the bridge against a scripted ArduCopter peer over real UDP.

The peer speaks like ArduCopter: HEARTBEAT with MAV_AUTOPILOT_ARDUPILOTMEGA and copter
custom modes (GUIDED 4, AUTO 3, LAND 9), DO_SET_MODE with the mode number in param2, and the
older MISSION_REQUEST / MISSION_ITEM mission upload with item 0 reserved for home.
"""

from __future__ import annotations

import socket
import threading
import time
from collections.abc import Iterator
from dataclasses import dataclass, field

import pytest
from pymavlink import mavutil
from uav_sim_bridge.flight.autopilot import Autopilot, AutopilotConfig, Dialect, Role
from uav_sim_bridge.flight.errors import AutopilotRejectedError
from uav_sim_bridge.flight.mavlink_link import LinkConfig, MavlinkLink
from uav_sim_bridge.flight.mission import GlobalWaypoint
from uav_sim_bridge.sitl.frames import MapFrame

mavlink = mavutil.mavlink
GUIDED, AUTO, LAND = 4, 3, 9


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


@dataclass
class FakeArduCopter:
    """A scripted ArduCopter: answers mode changes and mission uploads the ArduPilot way."""

    port: int
    ignore_mode: int | None = None
    custom_mode: int = 5
    items: dict[int, object] = field(default_factory=dict)
    item_types: set[str] = field(default_factory=set)

    def __post_init__(self) -> None:
        self._stop = threading.Event()
        self._conn = mavutil.mavlink_connection(f"udpout:127.0.0.1:{self.port}", source_system=1, source_component=1)
        self._thread = threading.Thread(target=self._run, daemon=True)
        self._expected = 0

    def __enter__(self) -> FakeArduCopter:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=5)
        self._conn.close()

    def _heartbeat(self) -> None:
        self._conn.mav.heartbeat_send(
            mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA,
            mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, self.custom_mode, mavlink.MAV_STATE_STANDBY,
        )

    def _run(self) -> None:
        last_beat = 0.0
        while not self._stop.is_set():
            if time.monotonic() - last_beat > 0.2:
                self._heartbeat()
                last_beat = time.monotonic()
            msg = self._conn.recv_match(blocking=True, timeout=0.05)
            if msg is None:
                continue
            kind = msg.get_type()
            if kind == "COMMAND_LONG" and msg.command == mavlink.MAV_CMD_DO_SET_MODE:
                self._conn.mav.command_ack_send(msg.command, mavlink.MAV_RESULT_ACCEPTED)
                if int(msg.param2) != self.ignore_mode:
                    self.custom_mode = int(msg.param2)
            elif kind == "MISSION_COUNT":
                self._expected = msg.count
                self.items.clear()
                self._conn.mav.mission_request_send(msg.get_srcSystem(), msg.get_srcComponent(), 0)
            elif kind in ("MISSION_ITEM", "MISSION_ITEM_INT"):
                self.item_types.add(kind)
                self.items[msg.seq] = msg
                if len(self.items) < self._expected:
                    self._conn.mav.mission_request_send(msg.get_srcSystem(), msg.get_srcComponent(), msg.seq + 1)
                else:
                    self._conn.mav.mission_ack_send(msg.get_srcSystem(), msg.get_srcComponent(), mavlink.MAV_MISSION_ACCEPTED)


@pytest.fixture
def copter_link() -> Iterator[tuple[FakeArduCopter, Autopilot]]:
    port = _free_port()
    with MavlinkLink(LinkConfig(url=f"udpin:127.0.0.1:{port}")) as link, FakeArduCopter(port) as copter:
        link.wait_heartbeat(10.0)
        yield copter, Autopilot(link, MapFrame(), AutopilotConfig(mode_confirm_timeout_s=1.0, command_retries=1))


def test_ardupilot_is_detected_from_the_heartbeat(copter_link: tuple[FakeArduCopter, Autopilot]) -> None:
    _, autopilot = copter_link
    assert autopilot.dialect is Dialect.ARDUPILOT
    assert autopilot.custom_mode(Role.OFFBOARD) == GUIDED and autopilot.custom_mode(Role.MISSION) == AUTO


def test_guided_is_set_and_confirmed_from_the_heartbeat(copter_link: tuple[FakeArduCopter, Autopilot]) -> None:
    copter, autopilot = copter_link
    autopilot.set_mode(Role.OFFBOARD)
    assert copter.custom_mode == GUIDED
    assert autopilot.in_role(Role.OFFBOARD)


def test_a_mode_change_acked_but_never_shown_is_an_error(copter_link: tuple[FakeArduCopter, Autopilot]) -> None:
    copter, autopilot = copter_link
    copter.ignore_mode = LAND
    with pytest.raises(AutopilotRejectedError, match="never shown in HEARTBEAT"):
        autopilot.set_mode(Role.LAND)


def test_mission_upload_answers_mission_request_with_items_after_the_home_slot(
    copter_link: tuple[FakeArduCopter, Autopilot],
) -> None:
    copter, autopilot = copter_link
    waypoints = [GlobalWaypoint(47.0 + i * 1e-5, 8.0, 2.0 + i, 90.0, 0.0, 0.5, True) for i in range(3)]
    assert autopilot.upload_mission(waypoints) == 0
    assert copter.item_types == {"MISSION_ITEM"}
    assert sorted(copter.items) == [0, 1, 2, 3]
    for seq, wp in enumerate(waypoints, start=1):
        item = copter.items[seq]
        assert item.command == mavlink.MAV_CMD_NAV_WAYPOINT
        # MISSION_ITEM carries float32 degrees (about 0.5 m here), which is why MISSION_ITEM_INT exists
        assert item.x == pytest.approx(wp.lat_deg, abs=5e-6) and item.z == pytest.approx(wp.rel_alt_m)
