"""The SITL: sim clock, physics, commander, MAVLink links and LiDAR in one paced loop.

One thread steps everything at ``physics_rate_hz`` of sim time and paces sim time against the
wall clock at ``speed_factor`` (0: as fast as possible). When the host falls behind by more
than ``max_lag_s`` the pacing re-anchors instead of bursting to catch up, so the sim clock never
jumps and timeouts stay consistent; the achieved real-time factor is measured. LiDAR scans run
on a worker thread in lock-step: a new scan waits for the previous one, so none is dropped.
Stamps are ``epoch_ns + sim time``; MAVLink ``time_boot_ms`` is sim time; SYSTEM_TIME maps them.
"""

from __future__ import annotations

import json
import logging
import math
import queue
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType
from typing import Protocol

import numpy as np
import numpy.typing as npt
from pymavlink.dialects.v20 import common as mavlink

from uav_sim_bridge.raycast import MeshRaycaster
from uav_sim_bridge.sitl.commander import Commander, OffboardSetpoint
from uav_sim_bridge.sitl.errors import SitlError
from uav_sim_bridge.sitl.frames import (
    GeodeticReference,
    MapFrame,
    quat_ned_frd_to_enu_flu,
    quat_to_euler,
    quat_to_matrix,
)
from uav_sim_bridge.sitl.lidar import GroundPlane, LidarConfig, LidarScan, LidarScanner, RayCaster
from uav_sim_bridge.sitl.mavlink_server import DEFAULT_LINKS, LinkConfig, MavlinkServer
from uav_sim_bridge.sitl.mission import MissionStore, MissionTransfer
from uav_sim_bridge.sitl.params import ParameterSet
from uav_sim_bridge.sitl.px4_modes import FlightMode
from uav_sim_bridge.sitl.vehicle import Vehicle, VehicleConfig

__all__ = ["DEFAULT_RATES_HZ", "GroundTruth", "Sitl", "SitlConfig", "SitlOutput", "SitlStats", "load_mesh",
           "spawn_from_scene"]

_LOG = logging.getLogger("uav_sitl")

#: PX4-like default stream rates (Hz of sim time); SET_MESSAGE_INTERVAL changes them.
DEFAULT_RATES_HZ: dict[str, float] = {
    "HEARTBEAT": 1.0,
    "SYS_STATUS": 1.0,
    "EXTENDED_SYS_STATE": 5.0,
    "LOCAL_POSITION_NED": 30.0,
    "ATTITUDE": 50.0,
    "ATTITUDE_QUATERNION": 50.0,
    "GLOBAL_POSITION_INT": 20.0,
    "GPS_RAW_INT": 5.0,
    "HOME_POSITION": 0.5,
    "BATTERY_STATUS": 1.0,
    "SYSTEM_TIME": 1.0,
    "MISSION_CURRENT": 1.0,
    "VFR_HUD": 4.0,
    "POSITION_TARGET_LOCAL_NED": 10.0,
}
_MSG_IDS = {name: getattr(mavlink, f"MAVLINK_MSG_ID_{name}") for name in DEFAULT_RATES_HZ}
_MSG_IDS["AUTOPILOT_VERSION"] = mavlink.MAVLINK_MSG_ID_AUTOPILOT_VERSION
_NAMES_BY_ID = {v: k for k, v in _MSG_IDS.items()}
_SENSORS = (mavlink.MAV_SYS_STATUS_SENSOR_3D_GYRO | mavlink.MAV_SYS_STATUS_SENSOR_3D_ACCEL
            | mavlink.MAV_SYS_STATUS_SENSOR_3D_MAG | mavlink.MAV_SYS_STATUS_SENSOR_ABSOLUTE_PRESSURE
            | mavlink.MAV_SYS_STATUS_SENSOR_GPS | mavlink.MAV_SYS_STATUS_SENSOR_BATTERY)
_CAPABILITIES = (mavlink.MAV_PROTOCOL_CAPABILITY_MISSION_INT | mavlink.MAV_PROTOCOL_CAPABILITY_COMMAND_INT
                 | mavlink.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
                 | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_LOCAL_NED
                 | mavlink.MAV_PROTOCOL_CAPABILITY_SET_POSITION_TARGET_GLOBAL_INT
                 | mavlink.MAV_PROTOCOL_CAPABILITY_MAVLINK2)
_PX4_VERSION = (1 << 24) | (14 << 16) | (0 << 8) | 255


@dataclass(frozen=True)
class SitlConfig:
    """Everything the SITL needs; map ENU positions, WGS84 home, sim-time rates."""

    mesh_path: str | None = None
    spawn_map_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    spawn_yaw_enu_rad: float = 0.0
    home_lat_deg: float = 47.397742
    home_lon_deg: float = 8.545594
    home_alt_m: float = 488.0
    speed_factor: float = 1.0
    physics_rate_hz: float = 250.0
    odometry_rate_hz: float = 50.0
    collision_rate_hz: float = 50.0
    collision_radius_m: float = 0.2
    max_lag_s: float = 0.25
    links: tuple[LinkConfig, ...] = DEFAULT_LINKS
    lidar: LidarConfig | None = field(default_factory=LidarConfig)
    vehicle: VehicleConfig = field(default_factory=VehicleConfig)
    param_overrides: tuple[tuple[str, float], ...] = ()
    epoch_ns: int | None = None
    exit_on_crash: bool = False

    def __post_init__(self) -> None:
        if not (math.isfinite(self.speed_factor) and self.speed_factor >= 0.0):
            raise ValueError(f"speed_factor must be >= 0 (0: unpaced), got {self.speed_factor}")
        if not 50.0 <= self.physics_rate_hz <= 2000.0:
            raise ValueError(f"physics_rate_hz must be in [50, 2000], got {self.physics_rate_hz}")
        for name in ("odometry_rate_hz", "collision_rate_hz", "collision_radius_m", "max_lag_s"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive, got {value}")
        if len(self.spawn_map_m) != 3 or not all(math.isfinite(c) for c in self.spawn_map_m):
            raise ValueError(f"spawn_map_m must be 3 finite metres, got {self.spawn_map_m!r}")
        GeodeticReference(self.home_lat_deg, self.home_lon_deg, self.home_alt_m)


@dataclass(frozen=True)
class GroundTruth:
    """Body pose and twist in the map (ENU, FLU body) at ``stamp_ns``."""

    stamp_ns: int
    position_map_m: tuple[float, float, float]
    quaternion_map: tuple[float, float, float, float]
    velocity_map_mps: tuple[float, float, float]
    angular_velocity_flu_radps: tuple[float, float, float]


class SitlOutput(Protocol):
    """Where ground truth, scans and the clock go (ROS topics, a test recorder, nothing)."""

    def clock(self, stamp_ns: int) -> None:
        """The sim clock advanced to ``stamp_ns``."""

    def odometry(self, truth: GroundTruth) -> None:
        """Ground-truth odometry (called from the sim thread)."""

    def scan(self, scan: LidarScan, truth: GroundTruth) -> None:
        """A LiDAR scan and the pose it was taken from (called from the LiDAR thread)."""


@dataclass
class SitlStats:
    """What the run achieved (wall and sim seconds, rates, crash)."""

    sim_time_s: float = 0.0
    wall_time_s: float = 0.0
    steps: int = 0
    scans: int = 0
    rays_cast: int = 0
    lidar_busy_s: float = 0.0
    lag_resets: int = 0
    crashed: bool = False
    crash_reason: str = ""
    messages_sent: int = 0
    messages_received: int = 0

    @property
    def real_time_factor(self) -> float:
        """Sim seconds per wall second."""
        return self.sim_time_s / self.wall_time_s if self.wall_time_s > 0 else 0.0


def load_mesh(path: str | Path) -> MeshRaycaster:
    """A ray caster over a scene mesh file (PLY, OBJ, STL, COLLADA in its units, ...)."""
    from uav_sim_bridge.scene.mesh_io import load_mesh as read_mesh

    mesh = read_mesh(path)
    return MeshRaycaster(mesh.vertices_m, mesh.triangles)


def spawn_from_scene(mesh_path: str | Path) -> tuple[float, float, float] | None:
    """The ``spawn`` point of the ``scene.json`` beside a scene mesh, if there is one."""
    scene = Path(mesh_path).with_name("scene.json")
    if not scene.is_file():
        return None
    try:
        spawn = json.loads(scene.read_text())["spawn"]
        return float(spawn[0]), float(spawn[1]), float(spawn[2])
    except (KeyError, ValueError, TypeError, IndexError, json.JSONDecodeError) as exc:
        raise SitlError(f"{scene}: no usable 'spawn' [x, y, z]: {exc}") from exc


def _sphere_directions() -> npt.NDArray[np.float64]:
    dirs = [(x, y, z) for x in (-1, 0, 1) for y in (-1, 0, 1) for z in (-1, 0, 1) if (x, y, z) != (0, 0, 0)]
    d = np.asarray(dirs, dtype=np.float64)
    return d / np.linalg.norm(d, axis=1, keepdims=True)


class _LidarWorker:
    """Casts scans off the sim thread, one at a time (``submit`` waits for the previous)."""

    def __init__(self, scanner: LidarScanner, output: SitlOutput, stats: SitlStats) -> None:
        self._scanner = scanner
        self._output = output
        self._stats = stats
        self._jobs: queue.Queue[tuple[GroundTruth, npt.NDArray[np.float64]] | None] = queue.Queue(maxsize=1)
        self._idle = threading.Event()
        self._idle.set()
        self.error: BaseException | None = None
        self._thread = threading.Thread(target=self._run, name="uav_sitl-lidar", daemon=True)
        self._thread.start()

    def submit(self, truth: GroundTruth, rotation: npt.NDArray[np.float64], stop: threading.Event) -> None:
        while not self._idle.wait(0.05):
            if stop.is_set():
                return
        self._idle.clear()
        self._jobs.put((truth, rotation))

    def _run(self) -> None:
        while True:
            job = self._jobs.get()
            if job is None:
                return
            truth, rotation = job
            try:
                t0 = time.perf_counter()
                scan = self._scanner.scan(truth.stamp_ns, truth.position_map_m, rotation)
                self._output.scan(scan, truth)
                self._stats.lidar_busy_s += time.perf_counter() - t0
                self._stats.scans += 1
                self._stats.rays_cast += scan.rays_cast
            except Exception as exc:  # keep the sim alive; report once
                if self.error is None:
                    _LOG.exception("LiDAR scan failed")
                self.error = exc
            finally:
                self._idle.set()

    def close(self) -> None:
        self._idle.wait(2.0)
        self._jobs.put(None)
        self._thread.join(timeout=2.0)


class _NullOutput:
    def clock(self, stamp_ns: int) -> None:
        """Nothing."""

    def odometry(self, truth: GroundTruth) -> None:
        """Nothing."""

    def scan(self, scan: LidarScan, truth: GroundTruth) -> None:
        """Nothing."""


class Sitl:
    """The simulator as a context manager: ``with Sitl(cfg) as sim: sim.wait(...)``."""

    def __init__(self, config: SitlConfig, output: SitlOutput | None = None,
                 world: RayCaster | MeshRaycaster | None = None) -> None:
        self.config = config
        self.output: SitlOutput = output if output is not None else _NullOutput()
        self.mesh: RayCaster | MeshRaycaster | None = world
        if self.mesh is None and config.mesh_path is not None:
            self.mesh = load_mesh(config.mesh_path)
        self.world: RayCaster | MeshRaycaster = self.mesh if self.mesh is not None else GroundPlane(0.0)
        self.frame = MapFrame(config.spawn_map_m)
        self.geo = GeodeticReference(config.home_lat_deg, config.home_lon_deg, config.home_alt_m)
        self.params = ParameterSet(overrides=dict(config.param_overrides))
        self.missions = MissionStore()
        self.mission_transfer = MissionTransfer(self.missions)
        yaw_ned = math.pi / 2.0 - config.spawn_yaw_enu_rad
        self.vehicle = Vehicle(config.vehicle, self.params, yaw_rad=yaw_ned)
        self.commander = Commander(self.params, self.geo, self.missions, notify=self._statustext,
                                   on_item_reached=self._item_reached)
        self.stats = SitlStats()
        self.epoch_ns = config.epoch_ns if config.epoch_ns is not None else time.time_ns()
        self._dt_s = 1.0 / config.physics_rate_hz
        self._step = 0
        self._server: MavlinkServer | None = None
        self._lidar: _LidarWorker | None = None
        self._thread: threading.Thread | None = None
        self._stop = threading.Event()
        self._done = threading.Event()
        self._rates = {name: rate for name, rate in DEFAULT_RATES_HZ.items()}
        self._next_due = {name: 0.0 for name in self._rates}
        self._ground_down_m = self._ground_below(config.spawn_map_m, lift_m=0.5)
        if math.isfinite(self._ground_down_m):
            self.vehicle.place((0.0, 0.0, self._ground_down_m))  # at rest on the floor under the spawn
        self._sphere = _sphere_directions()
        self._last_center: npt.NDArray[np.float64] | None = None
        self._battery_used = 0.0
        self.error: BaseException | None = None

    # -- lifecycle -------------------------------------------------------------------------
    def __enter__(self) -> Sitl:
        self.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None,
                 tb: TracebackType | None) -> None:
        self.close()

    def start(self) -> None:
        """Open the links and start the sim and LiDAR threads."""
        cfg = self.config
        self._server = MavlinkServer(cfg.links, system_id=int(self.params["MAV_SYS_ID"]))
        if cfg.lidar is not None:
            self._lidar = _LidarWorker(LidarScanner(cfg.lidar, self.world), self.output, self.stats)
        self._thread = threading.Thread(target=self._run, name="uav_sitl-sim", daemon=True)
        self._thread.start()
        _LOG.info("SITL started: spawn %s (map ENU), home %.6f %.6f %.1f m, speed factor %g, %s",
                  cfg.spawn_map_m, cfg.home_lat_deg, cfg.home_lon_deg, cfg.home_alt_m, cfg.speed_factor,
                  f"scene mesh {cfg.mesh_path or ''}" if self.mesh is not None else "open space")

    def stop(self) -> None:
        """Ask the loop to end (safe from signal handlers and other threads)."""
        self._stop.set()

    def close(self) -> None:
        """Stop and release threads and sockets."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(timeout=5.0)
        if self._lidar is not None:
            self._lidar.close()
        if self._server is not None:
            self.stats.messages_sent = self._server.counters["sent"]
            self.stats.messages_received = self._server.counters["received"]
            self._server.close()
        _LOG.info("SITL stopped after %.1f s sim / %.1f s wall (x%.2f), %d scans%s",
                  self.stats.sim_time_s, self.stats.wall_time_s, self.stats.real_time_factor, self.stats.scans,
                  f", CRASHED: {self.stats.crash_reason}" if self.stats.crashed else "")

    def wait(self, timeout_s: float | None = None) -> bool:
        """Block until the loop ends (stop, crash with exit_on_crash, error); False on timeout."""
        return self._done.wait(timeout_s)

    @property
    def local_ports(self) -> list[int]:
        """The bound UDP port of each link (useful with local port 0)."""
        return self._server.local_ports if self._server is not None else []

    @property
    def sim_time_s(self) -> float:
        """Sim seconds since boot."""
        return self._step * self._dt_s

    def stamp_ns(self) -> int:
        """The current sim time as a stamp (epoch + sim time)."""
        return self.epoch_ns + round(self.sim_time_s * 1e9)

    # -- the loop --------------------------------------------------------------------------
    def _run(self) -> None:
        try:
            self._loop()
        except Exception as exc:
            _LOG.exception("SITL loop failed")
            self.error = exc
        finally:
            self._done.set()

    def _loop(self) -> None:
        cfg = self.config
        wall0 = anchor_wall = time.monotonic()
        anchor_sim = 0.0
        collision_every = max(1, round(cfg.physics_rate_hz / cfg.collision_rate_hz))
        odom_period = 1.0 / cfg.odometry_rate_hz
        scan_period = 1.0 / cfg.lidar.rate_hz if cfg.lidar is not None else math.inf
        next_odom = 0.0
        next_scan = 0.0 if self._lidar is not None else math.inf
        while not self._stop.is_set():
            t = self.sim_time_s
            if cfg.speed_factor > 0.0:
                delay = anchor_wall + (t - anchor_sim) / cfg.speed_factor - time.monotonic()
                if delay > 0.002:
                    self._stop.wait(delay)
                elif delay < -cfg.max_lag_s:
                    anchor_wall, anchor_sim = time.monotonic(), t
                    self.stats.lag_resets += 1
            self._handle_incoming(t)
            self.mission_transfer.poll(self._send)
            est = self.vehicle.estimated_state()
            setpoint = self.commander.update(t, est)
            impact = self.vehicle.step(self._dt_s, setpoint, self._ground_down_m)
            if impact > cfg.vehicle.crash_speed_mps and not self.commander.crashed:
                self._crash(f"hit the ground at {impact:.1f} m/s")
            if self.commander.armed:
                self._battery_used += self._dt_s * (0.2 + 0.8 * self.vehicle.thrust_n / self.vehicle.max_thrust_n)
            self._step += 1
            if self._step % collision_every == 0:
                self._check_collision()
            self._send_telemetry(t)
            if t >= next_odom or t >= next_scan:
                truth = self.ground_truth()
                self.output.clock(truth.stamp_ns)
                self.output.odometry(truth)
                if t >= next_odom:
                    next_odom += odom_period
                if t >= next_scan and self._lidar is not None:
                    next_scan += scan_period
                    rotation = quat_to_matrix(truth.quaternion_map)
                    self._lidar.submit(truth, rotation, self._stop)
            self.stats.sim_time_s = self.sim_time_s
            self.stats.wall_time_s = time.monotonic() - wall0
            self.stats.steps = self._step
            if self.commander.crashed and cfg.exit_on_crash:
                break

    # -- world -----------------------------------------------------------------------------
    def _ground_below(self, point_map: tuple[float, float, float] | npt.NDArray[np.float64],
                      lift_m: float = 0.05) -> float:
        """NED down the body origin has when resting on the floor under a map point (inf: none).

        The floor is looked for from ``lift_m`` above the point, so a point a little below the
        floor surface (a spawn on a floor with some thickness) still finds it.
        """
        origin = np.asarray(point_map, dtype=np.float64) + np.array([0.0, 0.0, lift_m])
        hits = self.world.cast(origin.reshape(1, 3), np.array([[0.0, 0.0, -1.0]]), 100.0)
        if not np.isfinite(hits.distance_m[0]):
            return math.inf
        floor_z = origin[2] - hits.distance_m[0]
        return float(self.config.spawn_map_m[2] - floor_z - self.config.vehicle.rest_height_m)

    def _check_collision(self) -> None:
        if self.mesh is None or self.commander.crashed:
            return
        radius = self.config.collision_radius_m
        pos_map = self.frame.ned_to_map(self.vehicle.p)
        center = pos_map
        self._ground_down_m = self._ground_below(pos_map)
        hits = self.world.cast(center.reshape(1, 3), self._sphere, radius * 0.999)
        hit = np.isfinite(hits.distance_m)
        # floor contact below the body is resolved by the physics, not a crash
        floor = (self._sphere[:, 2] < 0) & (np.abs(hits.normal[:, 2]) > 0.7)
        crash = hit & ~floor
        if not crash.any() and self._last_center is not None:
            delta = center - self._last_center
            length = float(np.linalg.norm(delta))
            if length > 1e-6:
                swept = self.world.cast(self._last_center.reshape(1, 3), (delta / length).reshape(1, 3), length)
                if np.isfinite(swept.distance_m[0]) and abs(swept.normal[0, 2]) <= 0.7:
                    crash = np.array([True])
        self._last_center = center
        if crash.any():
            self._crash(f"collided with the scene at map ({pos_map[0]:.2f}, {pos_map[1]:.2f}, {pos_map[2]:.2f})")

    def _crash(self, reason: str) -> None:
        self.stats.crashed = True
        self.stats.crash_reason = reason
        self.commander.crash(reason)

    def ground_truth(self) -> GroundTruth:
        """The true body state in the map frame, stamped now."""
        v = self.vehicle
        ox, oy, oz = self.config.spawn_map_m
        n, e, d = v.p
        vn, ve, vd = v.v
        w = v.w
        qw, qx, qy, qz = (float(c) for c in quat_ned_frd_to_enu_flu(v.q))
        return GroundTruth(self.stamp_ns(), (e + ox, n + oy, oz - d), (qw, qx, qy, qz),
                           (ve, vn, -vd), (w[0], -w[1], -w[2]))

    # -- MAVLink in ------------------------------------------------------------------------
    def _send(self, msg: object, link: int | None = None) -> None:
        if self._server is not None:
            self._server.send(msg, link)

    def _statustext(self, severity: int, text: str) -> None:
        self._send(mavlink.MAVLink_statustext_message(severity, text[:50].encode(), 0, 0))

    def _item_reached(self, seq: int) -> None:
        _LOG.info("mission item %d reached", seq)
        self._send(mavlink.MAVLink_mission_item_reached_message(seq))
        self._send_mission_current()

    def _send_mission_current(self) -> None:
        items = self.missions.get()
        cmd = self.commander
        if not items:
            state = mavlink.MISSION_STATE_NO_MISSION
        elif cmd.mission_finished:
            state = mavlink.MISSION_STATE_COMPLETE
        elif cmd.mode is FlightMode.AUTO_MISSION:
            state = mavlink.MISSION_STATE_ACTIVE
        else:
            state = mavlink.MISSION_STATE_NOT_STARTED
        self._send(mavlink.MAVLink_mission_current_message(
            cmd.mission_seq, len(items), state, int(cmd.mode is FlightMode.AUTO_MISSION)))

    def _handle_incoming(self, now_s: float) -> None:
        if self._server is None:
            return
        for link, msg in self._server.receive():
            try:
                self._dispatch(link, msg, now_s)
            except (ValueError, TypeError, AttributeError, OverflowError) as exc:
                _LOG.warning("ignored a malformed %s: %s", msg.get_type(), exc)  # type: ignore[attr-defined]

    def _for_us(self, msg: object) -> bool:
        system = getattr(msg, "target_system", 0)
        component = getattr(msg, "target_component", 0)
        return system in (0, self._server.system_id) and component in (0, 1)  # type: ignore[union-attr]

    def _dispatch(self, link: int, msg: object, now_s: float) -> None:
        kind = msg.get_type()  # type: ignore[attr-defined]
        send_back: Callable[[object], None] = lambda m: self._send(m, link)  # noqa: E731
        if kind in ("HEARTBEAT", "TIMESYNC", "SYSTEM_TIME"):
            if kind == "TIMESYNC" and msg.tc1 == 0:  # type: ignore[attr-defined]
                send_back(mavlink.MAVLink_timesync_message(round(now_s * 1e9), msg.ts1))  # type: ignore[attr-defined]
            return
        if not self._for_us(msg):
            return
        if self.mission_transfer.handle(msg, send_back):
            return
        if kind in ("COMMAND_LONG", "COMMAND_INT"):
            self._on_command(msg, send_back)
        elif kind == "SET_POSITION_TARGET_LOCAL_NED":
            sp = OffboardSetpoint.from_local_ned(msg, now_s, self.vehicle.true_state().yaw_rad)
            if sp is not None:
                self.commander.set_offboard(sp)
        elif kind == "SET_POSITION_TARGET_GLOBAL_INT":
            self._on_global_target(msg, now_s)
        elif kind == "MANUAL_CONTROL":
            self.commander.set_manual(msg.x, msg.y, msg.z, msg.r)  # type: ignore[attr-defined]
        elif kind == "MISSION_SET_CURRENT":
            if self.commander.set_mission_current(int(msg.seq)):  # type: ignore[attr-defined]
                self._send_mission_current()
        elif kind == "PARAM_REQUEST_LIST":
            for name in self.params:
                send_back(self._param_value(name))
        elif kind == "PARAM_REQUEST_READ":
            index = int(msg.param_index)  # type: ignore[attr-defined]
            found = self.params.name_at(index) if index >= 0 else _param_id(msg.param_id)  # type: ignore[attr-defined]
            if found is not None and found in self.params:
                send_back(self._param_value(found))
        elif kind == "PARAM_SET":
            name = _param_id(msg.param_id)  # type: ignore[attr-defined]
            if name in self.params:
                value = ParameterSet.decode(float(msg.param_value), int(msg.param_type))  # type: ignore[attr-defined]
                if self.params.set(name, value):
                    _LOG.info("param %s = %g", name, value)
                else:
                    _LOG.warning("param %s: %g refused (range %g..%g)", name, value,
                                 self.params.spec(name).min_value, self.params.spec(name).max_value)
                self._send(self._param_value(name))

    def _param_value(self, name: str) -> object:
        return mavlink.MAVLink_param_value_message(
            name.encode(), self.params.encode(name), self.params.spec(name).param_type,
            len(self.params), self.params.index_of(name))

    def _on_global_target(self, msg: object, now_s: float) -> None:
        m = msg
        frame = int(m.coordinate_frame)  # type: ignore[attr-defined]
        if frame not in (mavlink.MAV_FRAME_GLOBAL_INT, mavlink.MAV_FRAME_GLOBAL_RELATIVE_ALT_INT,
                         mavlink.MAV_FRAME_GLOBAL_TERRAIN_ALT_INT):
            return
        alt = float(m.alt)  # type: ignore[attr-defined]
        if frame != mavlink.MAV_FRAME_GLOBAL_INT:
            alt += self.geo.alt_m - self.commander.home_ned[2]
        n, e, d = self.geo.geodetic_to_ned(m.lat_int / 1e7, m.lon_int / 1e7, alt)  # type: ignore[attr-defined]
        local = mavlink.MAVLink_set_position_target_local_ned_message(
            0, 0, 0, mavlink.MAV_FRAME_LOCAL_NED, m.type_mask, n, e, d, m.vx, m.vy, m.vz,  # type: ignore[attr-defined]
            m.afx, m.afy, m.afz, m.yaw, m.yaw_rate)  # type: ignore[attr-defined]
        sp = OffboardSetpoint.from_local_ned(local, now_s, self.vehicle.true_state().yaw_rad)
        if sp is not None:
            self.commander.set_offboard(sp)

    def _on_command(self, msg: object, send_back: Callable[[object], None]) -> None:
        m = msg
        command = int(m.command)  # type: ignore[attr-defined]
        if m.get_type() == "COMMAND_INT":  # type: ignore[attr-defined]
            p = (m.param1, m.param2, m.param3, m.param4, m.x / 1e7, m.y / 1e7, m.z)  # type: ignore[attr-defined]
        else:
            p = (m.param1, m.param2, m.param3, m.param4, m.param5, m.param6, m.param7)  # type: ignore[attr-defined]
        params = tuple(float(v) for v in p)
        after: Callable[[], None] | None = None
        if command == mavlink.MAV_CMD_REQUEST_MESSAGE:
            name = _NAMES_BY_ID.get(int(params[0])) if math.isfinite(params[0]) else None
            result = mavlink.MAV_RESULT_ACCEPTED if name is not None else mavlink.MAV_RESULT_DENIED
            if name is not None:
                after = lambda: self._emit(name, self.sim_time_s)  # noqa: E731
        elif command == mavlink.MAV_CMD_REQUEST_AUTOPILOT_CAPABILITIES:
            result = mavlink.MAV_RESULT_ACCEPTED
            after = lambda: self._emit("AUTOPILOT_VERSION", self.sim_time_s)  # noqa: E731
        elif command == mavlink.MAV_CMD_SET_MESSAGE_INTERVAL:
            result = self._set_interval(params[0], params[1])
        elif command == mavlink.MAV_CMD_GET_MESSAGE_INTERVAL:
            name = _NAMES_BY_ID.get(int(params[0])) if math.isfinite(params[0]) else None
            result = mavlink.MAV_RESULT_ACCEPTED if name in self._rates else mavlink.MAV_RESULT_DENIED
            if name in self._rates:
                rate = self._rates[name]  # type: ignore[index]
                after = lambda: send_back(mavlink.MAVLink_message_interval_message(  # noqa: E731
                    int(params[0]), round(1e6 / rate) if rate > 0 else -1))
        else:
            result = self.commander.handle_command(command, params)
        send_back(mavlink.MAVLink_command_ack_message(command, result, 0, 0, m.get_srcSystem(),  # type: ignore[attr-defined]
                                                      m.get_srcComponent()))  # type: ignore[attr-defined]
        if after is not None:
            after()

    def _set_interval(self, message_id: float, interval_us: float) -> int:
        name = _NAMES_BY_ID.get(int(message_id)) if math.isfinite(message_id) else None
        if name is None or name not in self._rates or not math.isfinite(interval_us):
            return mavlink.MAV_RESULT_FAILED
        if interval_us == -1:
            self._rates[name] = 0.0
        elif interval_us == 0:
            self._rates[name] = DEFAULT_RATES_HZ[name]
        elif interval_us > 0:
            self._rates[name] = min(1e6 / interval_us, self.config.physics_rate_hz)
        else:
            return mavlink.MAV_RESULT_DENIED
        self._next_due[name] = self.sim_time_s
        return mavlink.MAV_RESULT_ACCEPTED

    # -- telemetry out ---------------------------------------------------------------------
    def _send_telemetry(self, now_s: float) -> None:
        for name, rate in self._rates.items():
            if rate > 0.0 and now_s >= self._next_due[name]:
                self._next_due[name] = max(self._next_due[name] + 1.0 / rate, now_s)
                self._emit(name, now_s)

    def _emit(self, name: str, now_s: float) -> None:
        msg = self._telemetry_message(name, now_s)
        if msg is not None:
            self._send(msg)

    def _telemetry_message(self, name: str, now_s: float) -> object | None:
        cmd = self.commander
        v = self.vehicle
        boot_ms = int(now_s * 1000.0)
        if name == "HEARTBEAT":
            base = mavlink.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | mavlink.MAV_MODE_FLAG_STABILIZE_ENABLED
            if cmd.armed:
                base |= mavlink.MAV_MODE_FLAG_SAFETY_ARMED
            if cmd.mode.main_mode in (4, 6):
                base |= mavlink.MAV_MODE_FLAG_GUIDED_ENABLED
            if cmd.mode.main_mode == 4:
                base |= mavlink.MAV_MODE_FLAG_AUTO_ENABLED
            status = (mavlink.MAV_STATE_EMERGENCY if cmd.crashed else
                      mavlink.MAV_STATE_ACTIVE if cmd.armed else mavlink.MAV_STATE_STANDBY)
            return mavlink.MAVLink_heartbeat_message(mavlink.MAV_TYPE_QUADROTOR, mavlink.MAV_AUTOPILOT_PX4,
                                                     base, cmd.mode.custom_mode, status, 3)
        est = v.estimated_state()
        if name == "LOCAL_POSITION_NED":
            p, vel = est.position_ned_m, est.velocity_ned_mps
            return mavlink.MAVLink_local_position_ned_message(boot_ms, p[0], p[1], p[2], vel[0], vel[1], vel[2])
        if name == "ATTITUDE":
            roll, pitch, yaw = quat_to_euler(est.quaternion)
            w = est.rates_frd_radps
            return mavlink.MAVLink_attitude_message(boot_ms, roll, pitch, yaw, w[0], w[1], w[2])
        if name == "ATTITUDE_QUATERNION":
            q, w = est.quaternion, est.rates_frd_radps
            return mavlink.MAVLink_attitude_quaternion_message(boot_ms, q[0], q[1], q[2], q[3], w[0], w[1], w[2],
                                                               [0.0, 0.0, 0.0, 0.0])
        if name in ("GLOBAL_POSITION_INT", "GPS_RAW_INT", "VFR_HUD"):
            p, vel = est.position_ned_m, est.velocity_ned_mps
            lat, lon, alt = self.geo.ned_to_geodetic(p[0], p[1], p[2])
            hdg = math.degrees(est.yaw_rad) % 360.0
            if name == "GLOBAL_POSITION_INT":
                return mavlink.MAVLink_global_position_int_message(
                    boot_ms, round(lat * 1e7), round(lon * 1e7), round(alt * 1000.0),
                    round((cmd.home_ned[2] - p[2]) * 1000.0), _cms(vel[0]), _cms(vel[1]), _cms(vel[2]),
                    round(hdg * 100.0) % 36000)
            ground_speed = math.hypot(vel[0], vel[1])
            if name == "GPS_RAW_INT":
                cog = round(math.degrees(math.atan2(vel[1], vel[0])) % 360.0 * 100.0) % 36000
                return mavlink.MAVLink_gps_raw_int_message(
                    round(now_s * 1e6), 3, round(lat * 1e7), round(lon * 1e7), round(alt * 1000.0), 70, 100,
                    round(ground_speed * 100.0), cog, 12)
            return mavlink.MAVLink_vfr_hud_message(ground_speed, ground_speed, round(hdg) % 360,
                                                   round(100.0 * est.thrust_fraction), alt, -vel[2])
        if name == "HOME_POSITION":
            h = cmd.home_ned
            lat, lon, alt = self.geo.ned_to_geodetic(h[0], h[1], h[2])
            return mavlink.MAVLink_home_position_message(
                round(lat * 1e7), round(lon * 1e7), round(alt * 1000.0), h[0], h[1], h[2],
                [1.0, 0.0, 0.0, 0.0], 0.0, 0.0, 0.0, round(now_s * 1e6))
        if name == "EXTENDED_SYS_STATE":
            return mavlink.MAVLink_extended_sys_state_message(mavlink.MAV_VTOL_STATE_UNDEFINED, int(cmd.landed_state))
        if name in ("SYS_STATUS", "BATTERY_STATUS"):
            remaining = max(0.0, 1.0 - self._battery_used / 1800.0)
            voltage_mv = round(4 * (3.5 + 0.7 * remaining) * 1000)
            current_ca = round(100 * (2.0 + 20.0 * est.thrust_fraction)) if cmd.armed else 50
            if name == "SYS_STATUS":
                # PX4 reports its pre-arm checks as the PREARM_CHECK sensor bit
                prearm = mavlink.MAV_SYS_STATUS_PREARM_CHECK
                health = _SENSORS | (prearm if self.commander.armable() else 0)
                return mavlink.MAVLink_sys_status_message(_SENSORS | prearm, _SENSORS | prearm, health, 200,
                                                          voltage_mv, current_ca,
                                                          round(100 * remaining), 0, 0, 0, 0, 0, 0)
            cells = [voltage_mv // 4] * 4 + [65535] * 6
            return mavlink.MAVLink_battery_status_message(
                0, mavlink.MAV_BATTERY_FUNCTION_ALL, mavlink.MAV_BATTERY_TYPE_LIPO, 2500, cells, current_ca,
                round(self._battery_used / 3.6 * 5.0), -1, round(100 * remaining))
        if name == "SYSTEM_TIME":
            return mavlink.MAVLink_system_time_message(self.stamp_ns() // 1000, boot_ms)
        if name == "MISSION_CURRENT":
            self._send_mission_current()
            return None
        if name == "POSITION_TARGET_LOCAL_NED":
            t = cmd.offboard
            if t is None or cmd.mode is not FlightMode.OFFBOARD:
                return None
            return mavlink.MAVLink_position_target_local_ned_message(
                boot_ms, mavlink.MAV_FRAME_LOCAL_NED, 0, *t.position_m, *t.velocity_mps, *t.acceleration_mps2,
                t.yaw_rad, t.yaw_rate_radps)
        if name == "AUTOPILOT_VERSION":
            return mavlink.MAVLink_autopilot_version_message(
                _CAPABILITIES, _PX4_VERSION, _PX4_VERSION, 0, 0, [0] * 8, [0] * 8, [0] * 8, 0x26AC, 0x11,
                0x4858_4649_4C4C_0001)
        return None


def _cms(value_mps: float) -> int:
    return max(-32768, min(32767, round(value_mps * 100.0)))


def _param_id(raw: object) -> str:
    text = raw.decode(errors="ignore") if isinstance(raw, bytes) else str(raw)
    return text.split("\x00", 1)[0]

