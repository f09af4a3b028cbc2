"""The one holes.json reader: full detector files, minimal hand-made files, clear errors."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from holefill.errors import HolefillError, HolesFormatError
from holefill.holes_json import HoleRecord, read_holes_json, write_holes_json

SQUARE = [[0.0, 0.0, 1.0], [2.0, 0.0, 1.0], [2.0, 2.0, 1.0], [0.0, 2.0, 1.0]]


def _write(path: Path, document: object) -> Path:
    path.write_text(json.dumps(document) if not isinstance(document, str) else document)
    return path


def test_minimal_file_gets_length_and_centroid_derived(tmp_path: Path) -> None:
    doc = read_holes_json(_write(tmp_path / "holes.json", {"holes": [{"id": 7, "boundary": SQUARE}]}))
    (hole,) = doc.holes
    assert hole.id == 7 and hole.boundary_m.shape == (4, 3) and hole.indices.size == 0
    assert hole.length_m == pytest.approx(8.0)
    np.testing.assert_allclose(hole.centroid_m, [1.0, 1.0, 1.0])
    assert doc.params == {} and doc.timings_s == {}


def test_write_then_read_is_exact(tmp_path: Path) -> None:
    rng = np.random.default_rng(3)
    boundary = rng.normal(size=(9, 3)) + 1e6  # large survey offsets survive as float64
    hole = HoleRecord(id=2, boundary_m=boundary, indices=np.arange(9, dtype=np.int64) * 5,
                      length_m=12.5, centroid_m=boundary.mean(axis=0))
    path = tmp_path / "holes.json"
    write_holes_json(path, [hole], {"k": 20, "nan": float("nan")}, {"loops": 0.25})
    back = read_holes_json(path)
    (got,) = back.holes
    assert np.array_equal(got.boundary_m, boundary) and np.array_equal(got.indices, hole.indices)
    assert got.length_m == 12.5 and np.array_equal(got.centroid_m, hole.centroid_m)
    assert back.params == {"k": 20, "nan": None} and back.timings_s == {"loops": 0.25}


@pytest.mark.parametrize(
    ("content", "message"),
    [
        ("{", "not valid JSON"),
        ('{"holes": 3}', "'holes' list"),
        ({"holes": [{"boundary": SQUARE}]}, r"holes\[0\]: each hole needs 'id'"),
        ({"holes": [{"id": True, "boundary": SQUARE}]}, "id must be an integer"),
        ({"holes": [{"id": 1, "boundary": [[0, 0]]}]}, "N x 3"),
        ({"holes": [{"id": 1, "boundary": SQUARE[:2]}]}, "N >= 3"),
        ({"holes": [{"id": 1, "boundary": [[0, 0, "x"]] * 3}]}, "numbers"),
        ({"holes": [{"id": 1, "boundary": [[0, 0, float("nan")]] * 3}]}, "finite"),
        ({"holes": [{"id": 1, "boundary": SQUARE, "indices": [1, 2]}]}, "2 indices for 4"),
        ({"holes": [{"id": 1, "boundary": SQUARE}, {"id": 1, "boundary": SQUARE}]}, "duplicate hole id 1"),
        ({"holes": [], "params": []}, "must be objects"),
    ],
)
def test_malformed_files_name_the_file_and_the_problem(tmp_path: Path, content: object, message: str) -> None:
    path = _write(tmp_path / "bad.json", content)
    with pytest.raises(HolesFormatError, match=message) as info:
        read_holes_json(path)
    assert "bad.json" in str(info.value) and isinstance(info.value, HolefillError)


def test_missing_and_binary_files_are_clear_errors(tmp_path: Path) -> None:
    with pytest.raises(HolesFormatError, match="does not exist"):
        read_holes_json(tmp_path / "missing.json")
    garbage = tmp_path / "garbage.json"
    garbage.write_bytes(b"\xff\xfe\x00binary")
    with pytest.raises(HolesFormatError, match="not valid JSON"):
        read_holes_json(garbage)
