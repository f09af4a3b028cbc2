"""Bounding rectangle of a hole in its plane and its split into sensor footprints (thesis 4.2.1-4.2.2)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np
import numpy.typing as npt

__all__ = ["Rectangle", "bounding_rectangle", "inside_polygon", "plane_basis", "split_rectangle"]

_UP = np.array([0.0, 0.0, 1.0])
_SIN_NEAR_HORIZONTAL = math.sin(math.radians(10.0))


@dataclass(frozen=True)
class Rectangle:
    """Rectangle in a hole plane: centre, in-plane unit axes ``u`` (horizontal) and ``v``, and
    ``normal`` pointing to the open side; half extents along ``u`` and ``v`` in metres.

    ``surface_m`` (K x 3, on the plane), when known, are the points of the hole's missing
    surface a viewpoint of this rectangle must see (see :mod:`scan_area_planner.hole_surface`).
    """

    center_m: npt.NDArray[np.float64]
    u_axis: npt.NDArray[np.float64]
    v_axis: npt.NDArray[np.float64]
    normal: npt.NDArray[np.float64]
    half_width_m: float
    half_height_m: float
    surface_m: npt.NDArray[np.float64] | None = field(default=None, compare=False, repr=False)

    @cached_property
    def corners_m(self) -> npt.NDArray[np.float64]:
        """The four corners, counter-clockwise seen from the open side: (-,-), (+,-), (+,+), (-,+)."""
        signs = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0]])
        return (
            self.center_m
            + signs[:, :1] * self.half_width_m * self.u_axis
            + signs[:, 1:] * self.half_height_m * self.v_axis
        )

    @cached_property
    def targets_m(self) -> npt.NDArray[np.float64]:
        """Points a viewpoint must see: ``surface_m`` when known, else the four corners and the centre (5 x 3)."""
        if self.surface_m is not None:
            return self.surface_m
        return np.vstack([self.corners_m, self.center_m])

    def distance_m(self, points_m: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Euclidean distance from each point to the (filled) rectangle."""
        local = self.to_local(np.atleast_2d(points_m))
        du = np.maximum(np.abs(local[:, 0]) - self.half_width_m, 0.0)
        dv = np.maximum(np.abs(local[:, 1]) - self.half_height_m, 0.0)
        return np.sqrt(du * du + dv * dv + local[:, 2] ** 2)

    def to_local(self, points_m: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Map ENU points to rectangle coordinates (along u, along v, height above the plane)."""
        return (points_m - self.center_m) @ self.basis.T

    @cached_property
    def basis(self) -> npt.NDArray[np.float64]:
        """Rows u, v, normal: local = (p - centre) @ basis.T, p = centre + local @ basis."""
        return np.stack([self.u_axis, self.v_axis, self.normal])


def plane_basis(normal: npt.NDArray[np.float64]) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64]]:
    """In-plane axes: ``u`` horizontal (``z x n``), ``v = n x u`` pointing up the plane.

    For a plane within 10 deg of horizontal ``u`` is the map x axis projected into the plane:
    the horizontal of a floor tilted by a fraction of a degree points anywhere, and would
    turn its rectangle off the building's axes.
    """
    n = normal / np.linalg.norm(normal)
    u = np.cross(_UP, n)
    if np.linalg.norm(u) < _SIN_NEAR_HORIZONTAL:
        x = np.array([1.0, 0.0, 0.0])
        u = x - (x @ n) * n
    u = u / np.linalg.norm(u)
    v = np.cross(n, u)
    return u, v / np.linalg.norm(v)


def bounding_rectangle(
    points_m: npt.NDArray[np.float64],
    plane_point_m: npt.NDArray[np.float64],
    normal: npt.NDArray[np.float64],
    *,
    min_size_m: float,
) -> Rectangle:
    """Axis-aligned (in the plane basis) rectangle around the points projected onto the plane.

    Extents thinner than ``min_size_m`` are widened to it about their middle.
    """
    n = normal / np.linalg.norm(normal)
    u, v = plane_basis(n)
    rel = points_m - plane_point_m
    pu, pv = rel @ u, rel @ v
    lo_u, hi_u, lo_v, hi_v = pu.min(), pu.max(), pv.min(), pv.max()
    center = plane_point_m + 0.5 * (lo_u + hi_u) * u + 0.5 * (lo_v + hi_v) * v
    return Rectangle(
        center_m=center,
        u_axis=u,
        v_axis=v,
        normal=n,
        half_width_m=max(0.5 * float(hi_u - lo_u), 0.5 * min_size_m),
        half_height_m=max(0.5 * float(hi_v - lo_v), 0.5 * min_size_m),
    )


def inside_polygon(points_uv: npt.NDArray[np.float64], polygon_uv: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
    """Even-odd test of 2-D points (M x 2) against a closed polygon (K x 2, last edge implied)."""
    x, y = points_uv[:, :1], points_uv[:, 1:]
    ax, ay = polygon_uv[:, 0], polygon_uv[:, 1]
    bx, by = np.roll(ax, -1), np.roll(ay, -1)
    straddles = (ay > y) != (by > y)
    with np.errstate(divide="ignore", invalid="ignore"):
        cross_x = ax + (y - ay) * (bx - ax) / (by - ay)
    return np.asarray(((straddles & (x < cross_x)).sum(axis=1) % 2) == 1)


def split_rectangle(
    rect: Rectangle,
    footprint_width_m: float,
    footprint_height_m: float,
    boundary_m: npt.NDArray[np.float64] | None = None,
) -> list[Rectangle]:
    """Tile ``rect`` into equal rectangles no larger than the footprint (thesis 4.2.2).

    With the hole's ordered ``boundary_m`` given, tiles that hold no boundary point strictly
    inside and whose centre and (inset) corners lie outside the boundary polygon are dropped:
    nothing to scan there.
    """
    nu = max(1, math.ceil(2.0 * rect.half_width_m / footprint_width_m - 1e-9))
    nv = max(1, math.ceil(2.0 * rect.half_height_m / footprint_height_m - 1e-9))
    tile_hw, tile_hh = rect.half_width_m / nu, rect.half_height_m / nv
    uv = None
    if boundary_m is not None and len(boundary_m) >= 3:
        uv = rect.to_local(boundary_m)[:, :2]
    tiles: list[Rectangle] = []
    for j in range(nv):
        for i in range(nu):
            cu = -rect.half_width_m + (2 * i + 1) * tile_hw
            cv = -rect.half_height_m + (2 * j + 1) * tile_hh
            if uv is not None and (nu > 1 or nv > 1):
                hw, hh = 0.99 * tile_hw, 0.99 * tile_hh
                inside = (np.abs(uv[:, 0] - cu) < hw) & (np.abs(uv[:, 1] - cv) < hh)
                probes = np.array(
                    [[cu, cv], [cu - hw, cv - hh], [cu + hw, cv - hh], [cu + hw, cv + hh], [cu - hw, cv + hh]]
                )
                if not inside.any() and not inside_polygon(probes, uv).any():
                    continue
            tiles.append(
                Rectangle(
                    center_m=rect.center_m + cu * rect.u_axis + cv * rect.v_axis,
                    u_axis=rect.u_axis,
                    v_axis=rect.v_axis,
                    normal=rect.normal,
                    half_width_m=tile_hw,
                    half_height_m=tile_hh,
                )
            )
    return tiles
