"""Benchmark of the scan area planner (issue 5) against the thesis' obstacle-free sampling.

For each seed of the default scene (``holefill scene``), the scene's cloud goes through
``holefill detect``; both are cached under ``--work``. On the detected holes the planner runs
twice in the same process: ``ours`` (clearance, free-space, FOV and occlusion checks) and
``thesis`` (``obstacle_checks=False``, the thesis' assumption of no obstacles). Each emitted
viewpoint is then checked against the scene *mesh* (not the cloud): does the ray to its
target (and to all five targets: points of the hole's missing surface) reach it, and is it
clear of every surface? ``truth_seen`` asks what the viewpoints are for: of the reachable
truth-hole area inside the detected loops, how much the planned viewpoints of each loop see
under the flight LiDAR (``SensorReach``: range, level vertical FOV, incidence, mesh line of
sight), ``expected`` when the tour picks any one viewpoint per cluster. It predicts the
flight's fill without flying (no GTSP, no transit scans).
A separate timing plans 100 holes (the seed-0 truth holes topped up with detected ones).

    python bench/plan.py [--seeds 0 1 2 3 4] [--work /tmp/holefill_plan_bench] [--results FILE]

Prints a table and writes bench/results/plan.json. Times are wall clock and process CPU
(the machine is shared: CPU time is the fairer number); ``plan s`` includes building the
occupancy map, ``plan_warm`` reuses it (the node's re-plan).
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import os
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

import numpy as np
from hole_detector.config import DetectorConfig
from holefill.cloud_io import read_points
from scan_area_planner.areas_json import read_holes
from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.pipeline import HoleInput, ScanPlan, occupancy_for, plan_scan_areas
from uav_sim_bridge.evaluation.loss_attribution import SensorReach, inside_loops
from uav_sim_bridge.evaluation.truth_io import load_truth
from uav_sim_bridge.raycast import MeshRaycaster
from uav_sim_bridge.scene.mesh_io import load_mesh

RESULTS = Path(__file__).resolve().parent / "results" / "plan.json"
#: Where scenes and their detected holes are kept between runs (``--work``).
WORK = Path("/tmp/holefill_plan_bench")
VISIBLE_TOLERANCE_M = 0.10


def run_holefill(cmd: list[str]) -> float:
    """Seconds ``holefill`` took on ``cmd`` (its arguments), the console script beside this
    interpreter so that an unactivated venv works too; exits with its stderr on failure."""
    began = time.perf_counter()
    done = subprocess.run([str(Path(sys.executable).with_name("holefill")), *cmd],
                          capture_output=True, text=True, check=False)
    if done.returncode != 0:
        sys.exit(f"holefill {' '.join(cmd)} failed ({done.returncode}):\n{done.stderr[-2000:]}")
    return time.perf_counter() - began


def prepare(seed: int, kind: str, work: Path) -> dict[str, float]:
    """Scene and detected holes of one seed, made once and cached (detected again when stale)."""
    folder = work / f"{kind}_{seed}"
    timings = {}
    if not (folder / "scene.json").exists():
        timings["scene_s"] = run_holefill(["scene", "--seed", str(seed), "--kind", kind,
                                           "--out", str(folder), "--quiet"])
    if not _holes_current(folder / "holes.json"):
        timings["detect_s"] = run_holefill(["detect", str(folder / "cloud.ply"),
                                            "-o", str(folder / "holes.json"), "--quiet"])
    return timings


def _holes_current(path: Path) -> bool:
    """Whether a cached holes.json was detected with today's default detector configuration
    (fields left None by default must have been derived from the cloud)."""
    if not path.exists():
        return False
    chosen = json.loads(path.read_text(encoding="utf-8")).get("params", {})
    return all(
        chosen.get(f"{name.removesuffix('_m')}_derived") is True if value is None else chosen.get(name) == value
        for name, value in dataclasses.asdict(DetectorConfig()).items()
    )


def truth_check(plan: ScanPlan, raycaster: MeshRaycaster, clearance_m: float) -> dict[str, Any]:
    """Mesh ray casts for every viewpoint of the plan."""
    if not plan.clusters:
        return {"viewpoints": 0}
    pos = np.vstack([c.positions_m for c in plan.clusters])
    targets = np.stack([c.rectangle.targets_m for c in plan.clusters])  # (C, 5, 3)
    counts = [len(c.positions_m) for c in plan.clusters]
    per_vp = np.repeat(targets, counts, axis=0)  # (V, 5, 3)
    origins = np.repeat(pos, 5, axis=0)
    ends = per_vp.reshape(-1, 3)
    delta = ends - origins
    length = np.linalg.norm(delta, axis=1)
    hits = raycaster.cast(origins, delta / np.maximum(length, 1e-12)[:, None])
    seen = (hits.distance_m >= length - VISIBLE_TOLERANCE_M).reshape(-1, 5)
    distance = raycaster.distance(pos)
    axes = np.vstack([np.eye(3), -np.eye(3)])
    rays = raycaster.cast(np.repeat(pos, 6, axis=0), np.tile(axes, (len(pos), 1)))
    backface = (np.einsum("ij,ij->i", rays.normal, np.tile(axes, (len(pos), 1))) > 0) & rays.hit
    inside = backface.reshape(-1, 6).sum(axis=1) >= 4
    return {
        "viewpoints": len(pos),
        "sees_target": float(seen[:, 4].mean()),
        "sees_all_five": float(seen.all(axis=1).mean()),
        "within_clearance_of_mesh": int((distance < clearance_m).sum()),
        "inside_mesh": int(inside.sum()),
        "min_mesh_distance_m": float(distance.min()),
    }


def _seen_share(
    samples_m: np.ndarray, normals: np.ndarray, viewpoints_m: np.ndarray, raycaster: MeshRaycaster, reach: SensorReach
) -> np.ndarray:
    """Per truth sample, the share of the viewpoints that see it under ``reach``."""
    s, n = np.repeat(samples_m, len(viewpoints_m), 0), np.repeat(normals, len(viewpoints_m), 0)
    v = np.tile(viewpoints_m, (len(samples_m), 1))
    d = v - s
    length = np.maximum(np.linalg.norm(d, axis=1), 1e-12)
    elevation = np.degrees(np.arcsin(np.clip(-d[:, 2] / length, -1.0, 1.0)))
    ok = ((length >= reach.min_range_m) & (length <= reach.max_range_m)
          & (np.abs(elevation) <= reach.vertical_fov_deg / 2.0)
          & (np.abs(np.einsum("ij,ij->i", n, d)) / length >= np.cos(np.radians(reach.max_incidence_deg))))
    seen = np.zeros(len(s), dtype=bool)
    if ok.any():
        seen[ok] = raycaster.visible(v[ok], s[ok], tolerance_m=0.02)
    return seen.reshape(len(samples_m), len(viewpoints_m)).mean(axis=1)


def truth_seen(plan: ScanPlan, holes: list[HoleInput], folder: Path, raycaster: MeshRaycaster) -> dict[str, float]:
    """Reachable truth-hole area (m^2) inside the detected loops and the part the plan's viewpoints see."""
    truth = load_truth(folder)
    reach = SensorReach()
    area = truth.area_m2 * truth.reachable
    inside = inside_loops(truth.points_m, [h.boundary_m for h in holes], depth_window_m=1.0)
    miss, seen_any = np.ones(len(area)), np.zeros(len(area), dtype=bool)
    for k, hole in enumerate(holes):
        rows = np.flatnonzero(inside[:, k] & truth.reachable)
        for cluster in (c for c in plan.clusters if c.hole_id == hole.hole_id):
            if len(rows):
                share = _seen_share(truth.points_m[rows], truth.normals[rows], cluster.positions_m, raycaster, reach)
                miss[rows] *= 1.0 - share
                seen_any[rows] |= share > 0
    detected = inside.any(axis=1)
    return {"reachable_m2": float(area.sum()), "in_loops_m2": float((area * detected).sum()),
            "seen_any_m2": float((area * seen_any).sum()), "expected_m2": float((area * (1.0 - miss)).sum())}


def summarise(plan: ScanPlan, n_holes: int) -> dict[str, Any]:
    """Counts per hole and the share of samples each check rejected."""
    covered = {c.hole_id for c in plan.clusters}
    rejected = {k: v / max(plan.n_sampled, 1) for k, v in plan.rejected.items()}
    return {
        "holes": n_holes,
        "holes_with_clusters": len(covered),
        "holes_non_planar": sum(not r.planar for r in plan.planes),
        "clusters": len(plan.clusters),
        "viewpoints": plan.n_viewpoints,
        "shared_viewpoints": int(sum(int(c.shared.sum()) for c in plan.clusters)),
        "samples": plan.n_sampled,
        "clusters_per_hole": len(plan.clusters) / max(n_holes, 1),
        "samples_per_hole": plan.n_sampled / max(n_holes, 1),
        "viewpoints_per_cluster": plan.n_viewpoints / max(len(plan.clusters), 1),
        "rejected_share": rejected,
        "infeasible_holes": sorted({f.hole_id for f in plan.infeasible} - covered),
    }


def truth_holes(folder: Path) -> list[HoleInput]:
    """The scene's truth holes as boundary point sets (unordered seen samples around each)."""
    data = np.load(folder / "truth.npz")
    boundary, owner = data["boundary"], data["boundary_hole"]
    return [HoleInput(int(h), boundary[owner == h]) for h in np.unique(owner) if (owner == h).sum() >= 3]


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n", 1)[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    parser.add_argument("--kind", default="church")
    parser.add_argument("--work", type=Path, default=WORK)
    parser.add_argument("--results", type=Path, default=RESULTS, help="JSON to write")
    args = parser.parse_args()
    sensor = SensorModel.ouster_os0_64()
    ours = PlannerConfig()
    thesis = PlannerConfig(obstacle_checks=False)
    rows: list[dict[str, Any]] = []
    load_before = os.getloadavg()
    first_folder = None
    for seed in args.seeds:
        folder = args.work / f"{args.kind}_{seed}"
        prep = prepare(seed, args.kind, args.work)
        first_folder = first_folder or folder
        cloud = read_points(folder / "cloud.ply")
        holes = read_holes(folder / "holes.json")
        mesh = load_mesh(folder / "mesh.ply")
        raycaster = MeshRaycaster(mesh.vertices_m, mesh.triangles)
        began, cpu = time.perf_counter(), time.process_time()
        plan = plan_scan_areas(holes, cloud, sensor, ours)
        cold_s, cold_cpu_s = time.perf_counter() - began, time.process_time() - cpu
        occupancy = occupancy_for(cloud, ours)
        began, cpu = time.perf_counter(), time.process_time()
        plan = plan_scan_areas(holes, occupancy, sensor, ours)
        warm_s, warm_cpu_s = time.perf_counter() - began, time.process_time() - cpu
        began, cpu = time.perf_counter(), time.process_time()
        peer = plan_scan_areas(holes, occupancy, sensor, thesis)
        peer_s, peer_cpu_s = time.perf_counter() - began, time.process_time() - cpu
        rows.append({
            "seed": seed, "cloud_points": len(cloud), **prep,
            "ours": {"plan_s": cold_s, "plan_cpu_s": cold_cpu_s, "plan_warm_s": warm_s,
                     "plan_warm_cpu_s": warm_cpu_s, "timings_s": plan.timings_s,
                     **summarise(plan, len(holes)), "truth": truth_check(plan, raycaster, ours.clearance_m),
                     "truth_seen": truth_seen(plan, holes, folder, raycaster)},
            "thesis": {"plan_warm_s": peer_s, "plan_warm_cpu_s": peer_cpu_s, **summarise(peer, len(holes)),
                       "truth": truth_check(peer, raycaster, ours.clearance_m),
                       "truth_seen": truth_seen(peer, holes, folder, raycaster)},
        })
    scale: dict[str, Any] = {}
    if first_folder is not None:
        pool = truth_holes(first_folder)
        detected = read_holes(first_folder / "holes.json")
        offset = 1 + max((h.hole_id for h in pool), default=0)
        pool += [HoleInput(offset + h.hole_id, h.boundary_m) for h in detected]
        while len(pool) < 100 and detected:
            offset = 1 + max(h.hole_id for h in pool)
            pool += [HoleInput(offset + h.hole_id, h.boundary_m) for h in detected]
        hundred = pool[:100]
        cloud = read_points(first_folder / "cloud.ply")
        mesh = load_mesh(first_folder / "mesh.ply")
        raycaster = MeshRaycaster(mesh.vertices_m, mesh.triangles)
        began, cpu = time.perf_counter(), time.process_time()
        plan = plan_scan_areas(hundred, cloud, sensor, ours)
        cold_s, cold_cpu_s = time.perf_counter() - began, time.process_time() - cpu
        scale = {"holes": len(hundred), "plan_s": cold_s, "plan_cpu_s": cold_cpu_s, "timings_s": plan.timings_s,
                 **summarise(plan, len(hundred)), "truth": truth_check(plan, raycaster, ours.clearance_m)}

    print("plan s / cpu s: ours from the cloud (occupancy map included), thesis on the prebuilt map")
    print(f"{'seed':>4} {'method':>7} {'holes':>5} {'cov':>4} {'clus':>5} {'vps':>5} {'samp/h':>7} "
          f"{'plan s':>7} {'cpu s':>6} {'sees':>7} {'all5':>7} {'<clr':>5} {'in':>4} {'seen m2':>13}  rejected share (clr/free/fov/occ)")
    for r in rows:
        for name in ("ours", "thesis"):
            m = r[name]
            t = m["truth"]
            rej = m["rejected_share"]
            plan_s = m.get("plan_s", m["plan_warm_s"])
            print(f"{r['seed']:>4} {name:>7} {m['holes']:>5} {m['holes_with_clusters']:>4} {m['clusters']:>5} "
                  f"{m['viewpoints']:>5} {m['samples_per_hole']:>7.1f} {plan_s:>7.2f} "
                  f"{m.get('plan_cpu_s', m['plan_warm_cpu_s']):>6.2f} "
                  f"{t.get('sees_target', float('nan')):>7.3f} {t.get('sees_all_five', float('nan')):>7.3f} "
                  f"{t.get('within_clearance_of_mesh', 0):>5} {t.get('inside_mesh', 0):>4} "
                  f"{m['truth_seen']['expected_m2']:>6.2f}/{m['truth_seen']['in_loops_m2']:<6.2f}  "
                  f"{rej['clearance']:.2f}/{rej['outside_free_space']:.2f}/{rej['field_of_view']:.2f}/{rej['occluded']:.2f}")
    totals = {}
    for name in ("ours", "thesis"):
        vps = sum(r[name]["truth"].get("viewpoints", 0) for r in rows)
        seen = sum(r[name]["truth"].get("sees_target", 0) * r[name]["truth"].get("viewpoints", 0) for r in rows)
        five = sum(r[name]["truth"].get("sees_all_five", 0) * r[name]["truth"].get("viewpoints", 0) for r in rows)
        near = sum(r[name]["truth"].get("within_clearance_of_mesh", 0) for r in rows)
        inside = sum(r[name]["truth"].get("inside_mesh", 0) for r in rows)
        expected = sum(r[name]["truth_seen"]["expected_m2"] for r in rows)
        in_loops = sum(r[name]["truth_seen"]["in_loops_m2"] for r in rows)
        totals[name] = {"viewpoints": vps, "sees_target": seen / max(vps, 1), "sees_all_five": five / max(vps, 1),
                        "within_clearance_of_mesh": near, "inside_mesh": inside,
                        "truth_seen_expected_m2": expected, "truth_in_loops_m2": in_loops}
        print(f"all seeds {name:>7}: {vps} viewpoints, sees target {totals[name]['sees_target']:.4f}, "
              f"sees all five {totals[name]['sees_all_five']:.4f}, within clearance {near}, inside {inside}, "
              f"truth seen {expected:.2f} of {in_loops:.2f} m2 in the loops")
    if scale:
        print(f"100 holes (seed {args.seeds[0]} truth + detected): {scale['plan_s']:.2f} s wall, "
              f"{scale['plan_cpu_s']:.2f} s CPU "
              f"({', '.join(f'{k} {v:.2f}' for k, v in scale['timings_s'].items())}); "
              f"{scale['clusters']} clusters, {scale['viewpoints']} viewpoints, "
              f"sees target {scale['truth'].get('sees_target', float('nan')):.4f}, "
              f"within clearance {scale['truth'].get('within_clearance_of_mesh', 0)}")
    args.results.parent.mkdir(parents=True, exist_ok=True)
    args.results.write_text(json.dumps({"kind": args.kind, "seeds": args.seeds, "sensor": "ouster_os0_64",
                                   "visible_tolerance_m": VISIBLE_TOLERANCE_M,
                                   "load_average": {"before": load_before, "after": os.getloadavg()}, "rows": rows,
                                   "totals": totals, "hundred_holes": scale}, indent=1, default=float) + "\n")
    print(f"written {args.results}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
