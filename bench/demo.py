"""Benchmark of `holefill demo`: truth holes, holes detected, reachable truth-hole area filled.

For each seed of the default scene kind, runs the whole closed loop (separate node processes
over DDS) and reports, next to each other in one run, the thesis' single plan (after round 1)
and the closed loop (after all rounds), per round the fill, the holes detected and the truth
holes they find, and where the unfilled reachable area went (the loss attribution, m^2 by
cause). Targets: >= 90% after round 1, >= 98% after the loop, the whole demo within 10
minutes on 2 cores. Each row records the load average beside its time (shared machines).
Writes bench/results/demo.json.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

from holefill.progress import Progress
from uav_sim_bridge.evaluation.demo import DemoSettings, run_demo
from uav_sim_bridge.evaluation.errors import EvaluationError


def _round_rows(report: dict) -> list[dict]:
    """Per round: fill, holes detected, truth holes found, the plan's size, seconds and losses by cause."""
    return [
        {
            "round": r["round"],
            "truth_fill_fraction": r.get("truth_fill_fraction"),
            "holes_detected": r["holes_detected"],
            "truth_holes_found": (r.get("detection") or {}).get("found_holes"),
            "clusters": r["clusters"],
            "waypoints": r["waypoints"],
            "flight_m": r["flight_m"],
            "timings_s": r["timings_s"],
            "lost_m2": (r.get("loss_attribution") or {}).get("lost_m2"),
        }
        for r in report["rounds"]
    ]


def _save(rows: list[dict], iterations: int) -> Path:
    out = Path(__file__).resolve().parent / "results" / "demo.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"targets": {"fill_after_round_1": 0.9, "fill_after_loop": 0.98, "seconds": 600},
                               "iterations": iterations, "rows": rows}, indent=2) + "\n")
    return out


def _table(rows: list[dict]) -> None:
    print(f"{'seed':>4} {'truth':>6} {'reach':>6} {'detect':>6} {'area_m2':>8} {'round1':>7} {'loop':>7} {'rounds':>6} {'flight_m':>8} {'time_s':>7}")
    for r in rows:
        if "error" in r:
            print(f"{r['seed']:4d}  failed after {r['seconds']:.0f} s: {r['error'][:90]}")
            continue
        print(f"{r['seed']:4d} {r['truth_holes']:6d} {r['reachable_truth_holes']:6d} {r['holes_detected']:6d} "
              f"{r['reachable_area_m2']:8.2f} {100 * r['fill_after_round_1']:6.1f}% {100 * r['fill_after_loop']:6.1f}% "
              f"{r['rounds']:6d} {r['flight_m']:8.1f} {r['seconds']:7.0f}")
    for r in rows:
        if r.get("lost_m2"):
            lost = ", ".join(f"{k} {v:.2f}" for k, v in r["lost_m2"].items() if v >= 0.005)
            print(f"seed {r['seed']}: unfilled reachable m^2 after the loop: {lost or 'none'}")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2])
    parser.add_argument("--iterations", type=int, default=3)
    parser.add_argument("--out", type=Path, default=Path("/tmp/holefill_bench_demo"))
    parser.add_argument("--domain-id", type=int, help="ROS domain of seed 0, +1 per seed (default: free ones from 42)")
    parser.add_argument("--speed-factor", type=float, default=5.0)
    args = parser.parse_args()
    rows = []
    for seed in args.seeds:
        began = time.perf_counter()
        load_before = os.getloadavg()
        try:
            report = run_demo(
                DemoSettings(out_dir=args.out / f"seed_{seed}", seed=seed, iterations=args.iterations,
                             speed_factor=args.speed_factor, domain_id=None if args.domain_id is None else args.domain_id + seed),
                Progress(True),
            )
        except EvaluationError as exc:
            rows.append({"seed": seed, "error": str(exc), "seconds": time.perf_counter() - began,
                         "load_average": {"before": load_before, "after": os.getloadavg()}})
            print(f"seed {seed}: failed: {exc}", file=sys.stderr)
            continue
        rounds = report["rounds"]
        rows.append(
            {
                "seed": seed,
                "truth_holes": report["scene"]["truth_holes"],
                "reachable_truth_holes": report["scene"]["reachable_truth_holes"],
                "holes_detected": rounds[0]["holes_detected"] if rounds else report.get("last_round", {}).get("holes_detected", 0),
                "truth_holes_found": (rounds[0].get("detection") or {}).get("found_holes") if rounds else None,
                "reachable_area_m2": report["truth"]["reachable_area_m2"],
                "fill_after_round_1": rounds[0].get("truth_fill_fraction", 0.0) if rounds else 0.0,
                "fill_after_loop": report["truth"]["fill_fraction"],
                "rounds": len(rounds),
                "flight_m": report["total"]["flight_m"],
                "stop_reason": report["stop_reason"],
                "seconds": time.perf_counter() - began,
                "load_average": {"before": load_before, "after": os.getloadavg()},
                "per_round": _round_rows(report),
                "lost_m2": report["truth"].get("loss_attribution", {}).get("lost_m2"),
            }
        )
        _save(rows, args.iterations)
    _table(rows)
    print(f"wrote {_save(rows, args.iterations)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
