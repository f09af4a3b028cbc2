"""Conversions between integer nanosecond stamps and ROS ``builtin_interfaces/Time``."""

from __future__ import annotations

from builtin_interfaces.msg import Time

__all__ = ["from_time_msg", "to_time_msg"]

_NS_PER_S = 1_000_000_000


def to_time_msg(stamp_ns: int) -> Time:
    """A ``Time`` message for an integer nanosecond stamp (non-negative)."""
    if stamp_ns < 0:
        raise ValueError(f"stamp_ns must be >= 0, got {stamp_ns}")
    sec, nanosec = divmod(int(stamp_ns), _NS_PER_S)
    return Time(sec=sec, nanosec=nanosec)


def from_time_msg(msg: Time) -> int:
    """The integer nanosecond stamp of a ``Time`` message."""
    return int(msg.sec) * _NS_PER_S + int(msg.nanosec)
