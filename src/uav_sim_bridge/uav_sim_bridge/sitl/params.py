"""The SITL's MAVLink parameter set: PX4 names, types, defaults and ranges the SITL really uses.

INT32 parameters travel bytewise in PARAM_VALUE/PARAM_SET's float field (PX4's
MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE); REAL32 ones as plain floats.
"""

from __future__ import annotations

import math
import struct
from collections.abc import Iterator, Mapping
from dataclasses import dataclass

from uav_sim_bridge.sitl.errors import SitlError

__all__ = ["DEFAULT_PARAMS", "PARAM_TYPE_INT32", "PARAM_TYPE_REAL32", "ParamSpec", "ParameterSet"]

PARAM_TYPE_INT32 = 6
PARAM_TYPE_REAL32 = 9


@dataclass(frozen=True)
class ParamSpec:
    """One parameter: PX4 name (<= 16 chars), MAV_PARAM_TYPE, default, inclusive range, meaning."""

    name: str
    param_type: int
    default: float
    min_value: float
    max_value: float
    description: str

    def __post_init__(self) -> None:
        if not (0 < len(self.name) <= 16):
            raise ValueError(f"parameter id must be 1..16 characters, got {self.name!r}")
        if self.param_type not in (PARAM_TYPE_INT32, PARAM_TYPE_REAL32):
            raise ValueError(f"{self.name}: unsupported parameter type {self.param_type}")
        if not (self.min_value <= self.default <= self.max_value):
            raise ValueError(f"{self.name}: default {self.default} outside [{self.min_value}, {self.max_value}]")


def _r(name: str, default: float, lo: float, hi: float, text: str) -> ParamSpec:
    return ParamSpec(name, PARAM_TYPE_REAL32, default, lo, hi, text)


def _i(name: str, default: int, lo: int, hi: int, text: str) -> ParamSpec:
    return ParamSpec(name, PARAM_TYPE_INT32, float(default), float(lo), float(hi), text)


#: Every parameter the SITL exposes and reads (PX4 v1.14 names; defaults noted where they differ).
DEFAULT_PARAMS: tuple[ParamSpec, ...] = (
    _r("MPC_XY_VEL_MAX", 12.0, 0.0, 20.0, "maximum horizontal speed, m/s"),
    _r("MPC_XY_CRUISE", 5.0, 0.0, 20.0, "horizontal cruise speed in auto modes, m/s"),
    _r("MPC_Z_VEL_MAX_UP", 3.0, 0.5, 8.0, "maximum climb rate, m/s"),
    _r("MPC_Z_VEL_MAX_DN", 1.5, 0.5, 4.0, "maximum descent rate, m/s"),
    _r("MPC_ACC_HOR", 3.0, 2.0, 15.0, "horizontal acceleration in auto modes, m/s^2"),
    _r("MPC_ACC_HOR_MAX", 5.0, 2.0, 15.0, "maximum horizontal acceleration, m/s^2"),
    _r("MPC_ACC_UP_MAX", 4.0, 2.0, 15.0, "maximum upward acceleration, m/s^2"),
    _r("MPC_ACC_DOWN_MAX", 3.0, 2.0, 15.0, "maximum downward acceleration, m/s^2"),
    _r("MPC_TILTMAX_AIR", 45.0, 20.0, 89.0, "maximum tilt, deg"),
    _r("MPC_YAWRAUTO_MAX", 45.0, 5.0, 360.0, "maximum yaw rate in auto and offboard modes, deg/s"),
    _r("MPC_MAN_Y_MAX", 150.0, 5.0, 400.0, "maximum yaw rate from manual control, deg/s"),
    _r("MPC_TKO_SPEED", 1.5, 0.5, 5.0, "take-off climb rate, m/s"),
    _r("MPC_LAND_SPEED", 0.7, 0.3, 3.0, "landing descent rate, m/s"),
    _r("MPC_XY_P", 0.95, 0.0, 2.0, "horizontal position gain, 1/s"),
    _r("MPC_Z_P", 1.0, 0.1, 1.5, "vertical position gain, 1/s"),
    _r("MPC_XY_VEL_P_ACC", 1.8, 1.2, 5.0, "horizontal velocity gain, 1/s"),
    _r("MPC_XY_VEL_I_ACC", 0.4, 0.0, 60.0, "horizontal velocity integral gain, 1/s^2"),
    _r("MPC_Z_VEL_P_ACC", 4.0, 2.0, 15.0, "vertical velocity gain, 1/s"),
    _r("MPC_Z_VEL_I_ACC", 2.0, 0.2, 3.0, "vertical velocity integral gain, 1/s^2"),
    _r("MC_ROLL_P", 6.5, 0.0, 12.0, "roll attitude gain, 1/s"),
    _r("MC_PITCH_P", 6.5, 0.0, 12.0, "pitch attitude gain, 1/s"),
    _r("MC_YAW_P", 2.8, 0.0, 5.0, "yaw attitude gain, 1/s"),
    _r("MC_ROLLRATE_MAX", 220.0, 0.0, 1800.0, "maximum roll/pitch rate, deg/s"),
    _r("MC_YAWRATE_MAX", 200.0, 0.0, 1800.0, "maximum yaw rate, deg/s"),
    _r("MIS_TAKEOFF_ALT", 2.5, 0.0, 80.0, "take-off altitude above home, m"),
    _r("NAV_ACC_RAD", 2.0, 0.05, 200.0, "default waypoint acceptance radius, m (PX4 default 10)"),
    _r("NAV_MC_ALT_RAD", 0.8, 0.05, 200.0, "waypoint altitude acceptance, m"),
    _r("RTL_RETURN_ALT", 60.0, 0.0, 150.0, "return altitude above home, m"),
    _r("COM_OF_LOSS_T", 1.0, 0.0, 60.0, "offboard setpoint loss timeout, s"),
    _i("COM_OBL_RC_ACT", 4, 0, 7, "offboard loss action: 0-2,5 hold, 3 RTL, 4 land, 6 terminate, 7 disarm (PX4 default 0)"),
    _r("COM_FAIL_ACT_T", 5.0, 0.0, 25.0, "hold time before a failsafe action, s"),
    _r("COM_DISARM_PRFLT", 10.0, -1.0, 20.0, "auto-disarm after arming without take-off, s (<=0 off)"),
    _r("COM_DISARM_LAND", 2.0, -1.0, 20.0, "auto-disarm after landing, s (<=0 off)"),
    _i("MAV_SYS_ID", 1, 1, 250, "MAVLink system id"),
    _i("MAV_TYPE", 2, 0, 50, "MAV_TYPE (2 = quadrotor)"),
)


def _float_bits_to_int(value: float) -> int:
    return struct.unpack("<i", struct.pack("<f", value))[0]


def _int_bits_to_float(value: int) -> float:
    return struct.unpack("<f", struct.pack("<i", value))[0]


class ParameterSet(Mapping[str, float]):
    """Current values by name (a read-only mapping), set through :meth:`set` with range checks."""

    def __init__(self, specs: tuple[ParamSpec, ...] = DEFAULT_PARAMS, overrides: Mapping[str, float] | None = None) -> None:
        self._specs = {spec.name: spec for spec in specs}
        self._order = [spec.name for spec in specs]
        self._values = {spec.name: spec.default for spec in specs}
        for name, value in (overrides or {}).items():
            if not self.set(name, value):
                raise SitlError(f"parameter {name}={value} is unknown or out of range")

    def __getitem__(self, name: str) -> float:
        return self._values[name]

    def __iter__(self) -> Iterator[str]:
        return iter(self._order)

    def __len__(self) -> int:
        return len(self._order)

    def spec(self, name: str) -> ParamSpec:
        """The declaration of ``name`` (KeyError if unknown)."""
        return self._specs[name]

    def index_of(self, name: str) -> int:
        """Position of ``name`` in PARAM_VALUE's param_index order."""
        return self._order.index(name)

    def name_at(self, index: int) -> str | None:
        """The parameter at ``index``, or ``None`` past the end."""
        return self._order[index] if 0 <= index < len(self._order) else None

    def set(self, name: str, value: float) -> bool:
        """Set a value; ``False`` (nothing changed) for an unknown name, NaN or out-of-range value."""
        spec = self._specs.get(name)
        if spec is None or not math.isfinite(value) or not (spec.min_value <= value <= spec.max_value):
            return False
        if spec.param_type == PARAM_TYPE_INT32 and value != int(value):
            return False
        self._values[name] = float(value)
        return True

    def encode(self, name: str) -> float:
        """The float that carries ``name``'s value on the wire (bytewise for INT32)."""
        value = self._values[name]
        if self._specs[name].param_type == PARAM_TYPE_INT32:
            return _int_bits_to_float(int(value))
        return value

    @staticmethod
    def decode(wire_value: float, param_type: int) -> float:
        """The value a PARAM_SET float means: REAL32 as is, integer types bytewise (PX4)."""
        if param_type == PARAM_TYPE_REAL32:
            return wire_value
        return float(_float_bits_to_int(wire_value))
