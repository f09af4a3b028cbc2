"""``holefill detect`` end to end through the holefill command."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from holefill.cli import main
from holefill.cloud_io import write_ply


def test_detect_writes_holes_json_and_png(tmp_path: Path, make_annulus, capsys: pytest.CaptureFixture[str]) -> None:
    cloud = tmp_path / "annulus.ply"
    write_ply(cloud, make_annulus())
    out = tmp_path / "holes.json"
    params = tmp_path / "p.yaml"
    params.write_text("hole_detector_node:\n  ros__parameters:\n    k_neighbours: 16\n")
    code = main(["detect", str(cloud), "-o", str(out), "--params", str(params), "--set", "weight_shape=0.2", "--png"])
    assert code == 0
    doc = json.loads(out.read_text())
    assert len(doc["holes"]) == 1
    assert doc["params"]["k_neighbours"] == 16
    assert (tmp_path / "holes.png").stat().st_size > 10_000
    assert "1 holes" in capsys.readouterr().out


def test_missing_cloud_exits_2_naming_the_file(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["detect", str(tmp_path / "missing.ply"), "-o", str(tmp_path / "h.json")]) == 2
    assert "missing.ply" in capsys.readouterr().err


def test_bad_parameter_exits_2(tmp_path: Path, make_annulus, capsys: pytest.CaptureFixture[str]) -> None:
    cloud = tmp_path / "annulus.ply"
    write_ply(cloud, make_annulus())
    assert main(["detect", str(cloud), "-o", str(tmp_path / "h.json"), "--set", "weight_angle=0.9"]) == 2
    assert "sum to 1" in capsys.readouterr().err
