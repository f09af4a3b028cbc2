"""PX4-style commander and navigator: arming, modes, take-off/land/RTL, missions, failsafes.

Time here is sim time (seconds since boot), so timeouts such as COM_OF_LOSS_T scale with the
speed factor exactly as in a lock-stepped PX4 SITL. Command results follow PX4's Commander:
a refused mode or arming transition is MAV_RESULT_TEMPORARILY_REJECTED, an unknown command
MAV_RESULT_UNSUPPORTED, a malformed ARM_DISARM param1 MAV_RESULT_UNSUPPORTED, MISSION_START
without a mission MAV_RESULT_DENIED.
"""

from __future__ import annotations

import enum
import logging
import math
from collections.abc import Callable
from dataclasses import dataclass, field

from pymavlink.dialects.v20 import common as mavlink

from uav_sim_bridge.sitl.frames import GeodeticReference
from uav_sim_bridge.sitl.mission import MissionItem, MissionStore
from uav_sim_bridge.sitl.params import ParameterSet
from uav_sim_bridge.sitl.px4_modes import MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, FlightMode, mode_from_numbers
from uav_sim_bridge.sitl.vehicle import Setpoint, VehicleState

__all__ = ["Commander", "LandedState", "OffboardSetpoint"]

_LOG = logging.getLogger("uav_sitl.commander")
_NAN = float("nan")
_ARM_FORCE_MAGIC = 21196

# SET_POSITION_TARGET type_mask bits (POSITION_TARGET_TYPEMASK)
_IGNORE_PX, _IGNORE_PY, _IGNORE_PZ = 1, 2, 4
_IGNORE_VX, _IGNORE_VY, _IGNORE_VZ = 8, 16, 32
_IGNORE_AX, _IGNORE_AY, _IGNORE_AZ = 64, 128, 256
_IGNORE_YAW, _IGNORE_YAW_RATE = 1024, 2048


class LandedState(enum.IntEnum):
    """MAV_LANDED_STATE values reported in EXTENDED_SYS_STATE."""

    UNDEFINED = 0
    ON_GROUND = 1
    IN_AIR = 2
    TAKEOFF = 3
    LANDING = 4


@dataclass(frozen=True)
class OffboardSetpoint:
    """One SET_POSITION_TARGET_* message turned into NED setpoints (NaN = not commanded)."""

    position_m: tuple[float, float, float]
    velocity_mps: tuple[float, float, float]
    acceleration_mps2: tuple[float, float, float]
    yaw_rad: float
    yaw_rate_radps: float
    received_s: float

    @classmethod
    def from_local_ned(cls, msg: object, received_s: float, yaw_now_rad: float) -> OffboardSetpoint | None:
        """Decode SET_POSITION_TARGET_LOCAL_NED honouring type_mask; None for unsupported frames."""
        frame = int(msg.coordinate_frame)  # type: ignore[attr-defined]
        mask = int(msg.type_mask)  # type: ignore[attr-defined]
        m = msg

        def pick(values: tuple[float, float, float], bits: tuple[int, int, int]) -> tuple[float, float, float]:
            return tuple(_NAN if mask & b else float(v) for v, b in zip(values, bits, strict=True))  # type: ignore[return-value]

        pos = pick((m.x, m.y, m.z), (_IGNORE_PX, _IGNORE_PY, _IGNORE_PZ))  # type: ignore[attr-defined]
        vel = pick((m.vx, m.vy, m.vz), (_IGNORE_VX, _IGNORE_VY, _IGNORE_VZ))  # type: ignore[attr-defined]
        acc = pick((m.afx, m.afy, m.afz), (_IGNORE_AX, _IGNORE_AY, _IGNORE_AZ))  # type: ignore[attr-defined]
        if frame == mavlink.MAV_FRAME_BODY_NED:
            c, s = math.cos(yaw_now_rad), math.sin(yaw_now_rad)
            vel = (c * vel[0] - s * vel[1], s * vel[0] + c * vel[1], vel[2])
            acc = (c * acc[0] - s * acc[1], s * acc[0] + c * acc[1], acc[2])
        elif frame != mavlink.MAV_FRAME_LOCAL_NED:
            return None
        yaw = _NAN if mask & _IGNORE_YAW else float(m.yaw)  # type: ignore[attr-defined]
        yaw_rate = _NAN if mask & _IGNORE_YAW_RATE else float(m.yaw_rate)  # type: ignore[attr-defined]
        return cls(pos, vel, acc, yaw, yaw_rate, received_s)


@dataclass
class _Nav:
    """Navigator working state of the current auto mode."""

    target: tuple[float, float, float] = (_NAN, _NAN, _NAN)
    yaw_rad: float = _NAN
    phase: str = ""
    phase_started_s: float = 0.0
    reached_s: float = _NAN
    speed_xy_mps: float = _NAN


@dataclass
class _Failsafe:
    active: bool = False
    started_s: float = 0.0
    acted: bool = False


@dataclass
class Commander:
    """Mode and arming state machine; :meth:`update` returns the setpoint for this step."""

    params: ParameterSet
    geo: GeodeticReference
    missions: MissionStore
    notify: Callable[[int, str], None] = lambda severity, text: None
    on_item_reached: Callable[[int], None] = lambda seq: None
    armed: bool = False
    mode: FlightMode = FlightMode.AUTO_LOITER
    landed_state: LandedState = LandedState.ON_GROUND
    crashed: bool = False
    home_ned: tuple[float, float, float] = (0.0, 0.0, 0.0)
    home_yaw_rad: float = 0.0
    mission_seq: int = 0
    mission_finished: bool = False
    offboard: OffboardSetpoint | None = None
    _now_s: float = 0.0
    _armed_s: float = 0.0
    _took_off: bool = False
    _ground_since_s: float = 0.0
    _nav: _Nav = field(default_factory=_Nav)
    _failsafe: _Failsafe = field(default_factory=_Failsafe)
    _state: VehicleState | None = None
    _mission_version: int = -1
    _manual: tuple[float, float, float, float, float] | None = None

    # -- inputs ----------------------------------------------------------------------------
    def set_offboard(self, setpoint: OffboardSetpoint) -> None:
        """Record a fresh offboard setpoint."""
        self.offboard = setpoint
        if self.mode is FlightMode.OFFBOARD and self._failsafe.active:
            self._failsafe = _Failsafe()

    def set_manual(self, x: float, y: float, z: float, r: float) -> None:
        """MANUAL_CONTROL sticks (x, y, r in [-1000, 1000], z in [0, 1000]) for POSCTL."""
        self._manual = (x / 1000.0, y / 1000.0, (z - 500.0) / 500.0, r / 1000.0, self._now_s)

    def offboard_fresh(self) -> bool:
        """Whether an offboard setpoint arrived within COM_OF_LOSS_T."""
        return self.offboard is not None and self._now_s - self.offboard.received_s <= self.params["COM_OF_LOSS_T"]

    def _manual_fresh(self) -> bool:
        return self._manual is not None and self._now_s - self._manual[4] <= 1.0

    # -- commands --------------------------------------------------------------------------
    def handle_command(self, command: int, p: tuple[float, ...]) -> int:
        """Carry out a COMMAND_LONG/INT; returns the MAV_RESULT for the COMMAND_ACK."""
        if command == mavlink.MAV_CMD_COMPONENT_ARM_DISARM:
            return self._cmd_arm(p)
        if command == mavlink.MAV_CMD_DO_SET_MODE:
            if not round(p[0]) & MAV_MODE_FLAG_CUSTOM_MODE_ENABLED:
                return mavlink.MAV_RESULT_UNSUPPORTED
            mode = mode_from_numbers(round(p[1]), round(p[2]))
            return self._result(mode is not None and self.set_mode(mode))
        if command == mavlink.MAV_CMD_NAV_TAKEOFF:
            return self._result(self._start_takeoff(p[6]))
        if command == mavlink.MAV_CMD_NAV_LAND:
            return self._result(self.set_mode(FlightMode.AUTO_LAND))
        if command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
            return self._result(self.set_mode(FlightMode.AUTO_RTL))
        if command == mavlink.MAV_CMD_MISSION_START:
            items = self.missions.get()
            if not items or not (math.isfinite(p[0]) and -1 <= p[0] < len(items)):
                return mavlink.MAV_RESULT_DENIED
            if p[0] >= 0:
                self.set_mission_current(int(p[0]))
            ok = self.set_mode(FlightMode.AUTO_MISSION) and (self.armed or self.arm())
            return self._result(ok)
        if command == mavlink.MAV_CMD_DO_SET_MISSION_CURRENT:
            return self._result(self.set_mission_current(int(p[0])) if math.isfinite(p[0]) else False)
        return mavlink.MAV_RESULT_UNSUPPORTED

    @staticmethod
    def _result(ok: bool) -> int:
        return mavlink.MAV_RESULT_ACCEPTED if ok else mavlink.MAV_RESULT_TEMPORARILY_REJECTED

    def _cmd_arm(self, p: tuple[float, ...]) -> int:
        action = round(p[0]) if math.isfinite(p[0]) else -1
        if action not in (0, 1):
            self.notify(mavlink.MAV_SEVERITY_CRITICAL, f"Unsupported ARM_DISARM param: {p[0]:.3f}")
            return mavlink.MAV_RESULT_UNSUPPORTED
        forced = math.isfinite(p[1]) and round(p[1]) == _ARM_FORCE_MAGIC
        return self._result(self.arm(forced) if action == 1 else self.disarm(forced))

    def armable(self) -> bool:
        """Whether the pre-arm checks pass now (what SYS_STATUS reports as PREARM_CHECK)."""
        return self.armed or self._arming_refusal(False) is None

    def _arming_refusal(self, forced: bool) -> str | None:
        reason = None
        if self.crashed:
            reason = "Arming denied: vehicle crashed"
        elif self.landed_state is not LandedState.ON_GROUND and not forced:
            reason = "Arming denied: not landed"
        elif self.mode in (FlightMode.AUTO_RTL, FlightMode.AUTO_LAND):
            reason = f"Arming denied: not possible in {self.mode.label}"
        elif self.mode is FlightMode.OFFBOARD and not self.offboard_fresh():
            reason = "Arming denied: no offboard setpoints"
        elif self.mode is FlightMode.AUTO_MISSION and not self.missions.get():
            reason = "Arming denied: no valid mission"
        return reason

    def arm(self, forced: bool = False) -> bool:
        """Arm if the pre-arm checks pass (landed, not crashed, an armable mode)."""
        if self.armed:
            return True
        reason = self._arming_refusal(forced)
        if reason is not None:
            self.notify(mavlink.MAV_SEVERITY_CRITICAL, reason)
            return False
        self.armed = True
        self._armed_s = self._now_s
        self._took_off = False
        if self._state is not None:
            self.home_ned = self._state.position_ned_m
            self.home_yaw_rad = self._state.yaw_rad
        self._enter(self.mode)
        self.notify(mavlink.MAV_SEVERITY_INFO, "Armed by external command")
        _LOG.info("armed in %s", self.mode.label)
        return True

    def disarm(self, forced: bool = False, reason: str = "external command") -> bool:
        """Disarm (refused in the air unless forced, as PX4)."""
        if not self.armed:
            return True
        if self.landed_state is not LandedState.ON_GROUND and not forced:
            self.notify(mavlink.MAV_SEVERITY_CRITICAL, "Disarming denied: not landed")
            return False
        self.armed = False
        self.notify(mavlink.MAV_SEVERITY_INFO, f"Disarmed by {reason}")
        _LOG.info("disarmed (%s)", reason)
        return True

    def set_mode(self, mode: FlightMode) -> bool:
        """Switch mode if PX4 would (offboard needs a live stream, mission needs a mission)."""
        reason = None
        if mode is FlightMode.OFFBOARD and not self.offboard_fresh():
            reason = "Switching to Offboard is currently not available"
        elif mode is FlightMode.AUTO_MISSION and not self.missions.get():
            reason = "Switching to Mission is currently not available: no mission"
        elif mode in (FlightMode.POSCTL, FlightMode.ALTCTL, FlightMode.MANUAL, FlightMode.STABILIZED,
                      FlightMode.ACRO) and not self._manual_fresh():
            reason = f"Switching to {mode.label} is currently not available: no manual control"
        elif mode is FlightMode.AUTO_READY:
            reason = "AUTO.READY cannot be selected"
        elif self.crashed:
            reason = "vehicle crashed"
        if reason is not None:
            self.notify(mavlink.MAV_SEVERITY_CRITICAL, reason)
            return False
        if mode is not self.mode:
            _LOG.info("mode %s -> %s", self.mode.label, mode.label)
        self.mode = mode
        self._failsafe = _Failsafe()
        self._enter(mode)
        return True

    def set_mission_current(self, seq: int) -> bool:
        """Jump to a mission item (MISSION_SET_CURRENT, DO_SET_MISSION_CURRENT)."""
        if not 0 <= seq < len(self.missions.get()):
            return False
        self.mission_seq = seq
        self.mission_finished = False
        self._nav.phase = ""
        return True

    def _start_takeoff(self, alt_amsl_m: float) -> bool:
        if not self.armed or self.landed_state is not LandedState.ON_GROUND:
            self.notify(mavlink.MAV_SEVERITY_CRITICAL, "Takeoff denied: disarmed or not landed")
            return False
        if not self.set_mode(FlightMode.AUTO_TAKEOFF):
            return False
        if math.isfinite(alt_amsl_m):
            down = self.geo.alt_m - alt_amsl_m
            self._nav.target = (self._nav.target[0], self._nav.target[1], min(down, self.home_ned[2] - 0.5))
        return True

    def crash(self, where: str) -> None:
        """The vehicle hit something: motors off, no more arming."""
        self.crashed = True
        self.armed = False
        self.notify(mavlink.MAV_SEVERITY_EMERGENCY, f"Crash detected: {where}")
        _LOG.error("crash detected: %s", where)

    # -- mode entry ------------------------------------------------------------------------
    def _here(self) -> tuple[float, float, float]:
        return self._state.position_ned_m if self._state is not None else (0.0, 0.0, 0.0)

    def _yaw(self) -> float:
        return self._state.yaw_rad if self._state is not None else 0.0

    def _enter(self, mode: FlightMode) -> None:
        here = self._here()
        self._nav = _Nav(target=here, yaw_rad=self._yaw(), phase_started_s=self._now_s)
        if mode is FlightMode.AUTO_TAKEOFF:
            alt = self.params["MIS_TAKEOFF_ALT"]
            self._nav.target = (here[0], here[1], min(self.home_ned[2] - alt, here[2] - 0.5))
        elif mode is FlightMode.AUTO_RTL:
            self._nav.phase = "climb"
        elif mode is FlightMode.AUTO_MISSION:
            if self.mission_finished or self._mission_version != self.missions.version:
                self.mission_seq = 0
                self.mission_finished = False
                self._mission_version = self.missions.version

    # -- the step --------------------------------------------------------------------------
    def update(self, now_s: float, state: VehicleState) -> Setpoint | None:
        """Advance the state machine to ``now_s`` and return the setpoint (None: motors off)."""
        self._now_s = now_s
        self._state = state
        self._update_landed(state)
        if not self.armed:
            return None
        self._check_auto_disarm()
        self._check_offboard_loss()
        if not self.armed:
            return None
        return self._dispatch(state)

    def _dispatch(self, state: VehicleState) -> Setpoint | None:
        mode = self.mode
        if mode is FlightMode.OFFBOARD:
            return self._offboard_setpoint()
        if mode is FlightMode.AUTO_TAKEOFF:
            return self._takeoff_setpoint(state)
        if mode is FlightMode.AUTO_LAND:
            return self._land_setpoint(self._nav.target[0], self._nav.target[1])
        if mode is FlightMode.AUTO_RTL:
            return self._rtl_setpoint(state)
        if mode is FlightMode.AUTO_MISSION:
            return self._mission_setpoint(state)
        if mode in (FlightMode.POSCTL, FlightMode.ALTCTL, FlightMode.MANUAL, FlightMode.STABILIZED,
                    FlightMode.ACRO):
            return self._manual_setpoint(state)
        return self._hold_setpoint()

    def _update_landed(self, state: VehicleState) -> None:
        previous = self.landed_state
        if state.on_ground:
            if previous is not LandedState.ON_GROUND:
                if self.landed_state is not LandedState.LANDING:
                    self._ground_since_s = self._now_s
                    self.landed_state = LandedState.LANDING
                elif self._now_s - self._ground_since_s >= 0.3:
                    self.landed_state = LandedState.ON_GROUND
                    self.notify(mavlink.MAV_SEVERITY_INFO, "Landing detected")
                    self._ground_since_s = self._now_s
            return
        if not self.armed:
            self.landed_state = LandedState.IN_AIR
            return
        climbing = state.velocity_ned_mps[2] < -0.3
        if previous is LandedState.ON_GROUND:
            self.landed_state = LandedState.TAKEOFF
            self._took_off = True
        elif previous is LandedState.TAKEOFF and not climbing:
            self.landed_state = LandedState.IN_AIR
        elif previous is LandedState.LANDING and climbing:
            self.landed_state = LandedState.IN_AIR
        elif self.mode is FlightMode.AUTO_LAND or self._nav.phase == "land":
            self.landed_state = LandedState.LANDING
        elif previous is not LandedState.TAKEOFF:
            self.landed_state = LandedState.IN_AIR

    def _check_auto_disarm(self) -> None:
        prm = self.params
        if self.landed_state is not LandedState.ON_GROUND:
            return
        if not self._took_off:
            limit = prm["COM_DISARM_PRFLT"]
            if limit > 0 and self._now_s - self._armed_s >= limit:
                self.disarm(reason="auto preflight disarming")
        else:
            limit = prm["COM_DISARM_LAND"]
            if limit > 0 and self._now_s - self._ground_since_s >= limit:
                self.disarm(reason="auto disarm on land")

    def _check_offboard_loss(self) -> None:
        if self.mode is not FlightMode.OFFBOARD:
            return
        fs = self._failsafe
        if not fs.active and not self.offboard_fresh():
            fs.active = True
            fs.started_s = self._now_s
            self._nav = _Nav(target=self._here(), yaw_rad=self._yaw(), phase_started_s=self._now_s)
            self.notify(mavlink.MAV_SEVERITY_CRITICAL, "Failsafe activated: no offboard signal, holding")
            _LOG.warning("offboard signal lost at t=%.2f s", self._now_s)

    def _failsafe_action(self) -> None:
        """After COM_FAIL_ACT_T of holding, do COM_OBL_RC_ACT."""
        fs = self._failsafe
        if fs.acted or self._now_s - fs.started_s < self.params["COM_FAIL_ACT_T"]:
            return
        fs.acted = True
        action = int(self.params["COM_OBL_RC_ACT"])
        if action == 3:
            self._switch_failsafe(FlightMode.AUTO_RTL)
        elif action == 4:
            self._switch_failsafe(FlightMode.AUTO_LAND)
        elif action in (6, 7):
            self.disarm(forced=True, reason="offboard loss failsafe")
        else:
            self._switch_failsafe(FlightMode.AUTO_LOITER)

    def _switch_failsafe(self, mode: FlightMode) -> None:
        _LOG.warning("failsafe: switching to %s", mode.label)
        self.notify(mavlink.MAV_SEVERITY_WARNING, f"Failsafe action: {mode.label}")
        self.mode = mode
        self._enter(mode)

    # -- setpoints per mode ----------------------------------------------------------------
    def _hold_setpoint(self) -> Setpoint | None:
        if self.landed_state is LandedState.ON_GROUND and not self._took_off:
            return None
        n = self._nav
        return Setpoint(position_m=n.target, yaw_rad=n.yaw_rad)

    def _offboard_setpoint(self) -> Setpoint | None:
        if self._failsafe.active:
            self._failsafe_action()
            if self.mode is not FlightMode.OFFBOARD:
                return self._dispatch(self._state) if self.armed else None  # type: ignore[arg-type]
            return Setpoint(position_m=self._nav.target, yaw_rad=self._nav.yaw_rad)
        sp = self.offboard
        if sp is None:
            return None
        pos, vel = list(sp.position_m), list(sp.velocity_mps)
        here = self._here()
        for i in range(3):
            # an axis with nothing commanded holds where it is
            if pos[i] != pos[i] and vel[i] != vel[i] and sp.acceleration_mps2[i] != sp.acceleration_mps2[i]:
                pos[i] = self._nav.target[i] if self._nav.target[i] == self._nav.target[i] else here[i]
        return Setpoint(position_m=tuple(pos), velocity_mps=tuple(vel),  # type: ignore[arg-type]
                        acceleration_mps2=sp.acceleration_mps2, yaw_rad=sp.yaw_rad,
                        yaw_rate_radps=sp.yaw_rate_radps)

    def _climb_setpoint(self, x: float, y: float, down: float) -> Setpoint:
        speed = self.params["MPC_TKO_SPEED"]
        return Setpoint(position_m=(x, y, down), yaw_rad=self._nav.yaw_rad, max_speed_up_mps=speed)

    def _takeoff_setpoint(self, state: VehicleState) -> Setpoint:
        n = self._nav
        if abs(state.position_ned_m[2] - n.target[2]) <= self.params["NAV_MC_ALT_RAD"] * 0.5:
            self.notify(mavlink.MAV_SEVERITY_INFO, "Takeoff complete, holding")
            self.mode = FlightMode.AUTO_LOITER
            self._nav = _Nav(target=n.target, yaw_rad=n.yaw_rad, phase_started_s=self._now_s)
        return self._climb_setpoint(*n.target)

    def _land_setpoint(self, x: float, y: float) -> Setpoint | None:
        if self.landed_state is LandedState.ON_GROUND and self._took_off:
            return None
        speed = self.params["MPC_LAND_SPEED"]
        return Setpoint(position_m=(x, y, _NAN), velocity_mps=(_NAN, _NAN, speed), yaw_rad=self._nav.yaw_rad)

    def _rtl_setpoint(self, state: VehicleState) -> Setpoint | None:
        n = self._nav
        here = state.position_ned_m
        home = self.home_ned
        return_down = min(home[2] - self.params["RTL_RETURN_ALT"], here[2])
        if n.phase == "climb":
            if abs(here[2] - return_down) < 0.3 or here[2] <= return_down:
                n.phase, n.target = "return", (home[0], home[1], min(return_down, here[2]))
            else:
                n.target = (here[0], here[1], return_down) if n.target[2] != return_down else n.target
                return Setpoint(position_m=(n.target[0], n.target[1], return_down), yaw_rad=n.yaw_rad)
        if n.phase == "return":
            if math.hypot(here[0] - home[0], here[1] - home[1]) < 0.5:
                n.phase = "land"
                self.notify(mavlink.MAV_SEVERITY_INFO, "RTL: landing")
            else:
                return Setpoint(position_m=n.target, yaw_rad=self.home_yaw_rad,
                                max_speed_xy_mps=self.params["MPC_XY_CRUISE"])
        return self._land_setpoint(home[0], home[1])

    def _manual_setpoint(self, state: VehicleState) -> Setpoint:
        if not self._manual_fresh() or self._manual is None:
            return Setpoint(position_m=self._nav.target, yaw_rad=self._nav.yaw_rad)
        x, y, z, r, _ = self._manual
        vmax = self.params["MPC_XY_CRUISE"]
        yaw = state.yaw_rad
        c, s = math.cos(yaw), math.sin(yaw)
        vn, ve = vmax * (c * x - s * y), vmax * (s * x + c * y)
        vd = -z * self.params["MPC_Z_VEL_MAX_UP"] if z > 0 else -z * self.params["MPC_Z_VEL_MAX_DN"]
        self._nav.target = state.position_ned_m
        self._nav.yaw_rad = yaw
        return Setpoint(velocity_mps=(vn, ve, vd), yaw_rate_radps=math.radians(self.params["MPC_MAN_Y_MAX"]) * r)

    # -- missions --------------------------------------------------------------------------
    def _item_target(self, item: MissionItem, here: tuple[float, float, float]) -> tuple[float, float, float]:
        """Local NED target of a mission item (lat/lon 0 means 'here', as PX4 treats it)."""
        if item.frame == mavlink.MAV_FRAME_LOCAL_NED:
            return item.x / 1e4, item.y / 1e4, item.z
        home_amsl_m = self.geo.alt_m - self.home_ned[2]
        if item.is_global and not (item.x == 0 and item.y == 0):
            alt_amsl = home_amsl_m + item.z if item.relative_alt else item.z
            return self.geo.geodetic_to_ned(item.x / 1e7, item.y / 1e7, alt_amsl)
        down = self.home_ned[2] - item.z if item.relative_alt else self.geo.alt_m - item.z
        return here[0], here[1], down if math.isfinite(item.z) else here[2]

    def _advance(self, reached: bool) -> None:
        items = self.missions.get()
        if reached:
            self.on_item_reached(self.mission_seq)
        if self.mission_seq + 1 >= len(items):
            if not self.mission_finished:
                self.notify(mavlink.MAV_SEVERITY_INFO, "Mission finished, loitering")
            self.mission_finished = True
            self._nav.phase = "done"
            return
        self.mission_seq += 1
        self._nav.phase = ""

    def _mission_setpoint(self, state: VehicleState) -> Setpoint | None:
        items = self.missions.get()
        if self._mission_version != self.missions.version:
            self.mission_seq, self.mission_finished, self._mission_version = 0, False, self.missions.version
            self._nav.phase = ""
        if not items:
            return self._hold_setpoint()
        n = self._nav
        here = state.position_ned_m
        if self.mission_finished:
            if self.landed_state is LandedState.ON_GROUND:
                return None
            return Setpoint(position_m=n.target, yaw_rad=n.yaw_rad)
        for _ in range(len(items)):  # skip instant (DO_) items within one step
            item = items[self.mission_seq]
            if item.command != mavlink.MAV_CMD_DO_CHANGE_SPEED:
                break
            if item.param2 > 0:
                n.speed_xy_mps = item.param2
            self._advance(reached=True)
            if self.mission_finished:
                return Setpoint(position_m=n.target, yaw_rad=n.yaw_rad)
        item = items[self.mission_seq]
        if n.phase == "":
            n.phase = "go"
            n.reached_s = _NAN
            n.target = self._item_target(item, here)
            n.phase_started_s = self._now_s
            if item.command == mavlink.MAV_CMD_NAV_RETURN_TO_LAUNCH:
                self.mode = FlightMode.AUTO_RTL
                self._enter(FlightMode.AUTO_RTL)
                self.on_item_reached(self.mission_seq)
                return self._rtl_setpoint(state)
            if item.command == mavlink.MAV_CMD_NAV_LOITER_TIME:
                n.target = (here[0], here[1], here[2]) if item.is_global and item.x == 0 and item.y == 0 else n.target
        if state.on_ground and not self._took_off and item.command != mavlink.MAV_CMD_NAV_LAND:
            # PX4 takes off vertically first when a mission starts on the ground
            climb_down = min(n.target[2], self.home_ned[2] - self.params["MIS_TAKEOFF_ALT"])
            return self._climb_setpoint(here[0], here[1], climb_down)
        if item.command == mavlink.MAV_CMD_NAV_LAND:
            return self._mission_land(item, state)
        dx, dy = n.target[0] - here[0], n.target[1] - here[1]
        dist_xy = math.hypot(dx, dy)
        yaw = math.radians(item.param4) if math.isfinite(item.param4) else _NAN
        if yaw != yaw:
            yaw = math.atan2(dy, dx) if dist_xy > 1.0 else (n.yaw_rad if n.yaw_rad == n.yaw_rad else state.yaw_rad)
        n.yaw_rad = yaw
        radius = item.param2 if item.param2 > 0 else self.params["NAV_ACC_RAD"]
        alt_rad = self.params["NAV_MC_ALT_RAD"]
        if item.command == mavlink.MAV_CMD_NAV_TAKEOFF:
            radius = math.inf
        hold_s = item.param1 if item.command in (mavlink.MAV_CMD_NAV_WAYPOINT, mavlink.MAV_CMD_NAV_LOITER_TIME) else 0.0
        if n.reached_s != n.reached_s and dist_xy <= radius and abs(n.target[2] - here[2]) <= alt_rad:
            n.reached_s = self._now_s
            if hold_s <= 0.0:
                self._advance(reached=True)
                return Setpoint(position_m=n.target, yaw_rad=n.yaw_rad) if self._nav.phase == "done" else \
                    self._mission_setpoint(state)
            self.on_item_reached(self.mission_seq)
        if n.reached_s == n.reached_s and self._now_s - n.reached_s >= hold_s:
            self._advance(reached=False)
            if self._nav.phase != "done":
                return self._mission_setpoint(state)
        speed = n.speed_xy_mps if n.speed_xy_mps == n.speed_xy_mps else self.params["MPC_XY_CRUISE"]
        return Setpoint(position_m=n.target, yaw_rad=n.yaw_rad, max_speed_xy_mps=speed)

    def _mission_land(self, item: MissionItem, state: VehicleState) -> Setpoint | None:
        n = self._nav
        here = state.position_ned_m
        if n.phase == "go" and math.hypot(n.target[0] - here[0], n.target[1] - here[1]) > 0.5:
            return Setpoint(position_m=(n.target[0], n.target[1], here[2]), yaw_rad=n.yaw_rad,
                            max_speed_xy_mps=self.params["MPC_XY_CRUISE"])
        n.phase = "land"
        if self.landed_state is LandedState.ON_GROUND:
            self.on_item_reached(self.mission_seq)
            self.mission_finished = True
            n.phase = "done"
            return None
        return self._land_setpoint(n.target[0], n.target[1])
