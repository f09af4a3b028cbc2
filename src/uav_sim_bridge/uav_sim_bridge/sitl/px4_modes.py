"""PX4 flight modes and their MAVLink ``custom_mode`` encoding (``main << 16 | sub << 24``)."""

from __future__ import annotations

import enum

__all__ = [
    "MAV_MODE_FLAG_CUSTOM_MODE_ENABLED",
    "FlightMode",
    "decode_custom_mode",
    "encode_custom_mode",
    "mode_from_numbers",
]

#: base_mode / DO_SET_MODE param1 bit saying custom_mode is valid.
MAV_MODE_FLAG_CUSTOM_MODE_ENABLED = 1


class FlightMode(enum.Enum):
    """PX4 navigation states this SITL flies, valued ``(main_mode, sub_mode)`` as PX4 encodes them."""

    MANUAL = (1, 0)
    ALTCTL = (2, 0)
    POSCTL = (3, 0)
    AUTO_READY = (4, 1)
    AUTO_TAKEOFF = (4, 2)
    AUTO_LOITER = (4, 3)
    AUTO_MISSION = (4, 4)
    AUTO_RTL = (4, 5)
    AUTO_LAND = (4, 6)
    ACRO = (5, 0)
    OFFBOARD = (6, 0)
    STABILIZED = (7, 0)

    @property
    def main_mode(self) -> int:
        """PX4 main mode number."""
        return self.value[0]

    @property
    def sub_mode(self) -> int:
        """PX4 sub mode number (auto modes only; 0 otherwise)."""
        return self.value[1]

    @property
    def custom_mode(self) -> int:
        """The HEARTBEAT ``custom_mode`` word."""
        return encode_custom_mode(self.main_mode, self.sub_mode)

    @property
    def label(self) -> str:
        """PX4's display name, e.g. ``AUTO.LOITER``."""
        return self.name.replace("_", ".", 1) if self.name.startswith("AUTO_") else self.name


def encode_custom_mode(main_mode: int, sub_mode: int = 0) -> int:
    """``custom_mode = main_mode << 16 | sub_mode << 24`` (PX4 px4_custom_mode union)."""
    if not (0 <= main_mode <= 255 and 0 <= sub_mode <= 255):
        raise ValueError(f"PX4 modes are bytes, got main {main_mode} sub {sub_mode}")
    return (main_mode << 16) | (sub_mode << 24)


def decode_custom_mode(custom_mode: int) -> FlightMode | None:
    """The PX4 mode of a ``custom_mode`` word, or ``None`` if it names no mode PX4 has here."""
    main_mode = (custom_mode >> 16) & 0xFF
    sub_mode = (custom_mode >> 24) & 0xFF
    return mode_from_numbers(main_mode, sub_mode)


def mode_from_numbers(main_mode: int, sub_mode: int) -> FlightMode | None:
    """The PX4 mode of a (main, sub) pair; non-auto modes ignore ``sub_mode``, as PX4 does."""
    if main_mode != 4:
        sub_mode = 0
    for mode in FlightMode:
        if mode.value == (main_mode, sub_mode):
            return mode
    return None

