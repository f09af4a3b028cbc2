"""SITL test fixtures: an in-process SITL on a private UDP port and a pymavlink client for it."""

from __future__ import annotations

import socket
import time
from collections.abc import Callable, Iterator
from typing import Any

import pytest
import trimesh
from pymavlink import mavutil
from uav_sim_bridge.raycast import MeshRaycaster
from uav_sim_bridge.sitl.mavlink_server import LinkConfig
from uav_sim_bridge.sitl.simulator import Sitl, SitlConfig

#: Position-only type_mask for SET_POSITION_TARGET_LOCAL_NED (velocity, acceleration, yaw rate ignored).
POSITION_MASK = 0b1001_1111_1000


def free_udp_port() -> int:
    """A UDP port nobody listens on right now."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def box_room(extents_m: tuple[float, float, float] = (8.0, 6.0, 3.0)) -> MeshRaycaster:
    """A closed box room whose floor is z = 0 and whose centre is above the map origin."""
    box = trimesh.creation.box(extents=extents_m)
    box.apply_translation((0.0, 0.0, extents_m[2] / 2.0))
    return MeshRaycaster(box.vertices, box.faces)


class Client:
    """A pymavlink ground station / companion talking to one SITL."""

    def __init__(self, port: int) -> None:
        self.conn = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=245, source_component=190)
        self.mav = self.conn.mav
        self.texts: list[str] = []

    def recv(self, timeout_s: float) -> Any:
        """The next message of any kind (None on timeout), noting STATUSTEXTs."""
        msg = self.conn.recv_match(blocking=True, timeout=timeout_s)
        if msg is not None and msg.get_type() == "STATUSTEXT":
            self.texts.append(msg.text)
        return msg

    def close(self) -> None:
        self.conn.close()

    def wait(self, kind: str | list[str], timeout_s: float = 10.0,
             predicate: Callable[[Any], bool] | None = None) -> Any:
        """The next message of ``kind`` (matching ``predicate``); AssertionError on timeout."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self.recv(0.05)
            kinds = [kind] if isinstance(kind, str) else kind
            if msg is not None and msg.get_type() in kinds and (predicate is None or predicate(msg)):
                return msg
        raise AssertionError(f"no {kind} within {timeout_s} s")

    def saw_text(self, fragment: str, timeout_s: float = 5.0) -> str:
        """A STATUSTEXT containing ``fragment``, seen already or arriving within ``timeout_s``."""
        for text in self.texts:
            if fragment in text:
                return text
        return str(self.wait("STATUSTEXT", timeout_s, lambda m: fragment in m.text).text)

    def command(self, command: int, *params: float, timeout_s: float = 5.0) -> int:
        """Send a COMMAND_LONG and return the MAV_RESULT of its COMMAND_ACK."""
        p = [*params, *([0.0] * (7 - len(params)))]
        self.mav.command_long_send(1, 1, command, 0, *p)
        ack = self.wait("COMMAND_ACK", timeout_s, lambda m: m.command == command)
        return int(ack.result)

    def setpoint(self, north_m: float, east_m: float, down_m: float, yaw_rad: float = 0.0) -> None:
        """One position setpoint (local NED)."""
        self.mav.set_position_target_local_ned_send(0, 1, 1, mavutil.mavlink.MAV_FRAME_LOCAL_NED, POSITION_MASK,
                                                    north_m, east_m, down_m, 0, 0, 0, 0, 0, 0, yaw_rad, 0)

    def stream(self, seconds: float, target: tuple[float, float, float], period_s: float = 0.02) -> Any:
        """Stream a setpoint for ``seconds`` of wall time; returns the last LOCAL_POSITION_NED."""
        last = None
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            self.setpoint(*target)
            end = time.monotonic() + period_s
            while time.monotonic() < end:
                msg = self.recv(0.005)
                if msg is not None and msg.get_type() == "LOCAL_POSITION_NED":
                    last = msg
        return last


@pytest.fixture
def box_world() -> MeshRaycaster:
    """An 8 x 6 x 3 m box room around the map origin."""
    return box_room()


@pytest.fixture
def sitl_factory() -> Iterator[Callable[..., tuple[Sitl, Client]]]:
    """Start SITLs (config overrides as keywords) each with its own client; all torn down after."""
    started: list[tuple[Sitl, Client]] = []

    def start(world: Any = None, **overrides: Any) -> tuple[Sitl, Client]:
        port = free_udp_port()
        settings: dict[str, Any] = {"speed_factor": 4.0, "lidar": None, "links": (LinkConfig(port, 0),)}
        settings.update(overrides)
        client = Client(port)
        sim = Sitl(SitlConfig(**settings), world=world)
        sim.start()
        started.append((sim, client))
        client.wait("HEARTBEAT", 10.0)
        return sim, client

    yield start
    for sim, client in started:
        sim.close()
        client.close()
