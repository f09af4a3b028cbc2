import json

import numpy as np
import pytest
from holefill.errors import HolesFormatError
from scan_area_planner.areas_json import read_areas, read_holes, write_areas
from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.pipeline import HoleInput, plan_scan_areas

PARAMS = PlannerConfig(ransac_iterations=100)


def test_areas_json_round_trip_keeps_clusters_and_infeasible(tmp_path, default_room):
    line = np.stack([np.full(10, 10.0), np.linspace(5, 6, 10), np.full(10, 1.5)], axis=1)
    holes = [HoleInput(0, default_room.boundaries[0]), HoleInput(9, line)]
    plan = plan_scan_areas(holes, default_room.points_m, SensorModel(), PARAMS)
    path = tmp_path / "areas.json"
    write_areas(path, plan, SensorModel(), PARAMS)
    doc = json.loads(path.read_text())
    assert {"clusters", "infeasible", "sensor", "params"} <= set(doc)
    assert set(doc["clusters"][0]) >= {"id", "hole_id", "rectangle", "viewpoints"}
    assert set(doc["clusters"][0]["viewpoints"][0]) >= {"position", "yaw", "target"}
    back = read_areas(path)
    (cluster,) = back.clusters
    np.testing.assert_allclose(cluster.positions_m, plan.clusters[0].positions_m, atol=1e-6)
    np.testing.assert_allclose(cluster.yaw_rad, plan.clusters[0].yaw_rad, atol=1e-6)
    np.testing.assert_allclose(cluster.rectangle_m, plan.clusters[0].rectangle.corners_m, atol=1e-6)
    assert back.infeasible[0][0] == 9 and "degenerate" in back.infeasible[0][1]
    assert back.params["d_min_m"] == PARAMS.d_min_m and back.sensor["vertical_fov_deg"] == 90.0


def test_holes_json_as_the_detector_writes_it_is_read(tmp_path):
    doc = {"holes": [{"id": 4, "boundary": [[0, 0, 0], [1, 0, 0], [1, 1, 0]], "indices": [1, 2, 3],
                      "length_m": 3.41, "centroid": [0.6, 0.3, 0]}], "params": {}, "timings_s": {}}
    (tmp_path / "holes.json").write_text(json.dumps(doc))
    (hole,) = read_holes(tmp_path / "holes.json")
    assert hole.hole_id == 4 and hole.boundary_m.shape == (3, 3)


@pytest.mark.parametrize(
    ("content", "message"),
    [("{", "not valid JSON"), ('{"holes": 3}', "'holes' list"),
     ('{"holes": [{"id": 1, "boundary": [[0, 0]]}]}', "x 3 coordinates"),
     ('{"holes": [{"id": 1, "boundary": [[0, 0, 0], [1, 0, 0], [1, 1, 0]]},'
      ' {"id": 1, "boundary": [[0, 0, 0], [1, 0, 0], [1, 1, 0]]}]}', "duplicate hole id")],
)
def test_malformed_holes_json_names_the_file_and_the_problem(tmp_path, content, message):
    path = tmp_path / "holes.json"
    path.write_text(content)
    with pytest.raises(HolesFormatError, match=message):
        read_holes(path)
