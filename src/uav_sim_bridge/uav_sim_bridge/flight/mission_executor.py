"""Flying a trajectory: offboard setpoint streaming or mission upload + AUTO, with pause, resume and faults.

Offboard style: a streaming thread sends the current setpoint at 20 Hz from before the mode
switch to the end; the control thread switches OFFBOARD (PX4) or GUIDED (ArduPilot), arms,
climbs to the first point, then advances the trajectory clock with the vehicle's own clock
(``time_boot_ms``, so a SITL speed factor is honoured) while the vehicle keeps up.
Faults: link loss (heartbeat timeout) freezes the clock and holds, and the flight resumes when
heartbeats return (re-entering OFFBOARD if the vehicle failed safe); leaving the geofence or a
low battery flies the trajectory backwards to the take-off point (the one path known to be
free) and lands; a refused command ends the flight with the autopilot's reason.
Mission style: uploads the corners of the collision-free legs, takes off, switches to the
mission mode and follows MISSION_ITEM_REACHED; faults switch to the autopilot's RTL.
"""

from __future__ import annotations

import enum
import math
import threading
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from types import TracebackType
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_sim_bridge.flight.autopilot import Autopilot, Dialect, Role, Telemetry
from uav_sim_bridge.flight.errors import FlightError
from uav_sim_bridge.flight.mavlink_link import mavlink
from uav_sim_bridge.flight.mission import MissionWaypoint, to_global
from uav_sim_bridge.flight.trajectory import Trajectory

__all__ = ["ExecutionStyle", "ExecutorConfig", "ExecutorStatus", "FlightState", "MissionExecutor"]


class ExecutionStyle(enum.Enum):
    """How the flight is handed to the autopilot."""

    OFFBOARD = "offboard"
    MISSION = "mission"


class FlightState(enum.Enum):
    """Where the executor is in the flight."""

    IDLE = "idle"
    CONNECTING = "connecting"
    TAKING_OFF = "taking_off"
    FLYING = "flying"
    PAUSED = "paused"
    LINK_LOST = "link_lost"
    RETURNING = "returning"
    LANDING = "landing"
    LANDED = "landed"
    ABORTED = "aborted"
    FAILED = "failed"


_FINAL = {FlightState.LANDED, FlightState.ABORTED, FlightState.FAILED}


@dataclass(frozen=True)
class ExecutorConfig:
    """Streaming rate, tolerances, fault thresholds and timeouts (wall seconds unless noted)."""

    style: ExecutionStyle = ExecutionStyle.OFFBOARD
    setpoint_rate_hz: float = 20.0
    prestream_s: float = 1.5
    takeoff_tolerance_m: float = 0.35
    max_lag_m: float = 1.0
    viewpoint_tolerance_m: float = 0.15
    viewpoint_settle_s: float = 5.0
    low_battery_pct: float = 20.0
    geofence_min_m: tuple[float, float, float] | None = None
    geofence_max_m: tuple[float, float, float] | None = None
    connect_timeout_s: float = 15.0
    takeoff_timeout_s: float = 60.0
    land_timeout_s: float = 60.0
    flight_timeout_s: float = 3600.0

    def __post_init__(self) -> None:
        if not self.setpoint_rate_hz >= 2.0:
            raise ValueError(f"setpoint_rate_hz must be >= 2 (PX4 needs > 2 Hz), got {self.setpoint_rate_hz}")
        for name in ("takeoff_tolerance_m", "max_lag_m", "viewpoint_tolerance_m", "viewpoint_settle_s",
                     "connect_timeout_s", "takeoff_timeout_s", "land_timeout_s"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.prestream_s < 1.0:
            raise ValueError(f"prestream_s must be >= 1 (PX4 wants a stream before OFFBOARD), got {self.prestream_s}")
        if (self.geofence_min_m is None) != (self.geofence_max_m is None):
            raise ValueError("geofence_min_m and geofence_max_m go together")


@dataclass(frozen=True)
class ExecutorStatus:
    """A snapshot for ``uav/state``: state, mode, progress, distance and every fault seen."""

    state: FlightState
    mode: str
    armed: bool
    link_alive: bool
    link_losses: int
    trajectory_time_s: float
    duration_s: float
    distance_m: float
    position_map_m: tuple[float, float, float] | None
    battery_pct: float
    faults: tuple[str, ...]
    message: str

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return {
            "state": self.state.value,
            "mode": self.mode,
            "armed": self.armed,
            "link_alive": self.link_alive,
            "link_losses": self.link_losses,
            "trajectory_time_s": round(self.trajectory_time_s, 3),
            "duration_s": round(self.duration_s, 3),
            "progress": round(self.trajectory_time_s / self.duration_s, 4) if self.duration_s > 0 else 0.0,
            "distance_m": round(self.distance_m, 3),
            "position": None if self.position_map_m is None else [round(v, 3) for v in self.position_map_m],
            "battery_pct": None if math.isnan(self.battery_pct) else self.battery_pct,
            "faults": list(self.faults),
            "message": self.message,
        }


@dataclass
class _Shared:
    state: FlightState = FlightState.IDLE
    tau_s: float = 0.0
    distance_m: float = 0.0
    last_position: npt.NDArray[np.float64] | None = None
    faults: list[str] = field(default_factory=list)
    message: str = ""
    setpoint: tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float] | None = None
    streaming: bool = False
    pause_requested: bool = False
    abort_requested: bool = False


class MissionExecutor:
    """Context manager running one flight in background threads; ``start/pause/resume/abort`` are thread-safe."""

    def __init__(
        self,
        autopilot: Autopilot,
        trajectory: Trajectory,
        config: ExecutorConfig | None = None,
        *,
        mission: Sequence[MissionWaypoint] = (),
        on_status: Callable[[ExecutorStatus], None] | None = None,
    ) -> None:
        self.autopilot = autopilot
        self.link = autopilot.link
        self.trajectory = trajectory
        self.config = config or ExecutorConfig()
        self.mission = list(mission)
        self._on_status = on_status
        self._lock = threading.Lock()
        self._s = _Shared()
        self._stop = threading.Event()
        self._started = threading.Event()
        self._done = threading.Event()
        self._threads: list[threading.Thread] = []
        self._mission_done = False
        self._reached_max = -1
        if self.config.style is ExecutionStyle.MISSION and not self.mission:
            raise FlightError("mission style needs mission waypoints")

    # -- lifecycle ------------------------------------------------------------------------------
    def __enter__(self) -> MissionExecutor:
        for target, name in ((self._control_loop, "flight-control"), (self._stream_loop, "flight-setpoints")):
            thread = threading.Thread(target=target, name=name, daemon=True)
            thread.start()
            self._threads.append(thread)
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self._stop.set()
        self._started.set()
        for thread in self._threads:
            thread.join(timeout=5.0)
        self._threads.clear()

    def start(self) -> tuple[bool, str]:
        """Begin the flight (once)."""
        if self._started.is_set():
            return False, f"flight already started ({self.state.value})"
        self._started.set()
        return True, "flight started"

    def pause(self) -> tuple[bool, str]:
        """Hold position; the trajectory clock stops."""
        with self._lock:
            if self._s.state not in (FlightState.FLYING, FlightState.TAKING_OFF):
                return False, f"cannot pause while {self._s.state.value}"
            self._s.pause_requested = True
        return True, "pausing"

    def resume(self) -> tuple[bool, str]:
        """Continue after a pause."""
        with self._lock:
            if not self._s.pause_requested:
                return False, f"not paused ({self._s.state.value})"
            self._s.pause_requested = False
        return True, "resuming"

    def abort(self) -> tuple[bool, str]:
        """Return to the take-off point and land."""
        with self._lock:
            if self._s.state in _FINAL:
                return False, f"flight already over ({self._s.state.value})"
            self._s.abort_requested = True
        self._started.set()
        return True, "aborting: returning to take-off point"

    def wait(self, timeout_s: float | None = None) -> ExecutorStatus:
        """Block until the flight is over (or the timeout) and return the final status."""
        self._done.wait(timeout_s)
        return self.status()

    @property
    def state(self) -> FlightState:
        """Current state."""
        with self._lock:
            return self._s.state

    def status(self) -> ExecutorStatus:
        """A consistent snapshot."""
        tel = self.autopilot.telemetry() if self.link.vehicle_heartbeat() is not None else None
        with self._lock:
            return ExecutorStatus(
                state=self._s.state,
                mode=self.autopilot.mode_name() if tel is not None else "UNKNOWN",
                armed=bool(tel.armed) if tel is not None else False,
                link_alive=self.link.alive,
                link_losses=self.link.link_losses,
                trajectory_time_s=self._s.tau_s,
                duration_s=self.trajectory.duration_s,
                distance_m=self._s.distance_m,
                position_map_m=None if tel is None else tuple(float(v) for v in tel.position_map_m),
                battery_pct=float("nan") if tel is None else tel.battery_pct,
                faults=tuple(self._s.faults),
                message=self._s.message,
            )

    # -- internals ------------------------------------------------------------------------------
    def _set(self, state: FlightState, message: str = "") -> None:
        with self._lock:
            self._s.state = state
            if message:
                self._s.message = message
        if self._on_status is not None:
            self._on_status(self.status())

    def _fault(self, text: str) -> None:
        with self._lock:
            self._s.faults.append(text)
            self._s.message = text

    def _tau(self) -> float:
        with self._lock:
            return self._s.tau_s

    def _setpoint_at(self, tau_s: float, *, still: bool = False) -> None:
        pos, vel, yaw = self.trajectory.sample(tau_s)
        with self._lock:
            self._s.setpoint = (pos, np.zeros(3) if still else vel, yaw)

    def _stream_loop(self) -> None:
        """Send the setpoint at ``setpoint_rate_hz`` of *vehicle* time (a SITL running N x faster
        gets N x the wall rate, capped at 200 Hz), so its offboard-loss timeout never starves."""
        next_t = time.monotonic()
        clock_ref: tuple[float, int] | None = None
        factor = 1.0
        while not self._stop.is_set():
            with self._lock:
                sp = self._s.setpoint if self._s.streaming else None
            tel = self.link.latest("LOCAL_POSITION_NED")
            now = time.monotonic()
            if tel is not None:
                if clock_ref is None or now - clock_ref[0] > 2.0:
                    if clock_ref is not None:
                        rate = (tel.time_boot_ms - clock_ref[1]) * 1e-3 / (now - clock_ref[0])
                        factor = float(np.clip(rate, 1.0, 10.0))
                    clock_ref = (now, int(tel.time_boot_ms))
            if sp is not None:
                self.autopilot.send_setpoint(sp[0], sp[1], sp[2], 0 if tel is None else tel.time_boot_ms)
            period = 1.0 / min(200.0, self.config.setpoint_rate_hz * factor)
            next_t += period
            delay = next_t - time.monotonic()
            if delay < -period:
                next_t = time.monotonic()
            self._stop.wait(max(0.0, delay))

    def _telemetry(self) -> Telemetry | None:
        tel = self.autopilot.telemetry()
        if tel is not None:
            with self._lock:
                if self._s.last_position is not None and tel.armed:
                    self._s.distance_m += float(np.linalg.norm(tel.position_map_m - self._s.last_position))
                self._s.last_position = tel.position_map_m
        return tel

    def _outside_fence(self, p: npt.NDArray[np.float64]) -> bool:
        if self.config.geofence_min_m is None or self.config.geofence_max_m is None:
            return False
        lo, hi = np.asarray(self.config.geofence_min_m), np.asarray(self.config.geofence_max_m)
        return bool(np.any(p < lo) or np.any(p > hi))

    def _control_loop(self) -> None:
        self._started.wait()
        if self._stop.is_set():
            return
        try:
            self._set(FlightState.CONNECTING, "waiting for the vehicle")
            self.link.wait_heartbeat(self.config.connect_timeout_s)
            deadline = time.monotonic() + self.config.connect_timeout_s
            while self.autopilot.telemetry() is None:
                if time.monotonic() > deadline:
                    raise FlightError("no LOCAL_POSITION_NED from the vehicle")
                time.sleep(0.05)
            if self.config.style is ExecutionStyle.OFFBOARD:
                self._fly_offboard()
            else:
                self._fly_mission()
        except FlightError as exc:
            with self._lock:
                self._s.streaming = False
            self._fault(str(exc))
            self._set(FlightState.FAILED, str(exc))
        finally:
            self._done.set()
            if self._on_status is not None:
                self._on_status(self.status())

    # offboard ------------------------------------------------------------------------------
    def _fly_offboard(self) -> None:
        ap = self.autopilot
        self._setpoint_at(0.0, still=True)
        with self._lock:
            self._s.streaming = True
        self._set(FlightState.TAKING_OFF, "streaming setpoints before the mode switch")
        self._stop.wait(self.config.prestream_s)
        ap.set_mode(Role.OFFBOARD)
        if not ap.armed:
            ap.arm(True)
        if ap.dialect is Dialect.ARDUPILOT:
            ap.takeoff(float(-ap.frame.map_to_ned(self.trajectory.positions_m[0])[2]))
        self._await_arrival(self.trajectory.positions_m[0], self.config.takeoff_timeout_s)
        self._set(FlightState.FLYING, "following the trajectory")
        self._follow()

    def _await_arrival(self, target: npt.NDArray[np.float64], timeout_s: float) -> None:
        deadline = time.monotonic() + timeout_s
        while not self._stop.is_set():
            tel = self._telemetry()
            if tel is not None and np.linalg.norm(tel.position_map_m - target) < self.config.takeoff_tolerance_m:
                return
            if time.monotonic() > deadline:
                raise FlightError(f"vehicle did not reach {np.round(target, 2).tolist()} within {timeout_s} s")
            time.sleep(0.05)

    def _follow(self) -> None:
        period = 1.0 / self.config.setpoint_rate_hz
        duration = self.trajectory.duration_s
        returning = False
        settle_since: float | None = None
        last_boot_ms: int | None = None
        wall_deadline = time.monotonic() + self.config.flight_timeout_s
        while not self._stop.is_set():
            time.sleep(period)
            if time.monotonic() > wall_deadline:
                raise FlightError("flight timed out")
            tel = self._telemetry()
            if not self.link.alive:
                if self.state is not FlightState.LINK_LOST:
                    self._fault(f"link lost at t={self._tau():.1f} s: holding")
                    self._set(FlightState.LINK_LOST, "link lost: holding, waiting for heartbeats")
                self._setpoint_at(self._tau(), still=True)
                last_boot_ms = None
                continue
            if self.state is FlightState.LINK_LOST:
                self._recover_link(tel)
                last_boot_ms = None
                continue
            if tel is None:
                continue
            with self._lock:
                abort = self._s.abort_requested
                paused = self._s.pause_requested
            if not returning:
                reason = ""
                if abort:
                    reason = "abort requested"
                elif self._outside_fence(tel.position_map_m):
                    reason = f"geofence left at {np.round(tel.position_map_m, 2).tolist()}"
                elif not math.isnan(tel.battery_pct) and tel.battery_pct < self.config.low_battery_pct:
                    reason = f"low battery ({tel.battery_pct:.0f} %)"
                if reason:
                    if not abort:
                        self._fault(reason)
                    returning = True
                    self._set(FlightState.RETURNING, f"{reason}: returning to take-off point")
            if not returning and paused:
                if self.state is not FlightState.PAUSED:
                    self._set(FlightState.PAUSED, "paused: holding")
                self._setpoint_at(self._tau(), still=True)
                last_boot_ms = None
                continue
            if not returning and self.state is FlightState.PAUSED:
                self._set(FlightState.FLYING, "resumed")
            dt = 0.0 if last_boot_ms is None else max(0.0, (tel.time_boot_ms - last_boot_ms) * 1e-3)
            last_boot_ms = tel.time_boot_ms
            with self._lock:
                tau = self._s.tau_s
            sp_pos, _, _ = self.trajectory.sample(tau)
            if np.linalg.norm(tel.position_map_m - sp_pos) < self.config.max_lag_m:
                if returning:
                    tau = max(0.0, tau - dt)
                else:
                    tau, settle_since = self._advance_to_viewpoint(tau, dt, tel.position_map_m, settle_since)
            with self._lock:
                self._s.tau_s = tau
            self._setpoint_at(tau, still=returning)
            end = 0.0 if returning else duration
            if tau == end and np.linalg.norm(tel.position_map_m - self.trajectory.sample(end)[0]) < self.config.takeoff_tolerance_m:
                break
        if self._stop.is_set():
            return
        with self._lock:
            aborted = self._s.abort_requested
        self._land()
        self._set(FlightState.ABORTED if aborted else FlightState.LANDED, "aborted and landed" if aborted else "landed")

    def _advance_to_viewpoint(
        self, tau: float, dt: float, position_map_m: npt.NDArray[np.float64], settle_since: float | None
    ) -> tuple[float, float | None]:
        """Advance the trajectory clock, but hold it at the next stop viewpoint until the vehicle is
        within ``viewpoint_tolerance_m`` of it (at most ``viewpoint_settle_s``), so each scan is
        taken where it was planned; returns the new clock and when the current hold began."""
        ahead = min(self.trajectory.duration_s, tau + dt)
        gates = self.trajectory.viewpoint_times_s
        gates = gates[(gates >= tau) & (gates < ahead)]
        if len(gates) == 0:
            return ahead, None
        gate = float(gates[0])
        gate_position, gate_velocity, _ = self.trajectory.sample(gate)
        if np.linalg.norm(gate_velocity) > 1e-3:  # a pass-through viewpoint: no hold
            return ahead, None
        arrived = np.linalg.norm(position_map_m - gate_position) < self.config.viewpoint_tolerance_m
        now = time.monotonic()
        if settle_since is None:
            settle_since = now
        if arrived or now - settle_since > self.config.viewpoint_settle_s:
            return ahead, None
        return gate, settle_since

    def _recover_link(self, tel: Telemetry | None) -> None:
        ap = self.autopilot
        if tel is not None and not tel.armed:
            raise FlightError("vehicle disarmed while the link was down")
        if not ap.in_role(Role.OFFBOARD):
            self._fault(f"vehicle left offboard during the link loss (now {ap.mode_name()}): re-engaging")
            ap.set_mode(Role.OFFBOARD)
        self._set(FlightState.FLYING, "link back: resuming")

    def _land(self) -> None:
        self._set(FlightState.LANDING, "landing")
        self.autopilot.land()
        with self._lock:
            self._s.streaming = False
        deadline = time.monotonic() + self.config.land_timeout_s
        while not self._stop.is_set():
            tel = self._telemetry()
            if tel is not None and (tel.landed or not tel.armed):
                return
            if time.monotonic() > deadline:
                raise FlightError("vehicle did not land in time")
            time.sleep(0.1)

    # mission -------------------------------------------------------------------------------
    def _fly_mission(self) -> None:
        ap = self.autopilot
        home = ap.home()
        items = to_global(self.mission, home)
        resent = ap.upload_mission(items)
        if resent:
            self._fault(f"mission upload needed {resent} resend(s)")
        self._set(FlightState.TAKING_OFF, "mission uploaded: taking off")
        first = self.trajectory.positions_m[0]
        height = float(-ap.frame.map_to_ned(first)[2])
        if ap.dialect is Dialect.ARDUPILOT:
            ap.set_mode(Role.OFFBOARD)
            ap.arm(True)
            ap.takeoff(height)
        else:
            ap.arm(True)
            ap.command_long(mavlink.MAV_CMD_NAV_TAKEOFF, [0, 0, 0, math.nan, math.nan, math.nan, home.alt_m + height])
        deadline = time.monotonic() + self.config.takeoff_timeout_s
        while True:
            tel = self._telemetry()
            if tel is not None and tel.position_map_m[2] > first[2] - self.config.takeoff_tolerance_m:
                break
            if time.monotonic() > deadline:
                raise FlightError("take-off did not reach the first waypoint's height")
            time.sleep(0.05)
        last = len(items) - 1 + (1 if ap.dialect is Dialect.ARDUPILOT else 0)
        with self.link.subscribe(["MISSION_ITEM_REACHED"]) as reached:
            ap.set_mode(Role.MISSION)
            self._set(FlightState.FLYING, "flying the mission")
            paused = False
            while not self._stop.is_set():
                tel = self._telemetry()
                with self._lock:
                    abort, want_pause = self._s.abort_requested, self._s.pause_requested
                    self._s.tau_s = self.trajectory.duration_s * self._progress(reached, last)
                if self._mission_done:
                    break
                fault = ""
                if tel is not None and self._outside_fence(tel.position_map_m):
                    fault = "geofence left"
                elif tel is not None and not math.isnan(tel.battery_pct) and tel.battery_pct < self.config.low_battery_pct:
                    fault = f"low battery ({tel.battery_pct:.0f} %)"
                if abort or fault:
                    if fault:
                        self._fault(fault)
                    self._set(FlightState.RETURNING, f"{fault or 'abort'}: autopilot RTL")
                    ap.set_mode(Role.RTL)
                    self._await_landed()
                    self._set(FlightState.ABORTED if abort else FlightState.LANDED, "returned and landed")
                    return
                if not self.link.alive:
                    if self.state is not FlightState.LINK_LOST:
                        self._fault("link lost during the mission (the autopilot continues on its own)")
                        self._set(FlightState.LINK_LOST, "link lost")
                    time.sleep(0.1)
                    continue
                if self.state is FlightState.LINK_LOST:
                    self._set(FlightState.PAUSED if paused else FlightState.FLYING, "link back")
                if want_pause and not paused:
                    ap.set_mode(Role.HOLD)
                    paused = True
                    self._set(FlightState.PAUSED, "paused: holding")
                elif paused and not want_pause:
                    ap.set_mode(Role.MISSION)
                    paused = False
                    self._set(FlightState.FLYING, "resumed")
                time.sleep(0.1)
        if self._stop.is_set():
            return
        self._land()
        self._set(FlightState.LANDED, "mission complete, landed")

    def _progress(self, reached: Any, last: int) -> float:
        while not reached.empty():
            self._reached_max = max(self._reached_max, int(reached.get_nowait().seq))
        if self._reached_max >= last:
            self._mission_done = True
        return max(0.0, self._reached_max + 1) / (last + 1)

    def _await_landed(self) -> None:
        deadline = time.monotonic() + self.config.land_timeout_s
        while not self._stop.is_set() and time.monotonic() < deadline:
            tel = self._telemetry()
            if tel is not None and (tel.landed or not tel.armed):
                return
            time.sleep(0.1)
        raise FlightError("vehicle did not land in time after RTL")
