"""Frame conventions written once: map ENU <-> MAVLink local NED, FLU <-> FRD, geodetic.

Conventions (REP-103 for ROS, PX4 for MAVLink):
- map: ENU (x east, y north, z up); body: FLU (x forward, y left, z up).
- MAVLink local: NED (x north, y east, z down) with its origin at the SITL spawn point;
  body: FRD (x forward, y right, z down).
- Quaternions are ``(w, x, y, z)`` arrays, Hamilton convention, rotating body vectors into the
  parent frame (``v_parent = R(q) @ v_body``).
- Yaw: ENU radians about +z from +x (east), counter-clockwise; NED radians about +z (down)
  from north, clockwise seen from above. ``yaw_ned = pi/2 - yaw_enu``.
- Geodetic: PX4's azimuthal equidistant projection on a sphere of radius 6 371 000 m around a
  reference (home) point, altitude AMSL in metres (``alt_m = ref_alt_m - down_m``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

__all__ = [
    "EARTH_RADIUS_M",
    "GeodeticReference",
    "MapFrame",
    "enu_to_ned",
    "flu_to_frd",
    "frd_to_flu",
    "ned_to_enu",
    "quat_enu_flu_to_ned_frd",
    "quat_from_euler",
    "quat_from_yaw",
    "quat_multiply",
    "quat_ned_frd_to_enu_flu",
    "quat_to_euler",
    "quat_to_matrix",
    "wrap_pi",
    "yaw_enu_to_ned",
    "yaw_ned_to_enu",
]

#: Sphere radius PX4 uses for its local <-> global projection (lib/geo), metres.
EARTH_RADIUS_M = 6_371_000.0

#: Rotation taking ENU vectors to NED (and back): swap x/y, negate z, i.e. (0, 1/sqrt 2, 1/sqrt 2, 0);
#: FRD to FLU is a half turn about x, (0, 1, 0, 0). ``_swap_frames`` multiplies them out.


def enu_to_ned(v: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """ENU vector(s) (..., 3) to NED: ``(y, x, -z)``."""
    a = np.asarray(v, dtype=np.float64)
    return np.stack([a[..., 1], a[..., 0], -a[..., 2]], axis=-1)


def ned_to_enu(v: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """NED vector(s) (..., 3) to ENU: ``(y, x, -z)`` (the same swap; it is its own inverse)."""
    return enu_to_ned(v)


def flu_to_frd(v: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """FLU body vector(s) (..., 3) to FRD: ``(x, -y, -z)``."""
    a = np.asarray(v, dtype=np.float64)
    return np.stack([a[..., 0], -a[..., 1], -a[..., 2]], axis=-1)


def frd_to_flu(v: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """FRD body vector(s) (..., 3) to FLU (the same sign flip; its own inverse)."""
    return flu_to_frd(v)


def wrap_pi(angle_rad: float) -> float:
    """Angle wrapped into [-pi, pi)."""
    return (angle_rad + math.pi) % (2.0 * math.pi) - math.pi


def yaw_enu_to_ned(yaw_enu_rad: float) -> float:
    """ENU yaw (from east, counter-clockwise) to NED yaw (from north, clockwise)."""
    return wrap_pi(math.pi / 2.0 - yaw_enu_rad)


def yaw_ned_to_enu(yaw_ned_rad: float) -> float:
    """NED yaw to ENU yaw (the same reflection; its own inverse)."""
    return wrap_pi(math.pi / 2.0 - yaw_ned_rad)


def quat_multiply(a: npt.ArrayLike, b: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Hamilton product ``a * b`` of (w, x, y, z) quaternions."""
    aw, ax, ay, az = np.asarray(a, dtype=np.float64)
    bw, bx, by, bz = np.asarray(b, dtype=np.float64)
    return np.array(
        [
            aw * bw - ax * bx - ay * by - az * bz,
            aw * bx + ax * bw + ay * bz - az * by,
            aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw,
        ]
    )


def _swap_frames(q: npt.ArrayLike) -> tuple[float, float, float, float]:
    """``q_ENU<-NED * q * q_FRD<-FLU`` in closed form; both factors are involutions up to sign,
    so the same map converts either way. Canonical sign (w >= 0), unit norm."""
    w, x, y, z = (float(c) for c in np.asarray(q, dtype=np.float64))
    a, b, c, d = -(w + z), -(x + y), y - x, z - w
    n = math.sqrt(a * a + b * b + c * c + d * d)
    if a < 0.0:
        n = -n
    return a / n, b / n, c / n, d / n


def quat_ned_frd_to_enu_flu(q_ned_frd: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Attitude of an FRD body in NED (PX4, MAVLink) as the FLU body in ENU (ROS), (w, x, y, z)."""
    return np.array(_swap_frames(q_ned_frd))


def quat_enu_flu_to_ned_frd(q_enu_flu: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Attitude of an FLU body in ENU (ROS) as the FRD body in NED (PX4, MAVLink), (w, x, y, z)."""
    return np.array(_swap_frames(q_enu_flu))


def quat_from_euler(roll_rad: float, pitch_rad: float, yaw_rad: float) -> npt.NDArray[np.float64]:
    """(w, x, y, z) from intrinsic z-y'-x'' (yaw, pitch, roll) Euler angles, as MAVLink ATTITUDE."""
    cr, sr = math.cos(roll_rad / 2.0), math.sin(roll_rad / 2.0)
    cp, sp = math.cos(pitch_rad / 2.0), math.sin(pitch_rad / 2.0)
    cy, sy = math.cos(yaw_rad / 2.0), math.sin(yaw_rad / 2.0)
    return np.array(
        [
            cr * cp * cy + sr * sp * sy,
            sr * cp * cy - cr * sp * sy,
            cr * sp * cy + sr * cp * sy,
            cr * cp * sy - sr * sp * cy,
        ]
    )


def quat_from_yaw(yaw_rad: float) -> npt.NDArray[np.float64]:
    """Level attitude with the given yaw about the parent's z axis."""
    return np.array([math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0)])


def quat_to_euler(q: npt.ArrayLike) -> tuple[float, float, float]:
    """(roll, pitch, yaw) in radians of a (w, x, y, z) quaternion, z-y'-x'' convention."""
    w, x, y, z = np.asarray(q, dtype=np.float64)
    roll = math.atan2(2.0 * (w * x + y * z), 1.0 - 2.0 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2.0 * (w * y - z * x))))
    yaw = math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))
    return roll, pitch, yaw


def quat_to_matrix(q: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """3 x 3 rotation matrix of a (w, x, y, z) quaternion (body to parent)."""
    w, x, y, z = np.asarray(q, dtype=np.float64) / np.linalg.norm(q)
    return np.array(
        [
            [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y)],
            [2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x)],
            [2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)],
        ]
    )


@dataclass(frozen=True)
class MapFrame:
    """The map ENU frame and the MAVLink local NED frame whose origin is ``origin_map`` (ENU m)."""

    origin_map: tuple[float, float, float] = (0.0, 0.0, 0.0)

    def __post_init__(self) -> None:
        if len(self.origin_map) != 3 or not all(math.isfinite(c) for c in self.origin_map):
            raise ValueError(f"origin_map must be 3 finite metres, got {self.origin_map!r}")

    def map_to_ned(self, p_map: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Map ENU position(s) (..., 3) to local NED metres."""
        return enu_to_ned(np.asarray(p_map, dtype=np.float64) - np.asarray(self.origin_map))

    def ned_to_map(self, p_ned: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Local NED position(s) (..., 3) to map ENU metres."""
        return ned_to_enu(p_ned) + np.asarray(self.origin_map)


@dataclass(frozen=True)
class GeodeticReference:
    """Local NED <-> latitude/longitude/AMSL altitude around a reference point (PX4 lib/geo)."""

    lat_deg: float
    lon_deg: float
    alt_m: float

    def __post_init__(self) -> None:
        if not (-90.0 < self.lat_deg < 90.0) or not (-180.0 <= self.lon_deg <= 180.0):
            raise ValueError(f"home latitude/longitude out of range: {self.lat_deg}, {self.lon_deg}")
        if not math.isfinite(self.alt_m):
            raise ValueError(f"home altitude must be finite, got {self.alt_m}")

    def ned_to_geodetic(self, north_m: float, east_m: float, down_m: float) -> tuple[float, float, float]:
        """(lat_deg, lon_deg, alt_m AMSL) of a local NED point (azimuthal equidistant)."""
        x = north_m / EARTH_RADIUS_M
        y = east_m / EARTH_RADIUS_M
        lat0 = math.radians(self.lat_deg)
        lon0 = math.radians(self.lon_deg)
        c = math.hypot(x, y)
        if c < 1e-15:
            return self.lat_deg, self.lon_deg, self.alt_m - down_m
        sin_c, cos_c = math.sin(c), math.cos(c)
        lat = math.asin(cos_c * math.sin(lat0) + x * sin_c * math.cos(lat0) / c)
        lon = lon0 + math.atan2(y * sin_c, c * math.cos(lat0) * cos_c - x * math.sin(lat0) * sin_c)
        return math.degrees(lat), math.degrees(lon), self.alt_m - down_m

    def geodetic_to_ned(self, lat_deg: float, lon_deg: float, alt_m: float) -> tuple[float, float, float]:
        """Local NED metres of a latitude/longitude/AMSL altitude (inverse of the above)."""
        lat0 = math.radians(self.lat_deg)
        lat = math.radians(lat_deg)
        dlon = math.radians(lon_deg - self.lon_deg)
        cos_c = math.sin(lat0) * math.sin(lat) + math.cos(lat0) * math.cos(lat) * math.cos(dlon)
        cos_c = max(-1.0, min(1.0, cos_c))
        c = math.acos(cos_c)
        k = c / math.sin(c) if abs(c) > 1e-15 else 1.0
        north = k * (math.cos(lat0) * math.sin(lat) - math.sin(lat0) * math.cos(lat) * math.cos(dlon))
        east = k * math.cos(lat) * math.sin(dlon)
        return north * EARTH_RADIUS_M, east * EARTH_RADIUS_M, self.alt_m - alt_m
