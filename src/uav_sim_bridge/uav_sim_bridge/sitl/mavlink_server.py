"""MAVLink 2 over UDP, vehicle side, laid out like PX4 SITL's links.

Each link binds a local UDP port and sends to a remote port on ``remote_host`` (PX4: 14580 ->
14540 for the companion/offboard API, 18570 -> 14550 for the GCS). When a packet arrives the
link answers to its sender's address from then on, as PX4 does. Both links carry everything.
"""

from __future__ import annotations

import logging
import socket
from dataclasses import dataclass
from types import TracebackType

from pymavlink.dialects.v20 import common as mavlink

from uav_sim_bridge.sitl.errors import SitlError

__all__ = ["DEFAULT_LINKS", "LinkConfig", "MavlinkServer", "parse_links"]

_LOG = logging.getLogger("uav_sitl.mavlink")


@dataclass(frozen=True)
class LinkConfig:
    """One UDP link: the vehicle sends to ``remote_host:remote_port`` from ``local_port`` (0: any)."""

    remote_port: int
    local_port: int = 0
    remote_host: str = "127.0.0.1"

    def __post_init__(self) -> None:
        if not 0 < self.remote_port < 65536 or not 0 <= self.local_port < 65536:
            raise ValueError(f"bad UDP ports remote {self.remote_port} local {self.local_port}")


#: PX4 SITL instance 0: offboard API and GCS links.
DEFAULT_LINKS = (LinkConfig(14540, 14580), LinkConfig(14550, 18570))


def parse_links(text: str, remote_host: str = "127.0.0.1") -> tuple[LinkConfig, ...]:
    """``REMOTE[:LOCAL],...`` (e.g. ``14540:14580,14550:18570``) to link configurations."""
    links = []
    for part in text.split(","):
        part = part.strip()
        if not part:
            continue
        try:
            remote, _, local = part.partition(":")
            links.append(LinkConfig(int(remote), int(local) if local else 0, remote_host))
        except ValueError as exc:
            raise SitlError(f"--ports wants REMOTE[:LOCAL],... got {part!r}: {exc}") from exc
    if not links:
        raise SitlError("--ports names no link")
    return tuple(links)


class _Link:
    def __init__(self, config: LinkConfig, system_id: int, component_id: int) -> None:
        self.config = config
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, 1 << 20)
        try:
            self.sock.bind(("0.0.0.0", config.local_port))
        except OSError as exc:
            self.sock.close()
            raise SitlError(f"cannot bind UDP port {config.local_port}: {exc}") from exc
        self.sock.setblocking(False)
        self.remote = (config.remote_host, config.remote_port)
        self.mav = mavlink.MAVLink(None, srcSystem=system_id, srcComponent=component_id)
        self.mav.robust_parsing = True
        self.sent = 0
        self.received = 0


class MavlinkServer:
    """The vehicle's MAVLink links (a context manager that closes its sockets)."""

    def __init__(self, links: tuple[LinkConfig, ...] = DEFAULT_LINKS, system_id: int = 1, component_id: int = 1) -> None:
        self._links = [_Link(cfg, system_id, component_id) for cfg in links]
        self.system_id = system_id
        self.component_id = component_id
        for link in self._links:
            _LOG.info("MAVLink link udp %s:%d -> %s:%d", "0.0.0.0", link.sock.getsockname()[1], *link.remote)

    def __enter__(self) -> MavlinkServer:
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def close(self) -> None:
        """Close every socket."""
        for link in self._links:
            link.sock.close()

    @property
    def local_ports(self) -> list[int]:
        """The bound local port of each link."""
        return [link.sock.getsockname()[1] for link in self._links]

    @property
    def counters(self) -> dict[str, int]:
        """Messages sent and received over all links."""
        return {"sent": sum(lk.sent for lk in self._links), "received": sum(lk.received for lk in self._links)}

    def receive(self) -> list[tuple[int, object]]:
        """Every message waiting on any link, as (link index, pymavlink message)."""
        out: list[tuple[int, object]] = []
        for index, link in enumerate(self._links):
            while True:
                try:
                    data, address = link.sock.recvfrom(65536)
                except (BlockingIOError, InterruptedError):
                    break
                except OSError:
                    break  # e.g. ICMP port unreachable from a client that went away
                link.remote = address
                try:
                    messages = link.mav.parse_buffer(data) or []
                except mavlink.MAVError as exc:
                    _LOG.debug("dropping a bad packet from %s: %s", address, exc)
                    continue
                for msg in messages:
                    if msg.get_type() != "BAD_DATA":
                        link.received += 1
                        out.append((index, msg))
        return out

    def send(self, msg: object, link: int | None = None) -> None:
        """Send on one link, or on all when ``link`` is None (lost packets are not errors: UDP)."""
        targets = self._links if link is None else [self._links[link]]
        for lk in targets:
            try:
                lk.sock.sendto(msg.pack(lk.mav), lk.remote)  # type: ignore[attr-defined]
                lk.sent += 1
            except OSError:
                pass
