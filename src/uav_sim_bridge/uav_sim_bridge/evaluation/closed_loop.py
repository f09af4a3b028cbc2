"""The closed loop: detect, plan, solve, fly, record, evaluate; re-detect on the merged cloud.

Beyond the thesis (which planned once): after each flight the recorded scans are merged into
the cloud, the detector runs again on it and the graph plans only for what is still open,
until no hole is left, no open hole has a feasible viewpoint, or ``max_rounds`` pass. Every
number of a round is recomputed from that round's recording.
"""

from __future__ import annotations

import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import TYPE_CHECKING, Any, Protocol

import numpy as np
import numpy.typing as npt
from holefill.cloud_io import write_ply

from uav_sim_bridge.evaluation.coverage import TruthCoverage, TruthSamples, truth_coverage
from uav_sim_bridge.evaluation.errors import EvaluationError
from uav_sim_bridge.evaluation.evaluator import DetectedLoop, Evaluation, EvaluationConfig, evaluate_recording
from uav_sim_bridge.evaluation.loss_attribution import LossAttribution, SensorReach, attribute_losses
from uav_sim_bridge.evaluation.merge import cloud_spacing_m
from uav_sim_bridge.evaluation.recording import read_recording
from uav_sim_bridge.evaluation.report import SceneLayers

if TYPE_CHECKING:
    from uav_sim_bridge.raycast import MeshRaycaster

__all__ = ["GraphDriver", "LoopConfig", "LoopResult", "PlanSummary", "RoundResult", "run_closed_loop"]


@dataclass(frozen=True)
class PlanSummary:
    """What the planner and the solver produced for one round; ``planned_holes``: the hole ids that got a cluster."""

    clusters: int
    viewpoints: int
    waypoints_m: npt.NDArray[np.float64]
    planned_holes: frozenset[int] = frozenset()


class GraphDriver(Protocol):
    """The running node graph, seen from the loop (DDS in the demo, a fake in tests)."""

    def publish_cloud(self, path: Path) -> None:
        """Make ``path`` the cloud every stage works on (latched ``cloud``)."""

    def wait_holes(self, timeout_s: float) -> list[DetectedLoop]:
        """The detector's loops for the cloud last published."""

    def wait_plan(self, timeout_s: float) -> PlanSummary:
        """The clusters and the solved tour for the holes last detected."""

    def fly(self, record_path: Path, timeout_s: float) -> Path:
        """Fly the current trajectory while recording; the recording's path."""


@dataclass(frozen=True)
class LoopConfig:
    """Rounds and time limits of the loop, the evaluation it runs after each flight, and the
    flight LiDAR's reach for the loss attribution."""

    max_rounds: int = 3
    detect_timeout_s: float = 600.0
    plan_timeout_s: float = 600.0
    flight_timeout_s: float = 600.0
    evaluation: EvaluationConfig = field(default_factory=EvaluationConfig)
    reach: SensorReach = field(default_factory=SensorReach)

    def __post_init__(self) -> None:
        if self.max_rounds < 1:
            raise ValueError(f"max_rounds must be >= 1, got {self.max_rounds}")
        for name in ("detect_timeout_s", "plan_timeout_s", "flight_timeout_s"):
            if getattr(self, name) <= 0:
                raise ValueError(f"{name} must be positive, got {getattr(self, name)}")


@dataclass(frozen=True)
class RoundResult:
    """One round: what was detected, planned and flown, and what it filled."""

    index: int
    holes_detected: int
    plan: PlanSummary | None
    evaluation: Evaluation | None
    truth: TruthCoverage | None
    stop_reason: str | None
    timings_s: dict[str, float]
    detection: dict[str, Any] | None = None
    losses: LossAttribution | None = None

    def to_dict(self) -> dict[str, Any]:
        """The round's entry of ``report.json``."""
        ev = self.evaluation
        rec = ev.recording if ev is not None else None
        row: dict[str, Any] = {
            "round": self.index,
            "holes_detected": self.holes_detected,
            "holes_filled": ev.holes_closed if ev is not None else 0,
            "flight_m": rec.poses.length_m if rec is not None and rec.poses is not None else 0.0,
            "scans": len(rec.scans) if rec is not None else 0,
            "scans_placed": ev.mapped.scans_used if ev is not None else 0,
            "points_added": ev.merged.added_count if ev is not None else 0,
            "clusters": self.plan.clusters if self.plan is not None else 0,
            "viewpoints": self.plan.viewpoints if self.plan is not None else 0,
            "waypoints": len(self.plan.waypoints_m) if self.plan is not None else 0,
            "recording": rec.path if rec is not None else None,
            "timings_s": dict(self.timings_s),
        }
        if ev is not None:
            row["holes"] = [
                {"id": h.hole_id, "area_m2": h.area_m2, "fraction_before": h.fraction_before,
                 "fraction_covered": h.fraction_covered, "points_added": h.points_added, "closed": h.closed}
                for h in ev.holes
            ]
            row["issues"] = list(ev.issues)
        if self.truth is not None:
            row["truth_fill_fraction"] = self.truth.fill_fraction
            row["truth_filled_area_m2"] = self.truth.filled_area_m2
        if self.detection is not None:
            row["detection"] = self.detection
        if self.losses is not None:
            summary = self.losses.to_dict()
            row["loss_attribution"] = {k: summary[k] for k in ("lost_area_m2", "lost_m2", "lost_fraction_of_reachable")}
        if self.stop_reason is not None:
            row["stop_reason"] = self.stop_reason
        return row


@dataclass(frozen=True)
class LoopResult:
    """All rounds, the scans gathered, and the final truth coverage."""

    rounds: tuple[RoundResult, ...]
    original_m: npt.NDArray[np.float64]
    scans_m: npt.NDArray[np.float64]
    truth: TruthCoverage | None
    final_cloud: Path
    stop_reason: str
    losses: LossAttribution | None = None

    @property
    def failed(self) -> bool:
        """Whether a round ended on a failure of the graph or the recording."""
        return " failed: " in self.stop_reason

    def to_dict(self) -> dict[str, Any]:
        """``report.json``: rounds, and the truth part when a truth file was given."""
        flown = [r for r in self.rounds if r.evaluation is not None]
        report: dict[str, Any] = {
            "rounds": [r.to_dict() for r in flown],
            "stop_reason": self.stop_reason,
            "final_cloud": str(self.final_cloud),
            "total": {
                "flight_m": float(sum(r.to_dict()["flight_m"] for r in flown)),
                "scans": int(sum(r.to_dict()["scans"] for r in flown)),
                "scan_points_thinned": len(self.scans_m),
            },
        }
        if self.rounds and self.rounds[-1].evaluation is None:
            report["last_round"] = self.rounds[-1].to_dict()
        if self.truth is not None:
            report["truth"] = {
                "reachable_area_m2": self.truth.reachable_area_m2,
                "filled_area_m2": self.truth.filled_area_m2,
                "fill_fraction": self.truth.fill_fraction,
                "unreachable_area_m2": self.truth.unreachable_area_m2,
                "holes": [
                    {"id": h.hole_id, "area_m2": h.area_m2, "reachable_area_m2": h.reachable_area_m2,
                     "filled_area_m2": h.filled_area_m2, "fill_fraction": h.fill_fraction}
                    for h in self.truth.holes
                ],
            }
            if self.losses is not None:
                report["truth"]["loss_attribution"] = self.losses.to_dict()
        return report

    def layers(self, truth: TruthSamples | None, title: str) -> SceneLayers:
        """Picture layers: survey cloud, every scan, truth (or last detected) holes by fill, paths."""
        if truth is not None and self.truth is not None:
            hole_pts, fill = truth.points_m, self.truth.sample_filled.astype(np.float64)
        else:
            last = next((r.evaluation for r in reversed(self.rounds) if r.evaluation is not None), None)
            if last is not None and last.holes:
                hole_pts = np.concatenate([h.sample_points_m for h in last.holes])
                fill = np.concatenate([h.sample_covered.astype(np.float64) for h in last.holes])
            else:
                hole_pts, fill = np.zeros((0, 3)), np.zeros(0)
        paths = tuple(
            r.evaluation.recording.poses.positions_m
            for r in self.rounds
            if r.evaluation is not None and r.evaluation.recording.poses is not None
        )
        views = [r.plan.waypoints_m for r in self.rounds if r.plan is not None and len(r.plan.waypoints_m)]
        return SceneLayers(
            cloud_m=self.original_m, added_m=self.scans_m, hole_points_m=hole_pts, hole_fill=fill,
            viewpoints_m=np.concatenate(views) if views else np.zeros((0, 3)), flown_paths_m=paths, title=title,
        )


def run_closed_loop(
    driver: GraphDriver,
    cloud_path: Path,
    original_m: npt.NDArray[np.float64],
    out_dir: Path,
    config: LoopConfig,
    *,
    truth: TruthSamples | None = None,
    note: Callable[[str], None] = lambda text: None,
    score_detection: Callable[[list[DetectedLoop]], dict[str, Any]] | None = None,
    raycaster: MeshRaycaster | None = None,
) -> LoopResult:
    """Run rounds until every hole is closed, none is plannable, or ``max_rounds`` pass.

    ``score_detection`` (e.g. the scene's scorer against the truth) rates each round's loops;
    with a truth, each round also attributes the unfilled area to causes (``raycaster`` over
    the building mesh adds the occlusion and sensor-reach checks).
    """
    current_cloud_path = cloud_path
    current_m = original_m
    # every round merges at the original cloud's spacing: the merged cloud is denser, and
    # merging at its own spacing would make each round's cloud denser still
    evaluation_config = config.evaluation
    if evaluation_config.merge.merge_voxel_m is None:
        spacing_m = max(evaluation_config.merge.voxel_m, cloud_spacing_m(original_m))
        evaluation_config = replace(evaluation_config, merge=replace(evaluation_config.merge, merge_voxel_m=spacing_m))
    scans_m = np.zeros((0, 3))
    rounds: list[RoundResult] = []
    truth_now = truth_coverage(truth, scans_m, config.evaluation.coverage.truth_radius_m) if truth is not None else None
    stop = f"{config.max_rounds} rounds flown"
    planned_loops: list[npt.NDArray[np.float64]] = []
    planned_flags: list[bool] = []
    sensors_m = np.zeros((0, 3))
    losses: LossAttribution | None = None
    for index in range(1, config.max_rounds + 1):
        timings: dict[str, float] = {}
        loops: list[DetectedLoop] = []
        plan: PlanSummary | None = None
        detection: dict[str, Any] | None = None
        try:
            began = time.perf_counter()
            driver.publish_cloud(current_cloud_path)
            loops = driver.wait_holes(config.detect_timeout_s)
            timings["detect_s"] = time.perf_counter() - began
            detection = score_detection(loops) if score_detection is not None else None
            found = f" ({detection['found_holes']} of {detection['eligible_holes']} truth holes found)" if detection else ""
            note(f"round {index}: {len(loops)} holes detected{found}")
            if not loops:
                stop = "no hole left to fill"
                rounds.append(RoundResult(index, 0, None, None, truth_now, stop, timings, detection))
                break
            began = time.perf_counter()
            plan = driver.wait_plan(config.plan_timeout_s)
            planned_holes = plan.planned_holes
            timings["plan_s"] = time.perf_counter() - began
            note(f"round {index}: {plan.clusters} clusters, {plan.viewpoints} viewpoints, {len(plan.waypoints_m)} waypoints")
            if plan.clusters == 0 or len(plan.waypoints_m) == 0:
                stop = "no feasible viewpoint for the open holes"
                rounds.append(RoundResult(index, len(loops), plan, None, truth_now, stop, timings, detection))
                break
            round_dir = out_dir / f"round_{index}"
            round_dir.mkdir(parents=True, exist_ok=True)
            shutil.rmtree(round_dir / "flight.mcap", ignore_errors=True)  # an earlier run's, in a reused folder
            began = time.perf_counter()
            record = driver.fly(round_dir / "flight.mcap", config.flight_timeout_s)
            timings["flight_s"] = time.perf_counter() - began
            began = time.perf_counter()
            recording = read_recording(record)
        except EvaluationError as exc:
            stop = f"round {index} failed: {exc}"
            note(stop)
            rounds.append(RoundResult(index, len(loops), plan, None, truth_now, stop, timings, detection))
            break
        evaluation = evaluate_recording(recording, current_m, loops, evaluation_config)
        scans_m = np.concatenate([scans_m, evaluation.scans_thin_m])
        sensors_m = np.concatenate([sensors_m, evaluation.mapped.sensor_positions_m])
        planned_loops += [loop for _, loop in loops]
        planned_flags += [hole_id in planned_holes for hole_id, _ in loops]
        if truth is not None:
            truth_now = truth_coverage(truth, scans_m, config.evaluation.coverage.truth_radius_m)
            losses = attribute_losses(
                truth, truth_now.sample_filled, planned_loops, planned_flags, sensors_m, config.reach,
                depth_window_m=config.evaluation.coverage.depth_window_m, raycaster=raycaster,
            )
        current_m = evaluation.merged.points_m
        current_cloud_path = round_dir / "merged.ply"
        write_ply(current_cloud_path, current_m)
        timings["evaluate_s"] = time.perf_counter() - began
        fill = f", truth fill {100 * truth_now.fill_fraction:.1f}%" if truth_now is not None else ""
        note(
            f"round {index}: flew {recording.poses.length_m if recording.poses else 0.0:.1f} m, "
            f"{len(recording.scans)} scans, {evaluation.holes_closed}/{len(loops)} holes closed{fill}"
        )
        if losses is not None:
            lost = ", ".join(f"{k} {v:.2f}" for k, v in losses.lost_m2.items() if v >= 0.005)
            note(f"round {index}: unfilled reachable area by cause (m^2): {lost or 'none'}")
        for issue in evaluation.issues:
            note(f"round {index}: {issue}")
        rounds.append(RoundResult(index, len(loops), plan, evaluation, truth_now, None, timings, detection, losses))
        if evaluation.mapped.scans_used == 0:
            stop = "the flight recorded no usable scan"
            break
    return LoopResult(tuple(rounds), original_m, scans_m, truth_now, current_cloud_path, stop, losses)
