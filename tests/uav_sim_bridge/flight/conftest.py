"""Flight test fixtures: a synthetic box room split by a wall with one door, its grid and planner."""

from __future__ import annotations

import select
import socket
import subprocess
import sys
import threading
from collections.abc import Callable, Iterator

import numpy as np
import numpy.typing as npt
import pytest
from holefill.occupancy import GridConfig, OccupancyGrid
from uav_sim_bridge.flight.path_planner import PathPlanner

#: The door in the wall at x = 5 m spans these y values (metres).
DOOR_Y_M = (3.6, 5.4)


def room_with_wall(step_m: float = 0.1) -> npt.NDArray[np.float64]:
    """Points of a 10 x 6 x 3 m room (floor, ceiling, walls) with an inner wall at x = 5 m and a door."""
    g = np.arange(0.0, 10.0 + 1e-9, step_m)
    h = np.arange(0.0, 6.0 + 1e-9, step_m)
    v = np.arange(0.0, 3.0 + 1e-9, step_m)
    pts = []
    gx, hy = np.meshgrid(g, h, indexing="ij")
    for z in (0.0, 3.0):
        pts.append(np.c_[gx.ravel(), hy.ravel(), np.full(gx.size, z)])
    hy2, vz = np.meshgrid(h, v, indexing="ij")
    for x in (0.0, 10.0):
        pts.append(np.c_[np.full(hy2.size, x), hy2.ravel(), vz.ravel()])
    gx2, vz2 = np.meshgrid(g, v, indexing="ij")
    for y in (0.0, 6.0):
        pts.append(np.c_[gx2.ravel(), np.full(gx2.size, y), vz2.ravel()])
    wall = np.c_[np.full(hy2.size, 5.0), hy2.ravel(), vz.ravel()]
    wall = wall[~((wall[:, 1] > DOOR_Y_M[0]) & (wall[:, 1] < DOOR_Y_M[1]))]
    pts.append(wall)
    return np.vstack(pts)


@pytest.fixture(scope="session")
def room_cloud() -> npt.NDArray[np.float64]:
    """The room's scan points."""
    return room_with_wall()


@pytest.fixture(scope="session")
def room_grid(room_cloud: npt.NDArray[np.float64]) -> OccupancyGrid:
    """The room at 0.2 m with 0.4 m clearance."""
    return OccupancyGrid.from_points(room_cloud, GridConfig(resolution_m=0.2, clearance_m=0.4))


@pytest.fixture(scope="session")
def room_planner(room_grid: OccupancyGrid) -> PathPlanner:
    """A roadmap over the room."""
    return PathPlanner(room_grid)


def free_udp_port() -> int:
    """A UDP port nobody holds right now on localhost."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def mavlink_msgid(datagram: bytes) -> int:
    """Message id of a MAVLink 2 (or 1) datagram's first packet; -1 if it is not MAVLink."""
    if len(datagram) >= 10 and datagram[0] == 0xFD:
        return int.from_bytes(datagram[7:10], "little")
    if len(datagram) >= 6 and datagram[0] == 0xFE:
        return int(datagram[5])
    return -1


class UdpRelay:
    """Man in the middle between the SITL and a client: forwards both ways, drops what ``drop`` says.

    The SITL sends to ``vehicle_port``; the relay passes it on to ``client_port`` and sends the
    client's replies back to the SITL. ``drop(direction, msgid)`` (direction ``"down"`` from
    the vehicle, ``"up"`` to it) returning True discards a datagram; ``blackout`` drops all.
    """

    def __init__(self, vehicle_port: int, client_port: int, drop: Callable[[str, int], bool] | None = None) -> None:
        self.vehicle_port = vehicle_port
        self.client_port = client_port
        self.drop = drop or (lambda _d, _m: False)
        self.blackout = threading.Event()
        self.dropped: list[tuple[str, int]] = []
        self._stop = threading.Event()
        self._vehicle_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._vehicle_side.bind(("127.0.0.1", vehicle_port))
        self._client_side = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self._client_side.bind(("127.0.0.1", 0))
        self._vehicle_addr: tuple[str, int] | None = None
        self._thread = threading.Thread(target=self._run, daemon=True)

    def __enter__(self) -> UdpRelay:
        self._thread.start()
        return self

    def __exit__(self, *exc: object) -> None:
        self._stop.set()
        self._thread.join(timeout=2.0)
        self._vehicle_side.close()
        self._client_side.close()

    def _run(self) -> None:
        socks = [self._vehicle_side, self._client_side]
        while not self._stop.is_set():
            ready, _, _ = select.select(socks, [], [], 0.05)
            for sock in ready:
                try:
                    data, addr = sock.recvfrom(65535)
                except OSError:
                    continue
                down = sock is self._vehicle_side
                if down:
                    self._vehicle_addr = addr
                direction = "down" if down else "up"
                msgid = mavlink_msgid(data)
                if self.blackout.is_set() or self.drop(direction, msgid):
                    self.dropped.append((direction, msgid))
                    continue
                try:
                    if down:
                        self._client_side.sendto(data, ("127.0.0.1", self.client_port))
                    elif self._vehicle_addr is not None:
                        self._vehicle_side.sendto(data, self._vehicle_addr)
                except OSError:
                    pass


@pytest.fixture
def sitl_factory() -> Iterator[Callable[..., tuple[int, subprocess.Popen[bytes]]]]:
    """Start ``uav_sitl`` processes (no ROS, no LiDAR, open space) sending to a fresh UDP port."""
    procs: list[subprocess.Popen[bytes]] = []

    def start(*extra: str, spawn: str = "1,1,0", speed_factor: float = 8.0, port: int | None = None) -> tuple[int, subprocess.Popen[bytes]]:
        port = port or free_udp_port()
        cmd = [
            sys.executable, "-m", "uav_sim_bridge.sitl", "--no-ros", "--no-lidar",
            "--speed-factor", str(speed_factor), "--ports", str(port), "--spawn", spawn,
            "--log-level", "WARNING", *extra,
        ]
        proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
        procs.append(proc)
        return port, proc

    yield start
    for proc in procs:
        proc.terminate()
        try:
            proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            proc.kill()
            proc.wait()


@pytest.fixture
def relay_factory() -> Iterator[Callable[..., UdpRelay]]:
    """Build running :class:`UdpRelay` instances (vehicle port, client port, drop rule); closed after the test."""
    relays: list[UdpRelay] = []

    def make(vehicle_port: int, client_port: int, drop: Callable[[str, int], bool] | None = None) -> UdpRelay:
        relay = UdpRelay(vehicle_port, client_port, drop).__enter__()
        relays.append(relay)
        return relay

    yield make
    for relay in relays:
        relay.__exit__(None, None, None)


@pytest.fixture
def udp_port() -> Callable[[], int]:
    """A function returning a free localhost UDP port."""
    return free_udp_port
