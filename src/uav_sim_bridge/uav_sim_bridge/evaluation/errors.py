"""Errors of the evaluation stage, rooted in :class:`uav_sim_bridge.errors.SimError`."""

from __future__ import annotations

from uav_sim_bridge.errors import SimError

__all__ = ["EvaluationError", "GraphError", "RecordingError"]


class EvaluationError(SimError):
    """Root of every error raised by the evaluation, the closed loop and the demo."""


class RecordingError(EvaluationError):
    """A recording is missing, unreadable, or holds nothing that can be evaluated."""


class GraphError(EvaluationError):
    """A node process of the graph failed to start, died, or a stage never answered."""
