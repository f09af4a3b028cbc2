"""Fixtures of the GTSP solver tests: the GTSP-LIB folder and small random instances."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from gtsp_solver.instance import GtspInstance

GTSPLIB = Path(__file__).resolve().parents[2].parent / "shared" / "gtsplib"


@pytest.fixture
def gtsplib() -> Path:
    """``../shared/gtsplib``; the test is skipped when it is absent."""
    if not GTSPLIB.is_dir():
        pytest.skip(f"GTSP-LIB folder {GTSPLIB} is absent")
    return GTSPLIB


def random_instance(seed: int, n_clusters: int, max_size: int, *, symmetric: bool = True,
                    closed: bool = True, start: bool = False) -> GtspInstance:
    """Random integer-cost instance with 1..max_size nodes per cluster."""
    rng = np.random.default_rng(seed)
    sizes = rng.integers(1, max_size + 1, size=n_clusters)
    n = int(sizes.sum())
    if symmetric:
        pts = rng.random((n, 2)) * 100.0
        matrix = np.floor(np.linalg.norm(pts[:, None] - pts[None], axis=2) + 0.5)
    else:
        matrix = rng.integers(1, 100, size=(n, n)).astype(np.float64)
    bounds = np.concatenate([[0], np.cumsum(sizes)])
    clusters = tuple(np.arange(bounds[k], bounds[k + 1]) for k in range(n_clusters))
    return GtspInstance(clusters=clusters, cost_matrix=matrix, closed=closed,
                        start=0 if start else None, integral=True)
