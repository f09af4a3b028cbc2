"""Errors of the SITL, rooted in :class:`uav_sim_bridge.errors.SimError`."""

from __future__ import annotations

from uav_sim_bridge.errors import SimError

__all__ = ["SitlError"]


class SitlError(SimError):
    """Bad SITL configuration or input (mesh, ports, home, spawn); the CLI exits 2."""
