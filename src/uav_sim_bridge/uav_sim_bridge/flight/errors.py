"""Errors of the flight stack, rooted in :class:`uav_sim_bridge.errors.SimError`."""

from __future__ import annotations

from uav_sim_bridge.errors import SimError

__all__ = [
    "AutopilotRejectedError",
    "FlightError",
    "LinkError",
    "MissionUploadError",
    "PlanningError",
    "RecordingError",
]


class FlightError(SimError):
    """Root of every error raised by the flight stack."""


class PlanningError(FlightError):
    """No collision-free path or trajectory exists for the given inputs."""


class LinkError(FlightError):
    """The MAVLink connection cannot be opened or the vehicle stopped answering."""


class AutopilotRejectedError(FlightError):
    """The autopilot refused a command or a mode change (the message says which and why)."""


class MissionUploadError(FlightError):
    """A mission upload failed after its retries."""


class RecordingError(FlightError):
    """A recording cannot be written, recovered or replayed."""
