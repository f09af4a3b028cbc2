"""Errors of the scene stage (meshes, survey, truth, scoring)."""

from __future__ import annotations

from uav_sim_bridge.errors import SimError

__all__ = ["SceneError"]


class SceneError(SimError):
    """A scene input is invalid: missing or empty mesh, bad station, unknown kind, bad truth file."""
