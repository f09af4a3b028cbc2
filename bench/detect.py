"""Hole detector benchmark: speed against Open3D and the bare kNN query, accuracy against truth.

Every measurement runs in its own subprocess (fresh peak-memory high-water mark, every numba
kernel loaded by ``hole_detector.pipeline.warm_up`` before the clock starts), on the same cloud,
in the same run:

* ``knn``: cKDTree build + (k+1)-nearest query of every point (the floor of any kNN method);
* ``ours``: ``hole_detector.pipeline.detect_holes`` with the default configuration;
* ``open3d``: Open3D tensor ``estimate_normals`` + ``compute_boundary_points`` (angle criterion
  only), on the cloud tilted by a small rotation because Open3D returns no boundary points
  where normals are exactly (0, 0, +-1); its boundary points are rotated back, grouped into
  clusters by radius connectivity and each cluster ordered around its centroid as a "loop".

Timing clouds (the default scene, seed 0, and ``room_scan1.pcd`` when present) run the three
methods interleaved ``--repeats`` times and report the fastest of each (the machine is shared;
every record carries the load average before and after it).

Accuracy: ``uav_sim_bridge.scene.scoring.score_holes`` on the default scene of 5 seeds under
three eligibility rules for the truth holes: ``area``, the scorer's default minimum area;
``area_rmin``, the detector's minimum hole area (pi r_min^2) alone (the rule of earlier runs);
``resolved``, that area and an inscribed width of at least the ``min_hole_width_m`` the detector
reports for the cloud (two spacings). The target, F1 >= 0.85 and above Open3D's, is judged on
``resolved``: the issue asks it of the holes above the minimum size the detector resolves.

    python bench/detect.py [--seeds 0 1 2 3 4] [--repeats 3] [--work /tmp/holefill-bench-detect] [--merge]

``--merge`` keeps the rows of the clouds not run from the existing results file (a timing run
on ``--seeds 0`` and room_scan1 then leaves the other seeds' accuracy rows as they were).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
ROOM_SCAN = ROOT.parent / "shared" / "data" / "scans" / "room_scan1.pcd"
RESULTS = ROOT / "bench" / "results" / "detect.json"
K = 20
#: Open3D hybrid search: 30 neighbours within 4 spacings (about our kNN U epsilon radius).
O3D_MAX_NN = 30
O3D_RADIUS_SPACINGS = 4.0
TILT_DEG = 3.0
METHODS = ("knn", "ours", "open3d")
#: Eligibility rule the F1 target is judged on (see the module doc).
TARGET_RULE = "resolved"
#: Scene seed whose cloud is a timing cloud (the default scene, ``holefill scene --seed 0``).
TIMING_SEED = 0


def tilt_matrix(angle_deg: float) -> np.ndarray:
    """Rotation by ``angle_deg`` about x, then about y."""
    a = math.radians(angle_deg)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    return ry @ rx


def peak_rss_mb() -> float:
    """This process's peak resident memory in MB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def rss_mb() -> float:
    """This process's current resident memory in MB (Linux /proc)."""
    return int(Path("/proc/self/statm").read_text().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def order_around_centroid(points: np.ndarray) -> np.ndarray:
    """Points of a cluster ordered by angle around their centroid in their PCA plane."""
    c = points - points.mean(axis=0)
    _, _, vt = np.linalg.svd(c, full_matrices=False)
    angle = np.arctan2(c @ vt[1], c @ vt[0])
    return points[np.argsort(angle)]


def worker(method: str, cloud: str, out: str) -> None:
    """Run one method on one cloud and write its timing, memory and loops to ``out``."""
    import warnings

    warnings.filterwarnings("ignore", message="The TBB threading layer")
    from holefill.cloud_io import read_cloud
    from scipy.spatial import cKDTree

    points = read_cloud(cloud).points_m
    record: dict[str, object] = {"method": method, "points": len(points), "load_before": os.getloadavg()}
    if method == "knn":
        began = time.perf_counter()
        tree = cKDTree(points - points.mean(axis=0))
        tree.query(tree.data, k=K + 1, workers=-1)
        record["time_s"] = time.perf_counter() - began
    elif method == "ours":
        from hole_detector.holes_json import holes_to_dict
        from hole_detector.pipeline import detect_holes, warm_up

        warm = time.perf_counter()
        warm_up()
        record["warmup_s"] = time.perf_counter() - warm
        record["rss_before_mb"] = rss_mb()
        began = time.perf_counter()
        result = detect_holes(points)
        record["time_s"] = time.perf_counter() - began
        record["stages_s"] = result.timings_s
        record["warnings"] = list(result.warnings)
        record["loops"] = [h.boundary_m.tolist() for h in result.holes]
        doc = holes_to_dict(result)
        keys = ("spacing_m", "epsilon_m", "min_hole_radius_m", "min_hole_width_m", "min_loop_edges", "closed_chains")
        record["params"] = {k: doc["params"][k] for k in keys}
    elif method == "open3d":
        import open3d as o3d

        rot = tilt_matrix(TILT_DEG)
        centre = points.mean(axis=0)
        tilted = (points - centre) @ rot.T
        sample = np.unique(tilted[:200_000], axis=0)
        spacing = float(np.median(cKDTree(sample).query(sample, k=2)[0][:, 1]))
        began = time.perf_counter()
        pcd = o3d.t.geometry.PointCloud(o3d.core.Tensor(tilted))
        radius = O3D_RADIUS_SPACINGS * spacing
        pcd.estimate_normals(max_nn=O3D_MAX_NN, radius=radius)
        t_normals = time.perf_counter() - began
        _, mask = pcd.compute_boundary_points(radius, O3D_MAX_NN, 90.0)
        record["time_s"] = time.perf_counter() - began
        record["stages_s"] = {"normals": t_normals, "boundary": record["time_s"] - t_normals}
        boundary = tilted[mask.numpy().astype(bool)] @ rot + centre
        record["boundary_points"] = len(boundary)
        record["loops"] = cluster_loops(boundary, spacing)
    else:
        raise SystemExit(f"unknown method {method}")
    record["peak_rss_mb"] = peak_rss_mb()
    record["load_after"] = os.getloadavg()
    Path(out).write_text(json.dumps(record))


def cluster_loops(boundary: np.ndarray, spacing_m: float, min_points: int = 20) -> list[list[list[float]]]:
    """Boundary points grouped by connectivity within 2.5 spacings, each ordered as a loop."""
    from scipy.sparse import coo_matrix
    from scipy.sparse.csgraph import connected_components
    from scipy.spatial import cKDTree

    if len(boundary) == 0:
        return []
    pairs = cKDTree(boundary).query_pairs(2.5 * spacing_m, output_type="ndarray")
    n = len(boundary)
    graph = coo_matrix((np.ones(len(pairs), np.int8), (pairs[:, 0], pairs[:, 1])), shape=(n, n))
    _, labels = connected_components(graph, directed=False)
    loops = []
    for label in np.flatnonzero(np.bincount(labels) >= min_points):
        loops.append(order_around_centroid(boundary[labels == label]).tolist())
    return loops


def run_worker(method: str, cloud: Path, work: Path) -> dict[str, object]:
    """One subprocess measurement."""
    out = work / f"{cloud.parent.name}_{cloud.stem}_{method}.json"
    subprocess.run([sys.executable, __file__, "--worker", method, str(cloud), str(out)], check=True)
    return json.loads(out.read_text())


def measure(cloud: Path, work: Path, repeats: int) -> dict[str, dict[str, object]]:
    """The three methods run interleaved ``repeats`` times; each method's fastest run, with all times."""
    runs: dict[str, list[dict[str, object]]] = {m: [] for m in METHODS}
    for _ in range(repeats):
        for method in METHODS:
            runs[method].append(run_worker(method, cloud, work))
    best = {}
    for method, records in runs.items():
        fastest = dict(min(records, key=lambda r: float(r["time_s"])))
        fastest["all_times_s"] = [r["time_s"] for r in records]
        fastest["all_loads"] = [[r["load_before"], r["load_after"]] for r in records]
        best[method] = fastest
    return best


def ensure_scene(seed: int, work: Path) -> Path:
    """The default scene of ``seed`` under ``work`` (built with ``holefill scene`` when missing)."""
    folder = work / f"scene_seed{seed}"
    if not (folder / "truth.npz").exists():
        subprocess.run(["holefill", "scene", "--seed", str(seed), "--out", str(folder), "--quiet"], check=True)
    return folder


def score(folder: Path, loops: list, rules: dict[str, tuple[float, float]]) -> dict[str, dict[str, float]]:
    """Scorer results under each eligibility rule (name: minimum area m^2, minimum width m)."""
    from uav_sim_bridge.scene.scoring import score_holes
    from uav_sim_bridge.scene.truth import Truth

    truth = Truth.load(folder)
    out = {}
    for name, (area, width) in rules.items():
        s = score_holes(truth, [np.asarray(lp) for lp in loops], min_area_m2=area, min_width_m=width)
        out[name] = {
            "min_area_m2": area, "min_width_m": width,
            "recall": s.recall, "precision": s.precision, "f1": s.f1, "eligible": s.eligible_holes,
            "found": s.found_holes, "loops": s.loops, "correct": s.correct_loops,
            "boundary_precision": s.boundary_precision, "boundary_recall": s.boundary_recall,
        }
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2, 3, 4])
    parser.add_argument("--work", default="/tmp/holefill-bench-detect")
    parser.add_argument("--repeats", type=int, default=3, help="interleaved runs on the timing clouds")
    parser.add_argument("--merge", action="store_true", help="keep the existing file's rows of clouds not run")
    parser.add_argument("--worker", nargs=3, metavar=("METHOD", "CLOUD", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(*args.worker)
        return 0
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    kept = json.loads(RESULTS.read_text()) if args.merge and RESULTS.exists() else {"timing": [], "accuracy": []}
    timing_rows, accuracy_rows = [], []
    clouds: list[tuple[str, Path, Path | None, int]] = []
    for seed in args.seeds:
        folder = ensure_scene(seed, work)
        clouds.append((f"scene seed {seed}", folder / "cloud.ply", folder, args.repeats if seed == TIMING_SEED else 1))
    if ROOM_SCAN.exists():
        clouds.append(("room_scan1.pcd", ROOM_SCAN, None, args.repeats))
    else:
        print(f"{ROOM_SCAN} not found: no room_scan1 timing row", file=sys.stderr)
    for name, cloud, folder, repeats in clouds:
        runs = measure(cloud, work, repeats)
        timing_rows.append({
            "repeats": repeats, "all_times_s": {m: runs[m]["all_times_s"] for m in METHODS},
            "load_avg": {m: runs[m]["all_loads"] for m in METHODS}, "ours_warnings": runs["ours"]["warnings"],
            "cloud": name, "points": runs["ours"]["points"],
            "knn_s": runs["knn"]["time_s"], "ours_s": runs["ours"]["time_s"], "open3d_s": runs["open3d"]["time_s"],
            "ours_over_knn": runs["ours"]["time_s"] / runs["knn"]["time_s"],
            "ours_over_open3d": runs["ours"]["time_s"] / runs["open3d"]["time_s"],
            "ours_peak_mb": runs["ours"]["peak_rss_mb"], "open3d_peak_mb": runs["open3d"]["peak_rss_mb"],
            "ours_peak_mb_per_mpt": runs["ours"]["peak_rss_mb"] / (runs["ours"]["points"] / 1e6),
            "ours_rss_before_mb": runs["ours"]["rss_before_mb"],
            "ours_peak_above_start_mb_per_mpt": (runs["ours"]["peak_rss_mb"] - runs["ours"]["rss_before_mb"])
            / (runs["ours"]["points"] / 1e6),
            "ours_stages_s": runs["ours"]["stages_s"], "open3d_stages_s": runs["open3d"]["stages_s"],
            "ours_warmup_s": runs["ours"]["warmup_s"], "ours_params": runs["ours"]["params"],
        })
        print(f"{name}: {timing_rows[-1]}", file=sys.stderr, flush=True)
        if folder is not None:
            r_min = float(runs["ours"]["params"]["min_hole_radius_m"])
            area_rmin = round(math.pi * r_min * r_min, 3)
            rules = {"area": (0.01, 0.0), "area_rmin": (area_rmin, 0.0),
                     "resolved": (area_rmin, float(runs["ours"]["params"]["min_hole_width_m"]))}
            accuracy_rows.append({
                "cloud": name, "rules": rules,
                "ours": score(folder, runs["ours"]["loops"], rules),
                "open3d": score(folder, runs["open3d"]["loops"], rules),
                "open3d_boundary_points": runs["open3d"]["boundary_points"],
            })
        write_results(*merged(kept, timing_rows, accuracy_rows), partial=True)
    print(f"\nOpen3D runs on the cloud tilted by {TILT_DEG} deg (it finds no boundary where normals are "
          "exactly (0, 0, +-1)); its boundary points are rotated back before scoring.")
    print(f"\n{'cloud':<16} {'points':>9} {'runs':>4} {'kNN s':>7} {'ours s':>7} {'Open3D s':>9} {'ours/kNN':>8} "
          f"{'ours/O3D':>8} {'ours MB':>8} {'MB/Mpt':>7} {'+MB/Mpt':>7} {'O3D MB':>7} {'load':>5}")
    for r in timing_rows:
        load = max(max(pair[0][0], pair[1][0]) for pairs in r["load_avg"].values() for pair in pairs)
        print(f"{r['cloud']:<16} {r['points']:>9} {r['repeats']:>4} {r['knn_s']:>7.2f} {r['ours_s']:>7.2f} "
              f"{r['open3d_s']:>9.2f} {r['ours_over_knn']:>8.2f} {r['ours_over_open3d']:>8.2f} "
              f"{r['ours_peak_mb']:>8.0f} {r['ours_peak_mb_per_mpt']:>7.0f} {r['ours_peak_above_start_mb_per_mpt']:>7.0f} "
              f"{r['open3d_peak_mb']:>7.0f} {load:>5.2f}")
    print("MB/Mpt: peak resident memory per million input points; +MB/Mpt: the same above the memory held "
          "before the timed run (interpreter, libraries, compiled kernels).")
    print(f"\n{'cloud':<16} {'rule':<10} {'min m2':>7} {'min w m':>7} {'ours R':>7} {'ours P':>7} {'ours F1':>8} "
          f"{'O3D R':>7} {'O3D P':>7} {'O3D F1':>7} {'holes':>6} {'loops':>6} {'O3D loops':>9} {'target':>6}")
    for r in accuracy_rows:
        for rule, (area, width) in r["rules"].items():
            o, b = r["ours"][rule], r["open3d"][rule]
            target = ("met" if o["f1"] >= 0.85 and o["f1"] > b["f1"] else "missed") if rule == TARGET_RULE else ""
            print(f"{r['cloud']:<16} {rule:<10} {area:>7.3f} {width:>7.3f} {o['recall']:>7.3f} {o['precision']:>7.3f} "
                  f"{o['f1']:>8.3f} {b['recall']:>7.3f} {b['precision']:>7.3f} {b['f1']:>7.3f} {o['eligible']:>6} "
                  f"{o['loops']:>6} {b['loops']:>9} {target:>6}")
    print("area: truth holes of at least 0.01 m2; area_rmin: at least pi r_min^2 (earlier runs' rule); resolved "
          "(the target's rule): that and an inscribed width of at least the detector's min_hole_width_m.")
    write_results(*merged(kept, timing_rows, accuracy_rows), partial=False)
    print(f"\nwritten {RESULTS}")
    return 0


def merged(kept: dict, timing_rows: list, accuracy_rows: list) -> tuple[list, list]:
    """The rows of this run, each in place of the kept row of its cloud, and the kept rows of other clouds."""

    def merge(old: list, new: list) -> list:
        fresh = {r["cloud"]: r for r in new}
        rows = [fresh.pop(r["cloud"], r) for r in old]
        return rows + [r for r in new if r["cloud"] in fresh]

    return merge(kept["timing"], timing_rows), merge(kept["accuracy"], accuracy_rows)


def write_results(timing_rows: list, accuracy_rows: list, *, partial: bool) -> None:
    """The JSON of the run so far (``partial`` while clouds remain)."""
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        "k": K, "open3d": {"max_nn": O3D_MAX_NN, "radius_spacings": O3D_RADIUS_SPACINGS, "tilt_deg": TILT_DEG},
        "partial": partial, "target_rule": TARGET_RULE,
        "load_avg_end": os.getloadavg(), "cpu_count": os.cpu_count(),
        "timing": timing_rows, "accuracy": accuracy_rows,
    }, indent=1) + "\n")


if __name__ == "__main__":
    sys.exit(main())
