"""Closed-form symmetric 3x3 eigen-decomposition against numpy."""

from __future__ import annotations

import numpy as np
from hole_detector.eigen3 import sym3_eigenvalues_batch, sym3_eigenvector


def test_eigenvalues_match_numpy_on_random_covariances() -> None:
    rng = np.random.default_rng(0)
    a = rng.normal(size=(500, 3, 5))
    mats = a @ a.transpose(0, 2, 1)
    mats[:10] = np.diag([1.0, 1.0, 0.0])
    ours = sym3_eigenvalues_batch(mats)
    ref = np.linalg.eigvalsh(mats)[:, ::-1]
    np.testing.assert_allclose(ours, ref, atol=1e-9 * np.abs(ref).max())


def test_eigenvector_of_smallest_eigenvalue_is_the_plane_normal() -> None:
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.normal(size=200), rng.normal(size=200), 0.01 * rng.normal(size=200)])
    rot, _ = np.linalg.qr(rng.normal(size=(3, 3)))
    pts = pts @ rot.T
    c = np.cov(pts.T)
    lam, vec = np.linalg.eigh(c)
    v = np.array(sym3_eigenvector(c[0, 0], c[0, 1], c[0, 2], c[1, 1], c[1, 2], c[2, 2], lam[0]))
    assert abs(abs(v @ vec[:, 0]) - 1.0) < 1e-9
    assert abs(abs(v @ rot[:, 2]) - 1.0) < 1e-4
