"""Exceptions of the hole detector, rooted in :class:`holefill.errors.HolefillError`."""

from __future__ import annotations

from holefill.errors import HolefillError

__all__ = ["DetectorError"]


class DetectorError(HolefillError):
    """The detector cannot run on its input (empty cloud, bad file, unusable parameters)."""
