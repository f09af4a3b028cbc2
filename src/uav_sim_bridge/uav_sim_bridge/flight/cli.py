"""``holefill fly`` (plan, fly and record a tour) and ``holefill replay`` (play a recording back onto ROS)."""

from __future__ import annotations

import argparse
import json
import signal
import subprocess
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Literal

import numpy as np
import numpy.typing as npt
from holefill.occupancy import GridConfig, OccupancyGrid
from holefill.params import load_config
from holefill.progress import Progress

from uav_sim_bridge.flight.errors import FlightError
from uav_sim_bridge.flight.path_planner import PathPlanner, PlannerConfig
from uav_sim_bridge.flight.trajectory import FlightPlan, TrajectoryConfig, plan_flight

__all__ = ["FlyCommand", "FlyConfig", "ReplayCommand", "mesh_clearance_m", "mesh_cloud"]


@dataclass(frozen=True)
class FlyConfig:
    """Everything ``holefill fly`` plans and flies with (``--set grid.clearance_m=0.6`` etc.)."""

    grid: GridConfig = field(default_factory=GridConfig)
    planner: PlannerConfig = field(default_factory=PlannerConfig)
    trajectory: TrajectoryConfig = field(default_factory=TrajectoryConfig)
    style: Literal["offboard", "mission"] = "offboard"
    speed_factor: float = 5.0
    surface_spacing_m: float = 0.1
    odometry_rate_hz: float = 20.0
    low_battery_pct: float = 20.0
    geofence_margin_m: float = 1.0
    home: tuple[float, float, float] = (47.397742, 8.545594, 488.0)

    def __post_init__(self) -> None:
        if not self.speed_factor > 0.0:
            raise ValueError(f"speed_factor must be > 0, got {self.speed_factor}")
        if not self.surface_spacing_m > 0.0:
            raise ValueError(f"surface_spacing_m must be > 0, got {self.surface_spacing_m}")
        if not self.odometry_rate_hz > 0.0:
            raise ValueError(f"odometry_rate_hz must be > 0, got {self.odometry_rate_hz}")


def _load_mesh(path: Path) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    from uav_sim_bridge.scene.mesh_io import load_mesh

    try:
        mesh = load_mesh(path)
    except (OSError, ValueError) as exc:
        raise FlightError(f"cannot read mesh {path}: {exc}") from exc
    return mesh.vertices_m, mesh.triangles


def mesh_cloud(vertices_m: npt.ArrayLike, triangles: npt.ArrayLike, spacing_m: float) -> npt.NDArray[np.float64]:
    """Points covering a mesh's surface at ``spacing_m`` (for the occupancy grid)."""
    from uav_sim_bridge.scene.truth import sample_surface

    samples = sample_surface(vertices_m, triangles, spacing_m)
    return np.vstack([samples.points_m, np.asarray(vertices_m, dtype=np.float64)])


def mesh_clearance_m(vertices_m: npt.ArrayLike, triangles: npt.ArrayLike, points_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Distance from each point to the mesh surface (metres)."""
    import open3d as o3d

    scene = o3d.t.geometry.RaycastingScene()
    scene.add_triangles(
        o3d.core.Tensor(np.asarray(vertices_m, dtype=np.float32)), o3d.core.Tensor(np.asarray(triangles, dtype=np.uint32))
    )
    query = o3d.core.Tensor(np.asarray(points_m, dtype=np.float32).reshape(-1, 3))
    return scene.compute_distance(query).numpy().astype(np.float64)


def _spawn(args: argparse.Namespace, tour_start: tuple[float, float, float] | None, mesh: Path) -> tuple[float, float, float]:
    if args.spawn:
        try:
            x, y, z = (float(v) for v in args.spawn.split(","))
        except ValueError as exc:
            raise FlightError(f"--spawn wants X,Y,Z, got {args.spawn!r}") from exc
        return x, y, z
    scene = mesh.with_name("scene.json")
    if scene.is_file():
        try:
            s = json.loads(scene.read_text())["spawn"]
            return float(s[0]), float(s[1]), float(s[2])
        except (KeyError, ValueError, TypeError, IndexError, json.JSONDecodeError) as exc:
            raise FlightError(f"{scene}: no usable spawn: {exc}") from exc
    if tour_start is not None:
        return tour_start
    raise FlightError("no take-off point: pass --spawn X,Y,Z or put scene.json beside the mesh")


def _free_udp_port() -> int:
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


class _Recording:
    """In-process ROS side of ``fly``: raw subscriptions to the SITL's scans into the bag."""

    def __init__(self, out: Path, chunk_period_s: float = 1.0) -> None:
        import rclpy
        from rclpy.executors import SingleThreadedExecutor

        from uav_sim_bridge.flight.recorder import (
            RecorderConfig,
            ScanRecorder,
            tune_allocator_for_large_messages,
        )
        from uav_sim_bridge.flight.recorder_node import DEFAULT_TOPICS, message_class, qos_for

        tune_allocator_for_large_messages()
        self.recorder = ScanRecorder(out, RecorderConfig(chunk_period_s=chunk_period_s))
        self.recorder.open()
        self._context = rclpy.Context()
        rclpy.init(context=self._context)
        self.node = rclpy.create_node("holefill_fly", context=self._context)
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        for entry in DEFAULT_TOPICS:
            topic, _, msgtype = entry.partition("=")
            self.recorder.add_topic(topic, msgtype)
            if topic in ("uav/lidar/points", "uav/ground_truth/odometry"):
                self.node.create_subscription(message_class(msgtype), topic, self._writer(topic), qos_for(topic), raw=True)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()

    def _spin(self) -> None:
        from rclpy.executors import ExternalShutdownException

        try:
            while self._context.ok():
                self._executor.spin_once(timeout_sec=0.1)
        except ExternalShutdownException:
            return

    def _writer(self, topic: str) -> Any:
        def write(data: bytes) -> None:
            self.recorder.write(topic, self.now_ns(), data)

        return write

    def now_ns(self) -> int:
        return int(self.node.get_clock().now().nanoseconds)

    def write(self, topic: str, msg: Any) -> None:
        from rclpy.serialization import serialize_message

        self.recorder.write(topic, self.now_ns(), serialize_message(msg))

    def close(self) -> None:
        self._context.try_shutdown()
        self._thread.join(timeout=3.0)
        self._executor.shutdown()
        self.node.destroy_node()
        self.recorder.close()


class FlyCommand:
    """``holefill fly tour.json --mesh MESH [--connect URL] --record OUT``."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Arguments of ``holefill fly``."""
        parser.add_argument("tour", type=Path, help="tour.json from `holefill solve`")
        parser.add_argument("--mesh", type=Path, required=True, help="scene mesh (collision geometry, SITL world)")
        parser.add_argument("--connect", help="MAVLink URL of a running autopilot (default: start the SITL)")
        parser.add_argument("--record", type=Path, help="rosbag2 MCAP directory to record into")
        parser.add_argument("--spawn", help="X,Y,Z take-off point in the map (default: scene.json beside the mesh)")
        parser.add_argument("--plan-out", type=Path, help="also write a QGroundControl .plan here")
        parser.add_argument("--config", type=Path, help="YAML with FlyConfig values")
        parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override a FlyConfig value")
        parser.add_argument("--timeout-s", type=float, default=1800.0, help="give up after this many wall seconds")
        parser.add_argument("--no-progress", action="store_true", help="no stage timings on stderr")

    def run(self, args: argparse.Namespace) -> int:
        """Plan, fly, record and print the summary; exit 0 when the vehicle landed without faults."""
        from uav_sim_bridge.flight.tour import read_tour

        cfg = load_config(FlyConfig, yaml_path=args.config, overrides=args.set)
        progress = Progress(not args.no_progress)
        tour = read_tour(args.tour)
        if not tour.waypoints:
            raise FlightError(f"{args.tour} has no waypoints")
        if not args.mesh.is_file():
            raise FlightError(f"mesh {args.mesh} does not exist")
        spawn = _spawn(args, tour.start_m, args.mesh)
        with progress.stage("plan"):
            vertices, triangles = _load_mesh(args.mesh)
            grid = OccupancyGrid.from_points(mesh_cloud(vertices, triangles, cfg.surface_spacing_m), cfg.grid)
            planner = PathPlanner(grid, cfg.planner)
            plan = plan_flight(planner, spawn, tour.positions_m, tour.yaws_rad, cfg.trajectory)
            clearance = mesh_clearance_m(vertices, triangles, plan.trajectory.positions_m)
        print(
            f"planned {plan.path_length_m:.1f} m through {len(tour.waypoints)} viewpoints, "
            f"{plan.trajectory.duration_s:.1f} s at the limits, min clearance {clearance.min():.2f} m",
            file=sys.stderr,
        )
        if args.plan_out is not None:
            self._write_plan(args.plan_out, plan, spawn, cfg)
        sitl: subprocess.Popen[bytes] | None = None
        url = args.connect
        if url is None:
            port = _free_udp_port()
            sitl = subprocess.Popen(
                [sys.executable, "-m", "uav_sim_bridge.sitl", "--mesh", str(args.mesh), "--spawn", ",".join(map(str, spawn)),
                 "--speed-factor", str(cfg.speed_factor), "--ports", str(port), "--log-level", "WARNING",
                 "--home", ",".join(map(str, cfg.home))],
                start_new_session=True,
            )
            url = f"udpin:127.0.0.1:{port}"
        try:
            summary = self._fly(url, plan, tour, spawn, cfg, args, grid)
        finally:
            if sitl is not None:
                sitl.send_signal(signal.SIGINT)
                try:
                    sitl.wait(timeout=10)
                except subprocess.TimeoutExpired:
                    sitl.kill()
                    sitl.wait()
        summary["min_planned_clearance_m"] = round(float(clearance.min()), 3)
        print(json.dumps(summary, indent=2))
        return 0 if summary["state"] == "landed" and not summary["faults"] else 1

    def _write_plan(self, path: Path, plan: FlightPlan, spawn: tuple[float, float, float], cfg: FlyConfig) -> None:
        from uav_sim_bridge.flight.mission import mission_waypoints, to_global
        from uav_sim_bridge.flight.qgc_plan import plan_document, write_plan
        from uav_sim_bridge.sitl.frames import GeodeticReference, MapFrame

        home = GeodeticReference(*cfg.home)
        items = to_global(mission_waypoints(plan, MapFrame(spawn), dwell_s=cfg.trajectory.dwell_s), home)
        write_plan(path, plan_document(items, cfg.home, cruise_speed_mps=cfg.trajectory.max_speed_xy_mps))

    def _fly(
        self,
        url: str,
        plan: FlightPlan,
        tour: Any,
        spawn: tuple[float, float, float],
        cfg: FlyConfig,
        args: argparse.Namespace,
        grid: OccupancyGrid,
    ) -> dict[str, Any]:
        from std_msgs.msg import String

        from uav_sim_bridge.flight.autopilot import Autopilot
        from uav_sim_bridge.flight.mavlink_link import LinkConfig, MavlinkLink
        from uav_sim_bridge.flight.messages import telemetry_to_odometry, trajectory_to_path
        from uav_sim_bridge.flight.mission import mission_waypoints
        from uav_sim_bridge.flight.mission_executor import ExecutionStyle, ExecutorConfig, MissionExecutor
        from uav_sim_bridge.sitl.frames import MapFrame

        frame = MapFrame(spawn)
        lo, hi = grid.bounds_m
        exec_cfg = ExecutorConfig(
            style=ExecutionStyle(cfg.style),
            low_battery_pct=cfg.low_battery_pct,
            geofence_min_m=tuple(float(v) for v in lo - cfg.geofence_margin_m),  # type: ignore[arg-type]
            geofence_max_m=tuple(float(v) for v in hi + cfg.geofence_margin_m),  # type: ignore[arg-type]
        )
        recording = _Recording(args.record) if args.record is not None else None
        statustext: list[str] = []
        t_wall = time.monotonic()
        try:
            with MavlinkLink(LinkConfig(url=url)) as link:
                autopilot = Autopilot(link, frame)
                mission = mission_waypoints(plan, frame) if cfg.style == "mission" else ()
                with MissionExecutor(autopilot, plan.trajectory, exec_cfg, mission=mission) as ex, link.subscribe(["STATUSTEXT"]) as texts:
                    if recording is not None:
                        now = recording.now_ns()
                        recording.write("uav/trajectory", trajectory_to_path(plan.trajectory, start_ns=now))
                        recording.write("tour/waypoints", _tour_path(tour, now))
                    ex.start()
                    boot_ms: list[int] = []
                    last_state = ""
                    period = 1.0 / cfg.odometry_rate_hz
                    while ex.state.value not in ("landed", "aborted", "failed"):
                        if time.monotonic() - t_wall > args.timeout_s:
                            ex.abort()
                            raise FlightError(f"flight did not finish within {args.timeout_s} s")
                        tel = autopilot.telemetry()
                        status = ex.status()
                        if tel is not None and status.armed:
                            boot_ms.append(tel.time_boot_ms)
                        if recording is not None and tel is not None:
                            recording.write("uav/odometry", telemetry_to_odometry(tel, stamp_ns=recording.now_ns()))
                        if status.state.value != last_state:
                            last_state = status.state.value
                            print(f"[{time.monotonic() - t_wall:6.1f} s] {last_state}: {status.message}", file=sys.stderr)
                            if recording is not None:
                                recording.write("uav/state", String(data=json.dumps(status.as_dict())))
                        while not texts.empty():
                            t = texts.get_nowait()
                            if t.severity <= 4:
                                statustext.append(str(t.text))
                        time.sleep(period)
                    status = ex.status()
                    if recording is not None:
                        recording.write("uav/state", String(data=json.dumps(status.as_dict())))
        finally:
            if recording is not None:
                recording.close()
        scans = recording.recorder.stats.messages.get("uav/lidar/points", 0) if recording is not None else 0
        flight_s = (boot_ms[-1] - boot_ms[0]) * 1e-3 if len(boot_ms) > 1 else 0.0
        return {
            "state": status.state.value,
            "distance_m": round(status.distance_m, 2),
            "planned_length_m": round(plan.path_length_m, 2),
            "flight_time_s": round(flight_s, 2),
            "planned_time_s": round(plan.trajectory.duration_s, 2),
            "wall_time_s": round(time.monotonic() - t_wall, 2),
            "scans_recorded": scans,
            "faults": list(status.faults) + [t for t in statustext if "rash" in t or "ailsafe" in t],
            "autopilot_warnings": statustext,
            "recording": None if args.record is None else str(args.record),
        }


def _tour_path(tour: Any, stamp_ns: int) -> Any:
    from geometry_msgs.msg import PoseStamped
    from holefill.stamps import to_time_msg
    from nav_msgs.msg import Path as PathMsg

    from uav_sim_bridge.sitl.frames import quat_from_yaw

    msg = PathMsg()
    msg.header.frame_id = "map"
    msg.header.stamp = to_time_msg(stamp_ns)
    for w in tour.waypoints:
        ps = PoseStamped()
        ps.header = msg.header
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = w.position_m
        q = quat_from_yaw(w.yaw_rad)
        ps.pose.orientation.w, ps.pose.orientation.x, ps.pose.orientation.y, ps.pose.orientation.z = (float(v) for v in q)
        msg.poses.append(ps)
    return msg


class ReplayCommand:
    """``holefill replay OUT``: publish a recording's messages on their topics, paced like the original."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Arguments of ``holefill replay``."""
        parser.add_argument("recording", type=Path, help="rosbag2 directory written by `holefill fly` or the recorder")
        parser.add_argument("--rate", type=float, default=1.0, help="playback speed (0: as fast as possible)")
        parser.add_argument("--topics", nargs="*", help="only these topics")
        parser.add_argument("--list", action="store_true", help="print the topics and counts, publish nothing")
        parser.add_argument("--wait-subscribers-s", type=float, default=2.0, help="time to let subscribers connect first")

    def run(self, args: argparse.Namespace) -> int:
        """Replay (or list) the recording."""
        from uav_sim_bridge.flight.replay import open_messages, pace, recording_topics

        topics = recording_topics(args.recording)
        if args.topics:
            topics = [t for t in topics if t.topic in set(args.topics)]
        if args.list:
            for t in topics:
                print(f"{t.topic}\t{t.msgtype}\t{t.count}")
            return 0
        import rclpy

        from uav_sim_bridge.flight.recorder_node import message_class, qos_for

        rclpy.init()
        node = rclpy.create_node("holefill_replay")
        try:
            pubs = {t.topic: node.create_publisher(message_class(t.msgtype), t.topic, qos_for(t.topic)) for t in topics}
            time.sleep(args.wait_subscribers_s)
            count = 0
            for msg in pace(open_messages(args.recording, pubs), rate=args.rate):
                pubs[msg.topic].publish(msg.data)
                count += 1
            print(f"replayed {count} messages on {len(pubs)} topics", file=sys.stderr)
            if any(t in pubs for t in ("uav/trajectory", "tour/waypoints")):
                time.sleep(0.5)
        finally:
            node.destroy_node()
            rclpy.try_shutdown()
        return 0
