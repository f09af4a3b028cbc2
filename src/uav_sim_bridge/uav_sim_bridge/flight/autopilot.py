"""Autopilot dialects over a :class:`MavlinkLink`: PX4 and ArduPilot modes, arming, setpoints, missions.

The dialect comes from the HEARTBEAT ``autopilot`` field. Every state change is confirmed from
what the vehicle reports (HEARTBEAT ``custom_mode`` and armed flag), retried, and never trusted
from a COMMAND_ACK alone; an ACK with a refusal raises :class:`AutopilotRejectedError` naming
the command and the MAV_RESULT. Mission upload answers both MISSION_REQUEST_INT and the older
MISSION_REQUEST, and resends MISSION_COUNT or the last item when a request does not come.
"""

from __future__ import annotations

import enum
import math
import queue
import time
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_sim_bridge.flight.errors import AutopilotRejectedError, LinkError, MissionUploadError
from uav_sim_bridge.flight.mavlink_link import MavlinkLink, mavlink
from uav_sim_bridge.flight.mission import GlobalWaypoint
from uav_sim_bridge.sitl.frames import (
    GeodeticReference,
    MapFrame,
    enu_to_ned,
    ned_to_enu,
    quat_ned_frd_to_enu_flu,
    yaw_enu_to_ned,
)
from uav_sim_bridge.sitl.px4_modes import FlightMode, decode_custom_mode

__all__ = ["Autopilot", "AutopilotConfig", "Dialect", "Role", "Telemetry"]


class Dialect(enum.Enum):
    """Which autopilot family the vehicle runs."""

    PX4 = "px4"
    ARDUPILOT = "ardupilot"


class Role(enum.Enum):
    """What a mode is for, independent of how each autopilot names it."""

    OFFBOARD = "offboard"
    MISSION = "mission"
    HOLD = "hold"
    RTL = "rtl"
    LAND = "land"


_PX4_ROLES = {
    Role.OFFBOARD: FlightMode.OFFBOARD,
    Role.MISSION: FlightMode.AUTO_MISSION,
    Role.HOLD: FlightMode.AUTO_LOITER,
    Role.RTL: FlightMode.AUTO_RTL,
    Role.LAND: FlightMode.AUTO_LAND,
}
#: ArduCopter custom modes.
_COPTER_MODES = {"STABILIZE": 0, "ALT_HOLD": 2, "AUTO": 3, "GUIDED": 4, "LOITER": 5, "RTL": 6, "LAND": 9, "BRAKE": 17}
_AP_ROLES = {Role.OFFBOARD: 4, Role.MISSION: 3, Role.HOLD: 5, Role.RTL: 6, Role.LAND: 9}

#: SET_POSITION_TARGET_LOCAL_NED type_mask: use position, velocity and yaw; ignore accel and yaw rate.
_POS_VEL_YAW_MASK = (
    mavlink.POSITION_TARGET_TYPEMASK_AX_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AY_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_AZ_IGNORE
    | mavlink.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
)


def _result_name(result: int) -> str:
    entry = mavlink.enums["MAV_RESULT"].get(result)
    return entry.name if entry is not None else f"MAV_RESULT {result}"


@dataclass(frozen=True)
class AutopilotConfig:
    """Timeouts and retries of commands, mode changes and mission uploads."""

    command_timeout_s: float = 1.5
    command_retries: int = 3
    mode_confirm_timeout_s: float = 3.0
    mission_item_timeout_s: float = 1.5
    mission_retries: int = 5

    def __post_init__(self) -> None:
        for name in ("command_timeout_s", "mode_confirm_timeout_s", "mission_item_timeout_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        for name in ("command_retries", "mission_retries"):
            if getattr(self, name) < 0:
                raise ValueError(f"{name} must be >= 0, got {getattr(self, name)}")


@dataclass(frozen=True)
class Telemetry:
    """The vehicle as last reported, in map ENU: position (m), velocity (m/s), attitude (w, x, y, z)."""

    position_map_m: npt.NDArray[np.float64]
    velocity_map_mps: npt.NDArray[np.float64]
    orientation_wxyz: npt.NDArray[np.float64]
    time_boot_ms: int
    armed: bool
    mode: str
    battery_pct: float
    landed: bool


class Autopilot:
    """One vehicle's command surface, speaking its dialect over a shared link."""

    def __init__(self, link: MavlinkLink, frame: MapFrame, config: AutopilotConfig | None = None) -> None:
        self.link = link
        self.frame = frame
        self.config = config or AutopilotConfig()

    # -- identity and state -------------------------------------------------------------------
    @property
    def dialect(self) -> Dialect:
        """PX4 or ArduPilot, from the vehicle's HEARTBEAT."""
        hb = self.link.vehicle_heartbeat()
        if hb is None:
            raise LinkError("no vehicle heartbeat yet")
        if hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
            return Dialect.ARDUPILOT
        return Dialect.PX4

    def custom_mode(self, role: Role) -> int:
        """HEARTBEAT ``custom_mode`` the vehicle reports in that role."""
        if self.dialect is Dialect.ARDUPILOT:
            return _AP_ROLES[role]
        return _PX4_ROLES[role].custom_mode

    def mode_name(self, heartbeat: Any | None = None) -> str:
        """Human name of the current (or given heartbeat's) mode, e.g. ``OFFBOARD``, ``GUIDED``."""
        hb = heartbeat if heartbeat is not None else self.link.vehicle_heartbeat()
        if hb is None:
            return "UNKNOWN"
        if hb.autopilot == mavlink.MAV_AUTOPILOT_ARDUPILOTMEGA:
            names = {v: k for k, v in _COPTER_MODES.items()}
            return names.get(hb.custom_mode, f"MODE_{hb.custom_mode}")
        try:
            return decode_custom_mode(hb.custom_mode).label
        except ValueError:
            return f"MODE_{hb.custom_mode:#x}"

    def in_role(self, role: Role) -> bool:
        """Whether the vehicle's last heartbeat shows the mode of that role."""
        hb = self.link.vehicle_heartbeat()
        return hb is not None and hb.custom_mode == self.custom_mode(role)

    @property
    def armed(self) -> bool:
        """Armed flag from the last heartbeat."""
        hb = self.link.vehicle_heartbeat()
        return hb is not None and bool(hb.base_mode & mavlink.MAV_MODE_FLAG_SAFETY_ARMED)

    def telemetry(self) -> Telemetry | None:
        """Latest position, velocity and attitude in map ENU (``None`` before LOCAL_POSITION_NED)."""
        lp = self.link.latest("LOCAL_POSITION_NED")
        if lp is None:
            return None
        att = self.link.latest("ATTITUDE_QUATERNION")
        q = np.array([1.0, 0.0, 0.0, 0.0]) if att is None else np.array([att.q1, att.q2, att.q3, att.q4])
        sys_status = self.link.latest("SYS_STATUS")
        battery = float("nan") if sys_status is None or sys_status.battery_remaining < 0 else float(sys_status.battery_remaining)
        ext = self.link.latest("EXTENDED_SYS_STATE")
        landed = ext is not None and ext.landed_state == mavlink.MAV_LANDED_STATE_ON_GROUND
        return Telemetry(
            position_map_m=self.frame.ned_to_map([lp.x, lp.y, lp.z]),
            velocity_map_mps=ned_to_enu([lp.vx, lp.vy, lp.vz]),
            orientation_wxyz=quat_ned_frd_to_enu_flu(q),
            time_boot_ms=int(lp.time_boot_ms),
            armed=self.armed,
            mode=self.mode_name(),
            battery_pct=battery,
            landed=landed,
        )

    # -- commands -------------------------------------------------------------------------------
    def command_long(self, command: int, params: Sequence[float] = (), *, accept_in_progress: bool = True) -> int:
        """Send COMMAND_LONG, retrying with a rising ``confirmation`` until an ACK; raise on refusal."""
        p = list(params) + [0.0] * (7 - len(params))
        with self.link.subscribe(["COMMAND_ACK"]) as acks:
            for attempt in range(self.config.command_retries + 1):
                self.link.send(
                    "command_long_send",
                    self.link.target_system,
                    self.link.target_component,
                    command,
                    attempt,
                    *p,
                )
                deadline = time.monotonic() + self.config.command_timeout_s
                while (left := deadline - time.monotonic()) > 0:
                    try:
                        ack = acks.get(timeout=left)
                    except queue.Empty:
                        break
                    if ack.command != command:
                        continue
                    if ack.result == mavlink.MAV_RESULT_ACCEPTED or (
                        accept_in_progress and ack.result == mavlink.MAV_RESULT_IN_PROGRESS
                    ):
                        return int(ack.result)
                    name = mavlink.enums["MAV_CMD"][command].name if command in mavlink.enums["MAV_CMD"] else command
                    raise AutopilotRejectedError(f"autopilot rejected {name}: {_result_name(ack.result)}")
        raise LinkError(f"no COMMAND_ACK for command {command} after {self.config.command_retries + 1} tries")

    def set_mode(self, role: Role) -> None:
        """Switch mode and wait until the heartbeat shows it; retried, raises when refused or unconfirmed."""
        want = self.custom_mode(role)
        if self.dialect is Dialect.ARDUPILOT:
            params = [float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(want)]
        else:
            mode = _PX4_ROLES[role]
            params = [float(mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED), float(mode.main_mode), float(mode.sub_mode)]
        for _ in range(self.config.command_retries + 1):
            if self._await_heartbeat(lambda hb: hb.custom_mode == want, 0.0):
                return
            try:
                self.command_long(mavlink.MAV_CMD_DO_SET_MODE, params)
            except AutopilotRejectedError as exc:
                raise AutopilotRejectedError(f"mode change to {role.value} ({self._mode_label(role)}) refused: {exc}") from exc
            if self._await_heartbeat(lambda hb: hb.custom_mode == want, self.config.mode_confirm_timeout_s):
                return
        raise AutopilotRejectedError(
            f"mode change to {role.value} ({self._mode_label(role)}) acknowledged but never shown in HEARTBEAT"
        )

    def _mode_label(self, role: Role) -> str:
        if self.dialect is Dialect.ARDUPILOT:
            return {v: k for k, v in _COPTER_MODES.items()}[_AP_ROLES[role]]
        return _PX4_ROLES[role].label

    def _await_heartbeat(self, predicate: Any, timeout_s: float) -> bool:
        hb = self.link.vehicle_heartbeat()
        if hb is not None and predicate(hb):
            return True
        deadline = time.monotonic() + timeout_s
        with self.link.subscribe(["HEARTBEAT"]) as beats:
            while (left := deadline - time.monotonic()) > 0:
                try:
                    hb = beats.get(timeout=left)
                except queue.Empty:
                    return False
                if hb.get_srcSystem() == self.link.target_system and predicate(hb):
                    return True
        return False

    def arm(self, arm: bool = True) -> None:
        """Arm (or disarm) and wait for the heartbeat's armed flag."""
        flag = mavlink.MAV_MODE_FLAG_SAFETY_ARMED
        for _ in range(self.config.command_retries + 1):
            self.command_long(mavlink.MAV_CMD_COMPONENT_ARM_DISARM, [1.0 if arm else 0.0])
            if self._await_heartbeat(lambda hb: bool(hb.base_mode & flag) == arm, self.config.mode_confirm_timeout_s):
                return
        raise AutopilotRejectedError(f"{'arming' if arm else 'disarming'} acknowledged but never shown in HEARTBEAT")

    def takeoff(self, height_m: float) -> None:
        """ArduPilot GUIDED take-off to a height above home (PX4 takes off from offboard setpoints)."""
        self.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, [0, 0, 0, math.nan, math.nan, math.nan, height_m])

    def land(self) -> None:
        """Switch to the land mode (confirmed)."""
        self.set_mode(Role.LAND)

    def send_setpoint(self, position_map_m: npt.ArrayLike, velocity_map_mps: npt.ArrayLike, yaw_enu_rad: float, time_boot_ms: int = 0) -> None:
        """SET_POSITION_TARGET_LOCAL_NED (MAV_FRAME_LOCAL_NED) with position, velocity and yaw."""
        p = self.frame.map_to_ned(position_map_m)
        v = enu_to_ned(velocity_map_mps)
        self.link.send(
            "set_position_target_local_ned_send",
            int(time_boot_ms) & 0xFFFFFFFF,
            self.link.target_system,
            self.link.target_component,
            mavlink.MAV_FRAME_LOCAL_NED,
            _POS_VEL_YAW_MASK,
            float(p[0]), float(p[1]), float(p[2]),
            float(v[0]), float(v[1]), float(v[2]),
            0.0, 0.0, 0.0,
            yaw_enu_to_ned(float(yaw_enu_rad)),
            0.0,
        )

    def home(self, timeout_s: float = 3.0) -> GeodeticReference:
        """The home point (origin of local NED), requested with MAV_CMD_REQUEST_MESSAGE if not seen."""
        msg = self.link.latest("HOME_POSITION")
        deadline = time.monotonic() + timeout_s
        while msg is None and time.monotonic() < deadline:
            try:
                self.command_long(mavlink.MAV_CMD_REQUEST_MESSAGE, [float(mavlink.MAVLINK_MSG_ID_HOME_POSITION)])
            except (AutopilotRejectedError, LinkError):
                pass
            time.sleep(0.2)
            msg = self.link.latest("HOME_POSITION")
        if msg is None:
            raise LinkError("the vehicle never reported HOME_POSITION")
        return GeodeticReference(msg.latitude * 1e-7, msg.longitude * 1e-7, msg.altitude * 1e-3)

    # -- missions -------------------------------------------------------------------------------
    def upload_mission(self, waypoints: Sequence[GlobalWaypoint]) -> int:
        """Upload NAV_WAYPOINT items (global, relative altitude); return how many times we resent.

        Answers MISSION_REQUEST_INT with MISSION_ITEM_INT and MISSION_REQUEST with MISSION_ITEM;
        when neither a request nor the ACK arrives within ``mission_item_timeout_s`` the last
        message (MISSION_COUNT or the last item) is sent again, up to ``mission_retries`` times.
        """
        if not waypoints:
            raise MissionUploadError("cannot upload an empty mission")
        if self.dialect is Dialect.ARDUPILOT:
            # ArduPilot keeps item 0 for home and overwrites it: send a placeholder there.
            waypoints = [waypoints[0], *waypoints]
        count = len(waypoints)
        tsys, tcomp = self.link.target_system, self.link.target_component
        mtype = mavlink.MAV_MISSION_TYPE_MISSION
        retries = 0
        kinds = ["MISSION_REQUEST_INT", "MISSION_REQUEST", "MISSION_ACK"]
        with self.link.subscribe(kinds) as inbox:
            last_sent: tuple[str, tuple[Any, ...]] = ("mission_count_send", (tsys, tcomp, count, mtype))
            self.link.send(last_sent[0], *last_sent[1])
            while True:
                try:
                    msg = inbox.get(timeout=self.config.mission_item_timeout_s)
                except queue.Empty:
                    retries += 1
                    if retries > self.config.mission_retries:
                        raise MissionUploadError(
                            f"mission upload stalled: no request or ack after {self.config.mission_retries} resends"
                        ) from None
                    self.link.send(last_sent[0], *last_sent[1])
                    continue
                if getattr(msg, "mission_type", mtype) != mtype:
                    continue
                if msg.get_type() == "MISSION_ACK":
                    if msg.type == mavlink.MAV_MISSION_ACCEPTED:
                        return retries
                    name = mavlink.enums["MAV_MISSION_RESULT"].get(msg.type)
                    raise AutopilotRejectedError(
                        f"autopilot rejected the mission: {name.name if name else msg.type}"
                    )
                seq = int(msg.seq)
                if not 0 <= seq < count:
                    raise MissionUploadError(f"autopilot requested item {seq} of a {count}-item mission")
                last_sent = self._mission_item(seq, waypoints[seq], as_int=msg.get_type() == "MISSION_REQUEST_INT")
                self.link.send(last_sent[0], *last_sent[1])

    def _mission_item(self, seq: int, wp: GlobalWaypoint, *, as_int: bool) -> tuple[str, tuple[Any, ...]]:
        tsys, tcomp = self.link.target_system, self.link.target_component
        yaw = wp.yaw_deg if not math.isnan(wp.yaw_deg) else math.nan
        common = (mavlink.MAV_CMD_NAV_WAYPOINT, 1 if seq == 0 else 0, 1, wp.hold_s, wp.acceptance_m, 0.0, yaw)
        if as_int:
            args = (
                tsys, tcomp, seq, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT, *common,
                round(wp.lat_deg * 1e7), round(wp.lon_deg * 1e7), float(wp.rel_alt_m),
                mavlink.MAV_MISSION_TYPE_MISSION,
            )
            return "mission_item_int_send", args
        args = (
            tsys, tcomp, seq, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT, *common,
            float(wp.lat_deg), float(wp.lon_deg), float(wp.rel_alt_m), mavlink.MAV_MISSION_TYPE_MISSION,
        )
        return "mission_item_send", args
