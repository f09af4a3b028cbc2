"""Hole detector benchmark: speed against Open3D and the bare kNN query, accuracy against truth.

Every measurement runs in its own subprocess (fresh peak-memory high-water mark, numba caches
loaded before the clock starts), on the same cloud, in the same run:

* ``knn``: cKDTree build + (k+1)-nearest query of every point (the floor of any kNN method);
* ``ours``: ``hole_detector.pipeline.detect_holes`` with the default configuration;
* ``open3d``: Open3D tensor ``estimate_normals`` + ``compute_boundary_points`` (angle criterion
  only), on the cloud tilted by a small rotation because Open3D returns no boundary points
  where normals are exactly (0, 0, +-1); its boundary points are rotated back, grouped into
  clusters by radius connectivity and each cluster ordered around its centroid as a "loop".

Accuracy: ``uav_sim_bridge.scene.scoring.score_holes`` on the default scene of 5 seeds, at the
scorer's default minimum area and at the detector's minimum hole size (pi r_min^2).

    python bench/detect.py [--seeds 0 1 2 3 4] [--work /tmp/holefill-bench-detect]
"""

from __future__ import annotations

import argparse
import json
import math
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


def tilt_matrix(angle_deg: float) -> np.ndarray:
    """Rotation by ``angle_deg`` about x, then about y."""
    a = math.radians(angle_deg)
    rx = np.array([[1, 0, 0], [0, math.cos(a), -math.sin(a)], [0, math.sin(a), math.cos(a)]])
    ry = np.array([[math.cos(a), 0, math.sin(a)], [0, 1, 0], [-math.sin(a), 0, math.cos(a)]])
    return ry @ rx


def peak_rss_mb() -> float:
    """This process's peak resident memory in MB."""
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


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
    record: dict[str, object] = {"method": method, "points": len(points)}
    if method == "knn":
        began = time.perf_counter()
        tree = cKDTree(points - points.mean(axis=0))
        tree.query(tree.data, k=K + 1, workers=-1)
        record["time_s"] = time.perf_counter() - began
    elif method == "ours":
        from hole_detector.holes_json import holes_to_dict
        from hole_detector.pipeline import detect_holes

        ring = np.random.default_rng(0).uniform(size=(2000, 3)) * [1, 1, 0]
        warm = time.perf_counter()
        detect_holes(ring)
        record["warmup_s"] = time.perf_counter() - warm
        began = time.perf_counter()
        result = detect_holes(points)
        record["time_s"] = time.perf_counter() - began
        record["stages_s"] = result.timings_s
        record["loops"] = [h.boundary_m.tolist() for h in result.holes]
        doc = holes_to_dict(result)
        record["params"] = {k: doc["params"][k] for k in ("spacing_m", "epsilon_m", "min_hole_radius_m", "min_loop_edges")}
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


def ensure_scene(seed: int, work: Path) -> Path:
    """The default scene of ``seed`` under ``work`` (built with ``holefill scene`` when missing)."""
    folder = work / f"scene_seed{seed}"
    if not (folder / "truth.npz").exists():
        subprocess.run(["holefill", "scene", "--seed", str(seed), "--out", str(folder), "--quiet"], check=True)
    return folder


def score(folder: Path, loops: list, min_areas: tuple[float, ...]) -> dict[str, dict[str, float]]:
    """Scorer results at each minimum area."""
    from uav_sim_bridge.scene.scoring import score_holes
    from uav_sim_bridge.scene.truth import Truth

    truth = Truth.load(folder)
    out = {}
    for area in min_areas:
        s = score_holes(truth, [np.asarray(lp) for lp in loops], min_area_m2=area)
        out[f"{area:.3f}"] = {
            "recall": s.recall, "precision": s.precision, "f1": s.f1, "eligible": s.eligible_holes,
            "found": s.found_holes, "loops": s.loops, "correct": s.correct_loops,
            "boundary_precision": s.boundary_precision, "boundary_recall": s.boundary_recall,
        }
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="*", default=[0, 1, 2, 3, 4])
    parser.add_argument("--work", default="/tmp/holefill-bench-detect")
    parser.add_argument("--worker", nargs=3, metavar=("METHOD", "CLOUD", "OUT"), help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.worker:
        worker(*args.worker)
        return 0
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    timing_rows, accuracy_rows = [], []
    clouds: list[tuple[str, Path, Path | None]] = []
    for seed in args.seeds:
        folder = ensure_scene(seed, work)
        clouds.append((f"scene seed {seed}", folder / "cloud.ply", folder))
    if ROOM_SCAN.exists():
        clouds.append(("room_scan1.pcd", ROOM_SCAN, None))
    for name, cloud, folder in clouds:
        runs = {m: run_worker(m, cloud, work) for m in ("knn", "ours", "open3d")}
        timing_rows.append({
            "cloud": name, "points": runs["ours"]["points"],
            "knn_s": runs["knn"]["time_s"], "ours_s": runs["ours"]["time_s"], "open3d_s": runs["open3d"]["time_s"],
            "ours_over_knn": runs["ours"]["time_s"] / runs["knn"]["time_s"],
            "ours_over_open3d": runs["ours"]["time_s"] / runs["open3d"]["time_s"],
            "ours_peak_mb": runs["ours"]["peak_rss_mb"], "open3d_peak_mb": runs["open3d"]["peak_rss_mb"],
            "ours_peak_mb_per_mpt": runs["ours"]["peak_rss_mb"] / (runs["ours"]["points"] / 1e6),
            "ours_stages_s": runs["ours"]["stages_s"], "open3d_stages_s": runs["open3d"]["stages_s"],
            "ours_warmup_s": runs["ours"]["warmup_s"], "ours_params": runs["ours"]["params"],
        })
        print(f"{name}: {timing_rows[-1]}", file=sys.stderr, flush=True)
        if folder is not None:
            r_min = float(runs["ours"]["params"]["min_hole_radius_m"])
            areas = (0.01, round(math.pi * r_min * r_min, 3))
            accuracy_rows.append({
                "cloud": name, "min_areas_m2": areas,
                "ours": score(folder, runs["ours"]["loops"], areas),
                "open3d": score(folder, runs["open3d"]["loops"], areas),
                "open3d_boundary_points": runs["open3d"]["boundary_points"],
            })
    print(f"\n{'cloud':<16} {'points':>9} {'kNN s':>7} {'ours s':>7} {'Open3D s':>9} {'ours/kNN':>8} "
          f"{'ours/O3D':>8} {'ours MB':>8} {'MB/Mpt':>7} {'O3D MB':>7}")
    for r in timing_rows:
        print(f"{r['cloud']:<16} {r['points']:>9} {r['knn_s']:>7.2f} {r['ours_s']:>7.2f} {r['open3d_s']:>9.2f} "
              f"{r['ours_over_knn']:>8.2f} {r['ours_over_open3d']:>8.2f} {r['ours_peak_mb']:>8.0f} "
              f"{r['ours_peak_mb_per_mpt']:>7.0f} {r['open3d_peak_mb']:>7.0f}")
    print(f"\n{'cloud':<16} {'min m2':>7} {'ours R':>7} {'ours P':>7} {'ours F1':>8} {'O3D R':>7} {'O3D P':>7} "
          f"{'O3D F1':>7} {'holes':>6} {'loops':>6} {'O3D loops':>9}")
    for r in accuracy_rows:
        for area in r["min_areas_m2"]:
            o, b = r["ours"][f"{area:.3f}"], r["open3d"][f"{area:.3f}"]
            print(f"{r['cloud']:<16} {area:>7.3f} {o['recall']:>7.3f} {o['precision']:>7.3f} {o['f1']:>8.3f} "
                  f"{b['recall']:>7.3f} {b['precision']:>7.3f} {b['f1']:>7.3f} {o['eligible']:>6} {o['loops']:>6} "
                  f"{b['loops']:>9}")
    RESULTS.parent.mkdir(parents=True, exist_ok=True)
    RESULTS.write_text(json.dumps({
        "k": K, "open3d": {"max_nn": O3D_MAX_NN, "radius_spacings": O3D_RADIUS_SPACINGS, "tilt_deg": TILT_DEG},
        "timing": timing_rows, "accuracy": accuracy_rows,
    }, indent=1) + "\n")
    print(f"\nwritten {RESULTS}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
