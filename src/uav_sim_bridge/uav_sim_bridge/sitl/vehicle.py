"""Quadrotor rigid body and a cascaded PX4-style position/velocity/attitude/rate controller.

Everything here is in the MAVLink local frame: NED metres for position, FRD body axes, quaternion
``(w, x, y, z)`` rotating FRD into NED. The inner loops (rate controller, motors) are modelled as
first-order lags of the body rates and the collective thrust; the translational dynamics are
``m a = R(q) (0, 0, -T) + m g + F_drag(v - wind)``. Scalar float arithmetic keeps one step in
tens of microseconds, so the body integrates at 250 Hz well above real time.
"""

from __future__ import annotations

import math
import random
from collections.abc import Mapping
from dataclasses import dataclass, field

__all__ = ["GRAVITY_MPS2", "Setpoint", "Vehicle", "VehicleConfig", "VehicleState"]

GRAVITY_MPS2 = 9.80665
_NAN = float("nan")


@dataclass(frozen=True)
class VehicleConfig:
    """Airframe, inner-loop lags, environment (wind, noise) and contact behaviour.

    ``rest_height_m`` is how high the body origin (where the LiDAR sits) is above the floor
    when landed; the spawn point on the floor is the local NED origin.
    """

    mass_kg: float = 1.5
    thrust_to_weight: float = 2.5
    linear_drag_n_per_mps: float = 0.25
    quadratic_drag_n_per_mps2: float = 0.03
    rate_time_constant_s: float = 0.03
    thrust_time_constant_s: float = 0.02
    wind_ned_mps: tuple[float, float, float] = (0.0, 0.0, 0.0)
    gust_std_mps: float = 0.0
    gust_time_constant_s: float = 2.0
    position_noise_std_m: float = 0.0
    velocity_noise_std_mps: float = 0.0
    crash_speed_mps: float = 2.5
    rest_height_m: float = 0.1
    seed: int = 0

    def __post_init__(self) -> None:
        positive = {
            "mass_kg": self.mass_kg,
            "rate_time_constant_s": self.rate_time_constant_s,
            "thrust_time_constant_s": self.thrust_time_constant_s,
            "gust_time_constant_s": self.gust_time_constant_s,
            "crash_speed_mps": self.crash_speed_mps,
        }
        for name, value in positive.items():
            if not (math.isfinite(value) and value > 0.0):
                raise ValueError(f"{name} must be positive, got {value}")
        if not self.thrust_to_weight > 1.2:
            raise ValueError(f"thrust_to_weight must exceed 1.2 to fly, got {self.thrust_to_weight}")
        for name in ("linear_drag_n_per_mps", "quadratic_drag_n_per_mps2", "gust_std_mps", "rest_height_m",
                     "position_noise_std_m", "velocity_noise_std_mps"):
            value = getattr(self, name)
            if not (math.isfinite(value) and value >= 0.0):
                raise ValueError(f"{name} must be >= 0, got {value}")
        if len(self.wind_ned_mps) != 3 or not all(math.isfinite(w) for w in self.wind_ned_mps):
            raise ValueError(f"wind_ned_mps must be 3 finite numbers, got {self.wind_ned_mps!r}")


@dataclass
class Setpoint:
    """What the controller tracks, NED; NaN marks a component as not commanded (type_mask)."""

    position_m: tuple[float, float, float] = (_NAN, _NAN, _NAN)
    velocity_mps: tuple[float, float, float] = (_NAN, _NAN, _NAN)
    acceleration_mps2: tuple[float, float, float] = (_NAN, _NAN, _NAN)
    yaw_rad: float = _NAN
    yaw_rate_radps: float = _NAN
    max_speed_xy_mps: float = _NAN
    max_speed_up_mps: float = _NAN


@dataclass(frozen=True)
class VehicleState:
    """A snapshot of the body (true or estimated), NED/FRD, SI units."""

    position_ned_m: tuple[float, float, float]
    velocity_ned_mps: tuple[float, float, float]
    quaternion: tuple[float, float, float, float]
    rates_frd_radps: tuple[float, float, float]
    acceleration_ned_mps2: tuple[float, float, float]
    on_ground: bool
    thrust_fraction: float

    @property
    def yaw_rad(self) -> float:
        """NED yaw of the body."""
        w, x, y, z = self.quaternion
        return math.atan2(2.0 * (w * z + x * y), 1.0 - 2.0 * (y * y + z * z))


@dataclass
class _Integrators:
    vel_i: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    vel_sp: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    yaw_sp: float = _NAN


def _clamp(value: float, lo: float, hi: float) -> float:
    return lo if value < lo else hi if value > hi else value


class Vehicle:
    """The quadrotor: :meth:`step` integrates controller and body over ``dt_s`` of sim time."""

    def __init__(self, config: VehicleConfig, params: Mapping[str, float], yaw_rad: float = 0.0) -> None:
        self.config = config
        self.params = params
        self._rng = random.Random(config.seed)
        self.p = [0.0, 0.0, 0.0]
        self.v = [0.0, 0.0, 0.0]
        self.a = [0.0, 0.0, 0.0]
        self.q = [math.cos(yaw_rad / 2.0), 0.0, 0.0, math.sin(yaw_rad / 2.0)]
        self.w = [0.0, 0.0, 0.0]
        self.thrust_n = 0.0
        self.on_ground = True
        self._in_contact = True
        self.gust = [0.0, 0.0, 0.0]
        self.max_thrust_n = config.thrust_to_weight * config.mass_kg * GRAVITY_MPS2
        self._ctl = _Integrators()

    # -- state -----------------------------------------------------------------------------
    def true_state(self) -> VehicleState:
        """The exact body state."""
        return VehicleState(
            tuple(self.p), tuple(self.v), tuple(self.q), tuple(self.w), tuple(self.a),  # type: ignore[arg-type]
            self.on_ground, self.thrust_n / self.max_thrust_n,
        )

    def estimated_state(self) -> VehicleState:
        """The state as the autopilot's estimator would report it (true plus sensor noise)."""
        cfg = self.config
        if cfg.position_noise_std_m == 0.0 and cfg.velocity_noise_std_mps == 0.0:
            return self.true_state()
        g = self._rng.gauss
        p = tuple(c + g(0.0, cfg.position_noise_std_m) for c in self.p)
        v = tuple(c + g(0.0, cfg.velocity_noise_std_mps) for c in self.v)
        return VehicleState(p, v, tuple(self.q), tuple(self.w), tuple(self.a),  # type: ignore[arg-type]
                            self.on_ground, self.thrust_n / self.max_thrust_n)

    def reset_controller(self) -> None:
        """Forget integrators and slewed setpoints (on arming, disarming, mode changes)."""
        self._ctl = _Integrators()
        self._ctl.vel_sp = list(self.v)

    def place(self, position_ned_m: tuple[float, float, float]) -> None:
        """Put the body at rest at a position (spawn)."""
        self.p = [float(c) for c in position_ned_m]
        self.v = [0.0, 0.0, 0.0]
        self.a = [0.0, 0.0, 0.0]
        self.w = [0.0, 0.0, 0.0]

    # -- control ---------------------------------------------------------------------------
    def _acceleration_setpoint(self, sp: Setpoint, est: VehicleState, dt: float) -> list[float]:
        """Position P -> velocity (limited, slewed) -> velocity PI -> acceleration, per axis."""
        prm = self.params
        ctl = self._ctl
        p, v = est.position_ned_m, est.velocity_ned_mps
        kp = (prm["MPC_XY_P"], prm["MPC_XY_P"], prm["MPC_Z_P"])
        vel_cmd: list[float | None] = [None, None, None]
        for i in range(3):
            pos_i, vel_i = sp.position_m[i], sp.velocity_mps[i]
            if pos_i == pos_i:
                vel_cmd[i] = kp[i] * (pos_i - p[i]) + (vel_i if vel_i == vel_i else 0.0)
            elif vel_i == vel_i:
                vel_cmd[i] = vel_i
        vmax_xy = prm["MPC_XY_VEL_MAX"]
        if sp.max_speed_xy_mps == sp.max_speed_xy_mps:
            vmax_xy = min(vmax_xy, sp.max_speed_xy_mps)
        acc_hor = prm["MPC_ACC_HOR_MAX"]
        if vel_cmd[0] is not None and vel_cmd[1] is not None:
            vx, vy = vel_cmd[0], vel_cmd[1]
            if sp.position_m[0] == sp.position_m[0] and sp.position_m[1] == sp.position_m[1]:
                dist = math.hypot(sp.position_m[0] - p[0], sp.position_m[1] - p[1])
                vmax_xy = min(vmax_xy, math.sqrt(2.0 * acc_hor * 0.8 * dist) + 0.05)
            speed = math.hypot(vx, vy)
            if speed > vmax_xy:
                vel_cmd[0], vel_cmd[1] = vx * vmax_xy / speed, vy * vmax_xy / speed
        if vel_cmd[2] is not None:
            up = prm["MPC_Z_VEL_MAX_UP"]
            if sp.max_speed_up_mps == sp.max_speed_up_mps:
                up = min(up, sp.max_speed_up_mps)
            vel_cmd[2] = _clamp(vel_cmd[2], -up, prm["MPC_Z_VEL_MAX_DN"])
        # slew the velocity setpoint: the acceleration limits of PX4's trajectory generator
        dvx = dvy = 0.0
        if vel_cmd[0] is not None and vel_cmd[1] is not None:
            dvx, dvy = vel_cmd[0] - ctl.vel_sp[0], vel_cmd[1] - ctl.vel_sp[1]
            dv = math.hypot(dvx, dvy)
            step = acc_hor * dt
            if dv > step:
                dvx, dvy = dvx * step / dv, dvy * step / dv
        ctl.vel_sp[0] = ctl.vel_sp[0] + dvx if vel_cmd[0] is not None else v[0]
        ctl.vel_sp[1] = ctl.vel_sp[1] + dvy if vel_cmd[1] is not None else v[1]
        if vel_cmd[2] is not None:
            dz = _clamp(vel_cmd[2] - ctl.vel_sp[2], -prm["MPC_ACC_UP_MAX"] * dt, prm["MPC_ACC_DOWN_MAX"] * dt)
            ctl.vel_sp[2] += dz
        else:
            ctl.vel_sp[2] = v[2]
        kv = (prm["MPC_XY_VEL_P_ACC"], prm["MPC_XY_VEL_P_ACC"], prm["MPC_Z_VEL_P_ACC"])
        ki = (prm["MPC_XY_VEL_I_ACC"], prm["MPC_XY_VEL_I_ACC"], prm["MPC_Z_VEL_I_ACC"])
        acc = [0.0, 0.0, 0.0]
        for i in range(3):
            ff = sp.acceleration_mps2[i]
            ff = ff if ff == ff else 0.0
            if vel_cmd[i] is None:
                acc[i] = ff
                continue
            err = ctl.vel_sp[i] - v[i]
            if not self.on_ground:
                ctl.vel_i[i] = _clamp(ctl.vel_i[i] + ki[i] * err * dt, -3.0, 3.0)
            acc[i] = kv[i] * err + ctl.vel_i[i] + ff
        return acc

    def _attitude_from_acceleration(self, acc: list[float], yaw_sp: float) -> tuple[list[float], float]:
        """Thrust direction (tilt-limited, vertical first) and yaw -> quaternion setpoint, thrust N."""
        m = self.config.mass_kg
        fx, fy, fz = acc[0], acc[1], acc[2] - GRAVITY_MPS2
        fz = min(fz, -0.1 * GRAVITY_MPS2)
        tilt_max = math.radians(self.params["MPC_TILTMAX_AIR"])
        horizontal = math.hypot(fx, fy)
        max_horizontal = -fz * math.tan(tilt_max)
        if horizontal > max_horizontal:
            fx, fy = fx * max_horizontal / horizontal, fy * max_horizontal / horizontal
        norm = math.sqrt(fx * fx + fy * fy + fz * fz)
        thrust = min(m * norm, self.max_thrust_n)
        zx, zy, zz = -fx / norm, -fy / norm, -fz / norm
        cy, sy = math.cos(yaw_sp), math.sin(yaw_sp)
        # x_b = y_c x z_b with y_c = (-sin yaw, cos yaw, 0)
        xx, xy, xz = cy * zz, sy * zz, -sy * zy - cy * zx
        xn = math.sqrt(xx * xx + xy * xy + xz * xz)
        xx, xy, xz = xx / xn, xy / xn, xz / xn
        yx, yy, yz = zy * xz - zz * xy, zz * xx - zx * xz, zx * xy - zy * xx
        return _matrix_to_quat(xx, yx, zx, xy, yy, zy, xz, yz, zz), thrust

    def _rate_setpoint(self, q_sp: list[float], yaw_rate_ff: float, yaw_rate_max: float) -> list[float]:
        """Quaternion attitude error -> body rate setpoint, limited (PX4 AttitudeControl)."""
        w, x, y, z = self.q
        sw, sx, sy, sz = q_sp
        # q_err = conj(q) * q_sp
        ew = w * sw + x * sx + y * sy + z * sz
        ex = w * sx - x * sw - y * sz + z * sy
        ey = w * sy + x * sz - y * sw - z * sx
        ez = w * sz - x * sy + y * sx - z * sw
        sign = 2.0 if ew >= 0.0 else -2.0
        prm = self.params
        rp_max = math.radians(prm["MC_ROLLRATE_MAX"])
        rates = [
            _clamp(sign * ex * prm["MC_ROLL_P"], -rp_max, rp_max),
            _clamp(sign * ey * prm["MC_PITCH_P"], -rp_max, rp_max),
            _clamp(sign * ez * prm["MC_YAW_P"] + yaw_rate_ff, -yaw_rate_max, yaw_rate_max),
        ]
        return rates

    def _yaw_setpoint(self, sp: Setpoint, dt: float, yaw_rate_max: float) -> tuple[float, float]:
        """Yaw target slewed at the yaw rate limit, and the yaw rate feed-forward."""
        ctl = self._ctl
        current = math.atan2(2.0 * (self.q[0] * self.q[3] + self.q[1] * self.q[2]),
                             1.0 - 2.0 * (self.q[2] ** 2 + self.q[3] ** 2))
        if ctl.yaw_sp != ctl.yaw_sp:
            ctl.yaw_sp = current
        if sp.yaw_rad == sp.yaw_rad:
            err = (sp.yaw_rad - ctl.yaw_sp + math.pi) % (2.0 * math.pi) - math.pi
            step = yaw_rate_max * dt
            ctl.yaw_sp += _clamp(err, -step, step)
            return ctl.yaw_sp, _clamp(err / dt, -yaw_rate_max, yaw_rate_max) if abs(err) > step else 0.0
        if sp.yaw_rate_radps == sp.yaw_rate_radps:
            rate = _clamp(sp.yaw_rate_radps, -yaw_rate_max, yaw_rate_max)
            ctl.yaw_sp += rate * dt
            return ctl.yaw_sp, rate
        return ctl.yaw_sp, 0.0

    # -- physics ---------------------------------------------------------------------------
    def step(self, dt_s: float, setpoint: Setpoint | None, ground_down_m: float) -> float:
        """Advance ``dt_s``; ``setpoint`` None means motors off (disarmed).

        ``ground_down_m`` is the floor's NED down coordinate under the body (``inf``: none).
        Returns the downward speed at a ground impact this step (0 without one), so the
        simulator can call a hard landing a crash.
        """
        cfg = self.config
        est = self.estimated_state()
        if setpoint is None:
            thrust_sp = 0.0
            rates_sp = [0.0, 0.0, 0.0]
        else:
            yaw_rate_max = math.radians(min(self.params["MPC_YAWRAUTO_MAX"], self.params["MC_YAWRATE_MAX"]))
            acc = self._acceleration_setpoint(setpoint, est, dt_s)
            yaw_sp, yaw_ff = self._yaw_setpoint(setpoint, dt_s, yaw_rate_max)
            q_sp, thrust_sp = self._attitude_from_acceleration(acc, yaw_sp)
            rates_sp = self._rate_setpoint(q_sp, yaw_ff, yaw_rate_max)
        # inner loops: first-order rate and thrust response
        k_rate = min(1.0, dt_s / cfg.rate_time_constant_s)
        k_thrust = min(1.0, dt_s / cfg.thrust_time_constant_s)
        w = self.w
        for i in range(3):
            w[i] += (rates_sp[i] - w[i]) * k_rate
        self.thrust_n += (thrust_sp - self.thrust_n) * k_thrust
        # attitude integration q <- q (x) exp(w dt / 2)
        qw, qx, qy, qz = self.q
        hx, hy, hz = 0.5 * w[0] * dt_s, 0.5 * w[1] * dt_s, 0.5 * w[2] * dt_s
        qw, qx, qy, qz = (
            qw - qx * hx - qy * hy - qz * hz,
            qx + qw * hx + qy * hz - qz * hy,
            qy + qw * hy - qx * hz + qz * hx,
            qz + qw * hz + qx * hy - qy * hx,
        )
        n = math.sqrt(qw * qw + qx * qx + qy * qy + qz * qz)
        self.q = [qw / n, qx / n, qy / n, qz / n]
        # translational dynamics
        self._update_gust(dt_s)
        wind = cfg.wind_ned_mps
        ax_air = [self.v[i] - wind[i] - self.gust[i] for i in range(3)]
        speed_air = math.sqrt(ax_air[0] ** 2 + ax_air[1] ** 2 + ax_air[2] ** 2)
        drag_k = cfg.linear_drag_n_per_mps + cfg.quadratic_drag_n_per_mps2 * speed_air
        qw, qx, qy, qz = self.q
        t_over_m = self.thrust_n / cfg.mass_kg
        # body z axis in NED is the third column of R(q); thrust acts along -z_b
        bzx = 2.0 * (qx * qz + qw * qy)
        bzy = 2.0 * (qy * qz - qw * qx)
        bzz = 1.0 - 2.0 * (qx * qx + qy * qy)
        acc = [
            -t_over_m * bzx - drag_k * ax_air[0] / cfg.mass_kg,
            -t_over_m * bzy - drag_k * ax_air[1] / cfg.mass_kg,
            -t_over_m * bzz - drag_k * ax_air[2] / cfg.mass_kg + GRAVITY_MPS2,
        ]
        for i in range(3):
            self.v[i] += acc[i] * dt_s
            self.p[i] += self.v[i] * dt_s
        self.a = acc
        return self._ground_contact(ground_down_m)

    def _ground_contact(self, ground_down_m: float) -> float:
        """Resolve contact with the floor; returns the downward speed of a touchdown, else 0."""
        if self.p[2] < ground_down_m:
            self.on_ground = False
            self._in_contact = False
            return 0.0
        impact = 0.0 if self._in_contact else max(0.0, self.v[2])
        self._in_contact = True
        self.p[2] = ground_down_m
        if self.v[2] > 0.0:
            self.v[2] = 0.0
        if self.thrust_n < self.config.mass_kg * GRAVITY_MPS2:
            # resting on the floor: friction stops it, the legs level it
            self.v[0] = self.v[1] = 0.0
            qw, qz = self.q[0], self.q[3]
            n = math.hypot(qw, qz) or 1.0
            self.q = [qw / n, 0.0, 0.0, qz / n]
            self.w = [0.0, 0.0, 0.0]
            self.a = [0.0, 0.0, 0.0]
            self.on_ground = True
        return impact

    def _update_gust(self, dt_s: float) -> None:
        cfg = self.config
        if cfg.gust_std_mps == 0.0:
            return
        decay = math.exp(-dt_s / cfg.gust_time_constant_s)
        scale = cfg.gust_std_mps * math.sqrt(1.0 - decay * decay)
        for i in range(3):
            self.gust[i] = self.gust[i] * decay + self._rng.gauss(0.0, scale)


def _matrix_to_quat(m00: float, m01: float, m02: float, m10: float, m11: float, m12: float,
                    m20: float, m21: float, m22: float) -> list[float]:
    """(w, x, y, z) of a rotation matrix given row by row (Shepperd's method)."""
    trace = m00 + m11 + m22
    if trace > 0.0:
        s = 2.0 * math.sqrt(trace + 1.0)
        return [0.25 * s, (m21 - m12) / s, (m02 - m20) / s, (m10 - m01) / s]
    if m00 > m11 and m00 > m22:
        s = 2.0 * math.sqrt(1.0 + m00 - m11 - m22)
        return [(m21 - m12) / s, 0.25 * s, (m01 + m10) / s, (m02 + m20) / s]
    if m11 > m22:
        s = 2.0 * math.sqrt(1.0 + m11 - m00 - m22)
        return [(m02 - m20) / s, (m01 + m10) / s, 0.25 * s, (m12 + m21) / s]
    s = 2.0 * math.sqrt(1.0 + m22 - m00 - m11)
    return [(m10 - m01) / s, (m02 + m20) / s, (m12 + m21) / s, 0.25 * s]
