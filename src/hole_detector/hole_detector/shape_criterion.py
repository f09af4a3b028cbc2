"""Shape criterion: eigenvalue decision vector against four reference shapes (thesis eq. 3.7-3.9)."""

from __future__ import annotations

from enum import IntEnum

import numpy as np

__all__ = ["REFERENCE_VECTORS", "TRIANGLE_CENTROID", "Shape", "decision_vectors", "shape_probabilities"]


class Shape(IntEnum):
    """The reference situations phi of table 3.1, in column order of :func:`shape_probabilities`."""

    BOUNDARY = 0
    INTERIOR = 1
    RIDGE = 2
    CORNER = 3


#: Lambda_phi of table 3.1, rows in :class:`Shape` order.
REFERENCE_VECTORS = np.array(
    [[2 / 3, 1 / 3, 0.0], [1 / 2, 1 / 2, 0.0], [1 / 2, 1 / 4, 1 / 4], [1 / 3, 1 / 3, 1 / 3]]
)
#: Centroid of the triangle of normalized eigenvalue vectors: line (1,0,0), plane (1/2,1/2,0),
#: sphere (1/3,1/3,1/3) (fig. 3.7).
TRIANGLE_CENTROID = np.array([1.0, 0.0, 0.0]) / 3 + np.array([0.5, 0.5, 0.0]) / 3 + np.full(3, 1 / 9)
#: sigma_phi = ||Lambda_phi - C|| / 3 (eq. 3.8).
REFERENCE_SIGMAS = np.linalg.norm(REFERENCE_VECTORS - TRIANGLE_CENTROID, axis=1) / 3.0


def decision_vectors(eigenvalues: np.ndarray) -> np.ndarray:
    """Lambda_p = (l0, l1, l2) / (l0 + l1 + l2), l0 >= l1 >= l2 (sec. 3.2.3); zero matrices give the corner."""
    lam = np.clip(np.sort(np.asarray(eigenvalues, dtype=np.float64), axis=1)[:, ::-1], 0.0, None)
    total = lam.sum(axis=1, keepdims=True)
    out = np.full(lam.shape, 1.0 / 3.0)
    ok = total[:, 0] > 0.0
    out[ok] = lam[ok] / total[ok]
    return out


def shape_probabilities(decision: np.ndarray) -> np.ndarray:
    """Pi_phi for every reference shape, (n, 4) in :class:`Shape` order (eq. 3.8-3.9).

    Tentative Pi~_phi = exp(-||Lambda_p - Lambda_phi||^2 / sigma_phi^2), normalized to sum 1; the
    normalization runs in log space so far-away vectors do not underflow to 0 / 0.
    """
    lam = np.asarray(decision, dtype=np.float64)
    d2 = ((lam[:, None, :] - REFERENCE_VECTORS[None, :, :]) ** 2).sum(axis=2)
    log_p = -d2 / REFERENCE_SIGMAS[None, :] ** 2
    log_p -= log_p.max(axis=1, keepdims=True)
    p = np.exp(log_p)
    p /= p.sum(axis=1, keepdims=True)
    return p
