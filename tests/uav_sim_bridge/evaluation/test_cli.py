"""``holefill evaluate`` on a synthetic recording: numbers recomputed from the scans."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from holefill.cli import main
from uav_sim_bridge.scene.truth import Hole, Truth

from .conftest import hole_loop, hover_recording, write_recording


@pytest.fixture
def inputs(tmp_path: Path, wall) -> Path:
    np.save(tmp_path / "cloud.npy", wall.cloud_m)
    (tmp_path / "holes.json").write_text(json.dumps({"holes": [{"id": 7, "boundary": hole_loop().tolist()}]}))
    n = len(wall.truth_m)
    hole = Hole(id=0, area_m2=n * 1e-4, reachable_area_m2=n * 1e-4, reachable=True, sample_count=n, boundary_count=0,
                centroid_m=tuple(wall.truth_m.mean(axis=0)))
    Truth(
        samples_m=np.concatenate([wall.truth_m, wall.cloud_m[:10]]), sample_normals=np.zeros((n + 10, 3)),
        sample_area_m2=np.full(n + 10, 1e-4), sample_hole=np.concatenate([np.zeros(n, np.int64), np.full(10, -1)]),
        sample_reachable=np.ones(n + 10, bool), boundary_m=np.zeros((0, 3)), boundary_hole=np.zeros(0, np.int64),
        holes=(hole,), summary={},
    ).save(tmp_path)
    return tmp_path


def _evaluate(folder: Path, recording: Path, *extra: str) -> dict:
    code = main(
        ["evaluate", str(recording), "--cloud", str(folder / "cloud.npy"), "--holes", str(folder / "holes.json"),
         "--truth", str(folder / "truth.npz"), "-o", str(folder / "report.json"), "--no-redetect", "--quiet", *extra]
    )
    assert code == 0
    return json.loads((folder / "report.json").read_text())


def test_partial_flight_is_measured(inputs: Path, wall) -> None:
    report = _evaluate(inputs, hover_recording(inputs / "rec", wall.truth_m, fill=0.5))
    (hole,) = report["holes"]
    assert hole["id"] == 7 and not hole["closed"]
    assert hole["fraction_before"] < hole["fraction_covered"] < 0.9
    assert report["truth"]["fill_fraction"] == pytest.approx(0.5, abs=0.05)
    assert report["summary"]["holes_remaining"] == [7]
    losses = report["truth"]["loss_attribution"]
    assert not losses["occlusion_checked"]  # no mesh.ply beside this truth
    assert losses["lost_area_m2"] == pytest.approx(report["truth"]["reachable_area_m2"] - report["truth"]["filled_area_m2"])


def test_full_flight_closes_the_hole_and_writes_pictures(inputs: Path, wall) -> None:
    report = _evaluate(inputs, hover_recording(inputs / "rec", wall.truth_m), "--png", "--html")
    assert report["holes"][0]["closed"]
    assert report["truth"]["fill_fraction"] > 0.95
    assert (inputs / "report.png").stat().st_size > 10_000
    html = (inputs / "report.html").read_text()
    assert "<script src=\"http" not in html and "Plotly.newPlot" in html


def test_recording_with_no_poses_reports_what_is_missing(inputs: Path) -> None:
    rec = write_recording(inputs / "rec", [(10**9, np.ones((5, 3)))], [], pose_topic="/nothing")
    report = _evaluate(inputs, rec)
    assert report["recording"]["scans_used"] == 0
    assert any("no poses" in i for i in report["issues"])
    assert report["truth"]["fill_fraction"] == 0.0


def test_missing_recording_exits_2(inputs: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["evaluate", str(inputs / "nope.mcap"), "--cloud", str(inputs / "cloud.npy"), "-o", str(inputs / "r.json")])
    assert code == 2
    assert "does not exist" in capsys.readouterr().err


def test_unknown_parameter_exits_2(inputs: Path, wall) -> None:
    rec = hover_recording(inputs / "rec", wall.truth_m, scans=2)
    code = main(["evaluate", str(rec), "--cloud", str(inputs / "cloud.npy"), "-o", str(inputs / "r.json"), "--set", "coverage.nope=1"])
    assert code == 2
