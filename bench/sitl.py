"""SITL benchmark: LiDAR rays per second, real-time factor with the LiDAR on, MAVLink rates.

Target (issue 9): 64 x 1024 at 10 Hz plus physics at a speed factor of at least 5 on 2 cores.

1. LiDAR: scans through ``LidarScanner`` (over ``MeshRaycaster``) against the peer, a bare
   Open3D ``RaycastingScene.cast_rays`` of the same rays, in a box room and in the Gazebo cafe
   (../shared/data/meshes/cafe.dae, skipped when absent).
2. Real-time factor: ``uav_sitl`` as its own process (ROS output on, LiDAR 64 x 1024 at 10 Hz)
   flown in OFFBOARD by a pymavlink client at speed factors 5 and 10 and unpaced.
3. MAVLink rates: messages per sim second and per wall second the client received.

Usage: python bench/sitl.py [--seconds S] [--quick]; writes bench/results/sitl.json.
"""

from __future__ import annotations

import argparse
import collections
import json
import math
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import open3d as o3d
import trimesh
from pymavlink import mavutil
from uav_sim_bridge.raycast import MeshRaycaster
from uav_sim_bridge.sitl.frames import quat_from_euler, quat_to_matrix
from uav_sim_bridge.sitl.lidar import GroundPlane, LidarConfig, LidarScanner

ROOT = Path(__file__).resolve().parents[1]
CAFE = ROOT.parent / "shared" / "data" / "meshes" / "cafe.dae"
POSITION_MASK = 0b1001_1111_1000


def box_room() -> trimesh.Trimesh:
    box = trimesh.creation.box(extents=(10.0, 8.0, 3.0))
    box.apply_translation((0.0, 0.0, 1.5))
    return box


def cafe_mesh() -> trimesh.Trimesh | None:
    if not CAFE.is_file():
        return None
    scene = trimesh.load(CAFE, force="scene")
    mesh = scene.to_geometry() if hasattr(scene, "to_geometry") else scene.dump(concatenate=True)
    mesh.apply_scale(0.0254)
    mesh.apply_translation(-np.array([*mesh.bounds.mean(axis=0)[:2], mesh.bounds[0, 2]]))
    return mesh


def free_point(caster: MeshRaycaster, mesh: trimesh.Trimesh, clearance_m: float = 0.8) -> np.ndarray:
    """A point 1.2 m above the floor with ``clearance_m`` free around it (for hovering)."""
    lo, hi = mesh.bounds
    dirs = np.array([[1, 0, 0], [-1, 0, 0], [0, 1, 0], [0, -1, 0], [0, 0, 1], [0, 0, -1]], dtype=float)
    for fx in np.linspace(0.5, 0.1, 5):
        for fy in np.linspace(0.5, 0.1, 9):
            p = np.array([lo[0] + fx * (hi[0] - lo[0]), lo[1] + fy * (hi[1] - lo[1]), lo[2] + 1.2])
            hits = caster.cast(p.reshape(1, 3), dirs)
            around = np.delete(hits.distance_m, 4)  # the cafe has no ceiling everywhere
            if around.min() > clearance_m and np.isfinite(hits.distance_m[5]):
                return p - (0.0, 0.0, hits.distance_m[5])  # on the floor below
    return np.array([0.0, 0.0, 0.0])


def bench_lidar(worlds: dict[str, tuple[trimesh.Trimesh | None, np.ndarray]], scans: int) -> list[dict]:
    """Scans 1.1 m above each world's floor point, ours against bare Open3D."""
    rows = []
    rotation = quat_to_matrix(quat_from_euler(0.05, -0.03, 0.7))
    for name, (mesh, floor_point) in worlds.items():
        position = floor_point + np.array([0.0, 0.0, 1.1])
        world = GroundPlane(0.0) if mesh is None else MeshRaycaster(mesh.vertices, mesh.faces)
        peer = None
        if mesh is not None:
            peer = o3d.t.geometry.RaycastingScene()
            peer.add_triangles(o3d.core.Tensor(np.asarray(mesh.vertices, np.float32)),
                               o3d.core.Tensor(np.asarray(mesh.faces, np.uint32)))
        for columns in (512, 1024):
            cfg = LidarConfig(columns=columns, max_range_m=2.0)
            scanner = LidarScanner(cfg, world)
            scanner.scan(0, position, rotation)
            t0 = time.perf_counter()
            points = 0
            for k in range(scans):
                points += len(scanner.scan(k, position, rotation).points_sensor_m)
            ours = (time.perf_counter() - t0) / scans
            peer_s = math.nan
            if peer is not None:
                rays = np.empty((cfg.rays_per_scan, 6), np.float32)
                rays[:, :3] = position
                rays[:, 3:] = scanner._dirs_sensor @ np.ascontiguousarray(rotation.T)
                tensor = o3d.core.Tensor(rays)
                peer.cast_rays(tensor)
                t0 = time.perf_counter()
                for _ in range(scans):
                    peer.cast_rays(tensor)["t_hit"].numpy()
                peer_s = (time.perf_counter() - t0) / scans
            rows.append({
                "world": name, "channels": 64, "columns": columns, "ms_per_scan": 1e3 * ours,
                "rays_per_s": cfg.rays_per_scan / ours, "points_per_scan": points / scans,
                "peer_open3d_ms_per_scan": 1e3 * peer_s,
                "peer_open3d_rays_per_s": cfg.rays_per_scan / peer_s if peer is not None else math.nan,
                "max_speed_factor_lidar_only": 1.0 / (ours * cfg.rate_hz),
            })
    return rows


def _free_port() -> int:
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def bench_rtf(mesh_path: Path, spawn: np.ndarray, speed_factor: float, seconds: float, ros: bool,
              lidar: bool = True) -> dict:
    port = _free_port()
    stats_path = Path(tempfile.mkdtemp(prefix="sitl-bench-")) / "stats.json"
    env = dict(os.environ, ROS_DOMAIN_ID=str(100 + port % 100), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST",
               AMENT_PREFIX_PATH=sys.prefix)
    cmd = [sys.executable, "-m", "uav_sim_bridge.sitl", "--mesh", str(mesh_path), "--spawn",
           ",".join(f"{c:.3f}" for c in spawn), "--ports", f"{port}:0",
           "--speed-factor", str(speed_factor), "--lidar-columns", "1024", "--lidar-range-m", "2",
           "--stats-json", str(stats_path), "--log-level", "WARNING"]
    if not ros:
        cmd.append("--no-ros")
    if not lidar:
        cmd.append("--no-lidar")
    client = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=245)
    proc = subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    counts: collections.Counter[str] = collections.Counter()
    first_boot_ms = last_boot_ms = None
    try:
        if client.wait_heartbeat(timeout=30) is None:
            raise RuntimeError("no heartbeat from uav_sitl")
        t_start = time.monotonic()
        armed = False
        hover_down = -1.1
        k = 0
        while time.monotonic() - t_start < seconds:
            k += 1
            north = 0.5 * math.sin(0.2 * k * 0.02 * max(speed_factor, 1.0))
            client.mav.set_position_target_local_ned_send(0, 1, 1, 1, POSITION_MASK, north, 0.0, hover_down,
                                                          0, 0, 0, 0, 0, 0, 0, 0)
            if not armed and k == 10:
                client.mav.command_long_send(1, 1, 176, 0, 1, 6, 0, 0, 0, 0, 0)
                client.mav.command_long_send(1, 1, 400, 0, 1, 0, 0, 0, 0, 0, 0)
                armed = True
            end = time.monotonic() + 0.01
            while time.monotonic() < end:
                msg = client.recv_match(blocking=True, timeout=0.002)
                if msg is None:
                    continue
                counts[msg.get_type()] += 1
                boot = getattr(msg, "time_boot_ms", None)
                if boot is not None and msg.get_type() == "LOCAL_POSITION_NED":
                    first_boot_ms = boot if first_boot_ms is None else first_boot_ms
                    last_boot_ms = boot
        wall = time.monotonic() - t_start
    finally:
        proc.send_signal(signal.SIGINT)
        try:
            proc.wait(timeout=20)
        except subprocess.TimeoutExpired:
            proc.kill()
        client.close()
    stats = json.loads(stats_path.read_text())
    sim_span = (last_boot_ms - first_boot_ms) / 1000.0 if first_boot_ms is not None else math.nan
    rates = {name: {"per_sim_s": n / sim_span, "per_wall_s": n / wall} for name, n in sorted(counts.items())}
    return {
        "speed_factor": speed_factor, "ros_output": ros, "lidar": lidar, "wall_s": stats["wall_time_s"],
        "sim_s": stats["sim_time_s"], "real_time_factor": stats["real_time_factor"],
        "scans": stats["scans"], "scans_per_sim_s": stats["scans"] / stats["sim_time_s"],
        "physics_steps_per_wall_s": stats["steps"] / stats["wall_time_s"],
        "rays_per_wall_s": stats["rays_cast"] / stats["wall_time_s"], "lag_resets": stats["lag_resets"],
        "lidar_busy_fraction": stats["lidar_busy_s"] / stats["wall_time_s"], "crashed": stats["crashed"],
        "mavlink_sent": stats["messages_sent"], "client_rates": rates,
    }


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=12.0, help="wall seconds per real-time-factor run")
    parser.add_argument("--scans", type=int, default=20, help="scans per LiDAR measurement")
    parser.add_argument("--quick", action="store_true", help="fewer runs (speed factor 5 only)")
    args = parser.parse_args()

    room = box_room()
    worlds: dict[str, tuple[trimesh.Trimesh | None, np.ndarray]] = {
        "open ground": (None, np.array([0.0, 0.0, 0.0])),
        "box room 10x8x3": (room, np.array([1.0, 0.5, 0.0])),
    }
    cafe = cafe_mesh()
    if cafe is not None:
        worlds["gazebo cafe"] = (cafe, free_point(MeshRaycaster(cafe.vertices, cafe.faces), cafe))
    lidar_rows = bench_lidar(worlds, args.scans)
    print(f"{'world':18} {'cols':>5} {'ms/scan':>8} {'Mrays/s':>8} {'points':>7} {'peer ms':>8} "
          f"{'peer Mrays/s':>12} {'max SF':>7}")
    for r in lidar_rows:
        print(f"{r['world']:18} {r['columns']:5d} {r['ms_per_scan']:8.1f} {r['rays_per_s'] / 1e6:8.2f} "
              f"{r['points_per_scan']:7.0f} {r['peer_open3d_ms_per_scan']:8.1f} "
              f"{r['peer_open3d_rays_per_s'] / 1e6:12.2f} {r['max_speed_factor_lidar_only']:7.1f}")

    mesh_name, (mesh, spawn) = ("gazebo cafe", worlds["gazebo cafe"]) if cafe is not None else \
        ("box room 10x8x3", worlds["box room 10x8x3"])
    mesh_path = Path(tempfile.mkdtemp(prefix="sitl-bench-mesh-")) / "mesh.ply"
    assert mesh is not None
    mesh.export(mesh_path)
    runs = [(5.0, True, True), (5.0, False, True)]
    if not args.quick:
        runs += [(10.0, True, True), (0.0, True, True), (0.0, False, True), (0.0, False, False)]
    rtf_rows = [bench_rtf(mesh_path, spawn, sf, args.seconds, ros, lidar) for sf, ros, lidar in runs]
    print(f"\nreal-time factor in the {mesh_name}, LiDAR 64 x 1024 at 10 Hz, range 2 m, physics 250 Hz")
    print(f"{'speed factor':>12} {'ROS':>4} {'LiDAR':>5} {'achieved':>9} {'steps/s':>8} {'scans/sim s':>11} {'Mrays/wall s':>12} "
          f"{'lag resets':>10} {'LiDAR busy':>10} {'crashed':>7}")
    for r in rtf_rows:
        label = "unpaced" if r["speed_factor"] == 0 else f"{r['speed_factor']:g}"
        print(f"{label:>12} {'on' if r['ros_output'] else 'off':>4} {'on' if r['lidar'] else 'off':>5} "
              f"{r['real_time_factor']:9.2f} {r['physics_steps_per_wall_s']:8.0f} "
              f"{r['scans_per_sim_s']:11.2f} {r['rays_per_wall_s'] / 1e6:12.2f} {r['lag_resets']:10d} "
              f"{100 * r['lidar_busy_fraction']:9.0f}% {r['crashed']!s:>7}")
    print("\nMAVLink messages the client received (speed factor 5, ROS on)")
    print(f"{'message':28} {'per sim s':>10} {'per wall s':>10}")
    for name, rate in rtf_rows[0]["client_rates"].items():
        print(f"{name:28} {rate['per_sim_s']:10.1f} {rate['per_wall_s']:10.1f}")

    out = ROOT / "bench" / "results" / "sitl.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"lidar": lidar_rows, "real_time_factor": rtf_rows, "mesh": mesh_name,
                               "cpu_count": os.cpu_count(), "load_avg": os.getloadavg()}, indent=2))
    print(f"\nwrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
