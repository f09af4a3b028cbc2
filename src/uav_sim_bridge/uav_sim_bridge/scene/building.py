"""Procedural historical interiors (church, hall, chapel) from a seed: metres, z up, map ENU.

The nave runs along +x from the west wall at ``x = 0``; its axis is ``y = 0``; the floor is
``z = 0``. A plan (:class:`BuildingPlan`) is drawn from the seed, then meshed by
:func:`build_building`, which also proposes TLS stations and a take-off spawn.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import asdict, dataclass

import numpy as np
import numpy.typing as npt
import trimesh

from uav_sim_bridge.scene.errors import SceneError
from uav_sim_bridge.scene.geometry import Material, MeshBuilder

__all__ = ["KINDS", "Building", "BuildingPlan", "build_building", "plan_building"]

KINDS = ("church", "hall", "chapel")
SCANNER_HEIGHT_M = 1.5


@dataclass(frozen=True)
class BuildingPlan:
    """Every dimension of one interior, in metres; drawn by :func:`plan_building`."""

    kind: str
    seed: int
    nave_length_m: float
    nave_width_m: float
    aisle_width_m: float
    aisle_height_m: float
    pillar_height_m: float
    springline_m: float
    vault: str
    pointed_ratio: float
    apse: bool
    pillar_shape: str
    pillar_radius_m: float
    bay_m: float
    gallery_depth_m: float
    gallery_height_m: float
    cornice_depth_m: float
    niche_bays: tuple[int, ...]
    niche_depth_m: float
    niche_width_m: float
    niche_height_m: float
    niche_sill_m: float
    pew_rows: int
    pew_pitch_m: float
    furniture: str

    def __post_init__(self) -> None:
        if self.kind not in KINDS:
            raise SceneError(f"unknown building kind {self.kind!r}; choose one of {', '.join(KINDS)}")

    @property
    def half_width_m(self) -> float:
        """Distance from the axis to the outer side wall."""
        return self.nave_width_m / 2 + (self.arcade_m + self.aisle_width_m if self.aisle_width_m > 0 else 0.0)

    @property
    def arcade_m(self) -> float:
        """Thickness of the arcade wall carried by the pillars (0 without aisles)."""
        return 1.8 * self.pillar_radius_m if self.aisle_width_m > 0 else 0.0

    @property
    def pillar_x_m(self) -> npt.NDArray[np.float64]:
        """x of the arcade pillars (one row each side)."""
        if self.aisle_width_m <= 0:
            return np.zeros(0)
        start = self.gallery_depth_m + self.bay_m * 0.75
        count = int(np.floor((self.nave_length_m - 1.0 - start) / self.bay_m)) + 1
        return np.asarray(start + self.bay_m * np.arange(max(count, 0)), dtype=np.float64)

    def vault_profile(self, y: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Height of the nave ceiling over ``y`` (|y| <= half nave width)."""
        r = self.nave_width_m / 2
        yy = np.clip(np.abs(y), 0.0, r)
        if self.vault == "flat":
            return np.full_like(yy, self.springline_m)
        if self.vault == "barrel":
            return self.springline_m + np.sqrt(np.maximum(r * r - yy * yy, 0.0))
        rho = self.pointed_ratio * self.nave_width_m
        centre = -r + rho
        return self.springline_m + np.sqrt(np.maximum(rho * rho - (-yy - centre) ** 2, 0.0))


@dataclass(frozen=True)
class Building:
    """A meshed interior with suggested TLS stations and a free take-off spawn (map ENU)."""

    plan: BuildingPlan
    vertices_m: npt.NDArray[np.float64]
    triangles: npt.NDArray[np.int64]
    material: npt.NDArray[np.uint8]
    stations_m: npt.NDArray[np.float64]
    spawn_m: npt.NDArray[np.float64]

    def to_trimesh(self) -> trimesh.Trimesh:
        """The mesh as a :class:`trimesh.Trimesh` (no processing, order kept)."""
        return trimesh.Trimesh(self.vertices_m, self.triangles, process=False)

    def plan_dict(self) -> dict[str, object]:
        """The plan as JSON-ready values."""
        return {k: (list(v) if isinstance(v, tuple) else v) for k, v in asdict(self.plan).items()}


def plan_building(kind: str, seed: int) -> BuildingPlan:
    """Draw the dimensions and features of a ``kind`` interior from ``seed``."""
    if kind not in KINDS:
        raise SceneError(f"unknown building kind {kind!r}; choose one of {', '.join(KINDS)}")
    rng = np.random.default_rng([seed, KINDS.index(kind)])
    u = lambda lo, hi: round(float(rng.uniform(lo, hi)), 2)  # noqa: E731
    if kind == "chapel":
        length, width = u(9.0, 11.0), u(5.5, 6.5)
        aisle, aisle_h, pillar_h = 0.0, 0.0, 0.0
        spring = u(4.0, 4.6)
        bay = length / 3
        gallery_d, gallery_h = 0.0, 0.0
        rows, pitch = 3, 1.0
    else:
        length = u(24.0, 36.0) if kind == "church" else u(20.0, 30.0)
        width = u(8.0, 11.0)
        aisle = u(3.2, 4.5)
        aisle_h = u(5.5, 7.0)
        pillar_h = round(aisle_h - u(0.9, 1.5), 2)
        spring = round(aisle_h + u(2.0, 4.0), 2)
        bay = u(4.4, 5.4)
        gallery_d = u(2.6, 3.6)
        gallery_h = round(min(u(3.0, 3.8), pillar_h - 1.6), 2)
        rows = int(rng.integers(5, 9))
        pitch = u(1.15, 1.35)
    vault = "flat" if kind == "hall" else str(rng.choice(["barrel", "pointed"]))
    n_bays = max(int((length - gallery_d - 1.75) // bay), 1)
    niche_bays = tuple(int(b) for b in np.flatnonzero(rng.random(2 * n_bays) < 0.45))
    return BuildingPlan(
        kind=kind, seed=int(seed), nave_length_m=length, nave_width_m=width, aisle_width_m=aisle,
        aisle_height_m=aisle_h, pillar_height_m=pillar_h, springline_m=spring, vault=vault,
        pointed_ratio=u(0.62, 0.8), apse=kind != "hall",
        pillar_shape=str(rng.choice(["round", "square"])), pillar_radius_m=u(0.35, 0.5),
        bay_m=round(bay, 2), gallery_depth_m=gallery_d, gallery_height_m=gallery_h,
        cornice_depth_m=u(0.25, 0.4), niche_bays=niche_bays, niche_depth_m=u(0.3, 1.0),
        niche_width_m=u(0.9, 1.6), niche_height_m=u(1.6, 2.4), niche_sill_m=u(0.5, 1.0),
        pew_rows=rows, pew_pitch_m=pitch, furniture="tables" if kind == "hall" else "pews",
    )


def _niche_openings(plan: BuildingPlan, side: int, wall_len: float, wall_h: float) -> list[tuple[float, float, float, float]]:
    """Niche rectangles (x0, x1, z0, z1) in metres on the outer wall of one side (0 or 1)."""
    n_bays = max(int((plan.nave_length_m - plan.gallery_depth_m - 1.75) // plan.bay_m), 1)
    out = []
    for b in plan.niche_bays:
        if b // n_bays != side:
            continue
        xc = plan.gallery_depth_m + plan.bay_m * (b % n_bays + 1.25)
        x0, x1 = xc - plan.niche_width_m / 2, xc + plan.niche_width_m / 2
        z0 = plan.niche_sill_m
        z1 = min(z0 + plan.niche_height_m, wall_h - 0.4)
        if x0 > 0.3 and x1 < wall_len - 0.3 and z1 > z0 + 0.3:
            out.append((x0, x1, z0, z1))
    return out


def _side_wall(mb: MeshBuilder, plan: BuildingPlan, side: int, y_wall: float, height: float) -> None:
    """Outer wall at ``y = y_wall`` facing the axis, with its niches recessed outward."""
    length = plan.nave_length_m
    sign = 1.0 if y_wall > 0 else -1.0
    niches = _niche_openings(plan, side, length, height)
    fractions = [(x0 / length, x1 / length, z0 / height, z1 / height) for x0, x1, z0, z1 in niches]
    mb.rect((0, y_wall, 0), (length, 0, 0), (0, 0, height), (0, -sign, 0), Material.PLASTER, fractions)
    d = plan.niche_depth_m
    yb = y_wall + sign * d
    for x0, x1, z0, z1 in niches:
        w, h = x1 - x0, z1 - z0
        mb.rect((x0, yb, z0), (w, 0, 0), (0, 0, h), (0, -sign, 0), Material.STONE)
        mb.rect((x0, y_wall, z0), (0, sign * d, 0), (0, 0, h), (1, 0, 0), Material.STONE)
        mb.rect((x1, y_wall, z0), (0, sign * d, 0), (0, 0, h), (-1, 0, 0), Material.STONE)
        mb.rect((x0, y_wall, z0), (w, 0, 0), (0, sign * d, 0), (0, 0, 1), Material.STONE)
        mb.rect((x0, y_wall, z1), (w, 0, 0), (0, sign * d, 0), (0, 0, -1), Material.STONE)


def _pillar(mb: MeshBuilder, plan: BuildingPlan, x: float, y: float, top: float) -> None:
    r = plan.pillar_radius_m
    if plan.pillar_shape == "round":
        mb.cylinder((x, y), r, 0.3, top - 0.3, Material.STONE, segments=20)
    else:
        mb.box((x - r, y - r, 0.3), (x + r, y + r, top - 0.3), Material.STONE, skip=("-z", "+z"))
    b = r + 0.12
    mb.box((x - b, y - b, 0.0), (x + b, y + b, 0.3), Material.STONE, skip=("-z",))
    half_t = plan.arcade_m / 2
    mb.box((x - b, y - half_t, top - 0.3), (x + b, y + half_t, top), Material.STONE, skip=("+z",))


def _pew(mb: MeshBuilder, x0: float, y0: float, y1: float) -> None:
    """A closed block pew (seat and backrest) standing on the floor, facing -x."""
    w = y1 - y0
    seat, back, h_seat, h_back = 0.45, 0.07, 0.45, 0.95
    m = Material.WOOD
    mb.rect((x0, y0, 0), (0, w, 0), (0, 0, h_seat), (-1, 0, 0), m)
    mb.rect((x0, y0, h_seat), (seat, 0, 0), (0, w, 0), (0, 0, 1), m)
    mb.rect((x0 + seat, y0, h_seat), (0, w, 0), (0, 0, h_back - h_seat), (-1, 0, 0), m)
    mb.rect((x0 + seat, y0, h_back), (back, 0, 0), (0, w, 0), (0, 0, 1), m)
    mb.rect((x0 + seat + back, y0, 0), (0, w, 0), (0, 0, h_back), (1, 0, 0), m)
    for y, ny in ((y0, -1.0), (y1, 1.0)):
        mb.rect((x0, y, 0), (seat, 0, 0), (0, 0, h_seat), (0, ny, 0), m)
        mb.rect((x0 + seat, y, 0), (back, 0, 0), (0, 0, h_back), (0, ny, 0), m)


def _table(mb: MeshBuilder, x: float, y: float) -> None:
    """A table: a top slab on four legs (its underside is a typical survey hole)."""
    m = Material.WOOD
    mb.box((x - 0.9, y - 0.45, 0.72), (x + 0.9, y + 0.45, 0.78), m)
    for dx in (-0.8, 0.75):
        for dy in (-0.38, 0.33):
            mb.box((x + dx, y + dy, 0.0), (x + dx + 0.05, y + dy + 0.05, 0.72), m, skip=("-z", "+z"))


def build_building(plan: BuildingPlan) -> Building:
    """Mesh ``plan`` and propose survey stations and a spawn point."""
    mb = MeshBuilder()
    length, half_nave = plan.nave_length_m, plan.nave_width_m / 2
    hw = plan.half_width_m
    aisles = plan.aisle_width_m > 0
    wall_top = plan.aisle_height_m if aisles else plan.springline_m
    spring = plan.springline_m
    ny = 48
    y = np.linspace(-half_nave, half_nave, ny + 1)
    z_vault = plan.vault_profile(y)

    mb.rect((0, -hw, 0), (length, 0, 0), (0, 2 * hw, 0), (0, 0, 1), Material.FLOOR)
    _side_wall(mb, plan, 1, hw, wall_top)
    _side_wall(mb, plan, 0, -hw, wall_top)
    if aisles:
        t = plan.arcade_m
        for s in (1.0, -1.0):
            inner, outer = s * half_nave, s * (half_nave + t)
            mb.rect((0, outer, wall_top), (length, 0, 0), (0, s * plan.aisle_width_m, 0), (0, 0, -1), Material.PLASTER)
            mb.rect((0, inner, plan.pillar_height_m), (length, 0, 0), (0, 0, spring - plan.pillar_height_m), (0, -s, 0), Material.PLASTER)
            mb.rect((0, inner, plan.pillar_height_m), (length, 0, 0), (0, outer - inner, 0), (0, 0, -1), Material.STONE)
            mb.rect((0, outer, plan.pillar_height_m), (length, 0, 0), (0, 0, wall_top - plan.pillar_height_m), (0, s, 0), Material.PLASTER)
            for x in plan.pillar_x_m:
                _pillar(mb, plan, float(x), s * (half_nave + t / 2), plan.pillar_height_m)
    # vault (or flat ceiling) over the nave
    profile = np.column_stack([y, z_vault])
    mb.extrude_x(profile, 0.0, length, Material.VAULT, (0.0, spring), x_segments=max(int(length / 2), 1))
    # west wall
    mb.rect((0, -hw, 0), (0, 2 * hw, 0), (0, 0, wall_top), (1, 0, 0), Material.PLASTER)
    if aisles:
        t = plan.arcade_m
        mb.rect((0, -half_nave - t, wall_top), (0, 2 * (half_nave + t), 0), (0, 0, spring - wall_top), (1, 0, 0), Material.PLASTER)
    mb.strip_x(0.0, y, np.full_like(y, spring), z_vault, 1.0, Material.PLASTER)
    # east end
    if aisles:
        for s in (1.0, -1.0):
            mb.rect((length, s * half_nave, 0), (0, s * (hw - half_nave), 0), (0, 0, wall_top), (-1, 0, 0), Material.PLASTER)
    if plan.apse:
        r = half_nave
        mb.disc((length, 0.0), r, 0.0, (0, 0, 1), Material.FLOOR, segments=32, theta_rad=(-np.pi / 2, np.pi / 2))
        mb.cylinder((length, 0.0), r, 0.0, spring, Material.PLASTER, segments=32, outward=False,
                    theta_rad=(-np.pi / 2, np.pi / 2), z_rings=2)
        mb.half_dome((length, 0.0, spring), r, Material.VAULT, segments=32, rings=8)
        z_dome = spring + np.sqrt(np.maximum(r * r - y * y, 0.0))
        mb.strip_x(length, y, z_dome, z_vault, -1.0, Material.PLASTER)
        _apse_cornice(mb, plan, r)
    else:
        mb.rect((length, -hw, 0), (0, 2 * hw, 0), (0, 0, wall_top), (-1, 0, 0), Material.PLASTER)
        if aisles:
            t = plan.arcade_m
            mb.rect((length, -half_nave - t, wall_top), (0, 2 * (half_nave + t), 0), (0, 0, spring - wall_top), (-1, 0, 0), Material.PLASTER)
        mb.strip_x(length, y, np.full_like(y, spring), z_vault, -1.0, Material.PLASTER)
    _nave_cornices(mb, plan)
    if plan.gallery_depth_m > 0:
        _gallery(mb, plan)
    stations = _furnish(mb, plan)
    vertices, triangles, material = mb.build()
    spawn = np.array([max(plan.gallery_depth_m, 0.0) + 1.2, 0.0, 0.0])
    return Building(plan, vertices, triangles, material, stations, spawn)


def _nave_cornices(mb: MeshBuilder, plan: BuildingPlan) -> None:
    """Cornice segments at the springline, interrupted by wall shafts above each pillar."""
    half_nave, spring, c = plan.nave_width_m / 2, plan.springline_m, plan.cornice_depth_m
    shafts = list(plan.pillar_x_m) if len(plan.pillar_x_m) else list(plan.bay_m * np.arange(1, 3))
    cuts = [0.0] + [x for s in shafts for x in (s - 0.25, s + 0.25)] + [plan.nave_length_m]
    # under a flat ceiling the shafts die into it and the cornice runs 1.2 m lower
    flat = plan.vault == "flat"
    shaft_top = spring if flat else spring + 0.5
    cornice_top = spring - 1.2 if flat else spring
    for s in (1.0, -1.0):
        wall = s * half_nave
        front = s * (half_nave - c)
        for x0, x1 in zip(cuts[0::2], cuts[1::2], strict=True):
            if x1 - x0 < 0.2:
                continue
            lo = (x0, min(wall, front), cornice_top - 0.35)
            hi = (x1, max(wall, front), cornice_top)
            mb.box(lo, hi, Material.STONE, skip=("+y" if s > 0 else "-y",))
        bottom = plan.pillar_height_m if plan.aisle_width_m > 0 else 0.0
        for x in shafts:
            lo = (x - 0.25, min(wall, s * (half_nave - c - 0.12)), bottom)
            hi = (x + 0.25, max(wall, s * (half_nave - c - 0.12)), shaft_top)
            mb.box(lo, hi, Material.STONE, skip=("+y" if s > 0 else "-y", "-z", *(("+z",) if flat else ())))


def _apse_cornice(mb: MeshBuilder, plan: BuildingPlan, r: float) -> None:
    """A ring ledge around the apse at the springline."""
    length, spring, c = plan.nave_length_m, plan.springline_m, plan.cornice_depth_m
    arc = (-np.pi / 2, np.pi / 2)
    mb.cylinder((length, 0.0), r - c, spring - 0.35, spring, Material.STONE, segments=32, outward=False, theta_rad=arc)
    for z, nz in ((spring, 1.0), (spring - 0.35, -1.0)):
        theta = arc[0] + (arc[1] - arc[0]) * np.arange(33) / 32
        outer = np.column_stack([length + r * np.cos(theta), r * np.sin(theta), np.full(33, z)])
        inner = np.column_stack([length + (r - c) * np.cos(theta), (r - c) * np.sin(theta), np.full(33, z)])
        verts = np.vstack([outer, inner])
        faces = [[i, i + 1, 33 + i + 1] for i in range(32)] + [[i, 33 + i + 1, 33 + i] for i in range(32)]
        mb.add(verts, faces, Material.STONE, _constant_facing(np.array([0.0, 0.0, nz])))
    for yy in (-1.0, 1.0):
        mb.rect((length, yy * r, spring - 0.35), (0, -yy * c, 0), (0, 0, 0.35), (-1, 0, 0), Material.STONE)


def _constant_facing(direction: npt.NDArray[np.float64]) -> Callable[[npt.NDArray[np.float64]], npt.NDArray[np.float64]]:
    def facing(centroids: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        return np.broadcast_to(direction, centroids.shape)

    return facing


def _gallery(mb: MeshBuilder, plan: BuildingPlan) -> None:
    """West gallery: a slab on two columns with a parapet."""
    d, h, half = plan.gallery_depth_m, plan.gallery_height_m, plan.nave_width_m / 2
    mb.box((0.0, -half, h), (d, half, h + 0.3), Material.STONE, skip=("-x",))
    mb.box((d - 0.15, -half, h + 0.3), (d, half, h + 1.3), Material.STONE, skip=("-z",))
    for yc in (-half / 2, half / 2):
        mb.cylinder((d - 0.45, yc), 0.18, 0.0, h, Material.STONE, segments=16)


def _furnish(mb: MeshBuilder, plan: BuildingPlan) -> npt.NDArray[np.float64]:
    """Pews or tables, altar and pulpit; returns the suggested survey stations."""
    length, half_nave = plan.nave_length_m, plan.nave_width_m / 2
    rng = np.random.default_rng([plan.seed, 99])
    x_first = plan.gallery_depth_m + 2.0
    if plan.furniture == "pews":
        for i in range(plan.pew_rows):
            x0 = x_first + i * plan.pew_pitch_m
            if x0 + 0.6 > length - 3.0:
                break
            _pew(mb, x0, -half_nave + 0.5, -0.9)
            _pew(mb, x0, 0.9, half_nave - 0.5)
    else:
        for i in range(plan.pew_rows // 2):
            x = x_first + 1.0 + 2.6 * i
            if x + 1.0 > length - 4.0:
                break
            for yc in (-half_nave / 2 - 0.3, half_nave / 2 + 0.3):
                _table(mb, x, yc)
        mb.box((length - 3.0, -half_nave, 0.0), (length, half_nave, 0.8), Material.WOOD, skip=("-z", "+x"))
    if plan.apse:
        r = half_nave
        mb.box((length - 0.6, -r * 0.75, 0.0), (length + r * 0.55, r * 0.75, 0.25), Material.STONE, skip=("-z",))
        mb.box((length + 0.3, -1.0, 0.25), (length + 1.2, 1.0, 1.25), Material.STONE, skip=("-z",))
    pulpit_x = float(plan.pillar_x_m[len(plan.pillar_x_m) // 2]) if len(plan.pillar_x_m) else length * 0.6
    py = half_nave - 0.85
    mb.cylinder((pulpit_x, py), 0.12, 0.0, 1.3, Material.WOOD, segments=12)
    mb.cylinder((pulpit_x, py), 0.5, 1.3, 2.3, Material.WOOD, segments=20, cap_bottom=True, cap_top=True)
    mb.cylinder((pulpit_x, py), 0.75, 3.4, 3.5, Material.WOOD, segments=20, cap_bottom=True, cap_top=True)

    z = SCANNER_HEIGHT_M
    stations = []
    end = length - (1.6 if plan.apse else 4.2)
    n_nave = max(int(np.ceil((end - x_first) / 8.5)), 1) + 1
    for x in np.linspace(x_first - 0.6, end, n_nave):
        stations.append([x + rng.uniform(-0.3, 0.3), rng.uniform(-0.2, 0.2), z])
    if plan.apse:
        stations.append([length + 0.775 * half_nave, rng.uniform(-0.3, 0.3), z])
    if plan.furniture == "tables":
        stations.append([length - 1.5, rng.uniform(-0.3, 0.3), 0.8 + z])  # on the stage
    if plan.aisle_width_m > 0:
        y_aisle = half_nave + plan.arcade_m + plan.aisle_width_m / 2
        n_aisle = max(int(np.ceil(length / 11.0)), 1)
        for side, shift in ((1.0, 0.3), (-1.0, 0.7)):
            for x in (np.arange(n_aisle) + shift) * (length / n_aisle):
                stations.append([x, side * (y_aisle + rng.uniform(-0.3, 0.3)), z])
    if plan.gallery_depth_m > 0:
        stations.append([plan.gallery_depth_m * 0.45, 0.0, plan.gallery_height_m + 0.3 + z])
    return np.asarray(np.round(np.array(stations, dtype=np.float64), 3), dtype=np.float64)
