"""Build a whole scene: mesh, stations, survey cloud, truth holes, and write its folder.

Folder layout (see docs/ARCHITECTURE.md): ``mesh.ply``, ``cloud.ply`` (x, y, z, station,
intensity), ``truth.npz``, ``truth.json``, ``scene.json`` (seed, kind, bounds, stations,
spawn). Same inputs give byte-identical files.
"""

from __future__ import annotations

import json
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from holefill.cloud_io import write_ply
from holefill.progress import Progress

from uav_sim_bridge.raycast import MeshRaycaster
from uav_sim_bridge.scene.building import KINDS, build_building, plan_building
from uav_sim_bridge.scene.errors import SceneError
from uav_sim_bridge.scene.geometry import ALBEDO
from uav_sim_bridge.scene.mesh_io import load_mesh, write_mesh_ply
from uav_sim_bridge.scene.survey import (
    ScannerConfig,
    Survey,
    check_stations,
    fibonacci_directions,
    simulate_survey,
)
from uav_sim_bridge.scene.truth import Truth, TruthConfig, compute_truth

__all__ = ["Scene", "SceneConfig", "auto_stations", "build_scene", "kind_defaults", "normals_consistent", "write_scene"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class SceneConfig:
    """What to build: a procedural ``kind`` from ``seed`` (or a loaded mesh), scanner and truth."""

    kind: str = "church"
    seed: int = 0
    scanner: ScannerConfig = field(default_factory=ScannerConfig)
    truth: TruthConfig = field(default_factory=TruthConfig)
    station_spacing_m: float = 8.0
    max_stations: int = 16

    def __post_init__(self) -> None:
        if self.kind not in (*KINDS, "mesh"):
            raise ValueError(f"kind must be one of {', '.join(KINDS)} or mesh, got {self.kind!r}")
        if self.station_spacing_m <= 0 or self.max_stations < 1:
            raise ValueError("station_spacing_m must be > 0 and max_stations >= 1")


def kind_defaults(kind: str) -> dict[str, Any]:
    """Per-kind overrides of the defaults; the chapel is the small, fast test scene."""
    if kind == "chapel":
        return {"scanner.angular_step_deg": 0.35, "scanner.spacing_m": 0.06, "truth.sample_spacing_m": 0.06}
    return {}


@dataclass(frozen=True)
class Scene:
    """Everything ``holefill scene`` produces, in memory."""

    config: SceneConfig
    source: str
    vertices_m: FloatArray
    triangles: npt.NDArray[np.int64]
    material: npt.NDArray[np.uint8] | None
    stations_m: FloatArray
    spawn_m: FloatArray
    survey: Survey
    truth: Truth
    plan: dict[str, Any] | None

    def metadata(self) -> dict[str, Any]:
        """The content of ``scene.json``."""
        lo, hi = self.vertices_m.min(axis=0), self.vertices_m.max(axis=0)
        a = np.array([h.area_m2 for h in self.truth.holes])
        return {
            "seed": self.config.seed,
            "kind": self.config.kind,
            "source": self.source,
            "frame_id": "map",
            "bounds": [np.round(lo, 6).tolist(), np.round(hi, 6).tolist()],
            "stations": np.round(self.stations_m, 6).tolist(),
            "spawn": np.round(self.spawn_m, 6).tolist(),
            "cloud_points": len(self.survey.points_m),
            "rays_cast": int(self.survey.rays_cast),
            "triangles": len(self.triangles),
            "holes": len(self.truth.holes),
            "holes_0p01_to_5_m2": int(np.sum((a >= 0.01) & (a <= 5.0))),
            "reachable_holes": int(sum(h.reachable for h in self.truth.holes)),
            "config": _plain(asdict(self.config)),
            "plan": self.plan,
            "files": ["mesh.ply", "cloud.ply", "truth.npz", "truth.json", "scene.json"],
        }


def _plain(value: Any) -> Any:
    if isinstance(value, dict):
        return {k: _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if isinstance(value, float):
        return round(value, 6)
    return value


def normals_consistent(raycaster: MeshRaycaster, stations_m: FloatArray, tolerance: float = 0.05) -> bool:
    """Whether the mesh normals face the free space the stations stand in (few back hits)."""
    probe = fibonacci_directions(4096)
    back = 0
    hit = 0
    for s in stations_m:
        hits = raycaster.cast(np.broadcast_to(s, probe.shape), probe)
        back += int(np.sum(np.einsum("ij,ij->i", probe[hits.hit], hits.normal[hits.hit]) > 0))
        hit += int(hits.hit.sum())
    return hit > 0 and back <= tolerance * hit


def auto_stations(raycaster: MeshRaycaster, vertices_m: FloatArray, cfg: SceneConfig) -> FloatArray:
    """Stations for a loaded mesh: free points at scanner height over an up-facing floor, spread out."""
    lo, hi = vertices_m.min(axis=0), vertices_m.max(axis=0)
    step = 0.5
    xs = np.arange(lo[0] + step / 2, hi[0], step)
    ys = np.arange(lo[1] + step / 2, hi[1], step)
    zs = np.arange(lo[2] + 0.3, hi[2], 1.0)
    grid = np.array(np.meshgrid(xs, ys, zs, indexing="ij")).reshape(3, -1).T
    down = np.broadcast_to([0.0, 0.0, -1.0], grid.shape)
    hits = raycaster.cast(grid, down)
    floor_ok = hits.hit & (np.abs(hits.normal[:, 2]) > 0.9)
    cand = grid[floor_ok]
    cand[:, 2] = cand[:, 2] - hits.distance_m[floor_ok] + 1.5
    cand = np.unique(np.round(cand, 3), axis=0)
    if len(cand) == 0:
        raise SceneError("no floor found to stand a survey station on; give --station X,Y,Z")
    clearance = raycaster.distance(cand)
    cand, clearance = cand[clearance > 0.4], clearance[clearance > 0.4]
    probe = fibonacci_directions(96)
    probe = probe[np.abs(probe[:, 2]) < 0.5]
    origins = np.repeat(cand, len(probe), axis=0)
    h = raycaster.cast(origins, np.tile(probe, (len(cand), 1)))
    inside = h.hit.reshape(len(cand), len(probe)).mean(axis=1) > 0.85
    cand, clearance = cand[inside], clearance[inside]
    if len(cand) == 0:
        raise SceneError("no enclosed free floor found for survey stations; give --station X,Y,Z")
    chosen = [int(np.argmax(clearance))]
    gap = np.linalg.norm(cand - cand[chosen[0]], axis=1)
    while len(chosen) < cfg.max_stations:
        k = int(np.argmax(gap))
        if gap[k] < cfg.station_spacing_m:
            break
        chosen.append(k)
        gap = np.minimum(gap, np.linalg.norm(cand - cand[k], axis=1))
    return cand[chosen]


def _spawn_below(raycaster: MeshRaycaster, station: FloatArray) -> FloatArray:
    hit = raycaster.cast(station[None, :], np.array([[0.0, 0.0, -1.0]]))
    drop = float(hit.distance_m[0]) if hit.hit[0] else 0.0
    return np.round(station - [0.0, 0.0, drop], 6)


def build_scene(
    cfg: SceneConfig,
    *,
    mesh_path: str | Path | None = None,
    stations_m: npt.ArrayLike | None = None,
    progress: Progress | None = None,
) -> Scene:
    """Mesh (procedural or loaded), stations, survey and truth for one scene."""
    prog = progress if progress is not None else Progress(enabled=False)
    plan: dict[str, Any] | None = None
    material = None
    with prog.stage("mesh"):
        if mesh_path is not None:
            mesh = load_mesh(mesh_path)
            vertices, triangles, source = mesh.vertices_m, mesh.triangles, mesh.source
            suggested, spawn = None, None
        else:
            building = build_building(plan_building(cfg.kind, cfg.seed))
            vertices, triangles, material = building.vertices_m, building.triangles, building.material
            suggested, spawn, source = building.stations_m, building.spawn_m, "procedural"
            plan = building.plan_dict()
        raycaster = MeshRaycaster(vertices, triangles)
    with prog.stage("stations"):
        if stations_m is not None:
            stations = np.asarray(stations_m, dtype=np.float64).reshape(-1, 3) if np.size(stations_m) else np.zeros((0, 3))
        elif suggested is not None:
            stations = suggested
        else:
            stations = auto_stations(raycaster, vertices, cfg)
        consistent = normals_consistent(raycaster, stations) if len(stations) else True
        stations = check_stations(raycaster, stations, check_backfaces=consistent)
        if spawn is None or stations_m is not None:
            spawn = _spawn_below(raycaster, stations[0])
    albedo = ALBEDO[material] if material is not None else None
    with prog.stage("survey"):
        survey = simulate_survey(raycaster, stations, cfg.scanner, seed=cfg.seed, albedo=albedo)
    with prog.stage("truth"):
        truth = compute_truth(vertices, triangles, stations, cfg.scanner, cfg.truth, raycaster=raycaster,
                              seed=cfg.seed, interior_test=consistent)
    return Scene(cfg, source, vertices, triangles, material, stations, np.asarray(spawn, dtype=np.float64),
                 survey, truth, plan)


def write_scene(scene: Scene, out_dir: str | Path) -> Path:
    """Write the scene folder; returns it."""
    out = Path(out_dir)
    try:
        out.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise SceneError(f"{out}: cannot create output folder ({exc})") from None
    write_mesh_ply(out / "mesh.ply", scene.vertices_m, scene.triangles, scene.material)
    write_ply(out / "cloud.ply", scene.survey.points_m,
              {"station": scene.survey.station, "intensity": scene.survey.intensity})
    scene.truth.save(out)
    (out / "scene.json").write_text(json.dumps(scene.metadata(), indent=1, sort_keys=True) + "\n")
    return out
