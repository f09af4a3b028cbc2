"""Exceptions shared by every holefill package; each package roots its own errors here."""

from __future__ import annotations

__all__ = ["CloudFormatError", "ConfigError", "DomainInUseError", "HolefillError", "HolesFormatError", "MessageError", "OccupancyError"]


class HolefillError(Exception):
    """Root of every error holefill raises on purpose; the CLI reports it and exits 2."""


class CloudFormatError(HolefillError):
    """A point cloud file is missing, unreadable or malformed; the message names the file."""


class HolesFormatError(HolefillError):
    """A holes.json file is missing, unreadable or malformed; the message names the file and hole."""


class MessageError(HolefillError):
    """A ROS message cannot be converted (wrong fields, sizes or types)."""


class ConfigError(HolefillError, ValueError):
    """A configuration value, YAML file or ``--set key=value`` override is invalid."""


class OccupancyError(HolefillError):
    """An occupancy grid cannot be built or queried (empty cloud, too many cells, bad shapes)."""


class DomainInUseError(HolefillError):
    """A ROS domain id is invalid or already used by another holefill graph or test on this host."""
