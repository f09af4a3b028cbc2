"""Time-optimal trajectory through the collision-free legs of a tour (TOPP-RA, velocity/acceleration limits).

Each leg is a shortened polyline from the path planner, densified and fitted with a cubic
spline in (x, y, z, yaw); a spline that cuts a corner into the clearance is refined with more
knots until it stays in free cells. TOPP-RA (Pham and Pham 2018) then finds the fastest timing
under PX4-style limits: horizontal speed as a norm, vertical speed, per-axis acceleration, yaw
rate and yaw acceleration (TOPP-RA has no jerk limit; the controller's own jerk limit applies).
The heading turns toward each hole: the viewpoint's yaw is reached at the viewpoint and the
yaw is interpolated along each leg. ``stop_at_viewpoints`` stops (and dwells) at every
viewpoint; otherwise the whole tour is one pass-through path.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import toppra
import toppra.algorithm
import toppra.constraint
from holefill.occupancy import OccupancyGrid

from uav_sim_bridge.flight.errors import PlanningError
from uav_sim_bridge.flight.path_planner import PathPlanner, PlannedPath

__all__ = ["FlightPlan", "Trajectory", "TrajectoryConfig", "plan_flight", "time_parametrize"]

toppra.setup_logging("WARNING")


@dataclass(frozen=True)
class TrajectoryConfig:
    """Kinematic limits, viewpoint behaviour and sampling of the flown trajectory."""

    max_speed_xy_mps: float = 1.0
    max_speed_z_mps: float = 0.5
    max_accel_xy_mps2: float = 1.0
    max_accel_z_mps2: float = 0.5
    max_yaw_rate_radps: float = 1.0
    max_yaw_accel_radps2: float = 2.0
    stop_at_viewpoints: bool = True
    dwell_s: float = 0.0
    sample_rate_hz: float = 20.0
    takeoff_height_m: float = 1.0
    return_to_start: bool = True
    knot_spacing_m: float = 0.5
    max_refinements: int = 6

    def __post_init__(self) -> None:
        for name in (
            "max_speed_xy_mps",
            "max_speed_z_mps",
            "max_accel_xy_mps2",
            "max_accel_z_mps2",
            "max_yaw_rate_radps",
            "max_yaw_accel_radps2",
            "sample_rate_hz",
            "knot_spacing_m",
        ):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.dwell_s < 0.0:
            raise ValueError(f"dwell_s must be >= 0, got {self.dwell_s}")
        if self.takeoff_height_m < 0.0:
            raise ValueError(f"takeoff_height_m must be >= 0, got {self.takeoff_height_m}")
        if self.max_refinements < 0:
            raise ValueError(f"max_refinements must be >= 0, got {self.max_refinements}")


@dataclass(frozen=True)
class Trajectory:
    """Setpoints sampled in time (map ENU): position, velocity, acceleration, yaw and yaw rate."""

    times_s: npt.NDArray[np.float64]
    positions_m: npt.NDArray[np.float64]
    velocities_mps: npt.NDArray[np.float64]
    accelerations_mps2: npt.NDArray[np.float64]
    yaws_rad: npt.NDArray[np.float64]
    yaw_rates_radps: npt.NDArray[np.float64]
    viewpoint_times_s: npt.NDArray[np.float64]

    @property
    def duration_s(self) -> float:
        """Time from the first to the last setpoint."""
        return float(self.times_s[-1] - self.times_s[0]) if len(self.times_s) else 0.0

    @property
    def length_m(self) -> float:
        """Length of the sampled flight path."""
        return float(np.linalg.norm(np.diff(self.positions_m, axis=0), axis=1).sum())

    def sample(self, t_s: float) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], float]:
        """Position, velocity and yaw at time ``t_s`` (clamped to the trajectory), interpolated."""
        t = float(np.clip(t_s, self.times_s[0], self.times_s[-1]))
        k = int(np.clip(np.searchsorted(self.times_s, t, side="right") - 1, 0, len(self.times_s) - 2))
        if len(self.times_s) < 2:
            return self.positions_m[0].copy(), self.velocities_mps[0].copy(), float(self.yaws_rad[0])
        span = self.times_s[k + 1] - self.times_s[k]
        w = 0.0 if span <= 0.0 else (t - self.times_s[k]) / span
        pos = (1.0 - w) * self.positions_m[k] + w * self.positions_m[k + 1]
        vel = (1.0 - w) * self.velocities_mps[k] + w * self.velocities_mps[k + 1]
        yaw = (1.0 - w) * self.yaws_rad[k] + w * self.yaws_rad[k + 1]
        return pos, vel, float(np.arctan2(np.sin(yaw), np.cos(yaw)))


@dataclass(frozen=True)
class FlightPlan:
    """Collision-free legs between the anchors (take-off, viewpoints, return) and their trajectory."""

    anchors_m: npt.NDArray[np.float64]
    anchor_yaws_rad: npt.NDArray[np.float64]
    legs: tuple[PlannedPath, ...]
    trajectory: Trajectory
    viewpoint_count: int

    @property
    def path_length_m(self) -> float:
        """Sum of the planned leg lengths (the polyline the trajectory follows)."""
        return float(sum(leg.length_m for leg in self.legs))


def _unwrap_from(start: float, target: float) -> float:
    """``target`` shifted by whole turns to lie within pi of ``start``."""
    return start + float(np.arctan2(np.sin(target - start), np.cos(target - start)))


def _densify(points: npt.NDArray[np.float64], spacing_m: float) -> npt.NDArray[np.float64]:
    out = [points[:1]]
    for a, b in itertools.pairwise(points):
        n = max(1, int(np.ceil(np.linalg.norm(b - a) / spacing_m)))
        t = np.linspace(0.0, 1.0, n + 1)[1:, None]
        out.append(a + t * (b - a))
    return np.vstack(out)


def _spline(points: npt.NDArray[np.float64], yaws: npt.NDArray[np.float64]) -> toppra.SplineInterpolator:
    chord = np.linalg.norm(np.diff(points, axis=0), axis=1)
    ss = np.concatenate([[0.0], np.cumsum(np.maximum(chord, 1e-6))])
    bc = "natural" if len(points) > 2 else "not-a-knot"
    return toppra.SplineInterpolator(ss, np.column_stack([points, yaws]), bc_type=bc)


def _leg_yaws(points: npt.NDArray[np.float64], yaw_start: float, yaw_end: float) -> npt.NDArray[np.float64]:
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(points, axis=0), axis=1))])
    w = s / s[-1] if s[-1] > 0 else np.linspace(0.0, 1.0, len(points))
    return yaw_start + w * (yaw_end - yaw_start)


def _fit_collision_free(
    grid: OccupancyGrid, polyline: npt.NDArray[np.float64], yaws: npt.NDArray[np.float64], cfg: TrajectoryConfig
) -> toppra.SplineInterpolator:
    """Spline through a densified polyline, with knots added where it leaves the free space."""
    pts = _densify(polyline, cfg.knot_spacing_m)
    yw = np.interp(
        np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))]),
        np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(polyline, axis=0), axis=1))]),
        yaws,
    )
    step = 0.5 * grid.resolution_m
    for _ in range(cfg.max_refinements + 1):
        if len(pts) < 2:
            break
        path = _spline(pts, yw)
        lo, hi = path.path_interval
        ss = np.linspace(lo, hi, max(2, int(np.ceil((hi - lo) / step)) + 1))
        sample = path(ss)[:, :3]
        bad = ~grid.is_free(sample)
        if not bad.any():
            return path
        knots = path.ss_waypoints
        seg = np.unique(np.clip(np.searchsorted(knots, ss[bad]) - 1, 0, len(knots) - 2))
        seg = np.unique(np.clip(np.concatenate([seg - 1, seg, seg + 1]), 0, len(knots) - 2))
        mids = 0.5 * (pts[seg] + pts[seg + 1])
        mid_yaws = 0.5 * (yw[seg] + yw[seg + 1])
        pts = np.insert(pts, seg + 1, mids, axis=0)
        yw = np.insert(yw, seg + 1, mid_yaws)
    fine = _densify(polyline, 0.5 * grid.resolution_m)
    return _spline(fine, np.interp(np.linspace(0, 1, len(fine)), np.linspace(0, 1, len(yaws)), yaws))


def time_parametrize(
    path: toppra.SplineInterpolator, cfg: TrajectoryConfig, *, t0_s: float = 0.0
) -> Trajectory:
    """Fastest timing of one geometric path with zero speed at both ends (TOPP-RA)."""
    lo, hi = path.path_interval
    v_xy, v_z, v_yaw = cfg.max_speed_xy_mps, cfg.max_speed_z_mps, cfg.max_yaw_rate_radps

    def vlim(s: float) -> npt.NDArray[np.float64]:
        d = np.asarray(path(s, 1), dtype=np.float64).reshape(4)
        dxy = float(np.hypot(d[0], d[1]))
        if dxy > 1e-9:
            lim_x = v_xy * abs(d[0]) / dxy
            lim_y = v_xy * abs(d[1]) / dxy
        else:
            lim_x = lim_y = v_xy
        lims = np.maximum([lim_x, lim_y, v_z, v_yaw], 1e-6)
        return np.column_stack([-lims, lims])

    a_axis = cfg.max_accel_xy_mps2 / np.sqrt(2.0)
    alim = np.array([a_axis, a_axis, cfg.max_accel_z_mps2, cfg.max_yaw_accel_radps2])
    constraints = [
        toppra.constraint.JointVelocityConstraintVarying(vlim),
        toppra.constraint.JointAccelerationConstraint(np.column_stack([-alim, alim])),
    ]
    n_grid = int(np.clip(np.ceil((hi - lo) / 0.05), 50, 2000))
    algo = toppra.algorithm.TOPPRA(
        constraints, path, gridpoints=np.linspace(lo, hi, n_grid + 1), parametrizer="ParametrizeConstAccel"
    )
    timed = algo.compute_trajectory(0.0, 0.0)
    if timed is None:
        raise PlanningError("TOPP-RA found no feasible timing for a leg")
    duration = float(timed.duration)
    n = max(2, int(np.ceil(duration * cfg.sample_rate_hz)) + 1)
    ts = np.linspace(0.0, duration, n)
    q, dq, ddq = timed(ts), timed(ts, 1), timed(ts, 2)
    return Trajectory(
        times_s=ts + t0_s,
        positions_m=np.asarray(q[:, :3], dtype=np.float64),
        velocities_mps=np.asarray(dq[:, :3], dtype=np.float64),
        accelerations_mps2=np.asarray(ddq[:, :3], dtype=np.float64),
        yaws_rad=np.asarray(q[:, 3], dtype=np.float64),
        yaw_rates_radps=np.asarray(dq[:, 3], dtype=np.float64),
        viewpoint_times_s=np.empty(0),
    )


def _hold(position: npt.NDArray[np.float64], yaw: float, t0_s: float, dwell_s: float, rate_hz: float) -> Trajectory:
    n = max(2, int(np.ceil(dwell_s * rate_hz)) + 1)
    zeros = np.zeros((n, 3))
    return Trajectory(
        times_s=t0_s + np.linspace(0.0, dwell_s, n),
        positions_m=np.tile(position, (n, 1)),
        velocities_mps=zeros,
        accelerations_mps2=zeros.copy(),
        yaws_rad=np.full(n, yaw),
        yaw_rates_radps=np.zeros(n),
        viewpoint_times_s=np.empty(0),
    )


def _concat(parts: Sequence[Trajectory], viewpoint_times_s: npt.NDArray[np.float64]) -> Trajectory:
    def cat(name: str) -> npt.NDArray[np.float64]:
        arrays = [getattr(p, name) if k == 0 else getattr(p, name)[1:] for k, p in enumerate(parts)]
        return np.concatenate(arrays, axis=0)

    return Trajectory(
        times_s=cat("times_s"),
        positions_m=cat("positions_m"),
        velocities_mps=cat("velocities_mps"),
        accelerations_mps2=cat("accelerations_mps2"),
        yaws_rad=cat("yaws_rad"),
        yaw_rates_radps=cat("yaw_rates_radps"),
        viewpoint_times_s=viewpoint_times_s,
    )


def plan_flight(
    planner: PathPlanner,
    start_m: npt.ArrayLike,
    viewpoints_m: npt.ArrayLike,
    viewpoint_yaws_rad: npt.ArrayLike,
    config: TrajectoryConfig | None = None,
) -> FlightPlan:
    """Legs and trajectory: take off above ``start_m``, visit the viewpoints in order, come back."""
    cfg = config or TrajectoryConfig()
    grid = planner.grid
    vps = np.asarray(viewpoints_m, dtype=np.float64).reshape(-1, 3)
    yaws = np.asarray(viewpoint_yaws_rad, dtype=np.float64).reshape(-1)
    if len(vps) != len(yaws):
        raise PlanningError(f"{len(vps)} viewpoints but {len(yaws)} yaws")
    takeoff = np.asarray(start_m, dtype=np.float64).reshape(3) + np.array([0.0, 0.0, cfg.takeoff_height_m])
    takeoff = grid.nearest_free(takeoff)
    anchors = [takeoff, *vps]
    first_yaw = float(yaws[0]) if len(yaws) else 0.0
    anchor_yaws = [first_yaw]
    for y in yaws:
        anchor_yaws.append(_unwrap_from(anchor_yaws[-1], float(y)))
    if cfg.return_to_start and len(vps):
        anchors.append(takeoff)
        anchor_yaws.append(anchor_yaws[-1])
    anchors_m = np.vstack(anchors)
    anchor_yaws_rad = np.asarray(anchor_yaws)
    legs = tuple(planner.plan(a, b) for a, b in itertools.pairwise(anchors_m))

    parts: list[Trajectory] = []
    t = 0.0
    visit_times: list[float] = []
    if cfg.stop_at_viewpoints:
        for k, leg in enumerate(legs):
            ya, yb = anchor_yaws_rad[k], anchor_yaws_rad[k + 1]
            if leg.length_m < 1e-6 and abs(yb - ya) < 1e-6:
                continue
            geom = _fit_collision_free(grid, leg.points_m, _leg_yaws(leg.points_m, ya, yb), cfg)
            part = time_parametrize(geom, cfg, t0_s=t)
            parts.append(part)
            t = float(part.times_s[-1])
            if k + 1 <= len(vps):
                visit_times.append(t)
                if cfg.dwell_s > 0.0:
                    parts.append(_hold(part.positions_m[-1], float(part.yaws_rad[-1]), t, cfg.dwell_s, cfg.sample_rate_hz))
                    t += cfg.dwell_s
    else:
        pts, yw = [anchors_m[:1]], [anchor_yaws_rad[:1]]
        for k, leg in enumerate(legs):
            pts.append(leg.points_m[1:])
            yw.append(_leg_yaws(leg.points_m, anchor_yaws_rad[k], anchor_yaws_rad[k + 1])[1:])
        poly, poly_yaws = np.vstack(pts), np.concatenate(yw)
        keep = np.concatenate([[True], np.linalg.norm(np.diff(poly, axis=0), axis=1) > 1e-6])
        part = time_parametrize(_fit_collision_free(grid, poly[keep], poly_yaws[keep], cfg), cfg)
        parts.append(part)
        for p in vps:
            visit_times.append(float(part.times_s[int(np.argmin(np.linalg.norm(part.positions_m - p, axis=1)))]))
    if not parts:
        parts.append(_hold(takeoff, first_yaw, 0.0, 0.0, cfg.sample_rate_hz))
    return FlightPlan(
        anchors_m=anchors_m,
        anchor_yaws_rad=anchor_yaws_rad,
        legs=legs,
        trajectory=_concat(parts, np.asarray(visit_times)),
        viewpoint_count=len(vps),
    )
