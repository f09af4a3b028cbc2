"""Load the unseen surface samples of the truth holes written by ``holefill scene``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from uav_sim_bridge.evaluation.coverage import TruthSamples
from uav_sim_bridge.evaluation.errors import EvaluationError

__all__ = ["load_truth", "truth_samples"]


def truth_samples(truth: object) -> TruthSamples:
    """The unseen samples (hole id >= 0) of a :class:`uav_sim_bridge.scene.truth.Truth`."""
    hole = np.asarray(truth.sample_hole, dtype=np.int64)  # type: ignore[attr-defined]
    unseen = hole >= 0
    return TruthSamples(
        points_m=np.asarray(truth.samples_m, dtype=np.float64)[unseen],  # type: ignore[attr-defined]
        hole_id=hole[unseen],
        area_m2=np.asarray(truth.sample_area_m2, dtype=np.float64)[unseen],  # type: ignore[attr-defined]
        reachable=np.asarray(truth.sample_reachable, dtype=bool)[unseen],  # type: ignore[attr-defined]
    )


def load_truth(path: str | Path) -> TruthSamples:
    """Truth samples from ``truth.npz`` + ``truth.json`` (or the scene folder holding them)."""
    from uav_sim_bridge.scene.errors import SceneError
    from uav_sim_bridge.scene.truth import Truth

    try:
        return truth_samples(Truth.load(path))
    except SceneError as exc:
        raise EvaluationError(str(exc)) from None
