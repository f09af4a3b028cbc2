"""Flight benchmark: collision-free tour vs straight lines vs the thesis baseline, and MCAP recording.

Planning (``--scene DIR`` with cloud.ply, mesh.ply, scene.json and areas.json from
``holefill plan``; default: build the default scene and run detect + plan into /tmp):
  - straight-line GTSP tour (Euclidean costs, straight segments: what the thesis optimises),
  - thesis baseline: the Euclidean GTSP order, each leg then made collision-free,
  - ours: GTSP on the collision-free cost matrix, flown as planned,
  with planned length, flight time at the speed limits and the mesh clearance of every sample.
Cost matrix: the planner's candidates (dense sampling) for the scene's truth holes, random
subsets of ``--sizes`` viewpoints, the all-pairs matrix by the old roadmap planner (commit
``OLD_REV``, loaded from git, on the current grid) and by the current one in the same run:
wall and CPU seconds beside the load average, the relative difference on the pairs both join,
and, for 200 sampled pairs around obstacles, whether each matrix entry (old and new) is the
length of the leg ``plan`` flies.
Recording: a publisher process sends 64 x 1024 scans at 10 Hz x the speed factor to a
``scan_recorder_node`` process; published vs recorded, write throughput, and a run killed with
SIGKILL then recovered.

Prints a table and writes bench/results/flight.json.
"""

from __future__ import annotations

import argparse
import importlib
import json
import os
import signal
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path
from typing import Any

import numpy as np

RESULTS = Path(__file__).resolve().parent / "results" / "flight.json"
REPO = Path(__file__).resolve().parent.parent
#: The last commit with the old flight grid and the per-viewpoint Dijkstra cost matrix.
OLD_REV = "1c08e8e"


def _run(cmd: list[str]) -> None:
    subprocess.run(cmd, check=True, stdout=subprocess.DEVNULL)


def ensure_scene(scene: Path | None, seed: int) -> Path:
    """A scene folder with areas.json; built with the holefill CLI when not given."""
    if scene is not None:
        return scene
    out = Path(tempfile.gettempdir()) / f"holefill-bench-flight-scene-{seed}"
    if not (out / "areas.json").is_file():
        py = [sys.executable, "-m", "holefill.cli"]
        _run([*py, "scene", "--seed", str(seed), "--out", str(out), "--quiet"])
        _run([*py, "detect", str(out / "cloud.ply"), "-o", str(out / "holes.json"), "--quiet"])
        _run([*py, "plan", str(out / "holes.json"), "--cloud", str(out / "cloud.ply"), "-o", str(out / "areas.json"), "--quiet"])
    return out


def _solve(cost: np.ndarray, clusters: list[np.ndarray], time_limit_s: float) -> list[int]:
    from gtsp_solver.instance import GtspInstance
    from gtsp_solver.solver import SolverConfig, solve

    instance = GtspInstance(clusters=tuple(clusters), cost_matrix=cost, start=0, closed=True)
    result = solve(instance, SolverConfig(time_limit_s=time_limit_s, seed=0))
    nodes = list(result.tour.nodes)
    k = nodes.index(0)
    return nodes[k:] + nodes[:k]


def bench_planning(scene: Path, time_limit_s: float) -> dict[str, Any]:
    """Plan all three tours on one scene and measure them."""
    from holefill.cloud_io import read_points
    from holefill.occupancy import GridConfig, OccupancyGrid
    from uav_sim_bridge.flight.cli import mesh_clearance_m
    from uav_sim_bridge.flight.path_planner import PathPlanner, PlannerConfig
    from uav_sim_bridge.flight.trajectory import TrajectoryConfig, plan_flight
    from uav_sim_bridge.scene.mesh_io import load_mesh

    timings: dict[str, float] = {}
    t = time.perf_counter()
    cloud = read_points(scene / "cloud.ply")
    grid_cfg = GridConfig()
    grid = OccupancyGrid.from_points(cloud, grid_cfg)
    timings["grid_s"] = time.perf_counter() - t
    t = time.perf_counter()
    planner = PathPlanner(grid, PlannerConfig())
    timings["roadmap_s"] = time.perf_counter() - t
    spawn = np.asarray(json.loads((scene / "scene.json").read_text())["spawn"], dtype=np.float64)
    traj_cfg = TrajectoryConfig()
    takeoff = grid.nearest_free(spawn + np.array([0.0, 0.0, traj_cfg.takeoff_height_m]))
    areas = json.loads((scene / "areas.json").read_text())
    points, yaws, clusters = [takeoff], [0.0], [np.array([0])]
    dropped_viewpoints = dropped_clusters = 0
    for c in areas["clusters"]:
        vps = np.array([v["position"] for v in c["viewpoints"]], dtype=np.float64).reshape(-1, 3)
        free = grid.is_free(vps)
        dropped_viewpoints += int((~free).sum())
        if not free.any():
            dropped_clusters += 1
            continue
        idx = []
        for v, ok in zip(c["viewpoints"], free, strict=True):
            if ok:
                idx.append(len(points))
                points.append(np.asarray(v["position"], dtype=np.float64))
                yaws.append(float(v["yaw"]))
        clusters.append(np.array(idx))
    pts = np.vstack(points)
    euclid = np.linalg.norm(pts[:, None] - pts[None], axis=2)
    t = time.perf_counter()
    cost = planner.pairwise_lengths(pts)
    timings["cost_matrix_s"] = time.perf_counter() - t
    unreachable = cost >= planner.config.unreachable_cost_m
    # A viewpoint the roadmap cannot reach from the take-off point cannot be flown to.
    reachable = ~unreachable[0]
    clusters = [c[reachable[c]] for c in clusters]
    lost = sum(1 for c in clusters if len(c) == 0)
    clusters = [c for c in clusters if len(c)]
    t = time.perf_counter()
    order_e = _solve(euclid, clusters, time_limit_s)
    timings["gtsp_euclidean_s"] = time.perf_counter() - t
    t = time.perf_counter()
    order_c = _solve(cost, clusters, time_limit_s)
    timings["gtsp_collision_free_s"] = time.perf_counter() - t

    def tour_len(order: list[int], matrix: np.ndarray) -> float:
        return float(sum(matrix[a, b] for a, b in zip(order, order[1:] + order[:1], strict=True)))

    mesh = load_mesh(scene / "mesh.ply")
    out: dict[str, Any] = {}
    for name, order in (("baseline_euclidean_order", order_e), ("ours_collision_free_costs", order_c)):
        t = time.perf_counter()
        vp = order[1:]
        plan = plan_flight(planner, spawn, pts[vp], np.asarray(yaws)[vp], traj_cfg)
        elapsed = time.perf_counter() - t
        clearance = mesh_clearance_m(mesh.vertices_m, mesh.triangles, plan.trajectory.positions_m)
        out[name] = {
            "gtsp_cost_m": round(tour_len(order, euclid if name.startswith("baseline") else cost), 2),
            "planned_length_m": round(plan.path_length_m, 2),
            "trajectory_length_m": round(plan.trajectory.length_m, 2),
            "flight_time_s": round(plan.trajectory.duration_s, 1),
            "min_mesh_clearance_m": round(float(clearance.min()), 3),
            "samples_within_0.1m_of_mesh": int((clearance < 0.1).sum()),
            "samples": len(clearance),
            "plan_s": round(elapsed, 2),
        }
    straight = tour_len(order_e, euclid)
    straight_segments = np.vstack([pts[order_e], pts[order_e[:1]]])
    free_segments = grid.segments_free(straight_segments[:-1], straight_segments[1:])
    out["straight_line_gtsp"] = {
        "length_m": round(straight, 2),
        "legs": len(order_e),
        "legs_through_obstacles": int((~free_segments).sum()),
        "flight_time_at_max_speed_s": round(straight / traj_cfg.max_speed_xy_mps, 1),
    }
    out["scene"] = {
        "folder": scene.name,
        "cloud_points": len(cloud),
        "grid_cells": list(grid.shape),
        "roadmap_nodes": len(planner.nodes_m),
        "clusters": len(clusters) - 1,
        "viewpoints": len(pts) - 1,
        "viewpoints_dropped_inside_clearance": dropped_viewpoints,
        "clusters_dropped": dropped_clusters + lost,
        "clearance_m": grid_cfg.clearance_m,
        "max_speed_xy_mps": traj_cfg.max_speed_xy_mps,
    }
    out["timings_s"] = {k: round(v, 2) for k, v in timings.items()}
    return out


def _old_flight_modules() -> tuple[Any, Any]:
    """``occupancy_grid`` and ``path_planner`` of the flight package at ``OLD_REV``, imported from a temp copy."""
    root = Path(tempfile.mkdtemp(prefix="holefill-bench-old-flight-"))
    (root / "old_flight").mkdir()
    (root / "old_flight" / "__init__.py").write_text("")
    for name in ("occupancy_grid", "path_planner"):
        text = subprocess.run(
            ["git", "-C", str(REPO), "show", f"{OLD_REV}:src/uav_sim_bridge/uav_sim_bridge/flight/{name}.py"],
            check=True, capture_output=True, text=True,
        ).stdout
        (root / "old_flight" / f"{name}.py").write_text(text.replace("uav_sim_bridge.flight.occupancy_grid", "old_flight.occupancy_grid"))
    sys.path.insert(0, str(root))
    return importlib.import_module("old_flight.occupancy_grid"), importlib.import_module("old_flight.path_planner")


def candidate_viewpoints(scene: Path, cloud: np.ndarray) -> np.ndarray:
    """Every distinct viewpoint the planner keeps for the scene's truth holes, sampled densely (0.5 m, 100 per cluster)."""
    from scan_area_planner.config import PlannerConfig, SensorModel
    from scan_area_planner.pipeline import HoleInput, plan_scan_areas

    truth = np.load(scene / "truth.npz")
    owner = truth["boundary_hole"]
    holes = [HoleInput(int(h), truth["boundary"][owner == h]) for h in np.unique(owner) if (owner == h).sum() >= 3]
    plan = plan_scan_areas(holes, cloud, SensorModel(), PlannerConfig(sample_spacing_m=0.5, max_samples_per_cluster=100))
    return np.unique(np.vstack([c.positions_m for c in plan.clusters]), axis=0)


def _timed(fn: Any, *args: Any) -> tuple[Any, dict[str, float]]:
    load = os.getloadavg()[0]
    wall, cpu = time.perf_counter(), time.process_time()
    out = fn(*args)
    return out, {"wall_s": round(time.perf_counter() - wall, 2), "cpu_s": round(time.process_time() - cpu, 2),
                 "load_before": round(load, 2), "load_after": round(os.getloadavg()[0], 2)}


def bench_cost_matrix(scene: Path, sizes: list[int], seed: int) -> dict[str, Any]:
    """Old vs new all-pairs cost matrix on the same viewpoint subsets of one scene."""
    from holefill.cloud_io import read_points
    from holefill.occupancy import GridConfig, OccupancyGrid
    from uav_sim_bridge.flight.path_planner import PathPlanner

    _, old_planner_mod = _old_flight_modules()
    cloud = read_points(scene / "cloud.ply")
    candidates = candidate_viewpoints(scene, cloud)
    cfg = GridConfig()
    grid, grid_t = _timed(OccupancyGrid.from_points, cloud, cfg)
    planner, roadmap_t = _timed(PathPlanner, grid)
    # The old planner runs on the same (current) grid, so only the path search differs.
    old_planner, old_roadmap_t = _timed(old_planner_mod.PathPlanner, grid)
    pool = candidates[grid.is_free(candidates)]
    planner.pairwise_lengths(pool[:8])
    old_planner.pairwise_lengths(pool[:8])
    rng = np.random.default_rng(seed)
    out: dict[str, Any] = {
        "scene": scene.name, "candidates": len(candidates), "free_in_the_grid": len(pool),
        "clearance_m": cfg.clearance_m, "resolution_m": cfg.resolution_m, "old_rev": OLD_REV,
        "roadmap_nodes": {"old": len(old_planner.nodes_m), "new": len(planner.nodes_m)},
        "grid_build_new": grid_t, "roadmap_build": {"old": old_roadmap_t, "new": roadmap_t}, "sizes": [],
    }
    unreachable = planner.config.unreachable_cost_m
    for n in sizes:
        pts = pool[rng.permutation(len(pool))[:n]]
        new, new_t = _timed(planner.pairwise_lengths, pts)
        old, old_t = _timed(old_planner.pairwise_lengths, pts)
        both = (new < unreachable) & (old < unreachable)
        np.fill_diagonal(both, False)
        rel = (new[both] - old[both]) / np.maximum(old[both], 1e-9)
        euclid = np.sqrt(((pts[:, None] - pts[None]) ** 2).sum(axis=2))
        detour = np.argwhere(np.triu(new > euclid + 1e-9) & (new < unreachable))
        sample = detour[rng.permutation(len(detour))[:200]]
        flown = [planner.plan(pts[i], pts[j]) for i, j in sample]
        old_flown = np.array([old_planner.plan(pts[i], pts[j]).length_m for i, j in sample])
        old_gap = old[sample[:, 0], sample[:, 1]] - old_flown
        row = {
            "viewpoints": len(pts), "old": old_t, "new": new_t,
            "speedup_wall": round(old_t["wall_s"] / max(new_t["wall_s"], 1e-9), 1),
            "speedup_cpu": round(old_t["cpu_s"] / max(new_t["cpu_s"], 1e-9), 1),
            "pairs_joined_by_both": int(both.sum() // 2),
            "pairs_unreachable": {"old": int(np.triu(old >= unreachable).sum()), "new": int(np.triu(new >= unreachable).sum())},
            "pairs_around_obstacles_new": len(detour),
            "max_abs_relative_difference": round(float(np.abs(rel).max()), 4),
            "p99_abs_relative_difference": round(float(np.percentile(np.abs(rel), 99)), 4),
            "mean_relative_difference": round(float(rel.mean()), 5),
            "share_new_shorter": round(float((rel < -1e-9).mean()), 4),
            "share_new_longer": round(float((rel > 1e-9).mean()), 4),
            "old_shortened_costs": n <= old_planner.config.shorten_max_points,
            "sampled_legs": len(flown),
            "sampled_legs_max_abs_cost_minus_flown_m": float(max(
                (abs(new[i, j] - leg.length_m) for (i, j), leg in zip(sample, flown, strict=True)), default=0.0)),
            "sampled_legs_all_free": bool(all(grid.segments_free(leg.points_m[:-1], leg.points_m[1:]).all() for leg in flown)),
            "old_sampled_legs_cost_below_flown": int((old_gap < -1e-6).sum()),
            "old_sampled_legs_max_flown_over_cost_m": round(float(max(0.0, -old_gap.min(initial=0.0))), 3),
        }
        out["sizes"].append(row)
        print(f"{len(pts):5d} viewpoints: old {old_t['wall_s']:7.2f} s wall {old_t['cpu_s']:7.2f} s cpu | new "
              f"{new_t['wall_s']:6.2f} s wall {new_t['cpu_s']:6.2f} s cpu (load {new_t['load_before']}) | "
              f"max |rel diff| {row['max_abs_relative_difference']}, mean {row['mean_relative_difference']}, "
              f"cost - flown <= {row['sampled_legs_max_abs_cost_minus_flown_m']:.1e} m", flush=True)
    return out


_PUBLISHER = textwrap.dedent(
    """
    import sys, time, json
    import numpy as np, rclpy
    from holefill.pointcloud2 import to_pointcloud2
    from holefill.qos import STREAM_QOS
    from sensor_msgs.msg import PointCloud2
    rate_hz, count = float(sys.argv[1]), int(sys.argv[2])
    rclpy.init()
    node = rclpy.create_node("bench_scan_publisher")
    pub = node.create_publisher(PointCloud2, "uav/lidar/points", STREAM_QOS)
    rng = np.random.default_rng(0)
    pts = rng.normal(size=(64 * 1024, 3))
    msg = to_pointcloud2(pts, frame_id="lidar", fields={"intensity": rng.random(64 * 1024).astype(np.float32)})
    msg.height, msg.width, msg.row_step = 64, 1024, 1024 * msg.point_step
    deadline = time.monotonic() + 20
    while pub.get_subscription_count() == 0 and time.monotonic() < deadline:
        time.sleep(0.05)
    time.sleep(0.5)
    t0 = time.monotonic()
    sent = 0
    for k in range(count):
        due = t0 + k / rate_hz
        wait = due - time.monotonic()
        if wait > 0:
            time.sleep(wait)
        msg.header.stamp.sec, msg.header.stamp.nanosec = divmod(int(k * 1e8), 10**9)
        pub.publish(msg)
        sent += 1
        if k % 100 == 0:
            print(json.dumps({"sent": sent, "t": time.monotonic() - t0}), flush=True)
    elapsed = time.monotonic() - t0
    print(json.dumps({"sent": sent, "t": elapsed, "done": True, "bytes_per_msg": len(msg.data)}), flush=True)
    from rclpy.duration import Duration
    pub.wait_for_all_acked(Duration(seconds=60))
    time.sleep(1.0)
    node.destroy_node()
    rclpy.shutdown()
    """
)


def _recorder(out: Path, env: dict[str, str]) -> subprocess.Popen[bytes]:
    code = "import sys; from uav_sim_bridge.flight.recorder_node import main; sys.exit(main())"
    cmd = [sys.executable, "-c", code, "--ros-args", "-p", f"output:={out}",
           "-p", "topics:=['uav/lidar/points=sensor_msgs/msg/PointCloud2']", "-p", "chunk_period_s:=1.0"]
    return subprocess.Popen(cmd, env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _wait_until_quiet(bag: Path, quiet_s: float = 3.0, timeout_s: float = 120.0) -> None:
    """Wait until the bag's files stop growing (the recorder has drained its queue)."""
    deadline = time.monotonic() + timeout_s
    size, since = -1, time.monotonic()
    while time.monotonic() < deadline:
        now = sum(p.stat().st_size for p in bag.iterdir()) if bag.is_dir() else 0
        if now != size:
            size, since = now, time.monotonic()
        elif time.monotonic() - since >= quiet_s:
            return
        time.sleep(0.2)


def bench_recording(speed_factor: float, minutes: float, kill_after_s: float) -> dict[str, Any]:
    """Published vs recorded at 10 Hz x speed factor, throughput, and recovery after SIGKILL."""
    from holefill.ros_domain import claim_free_domain
    from holefill.testing import ros_environment
    from uav_sim_bridge.flight.recorder import recover_recording
    from uav_sim_bridge.flight.replay import recording_topics

    rate_hz = 10.0 * speed_factor
    count = round(minutes * 60.0 * 10.0)
    tmp = Path(tempfile.mkdtemp(prefix="holefill-bench-rec-"))
    env = ros_environment(claim_free_domain().domain_id)
    out: dict[str, Any] = {"rate_hz_wall": rate_hz, "scan_points": 64 * 1024, "sim_minutes": minutes}

    bag = tmp / "full"
    rec = _recorder(bag, env)
    time.sleep(2.0)
    pub = subprocess.run([sys.executable, "-c", _PUBLISHER, str(rate_hz), str(count)], env=env,
                         capture_output=True, text=True, check=True)
    last = json.loads(pub.stdout.strip().splitlines()[-1])
    _wait_until_quiet(bag)
    rec.send_signal(signal.SIGINT)
    rec.wait(timeout=60)
    recorded = recording_topics(bag)[0].count
    size = sum(p.stat().st_size for p in bag.iterdir())
    out["full_run"] = {
        "published": last["sent"],
        "recorded": recorded,
        "lost": last["sent"] - recorded,
        "publish_wall_s": round(last["t"], 1),
        "achieved_rate_hz": round(last["sent"] / last["t"], 1),
        "bag_bytes": size,
        "write_throughput_MBps": round(size / 1e6 / last["t"], 1),
    }
    for p in bag.iterdir():
        p.unlink()
    bag.rmdir()

    killed = tmp / "killed"
    rec = _recorder(killed, env)
    time.sleep(2.0)
    n = int(rate_hz * kill_after_s * 3)
    pub_proc = subprocess.Popen([sys.executable, "-c", _PUBLISHER, str(rate_hz), str(n)], env=env,
                                stdout=subprocess.PIPE, text=True)
    sent_at_kill = 0
    t0 = time.monotonic()
    while time.monotonic() - t0 < kill_after_s + 30:
        line = pub_proc.stdout.readline()
        if not line:
            break
        info = json.loads(line)
        sent_at_kill = info["sent"]
        if info["t"] >= kill_after_s:
            break
    os.kill(rec.pid, signal.SIGKILL)
    rec.wait()
    pub_proc.kill()
    pub_proc.wait()
    t = time.perf_counter()
    report = recover_recording(killed)
    out["kill9"] = {
        "published_before_kill_about": sent_at_kill,
        "recovered": report.messages.get("uav/lidar/points", 0),
        "truncated_tail": report.truncated,
        "metadata_yaml_before_recovery": (killed / "metadata.yaml").exists(),
        "recovery_s": round(time.perf_counter() - t, 2),
        "chunk_period_s": 1.0,
    }
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--scene", type=Path, help="scene folder with cloud.ply, mesh.ply, scene.json, areas.json")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--gtsp-time-s", type=float, default=10.0)
    parser.add_argument("--speed-factor", type=float, default=5.0)
    parser.add_argument("--minutes", type=float, default=10.0, help="sim minutes of 10 Hz scans")
    parser.add_argument("--kill-after-s", type=float, default=10.0)
    parser.add_argument("--skip-recording", action="store_true")
    parser.add_argument("--skip-planning", action="store_true")
    parser.add_argument("--skip-cost-matrix", action="store_true")
    parser.add_argument("--sizes", type=int, nargs="+", default=[500, 1000, 2000, 3000],
                        help="viewpoint counts of the cost-matrix comparison")
    args = parser.parse_args()
    results: dict[str, Any] = {}
    if RESULTS.is_file():
        results = json.loads(RESULTS.read_text())
    if not args.skip_planning:
        results["planning"] = bench_planning(ensure_scene(args.scene, args.seed), args.gtsp_time_s)
        p = results["planning"]
        print(f"{'tour':32s} {'length m':>9s} {'time s':>7s} {'min clr m':>9s} {'<0.1m':>6s}")
        s = p["straight_line_gtsp"]
        print(f"{'straight-line GTSP':32s} {s['length_m']:9.1f} {s['flight_time_at_max_speed_s']:7.1f} {'-':>9s} "
              f"{s['legs_through_obstacles']:>4d} legs blocked")
        for key in ("baseline_euclidean_order", "ours_collision_free_costs"):
            r = p[key]
            print(f"{key:32s} {r['planned_length_m']:9.1f} {r['flight_time_s']:7.1f} {r['min_mesh_clearance_m']:9.3f} "
                  f"{r['samples_within_0.1m_of_mesh']:6d}")
        print("timings", p["timings_s"], "scene", p["scene"])
    if not args.skip_cost_matrix:
        results["cost_matrix"] = bench_cost_matrix(ensure_scene(args.scene, args.seed), args.sizes, args.seed)
        RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    if not args.skip_recording:
        results["recording"] = bench_recording(args.speed_factor, args.minutes, args.kill_after_s)
        r = results["recording"]
        f, k = r["full_run"], r["kill9"]
        print(f"recording: published {f['published']} recorded {f['recorded']} lost {f['lost']} "
              f"at {f['achieved_rate_hz']} Hz wall, {f['write_throughput_MBps']} MB/s")
        print(f"kill -9 after ~{k['published_before_kill_about']} scans: recovered {k['recovered']} in {k['recovery_s']} s")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps(results, indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
