"""A MAVLink 2 connection to one vehicle: heartbeats both ways, message fan-out and link-loss detection.

Connection URLs are pymavlink's: ``udpin:0.0.0.0:14540`` (listen; PX4's companion port),
``udpout:HOST:PORT``, ``tcp:HOST:PORT``, or a serial device ``/dev/ttyACM0:921600``.
A reader thread receives everything, remembers the newest message of each type and hands
copies to subscribers; a heartbeat thread announces us as an onboard computer at 1 Hz.
"""

from __future__ import annotations

import os

os.environ.setdefault("MAVLINK20", "1")

import queue
import threading
import time
from collections.abc import Iterable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from types import TracebackType
from typing import Any

from pymavlink import mavutil

from uav_sim_bridge.flight.errors import LinkError

__all__ = ["LinkConfig", "MavlinkLink", "mavlink"]

#: The pymavlink dialect module (message classes and enums).
mavlink: Any = mavutil.mavlink


@dataclass(frozen=True)
class LinkConfig:
    """Where to connect, who we are on the link, and when a silent vehicle counts as lost."""

    url: str = "udpin:0.0.0.0:14540"
    source_system: int = 245
    source_component: int = 191
    heartbeat_rate_hz: float = 1.0
    link_timeout_s: float = 3.0
    baud: int = 921600

    def __post_init__(self) -> None:
        if not self.url:
            raise ValueError("url must not be empty")
        if not 1 <= self.source_system <= 255:
            raise ValueError(f"source_system must be 1..255, got {self.source_system}")
        if not 0 <= self.source_component <= 255:
            raise ValueError(f"source_component must be 0..255, got {self.source_component}")
        if not self.heartbeat_rate_hz > 0.0:
            raise ValueError(f"heartbeat_rate_hz must be > 0, got {self.heartbeat_rate_hz}")
        if not self.link_timeout_s > 0.0:
            raise ValueError(f"link_timeout_s must be > 0, got {self.link_timeout_s}")


def _is_vehicle_heartbeat(msg: Any) -> bool:
    return (
        msg.get_type() == "HEARTBEAT"
        and msg.type != mavlink.MAV_TYPE_GCS
        and msg.autopilot != mavlink.MAV_AUTOPILOT_INVALID
    )


class MavlinkLink:
    """Context manager owning the socket/serial port and its reader and heartbeat threads."""

    def __init__(self, config: LinkConfig | None = None) -> None:
        self.config = config or LinkConfig()
        self._conn: Any = None
        self._send_lock = threading.Lock()
        self._state_lock = threading.Lock()
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._latest: dict[str, Any] = {}
        self._subscribers: list[tuple[frozenset[str], queue.Queue[Any]]] = []
        self._last_heartbeat_s: float | None = None
        self._heartbeat_event = threading.Event()
        self.target_system = 0
        self.target_component = 0
        self.messages_received = 0
        self.link_losses = 0
        self._lost = False

    def __enter__(self) -> MavlinkLink:
        self.open()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def open(self) -> None:
        """Open the connection and start the reader and heartbeat threads."""
        try:
            self._conn = mavutil.mavlink_connection(
                self.config.url,
                baud=self.config.baud,
                source_system=self.config.source_system,
                source_component=self.config.source_component,
                autoreconnect=True,
            )
        except (OSError, ValueError) as exc:
            raise LinkError(f"cannot open MAVLink connection {self.config.url!r}: {exc}") from exc
        self._conn.mav.robust_parsing = True
        self._stop.clear()
        for target, name in ((self._read_loop, "mavlink-read"), (self._heartbeat_loop, "mavlink-heartbeat")):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)

    def close(self) -> None:
        """Stop the threads and release the connection."""
        self._stop.set()
        for thread in self._threads:
            thread.join(timeout=2.0)
        self._threads.clear()
        if self._conn is not None:
            conn, self._conn = self._conn, None
            conn.close()

    def _read_loop(self) -> None:
        while not self._stop.is_set():
            try:
                msg = self._conn.recv_match(blocking=True, timeout=0.05)
            except (OSError, ValueError):
                time.sleep(0.05)
                continue
            if msg is None or msg.get_type() == "BAD_DATA":
                continue
            self._dispatch(msg)

    def _dispatch(self, msg: Any) -> None:
        kind = msg.get_type()
        with self._state_lock:
            self.messages_received += 1
            self._latest[kind] = msg
            if _is_vehicle_heartbeat(msg):
                if self.target_system == 0:
                    self.target_system = msg.get_srcSystem()
                    self.target_component = msg.get_srcComponent()
                if msg.get_srcSystem() == self.target_system:
                    self._latest["_VEHICLE_HEARTBEAT"] = msg
                    self._last_heartbeat_s = time.monotonic()
                    self._lost = False
                    self._heartbeat_event.set()
            subscribers = list(self._subscribers)
        for kinds, q in subscribers:
            if kind in kinds:
                q.put(msg)

    def _heartbeat_loop(self) -> None:
        period = 1.0 / self.config.heartbeat_rate_hz
        while not self._stop.wait(0.0):
            self.send(
                "heartbeat_send",
                mavlink.MAV_TYPE_ONBOARD_CONTROLLER,
                mavlink.MAV_AUTOPILOT_INVALID,
                0,
                0,
                mavlink.MAV_STATE_ACTIVE,
            )
            self._stop.wait(period)

    def send(self, method: str, *args: Any) -> None:
        """Send one message by its pymavlink ``*_send`` method name; quietly dropped while closed."""
        with self._send_lock:
            if self._conn is None:
                return
            try:
                getattr(self._conn.mav, method)(*args)
            except OSError:
                pass

    @contextmanager
    def subscribe(self, kinds: Iterable[str]) -> Iterator[queue.Queue[Any]]:
        """A queue receiving every message of the given types while the ``with`` block runs."""
        entry = (frozenset(kinds), queue.Queue())
        with self._state_lock:
            self._subscribers.append(entry)
        try:
            yield entry[1]
        finally:
            with self._state_lock:
                self._subscribers.remove(entry)

    def latest(self, kind: str) -> Any | None:
        """The newest message of a type, or ``None`` if none has arrived."""
        with self._state_lock:
            return self._latest.get(kind)

    def wait_heartbeat(self, timeout_s: float) -> Any:
        """Block until the vehicle's first heartbeat; raise :class:`LinkError` on timeout."""
        if not self._heartbeat_event.wait(timeout_s):
            raise LinkError(f"no vehicle heartbeat on {self.config.url} within {timeout_s} s")
        return self.latest("HEARTBEAT")

    @property
    def heartbeat_age_s(self) -> float:
        """Seconds since the vehicle's last heartbeat (infinite before the first)."""
        with self._state_lock:
            last = self._last_heartbeat_s
        return float("inf") if last is None else time.monotonic() - last

    @property
    def alive(self) -> bool:
        """Whether the vehicle's heartbeat is fresher than ``link_timeout_s``; counts each loss once."""
        ok = self.heartbeat_age_s < self.config.link_timeout_s
        with self._state_lock:
            if not ok and not self._lost and self._last_heartbeat_s is not None:
                self._lost = True
                self.link_losses += 1
        return ok

    def vehicle_heartbeat(self) -> Any | None:
        """The newest heartbeat of the vehicle we follow (never our own or a GCS's)."""
        with self._state_lock:
            return self._latest.get("_VEHICLE_HEARTBEAT")
