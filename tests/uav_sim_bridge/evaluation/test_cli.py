"""``holefill evaluate`` on a synthetic recording: numbers recomputed from the scans."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from holefill.cli import main

from .conftest import hole_loop, hover_recording, write_recording


@pytest.fixture
def inputs(tmp_path: Path, wall) -> Path:
    np.save(tmp_path / "cloud.npy", wall.cloud_m)
    (tmp_path / "holes.json").write_text(json.dumps({"holes": [{"id": 7, "boundary": hole_loop().tolist()}]}))
    ids = np.full(len(wall.truth_m), 0, np.int64)
    np.savez(
        tmp_path / "truth.npz", samples=wall.truth_m, sample_hole=ids, hole_ids=np.array([0]),
        hole_area_m2=np.array([1.0]), hole_reachable=np.array([True]),
    )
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
