"""``holefill evaluate OUT.mcap --cloud CLOUD [--holes H] [--truth T] -o report.json [--png --html]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from holefill.cloud_io import read_points
from holefill.params import load_config
from holefill.progress import Progress

from uav_sim_bridge.evaluation.evaluator import Evaluation, EvaluationConfig, evaluate_recording
from uav_sim_bridge.evaluation.holes_io import detect_loops, read_holes_json
from uav_sim_bridge.evaluation.loss_attribution import SensorReach
from uav_sim_bridge.evaluation.recording import (
    GROUND_TRUTH_TOPIC,
    LIDAR_TOPIC,
    ODOMETRY_TOPIC,
    read_recording,
)
from uav_sim_bridge.evaluation.report import write_html, write_json, write_png
from uav_sim_bridge.evaluation.truth_io import load_raycaster, load_truth, truth_scorer

__all__ = ["EvaluateCommand", "summary_lines"]


def summary_lines(evaluation: Evaluation) -> list[str]:
    """A few human lines: scans used, holes closed, truth fill, remaining holes, issues."""
    rec = evaluation.recording
    lines = [
        f"scans: {len(rec.scans)} recorded, {evaluation.mapped.scans_used} placed, "
        f"{evaluation.merged.added_count} points added",
        f"holes: {evaluation.holes_closed} of {len(evaluation.holes)} closed",
    ]
    for h in evaluation.holes:
        lines.append(
            f"  hole {h.hole_id:4d}: {h.area_m2:7.3f} m^2  covered {100 * h.fraction_before:5.1f}% -> "
            f"{100 * h.fraction_covered:5.1f}%  +{h.points_added} pts  {'closed' if h.closed else 'open'}"
        )
    if evaluation.truth is not None:
        t = evaluation.truth
        lines.append(
            f"truth: {t.filled_area_m2:.3f} of {t.reachable_area_m2:.3f} m^2 reachable unseen surface filled "
            f"({100 * t.fill_fraction:.1f}%)"
        )
    if evaluation.losses is not None:
        lost = ", ".join(f"{k} {v:.2f}" for k, v in evaluation.losses.lost_m2.items() if v >= 0.005)
        lines.append(f"unfilled reachable area by cause (m^2): {lost or 'none'}")
    if evaluation.remaining_loops is not None:
        lines.append(f"re-detection on the merged cloud: {len(evaluation.remaining_loops)} holes remain")
    lines += [f"issue: {i}" for i in evaluation.issues]
    return lines


class EvaluateCommand:
    """Measure how much of every hole a recording filled, from the recorded scans alone."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("recording", type=Path, help="rosbag2 MCAP recording (folder or .mcap file)")
        parser.add_argument("--cloud", type=Path, required=True, help="the original cloud the flight was planned on")
        parser.add_argument("--holes", type=Path, help="holes.json of the holes to measure (default: detect on --cloud)")
        parser.add_argument("--truth", type=Path, help="truth.npz of `holefill scene` (or its folder)")
        parser.add_argument("--mesh", type=Path, help="building mesh for the loss attribution's occlusion and sensor-reach "
                            "checks (default: mesh.ply beside the truth)")
        parser.add_argument("--areas", type=Path, help="areas.json of the flown plan: which holes got viewpoints "
                            "(default: every hole did)")
        parser.add_argument("--lidar-range-m", type=float, default=4.0, help="the flight LiDAR's range (loss attribution)")
        parser.add_argument("-o", "--output", type=Path, required=True, help="report.json to write")
        parser.add_argument("--png", action="store_true", help="also write an overview picture next to the report")
        parser.add_argument("--html", action="store_true", help="also write a self-contained 3D view next to the report")
        parser.add_argument("--merged", type=Path, help="also write the merged cloud (PLY) here")
        parser.add_argument("--no-redetect", action="store_true", help="skip re-running the detector on the merged cloud")
        parser.add_argument("--lidar-topic", default=LIDAR_TOPIC)
        parser.add_argument(
            "--pose-topic", action="append", help=f"pose topic(s) in order of preference (default {GROUND_TRUTH_TOPIC}, {ODOMETRY_TOPIC})"
        )
        parser.add_argument("--params", type=Path, help="YAML of evaluation parameters (merge.*, coverage.*)")
        parser.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="override one parameter")
        parser.add_argument("--detector-set", action="append", default=[], metavar="KEY=VALUE", help="detector override")
        parser.add_argument("--quiet", action="store_true", help="no progress display")

    def run(self, args: argparse.Namespace) -> int:
        config = load_config(EvaluationConfig, yaml_path=args.params, overrides=tuple(args.set))
        progress = Progress(not args.quiet)
        with progress.stage("read recording"):
            recording = read_recording(
                args.recording,
                lidar_topic=args.lidar_topic,
                pose_topics=tuple(args.pose_topic) if args.pose_topic else (GROUND_TRUTH_TOPIC, ODOMETRY_TOPIC),
            )
        with progress.stage("read cloud"):
            cloud = read_points(args.cloud)
        truth = None
        if args.truth is not None:
            with progress.stage("read truth"):
                truth = load_truth(args.truth)
        if args.holes is not None:
            holes = read_holes_json(args.holes)
        else:
            with progress.stage("detect holes on the original cloud"):
                holes = detect_loops(cloud, args.detector_set)
        detector = None if args.no_redetect else (lambda pts: detect_loops(pts, args.detector_set))
        raycaster = None
        if truth is not None:
            mesh = args.mesh or (args.truth if args.truth.is_dir() else args.truth.parent) / "mesh.ply"
            if args.mesh is not None or mesh.is_file():
                raycaster = load_raycaster(mesh)
        planned = None
        if args.areas is not None:
            from scan_area_planner.areas_json import read_areas

            ids = {c.hole_id for c in read_areas(args.areas).clusters}
            planned = [hole_id in ids for hole_id, _ in holes]
        with progress.stage("evaluate"):
            evaluation = evaluate_recording(
                recording, cloud, holes, config, truth=truth, detector=detector, planned=planned,
                reach=SensorReach(max_range_m=args.lidar_range_m), raycaster=raycaster,
            )
        report = evaluation.to_dict(config)
        if args.truth is not None and evaluation.remaining_loops is not None:
            report["redetect"]["truth_scores"] = truth_scorer(args.truth)(evaluation.remaining_loops)
        out = write_json(args.output, report)
        if args.merged is not None:
            from holefill.cloud_io import write_ply

            write_ply(args.merged, evaluation.merged.points_m)
        layers = evaluation.layers(truth, title=f"holefill evaluate: {args.recording.name}")
        if args.png:
            with progress.stage("picture"):
                write_png(out.with_suffix(".png"), layers)
        if args.html:
            with progress.stage("3D view"):
                write_html(out.with_suffix(".html"), layers, summary=summary_lines(evaluation)[:2])
        print("\n".join(summary_lines(evaluation)), file=sys.stdout)
        print(f"report: {out}")
        return 0
