"""``holefill demo [--out DIR] [--iterations N] [--seed S]``: the whole chain on the default scene.

survey (``holefill scene``) -> detect -> plan -> solve -> fly -> record -> evaluate, as separate
node processes over DDS, closed-loop for up to N rounds, with a progress display; writes a
report folder: ``report.json``, ``overview.png``, ``view.html``, per-round recordings, node logs.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import time
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from holefill.cloud_io import read_points
from holefill.progress import Progress
from holefill.ros_domain import DomainClaim, claim_free_domain

from uav_sim_bridge.evaluation.closed_loop import LoopConfig, LoopResult, run_closed_loop
from uav_sim_bridge.evaluation.dds_driver import DdsGraphDriver
from uav_sim_bridge.evaluation.errors import EvaluationError
from uav_sim_bridge.evaluation.launcher import GraphSettings, free_udp_ports, graph_nodes
from uav_sim_bridge.evaluation.process_graph import NodeSpec, ProcessGraph, default_params_file
from uav_sim_bridge.evaluation.report import write_html, write_json, write_png
from uav_sim_bridge.evaluation.truth_io import load_raycaster, load_truth, truth_scorer

__all__ = ["DemoCommand", "DemoSettings", "run_demo"]

#: PX4's offboard-loss timeout (COM_OF_LOSS_T, 1 s) raised for the demo: on a loaded 2-core
#: machine the bridge's 20 Hz setpoint stream can stall for over a second, and the failsafe
#: would land the drone mid-tour.
SITL_ARGS = ("--param", "COM_OF_LOSS_T=5")


@dataclass(frozen=True)
class DemoSettings:
    """One demo run: where, which scene, how many rounds, the SITL speed and the ROS domain.

    ``domain_id`` None takes the first domain from 42 that no other holefill process holds.
    """

    out_dir: Path
    seed: int = 0
    iterations: int = 3
    kind: str | None = None
    scene_dir: Path | None = None
    speed_factor: float = 5.0
    domain_id: int | None = None
    loop: LoopConfig = field(default_factory=LoopConfig)

    def __post_init__(self) -> None:
        if self.iterations < 1:
            raise ValueError(f"iterations must be >= 1, got {self.iterations}")
        if self.speed_factor <= 0:
            raise ValueError(f"speed_factor must be positive, got {self.speed_factor}")


def _build_scene(settings: DemoSettings, progress: Progress) -> Path:
    if settings.scene_dir is not None:
        return settings.scene_dir
    scene = settings.out_dir / "scene"
    if (scene / "scene.json").is_file() and (scene / "truth.npz").is_file():
        progress.note(f"reusing the scene in {scene}")
        return scene
    command = [sys.executable, "-m", "holefill.cli", "scene", "--seed", str(settings.seed), "--out", str(scene)]
    if settings.kind is not None:
        command += ["--kind", settings.kind]
    with progress.stage(f"scene (seed {settings.seed}): build, survey, truth"):
        done = subprocess.run(command, capture_output=True, text=True, check=False)
    if done.returncode != 0:
        raise EvaluationError(f"`holefill scene` failed ({done.returncode}): {done.stderr.strip()[-800:]}")
    return scene


def _scene_info(scene: Path) -> dict[str, Any]:
    try:
        info = json.loads((scene / "scene.json").read_text())
    except (OSError, ValueError) as exc:
        raise EvaluationError(f"{scene}/scene.json is missing or unreadable ({exc})") from None
    if not isinstance(info, dict) or "spawn" not in info:
        raise EvaluationError(f"{scene}/scene.json has no 'spawn' take-off point")
    return info


def run_demo(settings: DemoSettings, progress: Progress) -> dict[str, Any]:
    """Run the demo and write its report folder; the report as a dict."""
    began = time.perf_counter()
    out = settings.out_dir
    out.mkdir(parents=True, exist_ok=True)
    scene = _build_scene(settings, progress)
    info = _scene_info(scene)
    cloud_path = scene / "cloud.ply"
    with progress.stage("read cloud, truth and mesh"):
        original = read_points(cloud_path)
        truth = load_truth(scene)
        scorer = truth_scorer(scene)
        raycaster = load_raycaster(scene / "mesh.ply")
    spawn = tuple(float(v) for v in info["spawn"])
    mavlink_port, sitl_port = free_udp_ports(2)
    graph_settings = GraphSettings(
        cloud=cloud_path.resolve(), mesh=(scene / "mesh.ply").resolve(), spawn_m=(spawn[0], spawn[1], spawn[2]),
        speed_factor=settings.speed_factor, mavlink_port=mavlink_port, sitl_port=sitl_port,
        sitl_args=SITL_ARGS,
    )
    nodes = [
        NodeSpec(n.name, n.script, {k: v for k, v in n.params.items() if k != "cloud_file"}, n.args)
        if n.name == "cloud_publisher" else n
        for n in graph_nodes(graph_settings)
    ]

    def recorder(path: Path) -> NodeSpec:
        return NodeSpec("scan_recorder", "scan_recorder_node", {"output": str(path.resolve())})

    loop = LoopConfig(
        max_rounds=settings.iterations, detect_timeout_s=settings.loop.detect_timeout_s,
        plan_timeout_s=settings.loop.plan_timeout_s, flight_timeout_s=settings.loop.flight_timeout_s,
        evaluation=settings.loop.evaluation,
        reach=replace(settings.loop.reach, max_range_m=graph_settings.lidar_range_m),
    )
    claim = claim_free_domain(start=42) if settings.domain_id is None else DomainClaim(settings.domain_id)
    progress.note(f"starting {len(nodes)} node processes in ROS domain {claim.domain_id}; logs in {out / 'logs'}")
    with (
        claim,
        ProcessGraph(nodes, domain_id=claim.domain_id, log_dir=out / "logs", params_file=default_params_file()) as graph,
        DdsGraphDriver(graph, recorder) as driver,
    ):
        with progress.stage("closed loop"):
            result = run_closed_loop(
                driver, cloud_path.resolve(), original, out, loop, truth=truth, note=progress.note,
                score_detection=scorer, raycaster=raycaster,
            )
    report = _report(result, info, truth, time.perf_counter() - began)
    with progress.stage("report"):
        write_json(out / "report.json", report)
        layers = result.layers(truth, title=f"holefill demo: seed {settings.seed}")
        write_png(out / "overview.png", layers)
        write_html(out / "view.html", layers, summary=_summary(report))
    return report


def _report(result: LoopResult, info: dict[str, Any], truth: Any, seconds: float) -> dict[str, Any]:
    report = result.to_dict()
    truth_holes = len(set(truth.hole_id.tolist()))
    reachable = len(set(truth.hole_id[truth.reachable].tolist()))
    report["scene"] = {
        "seed": info.get("seed"), "kind": info.get("kind"), "spawn": info.get("spawn"),
        "truth_holes": truth_holes, "reachable_truth_holes": reachable,
    }
    report["seconds"] = seconds
    report["failed"] = result.failed
    return report


def _summary(report: dict[str, Any]) -> list[str]:
    rounds = report.get("rounds", [])
    lines = [f"{len(rounds)} rounds, {report['total']['flight_m']:.0f} m flown, {report['total']['scans']} scans"]
    if "truth" in report:
        lines.append(f"reachable truth-hole area filled: {100 * report['truth']['fill_fraction']:.1f}%")
    return lines


def _env_domain_id() -> int | None:
    value = os.environ.get("ROS_DOMAIN_ID", "").strip()
    return int(value) if value.isdigit() else None


class DemoCommand:
    """Run the whole chain on the embedded default scene, as separate node processes."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--out", type=Path, default=Path("holefill_demo"), help="report folder")
        parser.add_argument("--iterations", type=int, default=3, help="closed-loop rounds at most")
        parser.add_argument("--seed", type=int, default=0, help="scene seed")
        parser.add_argument("--kind", help="scene kind (default: the scene's default)")
        parser.add_argument("--scene", type=Path, help="use this `holefill scene` folder instead of building one")
        parser.add_argument("--speed-factor", type=float, default=5.0, help="SITL speed factor")
        parser.add_argument("--domain-id", type=int, default=_env_domain_id(),
                            help="ROS domain (default: $ROS_DOMAIN_ID, else the first free one from 42)")
        parser.add_argument("--flight-timeout", type=float, default=600.0, help="seconds per flight at most")
        parser.add_argument("--quiet", action="store_true")

    def run(self, args: argparse.Namespace) -> int:
        if args.scene is not None and not (args.scene / "scene.json").is_file():
            raise EvaluationError(f"--scene {args.scene} holds no scene.json")
        try:
            settings = DemoSettings(
                out_dir=args.out, seed=args.seed, iterations=args.iterations, kind=args.kind, scene_dir=args.scene,
                speed_factor=args.speed_factor, domain_id=args.domain_id,
                loop=LoopConfig(max_rounds=max(1, args.iterations), flight_timeout_s=args.flight_timeout),
            )
        except ValueError as exc:
            raise EvaluationError(str(exc)) from None
        report = run_demo(settings, Progress(not args.quiet))
        print(f"{'round':>5} {'holes':>6} {'filled':>6} {'flight_m':>9} {'scans':>6} {'truth_fill':>10}")
        for r in report["rounds"]:
            fill = r.get("truth_fill_fraction")
            print(f"{r['round']:5d} {r['holes_detected']:6d} {r['holes_filled']:6d} {r['flight_m']:9.1f} {r['scans']:6d} "
                  f"{'' if fill is None else f'{100 * fill:9.1f}%'}")
        for line in _summary(report):
            print(line)
        print(f"stopped: {report['stop_reason']}; report in {args.out}/ (report.json, overview.png, view.html)")
        return 1 if report["failed"] else 0
