"""Load building meshes (PLY, OBJ, STL, COLLADA with its ``<unit>`` honoured) and write PLY."""

from __future__ import annotations

import logging
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import trimesh

from uav_sim_bridge.scene.errors import SceneError

__all__ = ["MESH_SUFFIXES", "LoadedMesh", "collada_unit_m", "load_mesh", "write_mesh_ply"]

MESH_SUFFIXES = (".ply", ".obj", ".stl", ".dae", ".off", ".glb", ".gltf")


@dataclass(frozen=True)
class LoadedMesh:
    """A triangle mesh in metres: vertices (N x 3 float64), triangles (M x 3 int64), its source."""

    vertices_m: npt.NDArray[np.float64]
    triangles: npt.NDArray[np.int64]
    source: str
    unit_m: float


def collada_unit_m(path: str | Path) -> float:
    """The ``<unit meter="...">`` scale of a COLLADA file (1.0 when absent)."""
    head = Path(path).read_bytes()[:65536].decode("utf-8", errors="replace")
    match = re.search(r"<unit\b[^>]*\bmeter\s*=\s*[\"']([0-9.eE+-]+)[\"']", head)
    return float(match.group(1)) if match else 1.0


def load_mesh(path: str | Path, *, z_up: bool = True) -> LoadedMesh:
    """Read a mesh file into metres; COLLADA ``Y_UP`` scenes are rotated to z up.

    Scenes with several geometries are flattened with their node transforms applied.
    """
    file = Path(path)
    if not file.exists():
        raise SceneError(f"{file}: mesh file does not exist")
    if not file.is_file():
        raise SceneError(f"{file}: not a file")
    suffix = file.suffix.lower()
    if suffix not in MESH_SUFFIXES:
        raise SceneError(f"{file}: unsupported mesh format {suffix!r} (use {', '.join(MESH_SUFFIXES)})")
    if file.stat().st_size == 0:
        raise SceneError(f"{file}: mesh file is empty")
    logger = logging.getLogger("trimesh")
    level = logger.level
    logger.setLevel(logging.CRITICAL)  # missing textures are irrelevant to geometry
    try:
        loaded = trimesh.load(file, force="scene", process=False)
    except Exception as exc:  # trimesh and its loaders raise many unrelated types
        raise SceneError(f"{file}: cannot read mesh ({type(exc).__name__}: {exc})") from None
    finally:
        logger.setLevel(level)
    geometry = loaded.to_geometry() if isinstance(loaded, trimesh.Scene) else loaded
    if not isinstance(geometry, trimesh.Trimesh) or len(geometry.faces) == 0:
        raise SceneError(f"{file}: mesh has no triangles")
    vertices = np.asarray(geometry.vertices, dtype=np.float64)
    triangles = np.asarray(geometry.faces, dtype=np.int64)
    unit = 1.0
    if suffix == ".dae":
        unit = collada_unit_m(file)
        head = file.read_bytes()[:65536].decode("utf-8", errors="replace")
        if z_up and re.search(r"<up_axis>\s*Y_UP\s*</up_axis>", head):
            vertices = vertices[:, [0, 2, 1]] * np.array([1.0, -1.0, 1.0])
            triangles = triangles[:, ::-1]
        vertices = vertices * unit
    if not np.all(np.isfinite(vertices)):
        raise SceneError(f"{file}: mesh has non-finite vertices")
    extent = np.ptp(vertices, axis=0)
    if not np.any(extent > 0):
        raise SceneError(f"{file}: mesh is degenerate (all vertices coincide)")
    return LoadedMesh(vertices_m=vertices, triangles=triangles, source=str(file), unit_m=unit)


def write_mesh_ply(path: str | Path, vertices_m: npt.ArrayLike, triangles: npt.ArrayLike,
                   material: npt.ArrayLike | None = None) -> None:
    """Binary little-endian PLY of a triangle mesh (float64 vertices, optional face material)."""
    v = np.ascontiguousarray(vertices_m, dtype="<f8").reshape(-1, 3)
    f = np.asarray(triangles, dtype=np.int64).reshape(-1, 3)
    header = ["ply", "format binary_little_endian 1.0", "comment written by holefill scene",
              f"element vertex {len(v)}", "property double x", "property double y", "property double z",
              f"element face {len(f)}", "property list uchar int vertex_indices"]
    face_dtype = [("n", "u1"), ("idx", "<i4", (3,))]
    if material is not None:
        header.append("property uchar material")
        face_dtype.append(("material", "u1"))
    header.append("end_header")
    table = np.empty(len(f), dtype=np.dtype(face_dtype))
    table["n"] = 3
    table["idx"] = f
    if material is not None:
        table["material"] = np.asarray(material, dtype=np.uint8)
    with open(path, "wb") as out:
        out.write(("\n".join(header) + "\n").encode("ascii"))
        out.write(v.tobytes())
        out.write(table.tobytes())
