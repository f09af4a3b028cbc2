"""Evaluate one recording against the cloud it was planned on: every number from the scans."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from uav_sim_bridge.evaluation.coverage import (
    CoverageConfig,
    HoleCoverage,
    TruthCoverage,
    TruthSamples,
    hole_coverage,
    truth_coverage,
)
from uav_sim_bridge.evaluation.loss_attribution import LossAttribution, SensorReach, attribute_losses
from uav_sim_bridge.evaluation.merge import (
    MappedScans,
    MergeConfig,
    MergedCloud,
    cloud_spacing_m,
    merge_with_cloud,
    scans_to_map,
    voxel_thin,
)
from uav_sim_bridge.evaluation.recording import Recording
from uav_sim_bridge.evaluation.report import SceneLayers

if TYPE_CHECKING:
    from uav_sim_bridge.raycast import MeshRaycaster

__all__ = ["DetectedLoop", "Evaluation", "EvaluationConfig", "evaluate_recording"]

#: A hole as the detector reports it: id and ordered boundary loop (K x 3, map metres).
DetectedLoop = tuple[int, npt.NDArray[np.float64]]
Detector = Callable[[npt.NDArray[np.float64]], Sequence[DetectedLoop]]


@dataclass(frozen=True)
class EvaluationConfig:
    """Placing/merging the scans and measuring coverage; see the two parts for units."""

    merge: MergeConfig = field(default_factory=MergeConfig)
    coverage: CoverageConfig = field(default_factory=CoverageConfig)

    def __post_init__(self) -> None:
        if self.merge.voxel_m > min(self.coverage.truth_radius_m, self.coverage.coverage_radius_m):
            raise ValueError(
                f"merge.voxel_m {self.merge.voxel_m} must not exceed the coverage radii "
                f"({self.coverage.coverage_radius_m}, {self.coverage.truth_radius_m}): thinning would hide coverage"
            )


@dataclass(frozen=True)
class Evaluation:
    """The outcome of one recording: placed scans (all, and voxel-thinned), merged cloud, coverage, what remains."""

    recording: Recording
    mapped: MappedScans
    merged: MergedCloud
    scans_thin_m: npt.NDArray[np.float64]
    holes: tuple[HoleCoverage, ...]
    truth: TruthCoverage | None
    remaining_loops: tuple[DetectedLoop, ...] | None
    issues: tuple[str, ...]
    losses: LossAttribution | None = None

    @property
    def holes_closed(self) -> int:
        """How many detected holes are now covered to ``closed_fraction``."""
        return sum(h.closed for h in self.holes)

    def to_dict(self, config: EvaluationConfig) -> dict[str, Any]:
        """The JSON report body (without pictures)."""
        rec = self.recording
        report: dict[str, Any] = {
            "recording": {
                "path": rec.path,
                "scans": len(rec.scans),
                "scans_used": self.mapped.scans_used,
                "scans_without_pose": self.mapped.scans_without_pose,
                "scan_points": rec.scan_point_count,
                "points_added": self.merged.added_count,
                "pose_topic": rec.poses.topic if rec.poses is not None else None,
                "flight_m": rec.poses.length_m if rec.poses is not None else 0.0,
                "truncated": rec.truncated,
                "topic_counts": dict(rec.topic_counts),
            },
            "issues": list(self.issues),
            "holes": [
                {
                    "id": h.hole_id,
                    "area_m2": h.area_m2,
                    "samples": h.samples,
                    "fraction_before": h.fraction_before,
                    "fraction_covered": h.fraction_covered,
                    "points_added": h.points_added,
                    "closed": h.closed,
                    "planarity_rms_m": h.planarity_rms_m,
                    "centroid": list(h.centroid_m),
                }
                for h in self.holes
            ],
            "summary": {
                "holes": len(self.holes),
                "holes_closed": self.holes_closed,
                "holes_remaining": [h.hole_id for h in self.holes if not h.closed],
                "area_m2": float(sum(h.area_m2 for h in self.holes)),
                "covered_area_m2": float(sum(h.area_m2 * h.fraction_covered for h in self.holes)),
            },
            "config": {
                "sample_spacing_m": config.coverage.sample_spacing_m,
                "coverage_radius_m": config.coverage.coverage_radius_m,
                "depth_window_m": config.coverage.depth_window_m,
                "closed_fraction": config.coverage.closed_fraction,
                "truth_radius_m": config.coverage.truth_radius_m,
                "voxel_m": config.merge.voxel_m,
                "mount_xyz_m": list(config.merge.mount_xyz_m),
                "mount_rpy_deg": list(config.merge.mount_rpy_deg),
            },
        }
        if self.truth is not None:
            report["truth"] = {
                "reachable_area_m2": self.truth.reachable_area_m2,
                "filled_area_m2": self.truth.filled_area_m2,
                "fill_fraction": self.truth.fill_fraction,
                "unreachable_area_m2": self.truth.unreachable_area_m2,
                "holes": [
                    {
                        "id": t.hole_id,
                        "area_m2": t.area_m2,
                        "reachable_area_m2": t.reachable_area_m2,
                        "filled_area_m2": t.filled_area_m2,
                        "fill_fraction": t.fill_fraction,
                    }
                    for t in self.truth.holes
                ],
            }
            if self.losses is not None:
                report["truth"]["loss_attribution"] = self.losses.to_dict()
        if self.remaining_loops is not None:
            report["redetect"] = {
                "holes_remaining": len(self.remaining_loops),
                "holes": [
                    {
                        "id": int(i),
                        "length_m": float(np.linalg.norm(np.diff(np.vstack([loop, loop[:1]]), axis=0), axis=1).sum()),
                        "centroid": loop.mean(axis=0).tolist(),
                    }
                    for i, loop in self.remaining_loops
                ],
            }
        return report

    def layers(self, truth: TruthSamples | None = None, title: str = "holefill evaluate") -> SceneLayers:
        """Picture layers: truth samples by fill when known, else the detected holes' samples."""
        if truth is not None and self.truth is not None:
            hole_pts, fill = truth.points_m, self.truth.sample_filled.astype(np.float64)
        elif self.holes:
            hole_pts = np.concatenate([h.sample_points_m for h in self.holes])
            fill = np.concatenate([h.sample_covered.astype(np.float64) for h in self.holes])
        else:
            hole_pts, fill = np.zeros((0, 3)), np.zeros(0)
        flown = self.recording.poses.positions_m if self.recording.poses is not None else np.zeros((0, 3))
        return SceneLayers(
            cloud_m=self.merged.points_m[~self.merged.added_mask],
            added_m=self.merged.points_m[self.merged.added_mask],
            hole_points_m=hole_pts,
            hole_fill=fill,
            viewpoints_m=self.recording.waypoints_m,
            flown_paths_m=(flown,),
            title=title,
        )


def evaluate_recording(
    recording: Recording,
    cloud_m: npt.NDArray[np.float64],
    holes: Sequence[DetectedLoop],
    config: EvaluationConfig,
    *,
    truth: TruthSamples | None = None,
    prior_scans_m: npt.NDArray[np.float64] | None = None,
    detector: Detector | None = None,
    planned: Sequence[bool] | None = None,
    reach: SensorReach | None = None,
    raycaster: MeshRaycaster | None = None,
) -> Evaluation:
    """Place the scans, merge, measure each hole (and the truth), optionally re-detect.

    ``prior_scans_m`` are scan points of earlier rounds (closed loop): they count as added.
    With a truth and a ``reach`` the unfilled area is attributed to causes; ``planned[i]``
    says whether hole i got viewpoints (default: all did), ``raycaster`` over the building
    mesh adds the occlusion and sensor-reach checks.
    """
    mapped = scans_to_map(recording, config.merge)
    added = mapped.points_map
    if prior_scans_m is not None and len(prior_scans_m):
        added = np.concatenate([prior_scans_m, added])
    thin = added[voxel_thin(added, config.merge.voxel_m)] if config.merge.thin_scans else added
    merge_voxel = config.merge.merge_voxel_m or max(config.merge.voxel_m, cloud_spacing_m(cloud_m))
    merged = merge_with_cloud(cloud_m, thin, merge_voxel)
    coverage = hole_coverage(
        [loop for _, loop in holes], cloud_m, thin, config.coverage, hole_ids=[i for i, _ in holes]
    )
    truth_cov = truth_coverage(truth, thin, config.coverage.truth_radius_m) if truth is not None else None
    remaining = tuple(detector(merged.points_m)) if detector is not None else None
    issues = (*recording.issues, *mapped.issues)
    if mapped.scans_used == 0 and recording.scans and recording.poses is not None:
        issues = (*issues, "no scan could be placed in the map: nothing was added")
    losses = None
    if truth is not None and truth_cov is not None and reach is not None:
        losses = attribute_losses(
            truth, truth_cov.sample_filled, [loop for _, loop in holes],
            [True] * len(holes) if planned is None else planned, mapped.sensor_positions_m, reach,
            depth_window_m=config.coverage.depth_window_m, raycaster=raycaster,
        )
    return Evaluation(recording, mapped, merged, thin, tuple(coverage), truth_cov, remaining, issues, losses)
