"""Ground-truth holes of a survey: dense surface samples, seen/unseen, holes, reachability.

1. The mesh surface is sampled on a per-triangle lattice of ``sample_spacing_m`` (each sample
   carries its share of the triangle's area).
2. A sample is *seen* when some station sees it under the scanner's rules (range, incidence,
   elevation limits, no occluder), exactly as :mod:`~uav_sim_bridge.scene.survey` scans.
3. An unseen sample is *interior* (not a surface anyone could scan: a face hidden inside a
   solid) when most probe rays from just in front of it hit triangles from behind.
4. The remaining unseen samples are linked when closer than ``link_factor * sample_spacing_m``
   and their normals are not opposed (two faces of a thin slab stay apart); the connected
   components are the holes. Their boundary is the seen samples linked to them.
5. A sample is *reachable* when a drone-reachable free point (voxels at least
   ``drone_radius_m`` from every surface, connected to the stations) sees it within the
   onboard LiDAR's range and incidence; a hole is reachable when at least
   ``reachable_min_fraction`` of its area is.
"""

from __future__ import annotations

import io
import json
import zipfile
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from scipy import ndimage, sparse
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from uav_sim_bridge.raycast import MeshRaycaster
from uav_sim_bridge.scene.errors import SceneError
from uav_sim_bridge.scene.survey import ScannerConfig, fibonacci_directions

__all__ = ["Hole", "SurfaceSamples", "Truth", "TruthConfig", "compute_truth", "sample_surface", "write_npz"]

FloatArray = npt.NDArray[np.float64]
IntArray = npt.NDArray[np.int64]


@dataclass(frozen=True)
class TruthConfig:
    """Sampling, hole linking and reachability parameters (metres, degrees)."""

    sample_spacing_m: float = 0.05
    link_factor: float = 1.6
    min_hole_area_m2: float = 0.02
    visibility_tolerance_m: float = 0.01
    drone_radius_m: float = 0.35
    voxel_m: float = 0.25
    lidar_min_range_m: float = 0.3
    lidar_max_range_m: float = 10.0
    lidar_max_incidence_deg: float = 75.0
    reachable_min_fraction: float = 0.5
    max_viewpoints: int = 160
    max_probe_samples: int = 600

    def __post_init__(self) -> None:
        for name in ("sample_spacing_m", "voxel_m", "lidar_max_range_m", "visibility_tolerance_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.link_factor < 1.0:
            raise ValueError(f"link_factor must be >= 1, got {self.link_factor}")
        if self.drone_radius_m < 0 or self.min_hole_area_m2 < 0 or self.lidar_min_range_m < 0:
            raise ValueError("drone_radius_m, min_hole_area_m2 and lidar_min_range_m must be >= 0")
        if not 0 < self.lidar_max_incidence_deg <= 90:
            raise ValueError(f"lidar_max_incidence_deg must be in (0, 90], got {self.lidar_max_incidence_deg}")
        if not 0 < self.reachable_min_fraction <= 1:
            raise ValueError(f"reachable_min_fraction must be in (0, 1], got {self.reachable_min_fraction}")
        if self.max_viewpoints < 1 or self.max_probe_samples < 1:
            raise ValueError("max_viewpoints and max_probe_samples must be >= 1")


@dataclass(frozen=True)
class SurfaceSamples:
    """Lattice samples of a mesh: position, unit normal, area share and source triangle."""

    points_m: FloatArray
    normals: FloatArray
    area_m2: FloatArray
    triangle: IntArray


@dataclass(frozen=True)
class Hole:
    """One truth hole: unseen, connected surface (areas in m^2)."""

    id: int
    area_m2: float
    reachable_area_m2: float
    reachable: bool
    sample_count: int
    boundary_count: int
    centroid_m: tuple[float, float, float]


@dataclass(frozen=True)
class Truth:
    """Unseen samples grouped into holes, their boundaries and the survey's surface totals."""

    samples_m: FloatArray
    sample_normals: FloatArray
    sample_area_m2: FloatArray
    sample_hole: IntArray
    sample_reachable: npt.NDArray[np.bool_]
    boundary_m: FloatArray
    boundary_hole: IntArray
    holes: tuple[Hole, ...]
    summary: dict[str, Any]

    def hole_samples(self, hole_id: int) -> FloatArray:
        """Unseen samples of one hole."""
        return self.samples_m[self.sample_hole == hole_id]

    def hole_boundary(self, hole_id: int) -> FloatArray:
        """Seen samples bordering one hole."""
        return self.boundary_m[self.boundary_hole == hole_id]

    def arrays(self) -> dict[str, np.ndarray]:
        """The arrays of ``truth.npz``."""
        return {
            "samples": self.samples_m,
            "sample_normals": self.sample_normals,
            "sample_area_m2": self.sample_area_m2,
            "sample_hole": self.sample_hole,
            "sample_reachable": self.sample_reachable,
            "boundary": self.boundary_m,
            "boundary_hole": self.boundary_hole,
            "hole_ids": np.array([h.id for h in self.holes], dtype=np.int64),
            "hole_area_m2": np.array([h.area_m2 for h in self.holes], dtype=np.float64),
            "hole_reachable_area_m2": np.array([h.reachable_area_m2 for h in self.holes], dtype=np.float64),
            "hole_reachable": np.array([h.reachable for h in self.holes], dtype=bool),
            "hole_centroid": np.array([h.centroid_m for h in self.holes], dtype=np.float64).reshape(-1, 3),
        }

    def to_json(self) -> dict[str, Any]:
        """The small summary of ``truth.json``."""
        return {"summary": self.summary, "holes": [asdict(h) for h in self.holes]}

    def save(self, directory: str | Path) -> None:
        """Write ``truth.npz`` and ``truth.json`` into ``directory`` (byte-reproducible)."""
        out = Path(directory)
        write_npz(out / "truth.npz", self.arrays())
        (out / "truth.json").write_text(json.dumps(self.to_json(), indent=1, sort_keys=True) + "\n")

    @classmethod
    def load(cls, path: str | Path) -> Truth:
        """Read a truth written by :meth:`save` (``path`` is the folder or the ``truth.npz``)."""
        file = Path(path)
        if file.is_dir():
            file = file / "truth.npz"
        meta_file = file.with_suffix(".json")
        if not file.is_file() or not meta_file.is_file():
            raise SceneError(f"{file}: truth.npz and truth.json are both needed")
        try:
            with np.load(file, allow_pickle=False) as data:
                arrays = {k: data[k] for k in data.files}
            meta = json.loads(meta_file.read_text())
            holes = tuple(Hole(**{**h, "centroid_m": tuple(h["centroid_m"])}) for h in meta["holes"])
            return cls(
                samples_m=arrays["samples"], sample_normals=arrays["sample_normals"],
                sample_area_m2=arrays["sample_area_m2"], sample_hole=arrays["sample_hole"],
                sample_reachable=arrays["sample_reachable"], boundary_m=arrays["boundary"],
                boundary_hole=arrays["boundary_hole"], holes=holes, summary=meta["summary"],
            )
        except (OSError, ValueError, KeyError, TypeError) as exc:
            raise SceneError(f"{file}: not a readable truth ({exc})") from None


def write_npz(path: str | Path, arrays: dict[str, np.ndarray]) -> None:
    """``np.savez_compressed`` with fixed zip timestamps, so equal arrays give equal bytes."""
    with zipfile.ZipFile(path, "w", compression=zipfile.ZIP_DEFLATED) as archive:
        for name, array in arrays.items():
            buffer = io.BytesIO()
            np.lib.format.write_array(buffer, np.ascontiguousarray(array), allow_pickle=False)
            info = zipfile.ZipInfo(f"{name}.npy", date_time=(1980, 1, 1, 0, 0, 0))
            info.compress_type = zipfile.ZIP_DEFLATED
            archive.writestr(info, buffer.getvalue())


def sample_surface(vertices_m: npt.ArrayLike, triangles: npt.ArrayLike, spacing_m: float) -> SurfaceSamples:
    """Samples on a square lattice of ``spacing_m`` in each triangle's plane (centroid if none fit)."""
    v = np.asarray(vertices_m, dtype=np.float64)
    f = np.asarray(triangles, dtype=np.int64)
    a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
    e1, e2 = b - a, c - a
    cross = np.cross(e1, e2)
    double_area = np.linalg.norm(cross, axis=1)
    good = double_area > 1e-12
    a, e1, e2, cross, double_area, tri_ids = a[good], e1[good], e2[good], cross[good], double_area[good], np.flatnonzero(good)
    normal = cross / double_area[:, None]
    u_axis = e1 / np.linalg.norm(e1, axis=1)[:, None]
    v_axis = np.cross(normal, u_axis)
    # triangle in its own (u, v) frame: a = (0, 0), b = (bu, 0), c = (cu, cv)
    bu = np.einsum("ij,ij->i", e1, u_axis)
    cu, cv = np.einsum("ij,ij->i", e2, u_axis), np.einsum("ij,ij->i", e2, v_axis)
    u_lo, u_hi = np.minimum(0.0, cu), np.maximum(bu, cu)
    nu = np.floor((u_hi - u_lo) / spacing_m).astype(np.int64) + 1
    nv = np.floor(cv / spacing_m).astype(np.int64) + 1
    counts = nu * nv
    owner = np.repeat(np.arange(len(a)), counts)
    local = np.arange(counts.sum()) - np.repeat(np.cumsum(counts) - counts, counts)
    iu, iv = local % nu[owner], local // nu[owner]
    pu = u_lo[owner] + (iu + 0.5) * spacing_m
    pv = (iv + 0.5) * spacing_m
    # barycentric inside test in the (u, v) frame
    w_c = pv / cv[owner]
    w_b = (pu - w_c * cu[owner]) / bu[owner]
    inside = (w_c >= 0) & (w_b >= 0) & (w_b + w_c <= 1)
    owner, pu, pv = owner[inside], pu[inside], pv[inside]
    per_tri = np.bincount(owner, minlength=len(a))
    empty = np.flatnonzero(per_tri == 0)
    cen_u, cen_v = (bu + cu) / 3, cv / 3
    owner = np.concatenate([owner, empty])
    pu = np.concatenate([pu, cen_u[empty]])
    pv = np.concatenate([pv, cen_v[empty]])
    order = np.argsort(owner, kind="stable")
    owner, pu, pv = owner[order], pu[order], pv[order]
    per_tri = np.bincount(owner, minlength=len(a))
    points = a[owner] + pu[:, None] * u_axis[owner] + pv[:, None] * v_axis[owner]
    area = (double_area / 2 / np.maximum(per_tri, 1))[owner]
    return SurfaceSamples(points_m=points, normals=normal[owner], area_m2=area, triangle=tri_ids[owner])


def _seen_by_stations(
    raycaster: MeshRaycaster, samples: SurfaceSamples, stations_m: FloatArray, scanner: ScannerConfig, tol_m: float
) -> npt.NDArray[np.bool_]:
    seen = np.zeros(len(samples.points_m), dtype=bool)
    cos_max = np.cos(np.deg2rad(scanner.max_incidence_deg))
    sin_lo, sin_hi = np.sin(np.deg2rad(scanner.min_elevation_deg)), np.sin(np.deg2rad(scanner.max_elevation_deg))
    for station in stations_m:
        todo = np.flatnonzero(~seen)
        delta = samples.points_m[todo] - station
        dist = np.linalg.norm(delta, axis=1)
        unit = delta / np.maximum(dist, 1e-12)[:, None]
        cos_inc = np.abs(np.einsum("ij,ij->i", unit, samples.normals[todo]))
        ok = ((dist >= scanner.min_range_m) & (dist <= scanner.max_range_m) & (cos_inc >= cos_max)
              & (unit[:, 2] >= sin_lo - 1e-9) & (unit[:, 2] <= sin_hi + 1e-9))
        cand = todo[ok]
        seen[cand] = raycaster.visible(station[None, :], samples.points_m[cand], tol_m)
    return seen


def _interior(raycaster: MeshRaycaster, points_m: FloatArray, normals: FloatArray, probes: int = 8) -> npt.NDArray[np.bool_]:
    """Samples whose front side is enclosed: most probe rays hit triangles from behind."""
    if len(points_m) == 0:
        return np.zeros(0, dtype=bool)
    sphere = fibonacci_directions(2 * probes)
    back = np.zeros(len(points_m), dtype=np.int64)
    for d in sphere:
        direction = np.where((normals @ d)[:, None] >= 0, d, -d)
        direction = direction + normals * 0.05
        direction /= np.linalg.norm(direction, axis=1)[:, None]
        hits = raycaster.cast(points_m + normals * 0.004, direction)
        back += hits.hit & (np.einsum("ij,ij->i", direction, hits.normal) > 0)
    return back > len(sphere) // 2


def _free_space(samples_m: FloatArray, stations_m: FloatArray, cfg: TruthConfig) -> tuple[FloatArray, float]:
    """Centres of the drone-reachable free voxels (clearance ``drone_radius_m``, linked to a station)."""
    voxel = cfg.voxel_m
    # one voxel of margin (no clearance there), none above: the outside of a model is not free
    lo = samples_m.min(axis=0) - voxel
    hi = samples_m.max(axis=0) + np.array([voxel, voxel, 0.0])
    shape = np.floor((hi - lo) / voxel).astype(np.int64) + 1
    occupied = np.zeros(tuple(shape), dtype=bool)
    idx = np.floor((samples_m - lo) / voxel).astype(np.int64)
    occupied[idx[:, 0], idx[:, 1], idx[:, 2]] = True
    clearance = ndimage.distance_transform_edt(~occupied) * voxel
    free = clearance > cfg.drone_radius_m + 0.5 * voxel
    labels, _ = ndimage.label(free)
    s_idx = np.clip(np.floor((stations_m - lo) / voxel).astype(np.int64), 0, shape - 1)
    seeds = {int(labels[tuple(i)]) for i in s_idx} - {0}
    if not seeds:
        near = clearance[tuple(s_idx.T)]
        raise SceneError(f"no station lies in free space with {cfg.drone_radius_m} m drone clearance "
                         f"(station clearance {np.round(near, 2).tolist()} m)")
    reachable = np.isin(labels, sorted(seeds))
    centres = lo + (np.argwhere(reachable) + 0.5) * voxel
    return centres, voxel


def _exposed_triangles(
    raycaster: MeshRaycaster, free_m: FloatArray, n_triangles: int, seed: int, views: int = 1500, rays: int = 1500
) -> npt.NDArray[np.bool_]:
    """Triangles some reachable free point sees at all: omnidirectional casts from free voxels."""
    rng = np.random.default_rng([seed, 11])
    exposed = np.zeros(n_triangles, dtype=bool)
    picks = free_m if len(free_m) <= views else free_m[np.sort(rng.choice(len(free_m), views, replace=False))]
    directions = fibonacci_directions(rays)
    for start in range(0, len(picks), 200):
        origin = np.repeat(picks[start:start + 200], len(directions), axis=0)
        hits = raycaster.cast(origin, np.tile(directions, (len(origin) // len(directions), 1)))
        exposed[hits.triangle_id[hits.hit]] = True
    return exposed


def _reachable_samples(
    raycaster: MeshRaycaster, points_m: FloatArray, normals: FloatArray, free_m: FloatArray, cfg: TruthConfig, seed: int
) -> npt.NDArray[np.bool_]:
    """Whether some reachable free point sees each sample within LiDAR range and incidence."""
    rng = np.random.default_rng([seed, 3])
    ok = np.zeros(len(points_m), dtype=bool)
    if len(points_m) == 0 or len(free_m) == 0:
        return ok
    centre = points_m.mean(axis=0)
    radius = float(np.max(np.linalg.norm(points_m - centre, axis=1)))
    dist_c = np.linalg.norm(free_m - centre, axis=1)
    cand = np.flatnonzero(dist_c <= cfg.lidar_max_range_m + radius)
    if len(cand) == 0:
        return ok
    if len(cand) > cfg.max_viewpoints:
        by_dist = cand[np.argsort(dist_c[cand], kind="stable")]
        n_near = cfg.max_viewpoints // 3
        far = rng.choice(by_dist[n_near:], cfg.max_viewpoints - n_near, replace=False)
        cand = np.concatenate([by_dist[:n_near], np.sort(far)])
    views = free_m[cand]
    probe = np.arange(len(points_m))
    if len(probe) > cfg.max_probe_samples:
        probe = np.sort(rng.choice(probe, cfg.max_probe_samples, replace=False))
    cos_max = np.cos(np.deg2rad(cfg.lidar_max_incidence_deg))
    p, n = points_m[probe], normals[probe]
    delta = p[None, :, :] - views[:, None, :]
    dist = np.linalg.norm(delta, axis=2)
    cos_inc = -np.einsum("vpk,pk->vp", delta, n) / np.maximum(dist, 1e-12)
    good = (dist >= cfg.lidar_min_range_m) & (dist <= cfg.lidar_max_range_m) & (cos_inc >= cos_max)
    v_idx, p_idx = np.nonzero(good)
    got = np.zeros(len(probe), dtype=bool)
    if len(v_idx):
        vis = raycaster.visible(views[v_idx], p[p_idx], cfg.visibility_tolerance_m)
        got[p_idx[vis]] = True
    if len(probe) == len(points_m):
        return got
    _, nearest = cKDTree(p).query(points_m, k=1)
    return got[nearest]


def _components(points_m: FloatArray, normals: FloatArray, radius_m: float) -> IntArray:
    """Connected components of samples linked within ``radius_m`` with non-opposed normals."""
    n = len(points_m)
    if n == 0:
        return np.zeros(0, dtype=np.int64)
    pairs = cKDTree(points_m).query_pairs(radius_m, output_type="ndarray")
    if len(pairs):
        pairs = pairs[np.einsum("ij,ij->i", normals[pairs[:, 0]], normals[pairs[:, 1]]) > -0.5]
    graph = sparse.coo_matrix((np.ones(len(pairs)), (pairs[:, 0], pairs[:, 1])), shape=(n, n)) if len(pairs) else sparse.coo_matrix((n, n))
    _, labels = connected_components(graph, directed=False)
    return labels.astype(np.int64)


def compute_truth(
    vertices_m: npt.ArrayLike,
    triangles: npt.ArrayLike,
    stations_m: npt.ArrayLike,
    scanner: ScannerConfig,
    cfg: TruthConfig,
    *,
    raycaster: MeshRaycaster | None = None,
    seed: int = 0,
    interior_test: bool = True,
) -> Truth:
    """The truth holes the survey from ``stations_m`` leaves on the mesh.

    ``interior_test=False`` (for meshes whose normals do not face free space) replaces the
    back-face test by exposure: only triangles that some reachable free point sees can hold holes
    (so the outside of a model's shell is not a hole).
    """
    rc = raycaster if raycaster is not None else MeshRaycaster(vertices_m, triangles)
    stations = np.asarray(stations_m, dtype=np.float64).reshape(-1, 3)
    if len(stations) == 0:
        raise SceneError("no survey stations: give at least one station")
    samples = sample_surface(vertices_m, triangles, cfg.sample_spacing_m)
    seen = _seen_by_stations(rc, samples, stations, scanner, cfg.visibility_tolerance_m)
    unseen_idx = np.flatnonzero(~seen)
    free_m, _ = _free_space(samples.points_m, stations, cfg)
    if interior_test:
        interior = _interior(rc, samples.points_m[unseen_idx], samples.normals[unseen_idx])
    else:
        exposed = _exposed_triangles(rc, free_m, len(np.asarray(triangles)), seed)
        interior = ~exposed[samples.triangle[unseen_idx]]
    hole_idx = unseen_idx[~interior]
    link = cfg.link_factor * cfg.sample_spacing_m
    labels = _components(samples.points_m[hole_idx], samples.normals[hole_idx], link)
    area = np.bincount(labels, weights=samples.area_m2[hole_idx]) if len(labels) else np.zeros(0)
    big = np.flatnonzero(area >= max(cfg.min_hole_area_m2, 1e-12))
    first = np.full(len(area), len(labels), dtype=np.int64)
    np.minimum.at(first, labels, np.arange(len(labels)))
    ranked = big[np.lexsort((first[big], -area[big]))]
    new_id = np.full(len(area), -1, dtype=np.int64)
    new_id[ranked] = np.arange(len(ranked))
    sample_hole_all = new_id[labels] if len(labels) else np.zeros(0, dtype=np.int64)
    keep = sample_hole_all >= 0
    hole_idx, sample_hole = hole_idx[keep], sample_hole_all[keep]
    order = np.lexsort((hole_idx, sample_hole))
    hole_idx, sample_hole = hole_idx[order], sample_hole[order]
    pts, nrm, sarea = samples.points_m[hole_idx], samples.normals[hole_idx], samples.area_m2[hole_idx]

    seen_idx = np.flatnonzero(seen)
    b = np.zeros((0, 2), dtype=np.int64)
    if len(pts) and len(seen_idx):
        near = cKDTree(samples.points_m[seen_idx]).query_ball_point(pts, link)
        counts = np.fromiter((len(x) for x in near), dtype=np.int64, count=len(near))
        if counts.sum():
            seen_j = seen_idx[np.concatenate([np.asarray(x, dtype=np.int64) for x in near if x])]
            hole_k = np.repeat(np.arange(len(pts)), counts)
            facing = np.einsum("ij,ij->i", samples.normals[seen_j], nrm[hole_k]) > -0.5
            b = np.unique(np.column_stack([sample_hole[hole_k[facing]], seen_j[facing]]), axis=0)
    boundary_hole, boundary_sample = b[:, 0], b[:, 1]

    reach = np.zeros(len(pts), dtype=bool)
    starts = np.searchsorted(sample_hole, np.arange(len(ranked) + 1))
    for h in range(len(ranked)):
        sl = slice(starts[h], starts[h + 1])
        reach[sl] = _reachable_samples(rc, pts[sl], nrm[sl], free_m, cfg, seed + h)
    holes = []
    for h in range(len(ranked)):
        sl = slice(starts[h], starts[h + 1])
        a = float(sarea[sl].sum())
        ra = float((sarea[sl] * reach[sl]).sum())
        centroid = np.average(pts[sl], axis=0, weights=sarea[sl])
        holes.append(Hole(
            id=h, area_m2=a, reachable_area_m2=ra, reachable=ra >= cfg.reachable_min_fraction * a,
            sample_count=int(sl.stop - sl.start), boundary_count=int(np.sum(boundary_hole == h)),
            centroid_m=(float(centroid[0]), float(centroid[1]), float(centroid[2])),
        ))
    summary = {
        "surface_area_m2": float(samples.area_m2.sum()),
        "seen_area_m2": float(samples.area_m2[seen].sum()),
        "interior_area_m2": float(samples.area_m2[unseen_idx[interior]].sum()),
        "unseen_area_m2": float(sarea.sum()),
        "reachable_unseen_area_m2": float((sarea * reach).sum()),
        "sample_count": len(samples.points_m),
        "hole_count": len(holes),
        "reachable_hole_count": int(sum(h.reachable for h in holes)),
        "free_voxels": len(free_m),
        "interior_test": bool(interior_test),
        "config": asdict(cfg),
    }
    return Truth(
        samples_m=pts, sample_normals=nrm, sample_area_m2=sarea, sample_hole=sample_hole,
        sample_reachable=reach, boundary_m=samples.points_m[boundary_sample], boundary_hole=boundary_hole,
        holes=tuple(holes), summary=summary,
    )
