"""``holefill scene``: the folder it writes, byte-identical reruns, seeds, and bad inputs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from holefill.cli import main
from holefill.cloud_io import read_cloud
from uav_sim_bridge.scene.building import build_building, plan_building
from uav_sim_bridge.scene.mesh_io import write_mesh_ply
from uav_sim_bridge.scene.truth import Truth

FILES = ("mesh.ply", "cloud.ply", "truth.npz", "truth.json", "scene.json")


@pytest.fixture(scope="module")
def chapels(tmp_path_factory: pytest.TempPathFactory) -> dict[str, Path]:
    root = tmp_path_factory.mktemp("scenes")
    out = {}
    for name, seed, extra in (("a", 4, ["--png"]), ("b", 4, [])):
        folder = root / name
        assert main(["scene", "--kind", "chapel", "--seed", str(seed), "--out", str(folder), "--quiet", *extra]) == 0
        out[name] = folder
    return out


def test_folder_holds_every_file_and_a_picture(chapels: dict[str, Path]) -> None:
    for name in FILES:
        assert (chapels["a"] / name).stat().st_size > 0
    assert (chapels["a"] / "scene.png").read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_same_seed_writes_byte_identical_files(chapels: dict[str, Path]) -> None:
    for name in FILES:
        assert (chapels["a"] / name).read_bytes() == (chapels["b"] / name).read_bytes(), name


def test_other_seed_builds_another_chapel(chapels: dict[str, Path], tmp_path: Path) -> None:
    other = build_building(plan_building("chapel", 5))
    write_mesh_ply(tmp_path / "mesh.ply", other.vertices_m, other.triangles, other.material)
    assert (chapels["a"] / "mesh.ply").read_bytes() != (tmp_path / "mesh.ply").read_bytes()


def test_chapel_is_the_small_fast_scene(chapels: dict[str, Path]) -> None:
    cloud = read_cloud(chapels["a"] / "cloud.ply")
    assert 50_000 <= len(cloud) <= 150_000
    assert set(cloud.fields) >= {"station", "intensity"}
    truth = Truth.load(chapels["a"])
    assert 3 <= len(truth.holes) <= 40


def test_scene_json_names_stations_bounds_and_a_free_spawn(chapels: dict[str, Path]) -> None:
    meta = json.loads((chapels["a"] / "scene.json").read_text())
    assert meta["seed"] == 4 and meta["kind"] == "chapel" and meta["frame_id"] == "map"
    lo, hi = np.array(meta["bounds"])
    stations = np.array(meta["stations"])
    assert np.all(stations >= lo) and np.all(stations <= hi)
    spawn = np.array(meta["spawn"])
    assert spawn[2] == pytest.approx(lo[2]) and np.all(spawn[:2] > lo[:2]) and np.all(spawn[:2] < hi[:2])
    cloud = read_cloud(chapels["a"] / "cloud.ply")
    assert np.min(np.linalg.norm(cloud.points_m[:, :2] - spawn[:2], axis=1)) < 0.2  # spawn is on scanned floor


def test_missing_mesh_exits_2_with_a_message(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["scene", "--mesh", str(tmp_path / "none.dae"), "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2
    assert "does not exist" in capsys.readouterr().err


def test_station_inside_a_wall_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["scene", "--kind", "chapel", "--station", "0.0,0.0,1.5", "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2
    assert "station 0" in capsys.readouterr().err


def test_unknown_setting_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    code = main(["scene", "--kind", "chapel", "--set", "scanner.beam_deg=1", "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 2
    assert "beam_deg" in capsys.readouterr().err


def test_a_loaded_mesh_gets_automatic_stations_on_its_floor(tmp_path: Path) -> None:
    from .conftest import pillar_room_mesh

    v, f = pillar_room_mesh()
    write_mesh_ply(tmp_path / "room.ply", v, f)
    code = main(["scene", "--mesh", str(tmp_path / "room.ply"), "--out", str(tmp_path / "o"), "--quiet",
                 "--set", "scanner.angular_step_deg=1.0", "--set", "truth.sample_spacing_m=0.08"])
    assert code == 0
    meta = json.loads((tmp_path / "o" / "scene.json").read_text())
    stations = np.array(meta["stations"])
    assert meta["kind"] == "mesh" and len(stations) >= 2
    np.testing.assert_allclose(stations[:, 2], 1.5)
    assert np.all((stations[:, :2] > 0.4) & (stations[:, :2] < 9.6))
    assert meta["spawn"][2] == pytest.approx(0.0)
    assert meta["holes"] >= 1


def test_yaml_settings_beat_the_kind_defaults(tmp_path: Path) -> None:
    (tmp_path / "s.yaml").write_text("scanner:\n  angular_step_deg: 1.5\n  spacing_m: 0.1\n")
    code = main(["scene", "--kind", "chapel", "--config", str(tmp_path / "s.yaml"), "--set", "scanner.spacing_m=0.2",
                 "--set", "truth.sample_spacing_m=0.1", "--out", str(tmp_path / "o"), "--quiet"])
    assert code == 0
    scanner = json.loads((tmp_path / "o" / "scene.json").read_text())["config"]["scanner"]
    assert scanner["angular_step_deg"] == 1.5  # YAML over the chapel's 0.35
    assert scanner["spacing_m"] == 0.2  # --set over YAML
