"""Terrestrial laser survey simulator: spherical scanners on stations, noise, dropout, thinning.

Each station casts an azimuth x elevation grid of rays (Open3D ``RaycastingScene`` through
:class:`~uav_sim_bridge.raycast.MeshRaycaster`); returns outside ``[min_range_m, max_range_m]``
or with incidence above ``max_incidence_deg`` are dropped (grazing dropout); the range gets
Gaussian noise; the merged cloud is thinned to one point per ``spacing_m`` voxel.
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from uav_sim_bridge.raycast import MeshRaycaster
from uav_sim_bridge.scene.errors import SceneError

__all__ = ["ScannerConfig", "Survey", "check_stations", "fibonacci_directions", "simulate_survey", "thin_to_spacing"]

FloatArray = npt.NDArray[np.float64]


@dataclass(frozen=True)
class ScannerConfig:
    """A spherical TLS scanner and the cloud thinning (angles in degrees, lengths in metres)."""

    angular_step_deg: float = 0.3
    min_range_m: float = 0.6
    max_range_m: float = 60.0
    range_noise_m: float = 0.002
    max_incidence_deg: float = 80.0
    min_elevation_deg: float = -60.0
    max_elevation_deg: float = 90.0
    spacing_m: float = 0.045

    def __post_init__(self) -> None:
        if not 0.005 <= self.angular_step_deg <= 10.0:
            raise ValueError(f"angular_step_deg must be in [0.005, 10], got {self.angular_step_deg}")
        if not 0.0 <= self.min_range_m < self.max_range_m:
            raise ValueError(f"need 0 <= min_range_m < max_range_m, got {self.min_range_m}, {self.max_range_m}")
        if self.range_noise_m < 0.0:
            raise ValueError(f"range_noise_m must be >= 0, got {self.range_noise_m}")
        if not 0.0 < self.max_incidence_deg <= 90.0:
            raise ValueError(f"max_incidence_deg must be in (0, 90], got {self.max_incidence_deg}")
        if not -90.0 <= self.min_elevation_deg < self.max_elevation_deg <= 90.0:
            raise ValueError(f"need -90 <= min_elevation_deg < max_elevation_deg <= 90, "
                             f"got {self.min_elevation_deg}, {self.max_elevation_deg}")
        if self.spacing_m < 0.0:
            raise ValueError(f"spacing_m must be >= 0 (0 keeps every return), got {self.spacing_m}")


@dataclass(frozen=True)
class Survey:
    """The merged, thinned survey cloud (map frame) with per-point station and intensity."""

    points_m: FloatArray
    station: npt.NDArray[np.int32]
    intensity: npt.NDArray[np.float32]
    rays_cast: int
    raw_returns: int
    cast_s: float


def fibonacci_directions(count: int) -> FloatArray:
    """``count`` nearly uniform unit vectors on the sphere (golden-angle spiral)."""
    i = np.arange(count) + 0.5
    z = 1.0 - 2.0 * i / count
    r = np.sqrt(np.maximum(1.0 - z * z, 0.0))
    phi = np.pi * (1.0 + 5 ** 0.5) * i
    return np.column_stack([r * np.cos(phi), r * np.sin(phi), z])


def check_stations(
    raycaster: MeshRaycaster, stations_m: npt.ArrayLike, clearance_m: float = 0.1, *, check_backfaces: bool = True
) -> FloatArray:
    """Validate stations: at least one, each off the surfaces, not inside a solid, not outside.

    Inside a solid means most probe rays hit triangles from behind (normals face free space);
    outside means most near-horizontal probe rays escape (a roofless model still passes). ``check_backfaces=False`` skips the
    inside test for meshes whose normals are not oriented.
    """
    stations = np.asarray(stations_m, dtype=np.float64).reshape(-1, 3) if np.size(stations_m) else np.zeros((0, 3))
    if len(stations) == 0:
        raise SceneError("no survey stations: give at least one station")
    if not np.all(np.isfinite(stations)):
        raise SceneError("survey stations must be finite coordinates")
    gap = raycaster.distance(stations)
    probe = fibonacci_directions(256)
    level = np.abs(probe[:, 2]) < 0.5
    for k, (s, g) in enumerate(zip(stations, gap, strict=True)):
        where = f"station {k} at ({s[0]:.2f}, {s[1]:.2f}, {s[2]:.2f})"
        if g < clearance_m:
            raise SceneError(f"{where} is {g:.3f} m from a surface (needs {clearance_m} m): it is inside a wall")
        hits = raycaster.cast(np.broadcast_to(s, probe.shape), probe)
        escape = float(np.mean(~hits.hit[level]))
        if escape > 0.5:
            raise SceneError(f"{where} is outside the building: {escape:.0%} of level rays escape")
        back = np.einsum("ij,ij->i", probe[hits.hit], hits.normal[hits.hit]) > 0
        if check_backfaces and np.mean(back) > 0.5:
            raise SceneError(f"{where} is inside a wall or solid: {np.mean(back):.0%} of rays hit surfaces from behind")
    return stations


def _scan_directions(cfg: ScannerConfig) -> FloatArray:
    step = np.deg2rad(cfg.angular_step_deg)
    n_az = round(float(2 * np.pi / step))
    az = np.arange(n_az) * (2 * np.pi / n_az)
    el_lo, el_hi = np.deg2rad(cfg.min_elevation_deg), np.deg2rad(cfg.max_elevation_deg)
    el = el_lo + step * (np.arange(int(np.floor((el_hi - el_lo) / step)) + 1))
    ce, se = np.cos(el), np.sin(el)
    return np.column_stack([
        (ce[:, None] * np.cos(az)[None, :]).ravel(),
        (ce[:, None] * np.sin(az)[None, :]).ravel(),
        np.repeat(se, n_az),
    ])


def thin_to_spacing(points_m: FloatArray, spacing_m: float) -> npt.NDArray[np.int64]:
    """Indices keeping, per ``spacing_m`` voxel, the point nearest the voxel centre (sorted)."""
    if spacing_m <= 0 or len(points_m) == 0:
        return np.arange(len(points_m))
    scaled = (points_m - points_m.min(axis=0)).astype(np.float32) / np.float32(spacing_m)
    cell = np.floor(scaled)
    frac = scaled - cell - np.float32(0.5)
    offset = np.einsum("ij,ij->i", frac, frac)
    cell_i = cell.astype(np.int64)
    dims = cell_i.max(axis=0) + 1
    key = (cell_i[:, 0] * dims[1] + cell_i[:, 1]) * dims[2] + cell_i[:, 2]
    rank = np.minimum(offset * np.float32(1023 / 0.75), 1023).astype(np.int64)
    order = np.argsort(key * 1024 + rank)
    sorted_key = key[order]
    first = np.ones(len(order), dtype=bool)
    first[1:] = sorted_key[1:] != sorted_key[:-1]
    return np.sort(order[first])


def simulate_survey(
    raycaster: MeshRaycaster,
    stations_m: npt.ArrayLike,
    cfg: ScannerConfig,
    *,
    seed: int = 0,
    albedo: npt.ArrayLike | None = None,
    chunk_rays: int = 1_000_000,
) -> Survey:
    """Scan from every station and merge the returns; ``albedo`` is per triangle (0..1)."""
    stations = np.asarray(stations_m, dtype=np.float64).reshape(-1, 3)
    directions = _scan_directions(cfg)
    rng = np.random.default_rng([seed, 7])
    reflect = None if albedo is None else np.asarray(albedo, dtype=np.float64)
    cos_max = np.cos(np.deg2rad(cfg.max_incidence_deg))
    points, station_of, intensity = [], [], []
    cast_s = 0.0
    for k, origin in enumerate(stations):
        for start in range(0, len(directions), chunk_rays):
            d = directions[start:start + chunk_rays]
            t0 = time.perf_counter()
            hits = raycaster.cast(origin[None, :], d, cfg.max_range_m)
            cast_s += time.perf_counter() - t0
            cos_inc = np.abs(np.einsum("ij,ij->i", d, hits.normal))
            keep = hits.hit & (hits.distance_m >= cfg.min_range_m) & (cos_inc >= cos_max)
            r = hits.distance_m[keep]
            noise = rng.normal(0.0, cfg.range_noise_m, len(d))[keep] if cfg.range_noise_m > 0 else 0.0
            points.append(origin + d[keep] * (r + noise)[:, None])
            rho = 0.5 if reflect is None else reflect[hits.triangle_id[keep]]
            value = rho * cos_inc[keep] / (1.0 + (r / 25.0) ** 2)
            intensity.append(np.clip(value, 0.0, 1.0).astype(np.float32))
            station_of.append(np.full(int(keep.sum()), k, dtype=np.int32))
    all_points = np.vstack(points) if points else np.zeros((0, 3))
    all_station = np.concatenate(station_of) if station_of else np.zeros(0, np.int32)
    all_intensity = np.concatenate(intensity) if intensity else np.zeros(0, np.float32)
    keep_idx = thin_to_spacing(all_points, cfg.spacing_m)
    return Survey(
        points_m=all_points[keep_idx], station=all_station[keep_idx], intensity=all_intensity[keep_idx],
        rays_cast=len(directions) * len(stations), raw_returns=len(all_points), cast_s=cast_s,
    )
