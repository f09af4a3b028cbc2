"""Mission protocol, vehicle side: upload, download, clear, with PX4's timeouts and retries.

Upload: MISSION_COUNT -> MISSION_REQUEST_INT(0..n-1) <- MISSION_ITEM_INT -> MISSION_ACK.
A request unanswered for ``retry_timeout_s`` is re-sent, up to ``max_retries`` times, then the
transfer is abandoned with MAV_MISSION_OPERATION_CANCELLED (wall-clock time: link timing,
unlike flight timing which runs on the sim clock). Items are validated when they arrive.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

from pymavlink.dialects.v20 import common as mavlink

__all__ = ["SUPPORTED_MISSION_COMMANDS", "MissionItem", "MissionStore", "MissionTransfer"]

_LOG = logging.getLogger("uav_sitl.mission")

#: Mission commands this SITL flies (everything else is refused with MAV_MISSION_UNSUPPORTED).
SUPPORTED_MISSION_COMMANDS = frozenset({
    mavlink.MAV_CMD_NAV_WAYPOINT,
    mavlink.MAV_CMD_NAV_TAKEOFF,
    mavlink.MAV_CMD_NAV_LAND,
    mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH,
    mavlink.MAV_CMD_NAV_LOITER_TIME,
    mavlink.MAV_CMD_DO_CHANGE_SPEED,
})

_GLOBAL_FRAMES = frozenset({
    mavlink.MAV_FRAME_GLOBAL,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT,
    mavlink.MAV_FRAME_GLOBAL_INT,
    mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
})
_SUPPORTED_FRAMES = _GLOBAL_FRAMES | {mavlink.MAV_FRAME_MISSION, mavlink.MAV_FRAME_LOCAL_NED}


@dataclass(frozen=True)
class MissionItem:
    """One stored item, as MISSION_ITEM_INT carries it (x, y: degE7 or, in LOCAL_NED, m * 1e4)."""

    seq: int
    frame: int
    command: int
    current: int
    autocontinue: int
    param1: float
    param2: float
    param3: float
    param4: float
    x: int
    y: int
    z: float
    mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION

    @property
    def is_global(self) -> bool:
        """Whether x/y are latitude/longitude in degE7."""
        return self.frame in _GLOBAL_FRAMES

    @property
    def relative_alt(self) -> bool:
        """Whether z is relative to home (else AMSL for global, NED down-negated for local)."""
        return self.frame in (mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT)

    def to_message(self, target_system: int, target_component: int) -> mavlink.MAVLink_mission_item_int_message:
        """The MISSION_ITEM_INT that sends this item back (mission download)."""
        return mavlink.MAVLink_mission_item_int_message(
            target_system, target_component, self.seq, self.frame, self.command, self.current,
            self.autocontinue, self.param1, self.param2, self.param3, self.param4,
            self.x, self.y, self.z, self.mission_type,
        )


def _validate(item: MissionItem) -> int:
    """MAV_MISSION_RESULT for one arriving item (ACCEPTED if PX4 would take it)."""
    if item.command not in SUPPORTED_MISSION_COMMANDS:
        return mavlink.MAV_MISSION_UNSUPPORTED
    if item.frame not in _SUPPORTED_FRAMES:
        return mavlink.MAV_MISSION_UNSUPPORTED_FRAME
    if item.is_global and item.command != mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
        if not (-90e7 <= item.x <= 90e7):
            return mavlink.MAV_MISSION_INVALID_PARAM5_X
        if not (-180e7 <= item.y <= 180e7):
            return mavlink.MAV_MISSION_INVALID_PARAM6_Y
    if not math.isfinite(item.z) and item.command in (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_TAKEOFF):
        return mavlink.MAV_MISSION_INVALID_PARAM7
    if item.command == mavlink.MAV_CMD_NAV_WAYPOINT and (item.param1 < 0.0 or item.param2 < 0.0):
        return mavlink.MAV_MISSION_INVALID_PARAM1 if item.param1 < 0.0 else mavlink.MAV_MISSION_INVALID_PARAM2
    return mavlink.MAV_MISSION_ACCEPTED


class MissionStore:
    """The vehicle's missions by MAV_MISSION_TYPE; ``version`` bumps on every change."""

    def __init__(self) -> None:
        self.items: dict[int, list[MissionItem]] = {}
        self.version = 0

    def get(self, mission_type: int = mavlink.MAV_MISSION_TYPE_MISSION) -> list[MissionItem]:
        """Items of one type, in sequence order."""
        return self.items.get(mission_type, [])

    def replace(self, mission_type: int, items: list[MissionItem]) -> None:
        """Store a completed upload."""
        self.items[mission_type] = items
        self.version += 1

    def clear(self, mission_type: int) -> None:
        """MISSION_CLEAR_ALL (MAV_MISSION_TYPE_ALL clears every type)."""
        if mission_type == mavlink.MAV_MISSION_TYPE_ALL:
            self.items.clear()
        else:
            self.items.pop(mission_type, None)
        self.version += 1


Send = Callable[[object], None]


@dataclass
class _Upload:
    mission_type: int
    count: int
    items: list[MissionItem]
    partner: tuple[int, int]
    last_request_s: float
    retries: int = 0


class MissionTransfer:
    """Mission protocol state machine for one vehicle; feed it messages, call :meth:`poll`."""

    def __init__(self, store: MissionStore, *, retry_timeout_s: float = 0.25, max_retries: int = 8,
                 clock: Callable[[], float] = time.monotonic) -> None:
        self.store = store
        self.retry_timeout_s = retry_timeout_s
        self.max_retries = max_retries
        self._clock = clock
        self._upload: _Upload | None = None

    @property
    def uploading(self) -> bool:
        """Whether an upload is in progress."""
        return self._upload is not None

    def handle(self, msg: object, send: Send) -> bool:
        """Process one mission-protocol message; ``False`` if it is not one."""
        kind = msg.get_type()  # type: ignore[attr-defined]
        handler = {
            "MISSION_COUNT": self._on_count,
            "MISSION_ITEM_INT": self._on_item,
            "MISSION_ITEM": self._on_item,
            "MISSION_REQUEST_LIST": self._on_request_list,
            "MISSION_REQUEST_INT": self._on_request,
            "MISSION_REQUEST": self._on_request,
            "MISSION_CLEAR_ALL": self._on_clear,
            "MISSION_ACK": self._on_ack,
        }.get(kind)
        if handler is None:
            return False
        handler(msg, send)
        return True

    def poll(self, send: Send) -> None:
        """Re-send an unanswered item request, or give the upload up after ``max_retries``."""
        up = self._upload
        if up is None or self._clock() - up.last_request_s < self.retry_timeout_s:
            return
        if up.retries >= self.max_retries:
            _LOG.warning("mission upload timed out waiting for item %d of %d", len(up.items), up.count)
            send(mavlink.MAVLink_mission_ack_message(*up.partner, mavlink.MAV_MISSION_OPERATION_CANCELLED,
                                                     up.mission_type))
            self._upload = None
            return
        up.retries += 1
        self._request(up, send)

    def _request(self, up: _Upload, send: Send) -> None:
        up.last_request_s = self._clock()
        send(mavlink.MAVLink_mission_request_int_message(*up.partner, len(up.items), up.mission_type))

    def _on_count(self, msg: object, send: Send) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())  # type: ignore[attr-defined]
        mission_type = int(getattr(msg, "mission_type", 0))
        count = int(msg.count)  # type: ignore[attr-defined]
        if count == 0:
            self.store.replace(mission_type, [])
            self._upload = None
            send(mavlink.MAVLink_mission_ack_message(*partner, mavlink.MAV_MISSION_ACCEPTED, mission_type))
            return
        if count > 1000:
            send(mavlink.MAVLink_mission_ack_message(*partner, mavlink.MAV_MISSION_NO_SPACE, mission_type))
            return
        self._upload = _Upload(mission_type, count, [], partner, self._clock())
        _LOG.info("mission upload of %d items started", count)
        self._request(self._upload, send)

    def _on_item(self, msg: object, send: Send) -> None:
        up = self._upload
        partner = (msg.get_srcSystem(), msg.get_srcComponent())  # type: ignore[attr-defined]
        mission_type = int(getattr(msg, "mission_type", 0))
        if up is None or mission_type != up.mission_type:
            send(mavlink.MAVLink_mission_ack_message(*partner, mavlink.MAV_MISSION_DENIED, mission_type))
            return
        seq = int(msg.seq)  # type: ignore[attr-defined]
        if seq != len(up.items):
            if seq < len(up.items):
                return  # a duplicate of an item we already have: our next request is on its way
            send(mavlink.MAVLink_mission_ack_message(*partner, mavlink.MAV_MISSION_INVALID_SEQUENCE, mission_type))
            self._upload = None
            return
        is_int = msg.get_type() == "MISSION_ITEM_INT"  # type: ignore[attr-defined]
        x, y = msg.x, msg.y  # type: ignore[attr-defined]
        if not is_int:
            scale = 1e7 if int(msg.frame) in _GLOBAL_FRAMES else 1e4  # type: ignore[attr-defined]
            x, y = round(x * scale), round(y * scale)
        item = MissionItem(
            seq, int(msg.frame), int(msg.command), int(msg.current), int(msg.autocontinue),  # type: ignore[attr-defined]
            float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4),  # type: ignore[attr-defined]
            int(x), int(y), float(msg.z), mission_type,  # type: ignore[attr-defined]
        )
        result = _validate(item)
        if result != mavlink.MAV_MISSION_ACCEPTED:
            _LOG.warning("mission item %d refused (MAV_MISSION_RESULT %d)", seq, result)
            send(mavlink.MAVLink_mission_ack_message(*partner, result, mission_type))
            self._upload = None
            return
        up.items.append(item)
        up.retries = 0
        if len(up.items) < up.count:
            self._request(up, send)
            return
        self.store.replace(mission_type, up.items)
        self._upload = None
        _LOG.info("mission of %d items accepted", up.count)
        send(mavlink.MAVLink_mission_ack_message(*partner, mavlink.MAV_MISSION_ACCEPTED, mission_type))

    def _on_request_list(self, msg: object, send: Send) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())  # type: ignore[attr-defined]
        mission_type = int(getattr(msg, "mission_type", 0))
        items = self.store.get(mission_type)
        send(mavlink.MAVLink_mission_count_message(*partner, len(items), mission_type))

    def _on_request(self, msg: object, send: Send) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())  # type: ignore[attr-defined]
        mission_type = int(getattr(msg, "mission_type", 0))
        items = self.store.get(mission_type)
        seq = int(msg.seq)  # type: ignore[attr-defined]
        if not 0 <= seq < len(items):
            send(mavlink.MAVLink_mission_ack_message(*partner, mavlink.MAV_MISSION_INVALID_SEQUENCE, mission_type))
            return
        item = items[seq]
        if msg.get_type() == "MISSION_REQUEST_INT":  # type: ignore[attr-defined]
            send(item.to_message(*partner))
            return
        scale = 1e7 if item.is_global else 1e4
        send(mavlink.MAVLink_mission_item_message(
            *partner, item.seq, item.frame, item.command, item.current, item.autocontinue,
            item.param1, item.param2, item.param3, item.param4, item.x / scale, item.y / scale, item.z,
            mission_type))

    def _on_clear(self, msg: object, send: Send) -> None:
        partner = (msg.get_srcSystem(), msg.get_srcComponent())  # type: ignore[attr-defined]
        mission_type = int(getattr(msg, "mission_type", 0))
        self._upload = None
        self.store.clear(mission_type)
        _LOG.info("missions cleared (type %d)", mission_type)
        send(mavlink.MAVLink_mission_ack_message(*partner, mavlink.MAV_MISSION_ACCEPTED, mission_type))

    def _on_ack(self, msg: object, send: Send) -> None:
        """The end of a download; nothing to do."""
