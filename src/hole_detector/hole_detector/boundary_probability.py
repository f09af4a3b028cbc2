"""Boundary probability of every point: weighted combination of the three criteria (thesis eq. 3.10)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from hole_detector.angle_criterion import angle_probability
from hole_detector.halfdisc_criterion import halfdisc_probability
from hole_detector.local_geometry import LocalGeometry
from hole_detector.shape_criterion import Shape, decision_vectors, shape_probabilities

__all__ = ["BoundaryProbabilities", "boundary_probabilities", "combine"]


@dataclass(frozen=True)
class BoundaryProbabilities:
    """Per-point probabilities in [0, 1]: each criterion and their combination Pi (eq. 3.10)."""

    angle: np.ndarray
    halfdisc: np.ndarray
    shape: np.ndarray
    combined: np.ndarray


def combine(
    angle: np.ndarray, halfdisc: np.ndarray, shape: np.ndarray, weights: tuple[float, float, float]
) -> np.ndarray:
    """Pi = w_angle Pi_angle + w_mu Pi_mu + w_phi Pi_Boundary, weights summing to 1 (eq. 3.10)."""
    w_a, w_m, w_s = weights
    return w_a * angle + w_m * halfdisc + w_s * shape


def boundary_probabilities(geometry: LocalGeometry, weights: tuple[float, float, float]) -> BoundaryProbabilities:
    """All criteria (eq. 3.3, 3.4, 3.9) from one :class:`LocalGeometry` and their combination."""
    angle = angle_probability(geometry.gap_rad, geometry.neighbour_count)
    offset = np.linalg.norm(geometry.halfdisc_offset_m, axis=1)
    halfdisc = halfdisc_probability(offset, geometry.mean_distance_m)
    shape = _boundary_shape(geometry.eigenvalues)
    return BoundaryProbabilities(
        angle=angle, halfdisc=halfdisc, shape=shape, combined=combine(angle, halfdisc, shape, weights)
    )


def _boundary_shape(eigenvalues: np.ndarray, chunk: int = 262144) -> np.ndarray:
    """Pi_Boundary of eq. 3.9 in chunks, bounding the (n, 4, 3) temporaries."""
    out = np.empty(eigenvalues.shape[0])
    for lo in range(0, eigenvalues.shape[0], chunk):
        block = eigenvalues[lo : lo + chunk]
        out[lo : lo + chunk] = shape_probabilities(decision_vectors(block))[:, Shape.BOUNDARY]
    return out
