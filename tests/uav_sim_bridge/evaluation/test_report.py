"""Report writers: JSON conversion, PNG and offline HTML."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from uav_sim_bridge.evaluation.report import SceneLayers, write_html, write_json, write_png


def _layers() -> SceneLayers:
    rng = np.random.default_rng(0)
    return SceneLayers(
        cloud_m=rng.random((500, 3)), added_m=rng.random((50, 3)), hole_points_m=rng.random((20, 3)),
        hole_fill=rng.random(20), viewpoints_m=rng.random((3, 3)), flown_paths_m=(rng.random((10, 3)),),
    )


def test_json_converts_numpy_and_non_finite(tmp_path: Path) -> None:
    out = write_json(tmp_path / "r.json", {"a": np.float32(1.5), "b": np.arange(2), "c": float("nan")})
    assert json.loads(out.read_text()) == {"a": 1.5, "b": [0, 1], "c": None}


def test_png_is_written(tmp_path: Path) -> None:
    out = write_png(tmp_path / "r.png", _layers())
    assert out.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_html_inlines_plotly(tmp_path: Path) -> None:
    html = write_html(tmp_path / "r.html", _layers(), summary=["x"]).read_text()
    assert len(html) > 1_000_000
    assert '<script src="http' not in html
