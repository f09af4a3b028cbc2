"""Synthetic clouds with known holes for the detector tests."""

from __future__ import annotations

from collections.abc import Callable

import numpy as np
import pytest

#: Grid spacing of the synthetic planar clouds, metres.
SPACING_M = 0.01


def jittered_grid(size_m: float, spacing_m: float, jitter: float, seed: int) -> np.ndarray:
    """(N, 2) grid points over [0, size)^2 with Gaussian jitter of ``jitter`` spacings."""
    rng = np.random.default_rng(seed)
    axis = np.arange(0.0, size_m, spacing_m)
    grid = np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)
    return grid + rng.normal(0.0, jitter * spacing_m, grid.shape)


def annulus(
    *, size_m: float = 1.0, hole_radius_m: float = 0.15, jitter: float = 0.15, seed: int = 1, noise: float = 0.0
) -> np.ndarray:
    """A square plate (z = 0) with one round hole in the middle, (N, 3)."""
    xy = jittered_grid(size_m, SPACING_M, jitter, seed)
    xy = xy[np.linalg.norm(xy - size_m / 2, axis=1) > hole_radius_m]
    z = np.random.default_rng(seed + 100).normal(0.0, noise * SPACING_M, len(xy))
    return np.column_stack([xy, z])


@pytest.fixture
def make_annulus() -> Callable[..., np.ndarray]:
    """Builder of :func:`annulus` clouds."""
    return annulus


@pytest.fixture
def plate() -> np.ndarray:
    """A 0.6 m square plate without holes, (N, 3)."""
    xy = jittered_grid(0.6, SPACING_M, 0.15, 3)
    return np.column_stack([xy, np.zeros(len(xy))])


@pytest.fixture
def make_grid() -> Callable[..., np.ndarray]:
    """Builder of :func:`jittered_grid` point sets (spacing in metres)."""
    return jittered_grid
