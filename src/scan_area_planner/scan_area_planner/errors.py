"""Errors of the scan area planner, rooted in :class:`holefill.errors.HolefillError`."""

from __future__ import annotations

from holefill.errors import HolefillError

__all__ = ["AreasFormatError", "PlannerError"]


class PlannerError(HolefillError):
    """Planning cannot start: bad inputs (cloud, holes) or an inconsistent configuration."""


class AreasFormatError(PlannerError):
    """A holes.json or areas.json file is missing or malformed; the message names the file."""
