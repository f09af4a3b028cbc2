"""The closed loop over a fake graph: re-detect on the merged cloud until the hole is filled."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from holefill.cloud_io import read_points, write_ply
from uav_sim_bridge.evaluation.closed_loop import LoopConfig, PlanSummary, run_closed_loop
from uav_sim_bridge.evaluation.coverage import TruthSamples
from uav_sim_bridge.evaluation.merge import voxel_thin

from .conftest import hole_loop, hover_recording, in_hole


class FakeGraph:
    """Detects the hole while the published cloud holds less than 60% of its 2 cm voxels; each flight fills more.

    A full flight gives about 70%: the scans are thinned on a grid of their own, then merged at
    the cloud's spacing on the cloud's grid, and two thinned points can share a merge voxel.
    """

    def __init__(self, truth_m: np.ndarray, fills: list[float], *, plannable: bool = True) -> None:
        self.truth_m = truth_m
        self.fills = fills
        self.plannable = plannable
        self.cloud: np.ndarray | None = None
        self.flights = 0
        self.published: list[Path] = []

    def publish_cloud(self, path: Path) -> None:
        self.published.append(path)
        self.cloud = read_points(path)

    def wait_holes(self, timeout_s: float) -> list[tuple[int, np.ndarray]]:
        inside = int(in_hole(self.cloud).sum())
        return [(0, hole_loop())] if inside < 0.6 * len(voxel_thin(self.truth_m, 0.02)) else []

    def wait_plan(self, timeout_s: float) -> PlanSummary:
        n = 1 if self.plannable else 0
        return PlanSummary(n, 4 * n, np.zeros((n, 3)), frozenset({0}) if self.plannable else frozenset())

    def fly(self, record_path: Path, timeout_s: float) -> Path:
        fill = self.fills[self.flights]
        self.flights += 1
        return hover_recording(record_path, self.truth_m, fill=fill, scans=6)


def _truth(wall) -> TruthSamples:
    return TruthSamples(wall.truth_m, np.zeros(len(wall.truth_m), np.int64), np.full(len(wall.truth_m), 1e-4), np.ones(len(wall.truth_m), bool))


def test_loop_refills_until_the_hole_is_gone(tmp_path: Path, wall) -> None:
    write_ply(tmp_path / "cloud.ply", wall.cloud_m)
    graph = FakeGraph(wall.truth_m, [0.5, 1.0, 1.0])
    result = run_closed_loop(
        graph, tmp_path / "cloud.ply", wall.cloud_m, tmp_path, LoopConfig(max_rounds=4), truth=_truth(wall),
        score_detection=lambda loops: {"found_holes": len(loops), "eligible_holes": 1},
    )
    report = result.to_dict()
    assert [r["detection"]["found_holes"] for r in report["rounds"]] == [1, 1]
    assert [r["holes_detected"] for r in report["rounds"]] == [1, 1]
    assert report["stop_reason"] == "no hole left to fill"
    assert report["rounds"][0]["truth_fill_fraction"] == pytest.approx(0.5, abs=0.06)
    assert report["truth"]["fill_fraction"] > 0.97
    assert graph.published[1] == tmp_path / "round_1" / "merged.ply"
    assert report["rounds"][1]["holes_filled"] == 1 and report["rounds"][0]["holes_filled"] == 0
    assert report["rounds"][0]["scans"] == 6
    losses = report["rounds"][0]["loss_attribution"]
    assert losses["lost_area_m2"] == pytest.approx(0.5 * 1e-4 * len(wall.truth_m), rel=0.15)
    assert max(losses["lost_m2"], key=losses["lost_m2"].get) == "sparse"
    assert report["truth"]["loss_attribution"]["lost_area_m2"] < 0.03 * losses["lost_area_m2"]


def test_loop_stops_when_nothing_is_plannable(tmp_path: Path, wall) -> None:
    write_ply(tmp_path / "cloud.ply", wall.cloud_m)
    graph = FakeGraph(wall.truth_m, [1.0], plannable=False)
    result = run_closed_loop(graph, tmp_path / "cloud.ply", wall.cloud_m, tmp_path, LoopConfig(max_rounds=3), truth=_truth(wall))
    assert result.stop_reason == "no feasible viewpoint for the open holes"
    assert graph.flights == 0
    assert result.to_dict()["truth"]["fill_fraction"] == 0.0


def test_loop_stops_after_max_rounds(tmp_path: Path, wall) -> None:
    write_ply(tmp_path / "cloud.ply", wall.cloud_m)
    graph = FakeGraph(wall.truth_m, [0.2, 0.3])
    result = run_closed_loop(graph, tmp_path / "cloud.ply", wall.cloud_m, tmp_path, LoopConfig(max_rounds=2))
    assert len(result.rounds) == 2 and result.stop_reason == "2 rounds flown"
    assert "truth" not in result.to_dict()


def test_a_second_run_in_the_same_folder_replaces_the_recordings(tmp_path: Path, wall) -> None:
    write_ply(tmp_path / "cloud.ply", wall.cloud_m)
    for _ in range(2):
        graph = FakeGraph(wall.truth_m, [1.0])
        result = run_closed_loop(graph, tmp_path / "cloud.ply", wall.cloud_m, tmp_path, LoopConfig(max_rounds=1))
        assert not result.failed and result.rounds[0].evaluation is not None
