"""Load the unseen surface samples of the truth holes written by ``holefill scene``."""

from __future__ import annotations

from collections.abc import Callable, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from uav_sim_bridge.evaluation.coverage import TruthSamples
from uav_sim_bridge.evaluation.errors import EvaluationError

if TYPE_CHECKING:
    from uav_sim_bridge.raycast import MeshRaycaster
    from uav_sim_bridge.scene.truth import Truth

__all__ = ["load_raycaster", "load_truth", "truth_samples", "truth_scorer"]


def truth_samples(truth: Truth) -> TruthSamples:
    """The unseen samples (hole id >= 0) of a :class:`uav_sim_bridge.scene.truth.Truth`."""
    hole = np.asarray(truth.sample_hole, dtype=np.int64)
    unseen = hole >= 0
    return TruthSamples(
        points_m=np.asarray(truth.samples_m, dtype=np.float64)[unseen],
        hole_id=hole[unseen],
        area_m2=np.asarray(truth.sample_area_m2, dtype=np.float64)[unseen],
        reachable=np.asarray(truth.sample_reachable, dtype=np.bool_)[unseen],
        normals=np.asarray(truth.sample_normals, dtype=np.float64)[unseen],
    )


def load_truth(path: str | Path) -> TruthSamples:
    """Truth samples from ``truth.npz`` + ``truth.json`` (or the scene folder holding them)."""
    from uav_sim_bridge.scene.errors import SceneError
    from uav_sim_bridge.scene.truth import Truth as SceneTruth

    try:
        return truth_samples(SceneTruth.load(path))
    except SceneError as exc:
        raise EvaluationError(str(exc)) from None


def truth_scorer(path: str | Path) -> Callable[[Sequence[tuple[int, np.ndarray]]], dict[str, Any]]:
    """Detected loops -> the scene scorer's hole recall, loop precision and F1 against the truth."""
    from uav_sim_bridge.scene.errors import SceneError
    from uav_sim_bridge.scene.scoring import score_holes
    from uav_sim_bridge.scene.truth import Truth as SceneTruth

    try:
        truth = SceneTruth.load(path)
    except SceneError as exc:
        raise EvaluationError(str(exc)) from None

    def score(loops: Sequence[tuple[int, np.ndarray]]) -> dict[str, Any]:
        scores = score_holes(truth, [loop for _, loop in loops]).as_dict()
        scores.pop("matches")
        return scores

    return score


def load_raycaster(path: str | Path) -> MeshRaycaster:
    """A ray caster over the building mesh (a ``holefill scene`` folder's ``mesh.ply``, or any mesh file)."""
    from uav_sim_bridge.errors import SimError
    from uav_sim_bridge.raycast import MeshRaycaster
    from uav_sim_bridge.scene.mesh_io import load_mesh

    file = Path(path)
    if file.is_dir():
        file = file / "mesh.ply"
    try:
        mesh = load_mesh(file)
        return MeshRaycaster(mesh.vertices_m, mesh.triangles)
    except (OSError, ValueError, SimError) as exc:
        raise EvaluationError(f"{file}: not a readable mesh ({exc})") from None
