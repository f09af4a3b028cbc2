"""The detector's holes.json round-trips through the shared reader unchanged."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from hole_detector.holes_json import write_holes_json
from hole_detector.pipeline import detect_holes
from holefill.holes_json import read_holes_json


def test_round_trip_keeps_every_hole_exactly(tmp_path: Path, make_annulus) -> None:
    result = detect_holes(make_annulus())
    path = tmp_path / "holes.json"
    write_holes_json(path, result)
    back = read_holes_json(path)
    assert len(back.holes) == len(result.holes) == 1
    a, b = result.holes[0], back.holes[0]
    assert a.id == b.id and a.length_m == b.length_m
    assert np.array_equal(a.indices, b.indices) and np.array_equal(a.boundary_m, b.boundary_m)
    assert np.array_equal(a.centroid_m, b.centroid_m)
    assert back.params["epsilon_m"] == result.params["epsilon_m"]
    assert back.timings_s == result.timings_s


def test_document_has_the_contract_keys(tmp_path: Path, make_annulus) -> None:
    path = tmp_path / "holes.json"
    write_holes_json(path, detect_holes(make_annulus()))
    doc = json.loads(path.read_text())
    assert set(doc) == {"holes", "params", "timings_s"}
    assert set(doc["holes"][0]) == {"id", "boundary", "indices", "length_m", "centroid"}
