"""Exceptions of the GTSP solver package, rooted in :class:`holefill.errors.HolefillError`."""

from __future__ import annotations

from holefill.errors import HolefillError

__all__ = ["GtspError", "InfeasibleError", "TsplibFormatError"]


class GtspError(HolefillError):
    """Root of every error the GTSP solver raises on purpose (bad instance, bad input file)."""


class TsplibFormatError(GtspError):
    """A TSPLIB / GTSP-LIB file is missing, unreadable or malformed; the message names it."""


class InfeasibleError(GtspError):
    """No tour exists: a cluster has no node, or no node of it can be reached."""
