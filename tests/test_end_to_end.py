"""End to end: a small scene through the real node graph (separate processes over DDS).

survey -> detect -> plan -> solve -> fly (SITL + MAVLink bridge) -> record -> evaluate. Checks
that the measured coverage of the truth holes goes up by a real amount, and that the report's
numbers are what the recording itself gives when evaluated again from scratch.
"""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest
from holefill.cloud_io import read_points
from holefill.progress import Progress
from uav_sim_bridge.evaluation.closed_loop import LoopConfig
from uav_sim_bridge.evaluation.coverage import truth_coverage
from uav_sim_bridge.evaluation.demo import DemoSettings, run_demo
from uav_sim_bridge.evaluation.evaluator import EvaluationConfig, evaluate_recording
from uav_sim_bridge.evaluation.recording import read_recording
from uav_sim_bridge.evaluation.truth_io import load_truth

#: A small chapel (about 130k points) whose detected holes have feasible viewpoints.
SCENE_ARGS = ("--seed", "2", "--kind", "chapel")


@pytest.fixture(scope="module")
def small_scene(tmp_path_factory: pytest.TempPathFactory) -> Path:
    out = tmp_path_factory.mktemp("scene") / "chapel"
    done = subprocess.run(
        [sys.executable, "-m", "holefill.cli", "scene", *SCENE_ARGS, "--out", str(out)],
        capture_output=True, text=True, timeout=240, check=False,
    )
    assert done.returncode == 0, done.stderr[-2000:]
    return out


@pytest.mark.timeout(600)
def test_flight_fills_truth_holes_and_report_comes_from_the_recording(
    small_scene: Path, tmp_path: Path, ros_domain: int
) -> None:
    config = EvaluationConfig()
    settings = DemoSettings(
        out_dir=tmp_path / "demo", scene_dir=small_scene, iterations=1, speed_factor=8.0, domain_id=ros_domain,
        loop=LoopConfig(max_rounds=1, flight_timeout_s=300.0, evaluation=config),
    )
    report = run_demo(settings, Progress(False))
    (round_1,) = report["rounds"]
    assert round_1["holes_detected"] > 0 and round_1["scans"] > 0

    truth = load_truth(small_scene)
    original = read_points(small_scene / "cloud.ply")
    before = truth_coverage(truth, original, config.coverage.truth_radius_m)
    after = report["truth"]["fill_fraction"]
    assert after - before.fill_fraction >= 0.02, f"truth fill only went from {before.fill_fraction:.3f} to {after:.3f}"
    was = {h.hole_id: h.fill_fraction for h in before.holes}
    now_filled = [h for h in report["truth"]["holes"] if h["reachable_area_m2"] > 0.05 and h["fill_fraction"] >= 0.5]
    assert any(was[h["id"]] < 0.1 for h in now_filled), "no truth hole went from open to at least half filled"
    losses = report["truth"]["loss_attribution"]
    assert losses["occlusion_checked"]
    assert sum(losses["lost_m2"].values()) == pytest.approx(
        report["truth"]["reachable_area_m2"] - report["truth"]["filled_area_m2"], abs=1e-6
    )

    recording = read_recording(round_1["recording"])
    assert {s.frame_id for s in recording.scans} == {"lidar"}
    again = evaluate_recording(recording, original, [], config, truth=truth)
    assert len(recording.scans) == round_1["scans"]
    assert again.truth is not None
    assert again.truth.fill_fraction == pytest.approx(after, abs=1e-9)
    assert recording.poses is not None and recording.poses.length_m == pytest.approx(round_1["flight_m"])

    mcap = next(Path(round_1["recording"]).glob("*.mcap"))
    cut = tmp_path / "cut.mcap"
    data = mcap.read_bytes()
    cut.write_bytes(data[: len(data) // 3])
    partial = evaluate_recording(read_recording(cut), original, [], config, truth=truth)
    assert partial.recording.truncated
    assert partial.truth is not None and partial.truth.fill_fraction < after
    assert (tmp_path / "demo" / "overview.png").stat().st_size > 10_000
    assert (tmp_path / "demo" / "view.html").stat().st_size > 1_000_000
