"""Benchmark of `holefill scene`: build time per stage, ray throughput, points, holes, memory.

Each seed of the default scene (church) is built in a fresh process so peak memory is per
scene. Ray throughput of our Open3D ``MeshRaycaster`` is compared, in the same run and on the
same rays, with a brute-force numpy Moller-Trumbore caster (the peer; trimesh's caster needs
rtree, which is not installed), which also checks the first hits agree. Targets from issue 3:
1-2 M cloud points, 20-80 truth holes of 0.01-5 m^2, under 60 s, under 4 GB.
Writes bench/results/scene.json.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

CHILD = """
import json, resource, sys, time
import numpy as np
from uav_sim_bridge.scene.pipeline import SceneConfig, build_scene, kind_defaults, write_scene
from holefill.params import load_config
kind, seed, out = sys.argv[1], int(sys.argv[2]), sys.argv[3]
cfg = load_config(SceneConfig, overrides=[f"kind={kind}", f"seed={seed}",
                  *[f"{k}={v}" for k, v in kind_defaults(kind).items()]])
stages = {}
t0 = time.perf_counter()
scene = build_scene(cfg)
stages["build_s"] = time.perf_counter() - t0
t1 = time.perf_counter()
write_scene(scene, out)
stages["write_s"] = time.perf_counter() - t1
areas = np.array([h.area_m2 for h in scene.truth.holes])
print(json.dumps({
    "kind": kind, "seed": seed, **stages, "total_s": time.perf_counter() - t0,
    "points": int(len(scene.survey.points_m)), "stations": int(len(scene.stations_m)),
    "rays": int(scene.survey.rays_cast), "survey_cast_s": scene.survey.cast_s,
    "survey_rays_per_s": scene.survey.rays_cast / max(scene.survey.cast_s, 1e-9),
    "holes": int(len(areas)), "holes_0p01_to_5_m2": int(np.sum((areas >= 0.01) & (areas <= 5.0))),
    "holes_above_5_m2": int(np.sum(areas > 5.0)),
    "reachable_holes": int(sum(h.reachable for h in scene.truth.holes)),
    "unseen_area_m2": scene.truth.summary["unseen_area_m2"],
    "peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0,
}))
"""


def _moller_trumbore(origin: np.ndarray, dirs: np.ndarray, tri: np.ndarray, chunk: int = 256) -> np.ndarray:
    """First-hit distance by brute force over every triangle (numpy Moller-Trumbore), the peer."""
    a, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    out = np.full(len(dirs), np.inf)
    s = origin - a
    for k in range(0, len(dirs), chunk):
        d = dirs[k:k + chunk, None, :]
        p = np.cross(d, e2[None])
        det = np.einsum("rtk,tk->rt", p, e1)
        inv = 1.0 / np.where(np.abs(det) < 1e-12, np.nan, det)
        u = np.einsum("rtk,tk->rt", p, s) * inv
        q = np.cross(s, e1)
        v = np.einsum("rk,tk->rt", dirs[k:k + chunk], q) * inv
        t = np.einsum("tk,tk->t", e2, q)[None, :] * inv
        ok = (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9)
        out[k:k + chunk] = np.min(np.where(ok, t, np.inf), axis=1)
    return out


def ray_throughput(n_rays: int, n_peer: int) -> dict[str, float]:
    """Rays per second of MeshRaycaster (all threads, one thread) and of a brute-force peer."""
    from uav_sim_bridge.raycast import MeshRaycaster
    from uav_sim_bridge.scene.building import build_building, plan_building
    from uav_sim_bridge.scene.survey import fibonacci_directions

    building = build_building(plan_building("church", 0))
    caster = MeshRaycaster(building.vertices_m, building.triangles)
    origin = building.stations_m[0]
    d = fibonacci_directions(n_rays)
    t = time.perf_counter()
    ours = caster.cast(origin[None, :], d)
    ours_s = time.perf_counter() - t
    step = max(n_rays // n_peer, 1)
    sub = d[::step][:n_peer]
    t = time.perf_counter()
    peer_dist = _moller_trumbore(origin, sub, building.vertices_m[building.triangles])
    peer_s = time.perf_counter() - t
    ours_sub = ours.distance_m[::step][:n_peer]
    agree = float(np.mean(np.isclose(peer_dist, ours_sub, atol=1e-3) | (np.isinf(peer_dist) & np.isinf(ours_sub))))
    return {"rays": n_rays, "ours_rays_per_s": n_rays / ours_s, "peer": "numpy brute-force Moller-Trumbore",
            "peer_rays": len(sub), "peer_rays_per_s": len(sub) / peer_s, "agreement": agree,
            "triangles": len(building.triangles)}


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1])
    parser.add_argument("--kinds", nargs="+", default=["church", "chapel"])
    parser.add_argument("--out", type=Path, default=Path("/tmp/holefill_bench_scene"))
    parser.add_argument("--rays", type=int, default=2_000_000)
    parser.add_argument("--peer-rays", type=int, default=4_000)
    args = parser.parse_args()
    rows = []
    for kind in args.kinds:
        for seed in args.seeds if kind == "church" else args.seeds[:1]:
            out = args.out / f"{kind}_{seed}"
            proc = subprocess.run([sys.executable, "-c", CHILD, kind, str(seed), str(out)],
                                  capture_output=True, text=True, check=False)
            if proc.returncode != 0:
                rows.append({"kind": kind, "seed": seed, "error": proc.stderr.strip().splitlines()[-1:]})
                continue
            rows.append(json.loads(proc.stdout.strip().splitlines()[-1]))
    rays = ray_throughput(args.rays, args.peer_rays)
    header = f"{'kind':8} {'seed':>4} {'total s':>8} {'points':>10} {'stations':>8} {'holes':>5} {'0.01-5':>6} {'>5':>3} {'reach':>5} {'Mrays/s':>8} {'peak MB':>8}"
    print(header)
    for r in rows:
        if "error" in r:
            print(f"{r['kind']:8} {r['seed']:>4} error: {r['error']}")
            continue
        print(f"{r['kind']:8} {r['seed']:>4} {r['total_s']:8.1f} {r['points']:>10,} {r['stations']:>8} {r['holes']:>5} "
              f"{r['holes_0p01_to_5_m2']:>6} {r['holes_above_5_m2']:>3} {r['reachable_holes']:>5} "
              f"{r['survey_rays_per_s'] / 1e6:8.2f} {r['peak_rss_mb']:8.0f}")
    print(f"ray throughput on {rays['triangles']} triangles: MeshRaycaster {rays['ours_rays_per_s'] / 1e6:.2f} Mrays/s, "
          f"{rays['peer']} {rays['peer_rays_per_s'] / 1e3:.1f} krays/s "
          f"(x{rays['ours_rays_per_s'] / rays['peer_rays_per_s']:.0f}), first-hit agreement {rays['agreement']:.4f}")
    result = {"scenes": rows, "ray_throughput": rays,
              "bench_peak_rss_mb": resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0}
    target = Path(__file__).resolve().parent / "results" / "scene.json"
    target.parent.mkdir(parents=True, exist_ok=True)
    target.write_text(json.dumps(result, indent=1) + "\n")
    print(f"wrote {target}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
