"""Half-disc criterion: offset of the Gaussian-weighted neighbourhood mean (thesis eq. 3.4-3.6)."""

from __future__ import annotations

import math

import numpy as np

__all__ = ["HALF_DISC_CENTROID_FACTOR", "gaussian_weight", "halfdisc_probability"]

#: Distance of the centroid of a half-disc of radius r from its centre, divided by r: 4 / (3 pi).
HALF_DISC_CENTROID_FACTOR = 4.0 / (3.0 * math.pi)


def gaussian_weight(distance_m: np.ndarray, sigma_m: np.ndarray | float) -> np.ndarray:
    """g_sigma(d) = exp(-d^2 / sigma^2) (eq. 3.6)."""
    d = np.asarray(distance_m, dtype=np.float64)
    return np.exp(-(d * d) / np.square(sigma_m))


def halfdisc_probability(offset_m: np.ndarray, mean_distance_m: np.ndarray) -> np.ndarray:
    """Pi_mu = min(||p - mu_bar|| / (4 r_p / (3 pi)), 1) (eq. 3.4).

    ``offset_m`` is ||p - mu_bar||: the tangent-plane projection of p minus the weighted mean of
    eq. 3.5 (sigma = r_p / 3); ``mean_distance_m`` is r_p. Points with r_p = 0 get 1.
    """
    offset = np.asarray(offset_m, dtype=np.float64)
    r = np.asarray(mean_distance_m, dtype=np.float64)
    out = np.ones(offset.shape, dtype=np.float64)
    ok = r > 0.0
    out[ok] = np.minimum(offset[ok] / (HALF_DISC_CENTROID_FACTOR * r[ok]), 1.0)
    return out
