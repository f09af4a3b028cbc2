"""Mesh loading: PLY/OBJ/STL round trips, COLLADA units, clear errors for bad files."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import trimesh
from uav_sim_bridge.scene.errors import SceneError
from uav_sim_bridge.scene.mesh_io import collada_unit_m, load_mesh, write_mesh_ply

CAFE = Path(__file__).resolve().parents[3].parent / "shared" / "data" / "meshes" / "cafe.dae"

DAE = """<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit meter="{unit}" name="custom"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="g" name="g"><mesh>
      <source id="g-pos"><float_array id="g-pos-a" count="9">0 0 0 100 0 0 0 50 20</float_array>
        <technique_common><accessor source="#g-pos-a" count="3" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common></source>
      <vertices id="g-v"><input semantic="POSITION" source="#g-pos"/></vertices>
      <triangles count="1"><input semantic="VERTEX" source="#g-v" offset="0"/><p>0 1 2</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="s"><node id="n"><instance_geometry url="#g"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#s"/></scene>
</COLLADA>
"""


def test_ply_round_trip_keeps_vertices_and_triangles(tmp_path: Path) -> None:
    box = trimesh.creation.box(extents=(2.0, 3.0, 4.0))
    write_mesh_ply(tmp_path / "m.ply", box.vertices, box.faces, np.arange(12) % 3)
    mesh = load_mesh(tmp_path / "m.ply")
    np.testing.assert_allclose(mesh.vertices_m, box.vertices)
    np.testing.assert_array_equal(mesh.triangles, box.faces)


@pytest.mark.parametrize("suffix", [".obj", ".stl"])
def test_obj_and_stl_load_in_metres(tmp_path: Path, suffix: str) -> None:
    box = trimesh.creation.box(extents=(2.0, 3.0, 4.0))
    box.export(tmp_path / f"m{suffix}")
    mesh = load_mesh(tmp_path / f"m{suffix}")
    np.testing.assert_allclose(np.ptp(mesh.vertices_m, axis=0), [2.0, 3.0, 4.0])
    assert len(mesh.triangles) == 12


def test_collada_unit_is_honoured(tmp_path: Path) -> None:
    (tmp_path / "inches.dae").write_text(DAE.format(unit="0.0254"))
    mesh = load_mesh(tmp_path / "inches.dae")
    assert mesh.unit_m == pytest.approx(0.0254)
    np.testing.assert_allclose(np.ptp(mesh.vertices_m, axis=0), [2.54, 1.27, 0.508], rtol=1e-6)
    assert collada_unit_m(tmp_path / "inches.dae") == pytest.approx(0.0254)


@pytest.mark.skipif(not CAFE.is_file(), reason="../shared/data/meshes/cafe.dae not present")
def test_real_cafe_model_is_10_by_24_metres() -> None:
    mesh = load_mesh(CAFE)
    np.testing.assert_allclose(np.ptp(mesh.vertices_m, axis=0), [10.2, 24.4, 2.9], atol=0.1)


def test_missing_mesh_is_a_clear_error(tmp_path: Path) -> None:
    with pytest.raises(SceneError, match="does not exist"):
        load_mesh(tmp_path / "nope.ply")


def test_empty_mesh_file_is_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / "empty.obj").write_bytes(b"")
    with pytest.raises(SceneError, match="empty"):
        load_mesh(tmp_path / "empty.obj")


def test_mesh_without_triangles_is_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / "points.obj").write_text("v 0 0 0\nv 1 0 0\nv 0 1 0\n")
    with pytest.raises(SceneError, match="no triangles"):
        load_mesh(tmp_path / "points.obj")


def test_unsupported_format_is_a_clear_error(tmp_path: Path) -> None:
    (tmp_path / "model.xyz").write_text("0 0 0\n")
    with pytest.raises(SceneError, match="unsupported mesh format"):
        load_mesh(tmp_path / "model.xyz")
