"""tour.json round trip."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from gtsp_solver.errors import GtspError
from gtsp_solver.tour_json import read_tour_json, write_tour_json
from gtsp_solver.viewpoints import ViewpointTour, Waypoint


def test_round_trip(tmp_path: Path) -> None:
    tour = ViewpointTour(waypoints=(Waypoint(3, (1.0, 2.0, 3.0), 0.5, (4.0, 5.0, 6.0)),
                                    Waypoint(1, (0.0, 0.0, 1.0), -1.0, (0.0, 1.0, 1.0))),
                         cost=12.5, start_m=(0.0, 0.0, 0.5), closed=False, skipped_clusters=(7,))
    write_tour_json(tmp_path / "tour.json", tour)
    doc = json.loads((tmp_path / "tour.json").read_text())
    assert set(doc) >= {"waypoints", "cost", "start"}
    assert set(doc["waypoints"][0]) == {"cluster_id", "position", "yaw", "target"}
    assert read_tour_json(tmp_path / "tour.json") == tour


def test_malformed_file_is_an_error(tmp_path: Path) -> None:
    (tmp_path / "t.json").write_text('{"waypoints": [{"cluster_id": 1}]}')
    with pytest.raises(GtspError, match=r"tour\.json"):
        read_tour_json(tmp_path / "t.json")
