"""Triangle-soup builder for procedural interiors: oriented rectangles, boxes, cylinders, vaults.

Every primitive is emitted with its normals facing the free space of the building (inward for
the shell, outward for solids), which the truth's interior test relies on.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from enum import IntEnum
from itertools import pairwise

import numpy as np
import numpy.typing as npt

__all__ = ["ALBEDO", "Material", "MeshBuilder"]

FloatArray = npt.NDArray[np.float64]


class Material(IntEnum):
    """Material codes stored per triangle; they drive the survey's intensity."""

    FLOOR = 0
    PLASTER = 1
    STONE = 2
    WOOD = 3
    VAULT = 4


#: Diffuse reflectance of each material (dimensionless, 0..1).
ALBEDO = np.array([0.35, 0.80, 0.55, 0.25, 0.70], dtype=np.float64)


def _face_normals(vertices: FloatArray, faces: npt.NDArray[np.int64]) -> FloatArray:
    tri = vertices[faces]
    return np.cross(tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0])


class MeshBuilder:
    """Accumulates oriented triangles with a material per triangle, then merges them."""

    def __init__(self) -> None:
        self._vertices: list[FloatArray] = []
        self._faces: list[npt.NDArray[np.int64]] = []
        self._materials: list[npt.NDArray[np.uint8]] = []
        self._count = 0

    def add(
        self,
        vertices: npt.ArrayLike,
        faces: npt.ArrayLike,
        material: int,
        facing: Callable[[FloatArray], FloatArray],
    ) -> None:
        """Add triangles, flipping any whose normal disagrees with ``facing(centroids)``."""
        v = np.asarray(vertices, dtype=np.float64).reshape(-1, 3)
        f = np.asarray(faces, dtype=np.int64).reshape(-1, 3).copy()
        centroids = v[f].mean(axis=1)
        flip = np.einsum("ij,ij->i", _face_normals(v, f), facing(centroids)) < 0
        f[flip] = f[flip][:, ::-1]
        self._vertices.append(v)
        self._faces.append(f + self._count)
        self._materials.append(np.full(len(f), material, dtype=np.uint8))
        self._count += len(v)

    def rect(
        self,
        origin: npt.ArrayLike,
        u: npt.ArrayLike,
        v: npt.ArrayLike,
        normal: npt.ArrayLike,
        material: int,
        openings: Iterable[tuple[float, float, float, float]] = (),
    ) -> None:
        """Rectangle ``origin + s*u + t*v`` (s, t in 0..1) facing ``normal``, minus openings.

        Openings are ``(s0, s1, t0, t1)`` fractions; the rest is split into grid cells.
        """
        o, uu, vv = (np.asarray(x, dtype=np.float64) for x in (origin, u, v))
        holes = list(openings)
        s_cuts = sorted({0.0, 1.0, *(c for h in holes for c in h[:2])})
        t_cuts = sorted({0.0, 1.0, *(c for h in holes for c in h[2:])})
        verts: list[FloatArray] = []
        for s0, s1 in pairwise(s_cuts):
            for t0, t1 in pairwise(t_cuts):
                sm, tm = (s0 + s1) / 2, (t0 + t1) / 2
                if any(h[0] < sm < h[1] and h[2] < tm < h[3] for h in holes):
                    continue
                verts += [o + s0 * uu + t0 * vv, o + s1 * uu + t0 * vv,
                          o + s1 * uu + t1 * vv, o + s0 * uu + t1 * vv]
        if not verts:
            return
        n_cells = len(verts) // 4
        base = 4 * np.arange(n_cells)[:, None]
        faces = np.vstack([base + np.array([0, 1, 2]), base + np.array([0, 2, 3])])
        direction = np.asarray(normal, dtype=np.float64)
        self.add(np.array(verts), faces, material, lambda c: np.broadcast_to(direction, c.shape))

    def box(
        self,
        lo: Sequence[float],
        hi: Sequence[float],
        material: int,
        skip: Iterable[str] = (),
    ) -> None:
        """Axis-aligned box with outward faces; ``skip`` names faces to omit ("-x" ... "+z")."""
        lo_a, hi_a = np.asarray(lo, dtype=np.float64), np.asarray(hi, dtype=np.float64)
        size = hi_a - lo_a
        omitted = set(skip)
        for axis in range(3):
            a, b = [k for k in range(3) if k != axis]
            for sign, name in ((-1.0, "-"), (1.0, "+")):
                if f"{name}{'xyz'[axis]}" in omitted:
                    continue
                origin = lo_a.copy()
                if sign > 0:
                    origin[axis] = hi_a[axis]
                u = np.zeros(3)
                v = np.zeros(3)
                u[a], v[b] = size[a], size[b]
                n = np.zeros(3)
                n[axis] = sign
                self.rect(origin, u, v, n, material)

    def cylinder(
        self,
        center_xy: Sequence[float],
        radius_m: float,
        z0_m: float,
        z1_m: float,
        material: int,
        *,
        segments: int = 24,
        outward: bool = True,
        theta_rad: tuple[float, float] = (0.0, 2 * np.pi),
        cap_bottom: bool = False,
        cap_top: bool = False,
        z_rings: int = 1,
    ) -> None:
        """Vertical cylinder (or arc of one) about ``center_xy``, facing out or toward its axis."""
        cx, cy = float(center_xy[0]), float(center_xy[1])
        full = np.isclose(theta_rad[1] - theta_rad[0], 2 * np.pi)
        count = segments if full else segments + 1
        theta = theta_rad[0] + (theta_rad[1] - theta_rad[0]) * np.arange(count) / segments
        zs = np.linspace(z0_m, z1_m, z_rings + 1)
        ring = np.column_stack([cx + radius_m * np.cos(theta), cy + radius_m * np.sin(theta)])
        verts = np.vstack([np.column_stack([ring, np.full(count, z)]) for z in zs])
        faces = []
        for r in range(z_rings):
            for i in range(segments):
                j = (i + 1) % count
                a, b, c, d = r * count + i, r * count + j, (r + 1) * count + j, (r + 1) * count + i
                faces += [[a, b, c], [a, c, d]]
        sign = 1.0 if outward else -1.0

        def facing(c: FloatArray) -> FloatArray:
            out = c.copy()
            out[:, 0] -= cx
            out[:, 1] -= cy
            out[:, 2] = 0.0
            return sign * out

        self.add(verts, faces, material, facing)
        for flag, z, nz in ((cap_bottom, z0_m, -1.0), (cap_top, z1_m, 1.0)):
            if flag:
                self.disc(center_xy, radius_m, z, (0.0, 0.0, nz * sign), material,
                          segments=segments, theta_rad=theta_rad)

    def disc(
        self,
        center_xy: Sequence[float],
        radius_m: float,
        z_m: float,
        normal: Sequence[float],
        material: int,
        *,
        segments: int = 24,
        theta_rad: tuple[float, float] = (0.0, 2 * np.pi),
    ) -> None:
        """Horizontal disc (or sector) fan at height ``z_m`` facing ``normal``."""
        theta = theta_rad[0] + (theta_rad[1] - theta_rad[0]) * np.arange(segments + 1) / segments
        rim = np.column_stack([center_xy[0] + radius_m * np.cos(theta),
                               center_xy[1] + radius_m * np.sin(theta), np.full(segments + 1, z_m)])
        verts = np.vstack([[center_xy[0], center_xy[1], z_m], rim])
        faces = [[0, i + 1, i + 2] for i in range(segments)]
        direction = np.asarray(normal, dtype=np.float64)
        self.add(verts, faces, material, lambda c: np.broadcast_to(direction, c.shape))

    def extrude_x(
        self,
        profile_yz: FloatArray,
        x0_m: float,
        x1_m: float,
        material: int,
        inside_yz: Sequence[float],
        *,
        x_segments: int = 1,
    ) -> None:
        """Extrude an open (y, z) polyline along x, facing the point ``inside_yz`` of each section."""
        xs = np.linspace(x0_m, x1_m, x_segments + 1)
        n = len(profile_yz)
        verts = np.vstack([np.column_stack([np.full(n, x), profile_yz]) for x in xs])
        faces = []
        for k in range(x_segments):
            for i in range(n - 1):
                a, b, c, d = k * n + i, k * n + i + 1, (k + 1) * n + i + 1, (k + 1) * n + i
                faces += [[a, b, c], [a, c, d]]
        iy, iz = float(inside_yz[0]), float(inside_yz[1])

        def facing(c: FloatArray) -> FloatArray:
            return np.column_stack([np.zeros(len(c)), iy - c[:, 1], iz - c[:, 2]])

        self.add(verts, faces, material, facing)

    def strip_x(
        self,
        x_m: float,
        y: FloatArray,
        z_low: FloatArray,
        z_high: FloatArray,
        normal_x: float,
        material: int,
    ) -> None:
        """Vertical wall in the plane ``x = x_m`` between two curves ``z_low(y) <= z_high(y)``."""
        keep = z_high - z_low > 1e-6
        if not np.any(keep):
            return
        n = len(y)
        verts = np.vstack([np.column_stack([np.full(n, x_m), y, z_low]),
                           np.column_stack([np.full(n, x_m), y, z_high])])
        faces = []
        for i in range(n - 1):
            if keep[i] or keep[i + 1]:
                faces += [[i, i + 1, n + i + 1], [i, n + i + 1, n + i]]
        direction = np.array([normal_x, 0.0, 0.0])
        self.add(verts, faces, material, lambda c: np.broadcast_to(direction, c.shape))

    def half_dome(
        self,
        center: Sequence[float],
        radius_m: float,
        material: int,
        *,
        segments: int = 24,
        rings: int = 8,
    ) -> None:
        """Quarter sphere over ``x >= center.x``, ``z >= center.z``, facing its centre (apse)."""
        c = np.asarray(center, dtype=np.float64)
        phi = -np.pi / 2 + np.pi * np.arange(segments + 1) / segments
        elev = (np.pi / 2) * np.arange(rings + 1) / rings
        verts = []
        for e in elev[:-1]:
            verts.append(np.column_stack([c[0] + radius_m * np.cos(e) * np.cos(phi),
                                          c[1] + radius_m * np.cos(e) * np.sin(phi),
                                          np.full(segments + 1, c[2] + radius_m * np.sin(e))]))
        verts.append(c[None, :] + [0.0, 0.0, radius_m])
        v = np.vstack(verts)
        apex = len(v) - 1
        faces = []
        m = segments + 1
        for r in range(rings - 1):
            for i in range(segments):
                a, b, cc, d = r * m + i, r * m + i + 1, (r + 1) * m + i + 1, (r + 1) * m + i
                faces += [[a, b, cc], [a, cc, d]]
        top = (rings - 1) * m
        faces += [[top + i, top + i + 1, apex] for i in range(segments)]
        self.add(v, faces, material, lambda cent: c[None, :] - cent)

    def build(self) -> tuple[FloatArray, npt.NDArray[np.int64], npt.NDArray[np.uint8]]:
        """Merged ``(vertices_m, triangles, material)`` with duplicate vertices welded."""
        vertices = np.vstack(self._vertices)
        faces = np.vstack(self._faces)
        materials = np.concatenate(self._materials)
        rounded = np.round(vertices, 6)
        unique, inverse = np.unique(rounded, axis=0, return_inverse=True)
        faces = inverse.reshape(-1)[faces]
        area2 = np.linalg.norm(_face_normals(unique, faces), axis=1)
        keep = area2 > 1e-10
        return unique, faces[keep], materials[keep]
