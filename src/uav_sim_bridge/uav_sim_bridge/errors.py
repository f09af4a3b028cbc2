"""Errors of the simulation and flight package, rooted in :class:`holefill.HolefillError`."""

from __future__ import annotations

from holefill.errors import HolefillError

__all__ = ["SimError"]


class SimError(HolefillError):
    """Root of every error raised by uav_sim_bridge."""
