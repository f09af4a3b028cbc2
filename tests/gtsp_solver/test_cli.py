"""``holefill gtsp`` and ``holefill solve`` through the holefill CLI."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from holefill.cli import main

from .test_viewpoints import line_areas

SQUARE = ("NAME : sq\nTYPE : GTSP\nDIMENSION : 6\nGTSP_SETS : 3\nEDGE_WEIGHT_TYPE : EUC_2D\n"
          "NODE_COORD_SECTION\n1 0 0\n2 10 0\n3 10 10\n4 50 50\n5 0 10\n6 60 60\n"
          "GTSP_SET_SECTION\n1 1 -1\n2 2 4 -1\n3 3 5 6 -1\nEOF\n")


@pytest.mark.parametrize(("search", "family"), [("auto", "population"),
                                              ("seed_tour", "seed_tour")])
def test_gtsp_json(tmp_path: Path, capsys: pytest.CaptureFixture[str], search: str,
                   family: str) -> None:
    (tmp_path / "sq.gtsp").write_text(SQUARE)
    assert main(["gtsp", str(tmp_path / "sq.gtsp"), "--time-limit", "0.2", "--json",
                 "--search", search]) == 0
    out = json.loads(capsys.readouterr().out)
    assert out["name"] == "sq" and out["cost"] == 34  # 10 + 10 + nint(14.14)
    assert sorted(out["tour"]) in ([1, 2, 3], [1, 2, 5])
    assert 0.0 < out["seconds"] < 2.0
    assert out["search"] == family


def test_gtsp_unknown_search_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "sq.gtsp").write_text(SQUARE)
    with pytest.raises(SystemExit) as exc:
        main(["gtsp", str(tmp_path / "sq.gtsp"), "--search", "tabu"])
    assert exc.value.code == 2
    assert "--search" in capsys.readouterr().err


def test_gtsp_bad_file_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "bad.gtsp").write_text("NAME : x\nEOF\n")
    assert main(["gtsp", str(tmp_path / "bad.gtsp")]) == 2
    assert "DIMENSION" in capsys.readouterr().err


def test_solve_writes_tour_json(tmp_path: Path) -> None:
    out = tmp_path / "tour.json"
    assert main(["solve", str(line_areas(tmp_path)), "-o", str(out), "--start", "0,0,1",
                 "--open", "--time-limit", "0.3"]) == 0
    doc = json.loads(out.read_text())
    assert [w["cluster_id"] for w in doc["waypoints"]] == [10, 11, 12, 13]
    assert doc["cost"] == pytest.approx(8.0) and doc["start"] == [0.0, 0.0, 1.0]


def test_solve_bad_start_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["solve", str(line_areas(tmp_path)), "-o", str(tmp_path / "t.json"),
                 "--start", "1,2"]) == 2
    assert "--start" in capsys.readouterr().err
