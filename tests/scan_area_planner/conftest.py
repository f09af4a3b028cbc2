"""Synthetic rooms with known holes for the scan area planner tests (analytic answers)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import pytest

SPACING_M = 0.05


@dataclass(frozen=True)
class Room:
    """A box room's surface cloud (with gaps cut out) and the boundary loop of each gap."""

    points_m: npt.NDArray[np.float64]
    boundaries: dict[int, npt.NDArray[np.float64]]


def _grid(lo: float, hi: float) -> npt.NDArray[np.float64]:
    return np.arange(lo, hi + 1e-9, SPACING_M)


def box_surfaces(size_m: tuple[float, float, float]) -> npt.NDArray[np.float64]:
    """Points on the six faces of the box [0, sx] x [0, sy] x [0, sz]."""
    sx, sy, sz = size_m
    faces = []
    xs, ys, zs = _grid(0, sx), _grid(0, sy), _grid(0, sz)
    gx, gy = np.meshgrid(xs, ys, indexing="ij")
    for z in (0.0, sz):
        faces.append(np.stack([gx.ravel(), gy.ravel(), np.full(gx.size, z)], axis=1))
    gx, gz = np.meshgrid(xs, zs, indexing="ij")
    for y in (0.0, sy):
        faces.append(np.stack([gx.ravel(), np.full(gx.size, y), gz.ravel()], axis=1))
    gy, gz = np.meshgrid(ys, zs, indexing="ij")
    for x in (0.0, sx):
        faces.append(np.stack([np.full(gy.size, x), gy.ravel(), gz.ravel()], axis=1))
    return np.unique(np.round(np.vstack(faces), 6), axis=0)


def rectangle_loop(corner_a: npt.ArrayLike, corner_b: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Ordered loop around an axis-aligned rectangle lying in a plane x = c or y = c."""
    a, b = np.asarray(corner_a, float), np.asarray(corner_b, float)
    flat = int(np.flatnonzero(np.isclose(a, b))[0])
    axes = [i for i in range(3) if i != flat]
    i, j = axes
    lo, hi = np.minimum(a, b), np.maximum(a, b)
    pts = []
    for s in _grid(lo[i], hi[i])[:-1]:
        pts.append((s, lo[j]))
    for s in _grid(lo[j], hi[j])[:-1]:
        pts.append((hi[i], s))
    for s in _grid(lo[i], hi[i])[::-1][:-1]:
        pts.append((s, hi[j]))
    for s in _grid(lo[j], hi[j])[::-1][:-1]:
        pts.append((lo[i], s))
    loop = np.zeros((len(pts), 3))
    loop[:, flat] = a[flat]
    loop[:, i] = [p[0] for p in pts]
    loop[:, j] = [p[1] for p in pts]
    return loop


def cut_gap(points_m: npt.NDArray[np.float64], corner_a: npt.ArrayLike, corner_b: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Remove the points strictly inside an axis-aligned wall rectangle (a hole in the scan)."""
    a, b = np.asarray(corner_a, float), np.asarray(corner_b, float)
    lo, hi = np.minimum(a, b) - 1e-6, np.maximum(a, b) + 1e-6
    flat = int(np.flatnonzero(np.isclose(a, b))[0])
    on_plane = np.abs(points_m[:, flat] - a[flat]) < 1e-6
    inside = np.ones(len(points_m), dtype=bool)
    for k in range(3):
        if k != flat:
            inside &= (points_m[:, k] > lo[k] + SPACING_M / 2) & (points_m[:, k] < hi[k] - SPACING_M / 2)
    return points_m[~(on_plane & inside)]


def pillar(center_xy: tuple[float, float], radius_m: float, height_m: float) -> npt.NDArray[np.float64]:
    """Points on a vertical cylinder's surface from the floor to ``height_m``."""
    n = max(12, int(2 * np.pi * radius_m / SPACING_M))
    theta = np.linspace(0, 2 * np.pi, n, endpoint=False)
    zs = _grid(0, height_m)
    t, z = np.meshgrid(theta, zs, indexing="ij")
    return np.stack(
        [center_xy[0] + radius_m * np.cos(t.ravel()), center_xy[1] + radius_m * np.sin(t.ravel()), z.ravel()],
        axis=1,
    )


def make_room(
    size_m: tuple[float, float, float] = (10.0, 8.0, 3.0),
    gaps: tuple[tuple[tuple[float, float, float], tuple[float, float, float]], ...] = (
        ((10.0, 3.0, 1.0), (10.0, 4.5, 2.0)),
    ),
    extra_m: npt.NDArray[np.float64] | None = None,
) -> Room:
    """A room with rectangular gaps (``(corner, opposite corner)`` in a wall plane) as holes."""
    pts = box_surfaces(size_m)
    boundaries = {}
    for hole_id, (a, b) in enumerate(gaps):
        pts = cut_gap(pts, a, b)
        boundaries[hole_id] = rectangle_loop(a, b)
    if extra_m is not None:
        pts = np.vstack([pts, extra_m])
    return Room(points_m=pts, boundaries=boundaries)


@pytest.fixture
def room_factory() -> Callable[..., Room]:
    """Build a synthetic room: ``room_factory(size_m=..., gaps=..., extra_m=...)``."""
    return make_room


@pytest.fixture
def pillar_factory() -> Callable[..., npt.NDArray[np.float64]]:
    """Points of a vertical pillar: ``pillar_factory((x, y), radius_m, height_m)``."""
    return pillar


@pytest.fixture(scope="session")
def default_room() -> Room:
    """10 x 8 x 3 m room with a 1.5 x 1 m hole in the wall x = 10 (y 3..4.5, z 1..2)."""
    return make_room()


@pytest.fixture
def box_factory() -> Callable[[tuple[float, float, float]], npt.NDArray[np.float64]]:
    """Points on the faces of a box at the origin: ``box_factory((sx, sy, sz))``."""
    return box_surfaces


@pytest.fixture
def loop_factory() -> Callable[..., npt.NDArray[np.float64]]:
    """Ordered loop around an axis-aligned wall rectangle: ``loop_factory(corner, opposite)``."""
    return rectangle_loop
