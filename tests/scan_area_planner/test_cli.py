import json

import numpy as np
from holefill.cli import main
from holefill.cloud_io import write_ply


def _inputs(tmp_path, room, holes):
    write_ply(tmp_path / "cloud.ply", room.points_m)
    doc = {"holes": [{"id": k, "boundary": v.tolist(), "indices": [], "length_m": 0.0, "centroid": v.mean(0).tolist()}
                     for k, v in holes.items()]}
    (tmp_path / "holes.json").write_text(json.dumps(doc))
    return str(tmp_path / "holes.json"), str(tmp_path / "cloud.ply")


def test_plan_writes_areas_json_and_png(tmp_path, default_room, capsys):
    holes, cloud = _inputs(tmp_path, default_room, default_room.boundaries)
    out = tmp_path / "out" / "areas.json"
    code = main(["plan", holes, "--cloud", cloud, "-o", str(out), "--png", "--quiet",
                 "--set", "ransac_iterations=100", "--set", "sensor.vertical_fov_deg=80"])
    assert code == 0
    doc = json.loads(out.read_text())
    assert len(doc["clusters"]) == 1 and doc["clusters"][0]["viewpoints"]
    assert doc["sensor"]["vertical_fov_deg"] == 80.0 and doc["params"]["ransac_iterations"] == 100
    assert (tmp_path / "out" / "areas.png").stat().st_size > 10_000
    assert "1 clusters" in capsys.readouterr().out


def test_plan_names_the_infeasible_hole(tmp_path, room_factory, capsys):
    room = room_factory(size_m=(1.4, 4.0, 3.0), gaps=(((1.4, 1.5, 1.0), (1.4, 2.5, 2.0)),))
    holes, cloud = _inputs(tmp_path, room, {12: room.boundaries[0]})
    out = tmp_path / "areas.json"
    assert main(["plan", holes, "--cloud", cloud, "-o", str(out), "--quiet"]) == 0
    doc = json.loads(out.read_text())
    assert doc["clusters"] == [] and {f["hole_id"] for f in doc["infeasible"]} == {12}
    assert "infeasible hole 12" in capsys.readouterr().out


def test_plan_with_no_holes_writes_an_empty_plan(tmp_path, default_room, capsys):
    holes, cloud = _inputs(tmp_path, default_room, {})
    out = tmp_path / "areas.json"
    assert main(["plan", holes, "--cloud", cloud, "-o", str(out), "--quiet"]) == 0
    assert json.loads(out.read_text())["clusters"] == []
    assert "nothing to plan" in capsys.readouterr().err


def test_unknown_parameter_exits_2(tmp_path, default_room, capsys):
    holes, cloud = _inputs(tmp_path, default_room, default_room.boundaries)
    assert main(["plan", holes, "--cloud", cloud, "-o", str(tmp_path / "a.json"), "--set", "dmin=1"]) == 2
    assert "unknown parameter" in capsys.readouterr().err


def test_camera_preset_and_yaml_parameters(tmp_path, default_room):
    holes, cloud = _inputs(tmp_path, default_room, default_room.boundaries)
    (tmp_path / "p.yaml").write_text("d_max_m: 3.5\nsensor:\n  horizontal_fov_deg: 60.0\n")
    out = tmp_path / "areas.json"
    assert main(["plan", holes, "--cloud", cloud, "-o", str(out), "--quiet", "--sensor", "camera",
                 "--params", str(tmp_path / "p.yaml")]) == 0
    doc = json.loads(out.read_text())
    assert doc["sensor"]["name"] == "camera" and doc["sensor"]["horizontal_fov_deg"] == 60.0
    assert doc["params"]["d_max_m"] == 3.5
    # a 60 x 50 deg camera at d_min = 1 m covers 1.15 x 0.93 m: the 1.5 x 1 m hole needs 2 x 2
    assert len(doc["clusters"]) == 4
    pitches = [v["pitch"] for c in doc["clusters"] for v in c["viewpoints"]]
    assert np.ptp(pitches) > 0.1
