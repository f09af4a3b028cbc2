"""ROS message conversions of the flight stack: trajectories and tours as nav_msgs/Path, odometry, matrices."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from geometry_msgs.msg import PoseStamped
from holefill.stamps import from_time_msg, to_time_msg
from nav_msgs.msg import Odometry, Path
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from uav_sim_bridge.flight.autopilot import Telemetry
from uav_sim_bridge.flight.errors import FlightError
from uav_sim_bridge.flight.trajectory import Trajectory
from uav_sim_bridge.sitl.frames import quat_from_yaw, quat_to_euler

__all__ = [
    "matrix_to_multiarray",
    "multiarray_to_matrix",
    "path_to_poses",
    "path_to_trajectory",
    "telemetry_to_odometry",
    "trajectory_to_path",
]


def trajectory_to_path(traj: Trajectory, *, frame_id: str = "map", start_ns: int = 0) -> Path:
    """``uav/trajectory``: one pose per setpoint, stamped ``start_ns`` + its time, yaw as orientation."""
    msg = Path()
    msg.header.frame_id = frame_id
    msg.header.stamp = to_time_msg(start_ns)
    for t, p, yaw in zip(traj.times_s, traj.positions_m, traj.yaws_rad, strict=True):
        pose = PoseStamped()
        pose.header.frame_id = frame_id
        pose.header.stamp = to_time_msg(start_ns + round(float(t) * 1e9))
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (float(v) for v in p)
        q = quat_from_yaw(float(yaw))
        o = pose.pose.orientation
        o.w, o.x, o.y, o.z = (float(v) for v in q)
        msg.poses.append(pose)
    return msg


def path_to_poses(msg: Path) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.int64]]:
    """Positions (N x 3), yaws (N, rad ENU) and stamps (N, ns) of a nav_msgs/Path."""
    n = len(msg.poses)
    pos = np.empty((n, 3))
    yaw = np.empty(n)
    stamps = np.empty(n, dtype=np.int64)
    for k, ps in enumerate(msg.poses):
        p, o = ps.pose.position, ps.pose.orientation
        pos[k] = (p.x, p.y, p.z)
        yaw[k] = quat_to_euler([o.w, o.x, o.y, o.z])[2]
        stamps[k] = from_time_msg(ps.header.stamp)
    return pos, yaw, stamps


def _stop_indices(pos: npt.NDArray[np.float64], t: npt.NDArray[np.float64], slow_mps: float = 0.1) -> npt.NDArray[np.int64]:
    """Samples where the path comes to rest (first sample of each rest), neither end included."""
    step = np.linalg.norm(np.diff(pos, axis=0), axis=1) / np.diff(t)
    before = np.concatenate([[np.inf], step])
    after = np.concatenate([step, [np.inf]])
    score = before + after
    prev = np.concatenate([[np.inf], score[:-1]])
    nxt = np.concatenate([score[1:], [np.inf]])
    slow = (score < 2.0 * slow_mps) & (score <= prev) & (score <= nxt)
    slow[[0, -1]] = False
    rest = np.flatnonzero(slow)
    if len(rest) == 0:
        return rest
    first = np.concatenate([[True], np.diff(rest) > 1])
    return rest[first]


def path_to_trajectory(msg: Path) -> Trajectory:
    """Rebuild a trajectory from a stamped Path: velocities by central differences, yaw unwrapped."""
    pos, yaw, stamps = path_to_poses(msg)
    if len(pos) < 2:
        raise FlightError(f"a trajectory needs at least 2 poses, got {len(pos)}")
    t = (stamps - stamps[0]) * 1e-9
    if np.any(np.diff(t) <= 0.0):
        raise FlightError("trajectory pose stamps must increase strictly")
    yaw = np.unwrap(yaw)
    vel = np.gradient(pos, t, axis=0)
    acc = np.gradient(vel, t, axis=0)
    stops = t[_stop_indices(pos, t)]
    return Trajectory(
        times_s=t,
        positions_m=pos,
        velocities_mps=vel,
        accelerations_mps2=acc,
        yaws_rad=yaw,
        yaw_rates_radps=np.gradient(yaw, t),
        viewpoint_times_s=stops,
    )


def telemetry_to_odometry(tel: Telemetry, *, stamp_ns: int, frame_id: str = "map", child_frame_id: str = "base_link") -> Odometry:
    """``uav/odometry`` in map ENU (twist in the map frame, as the bridge gets it from LOCAL_POSITION_NED)."""
    msg = Odometry()
    msg.header.frame_id = frame_id
    msg.header.stamp = to_time_msg(stamp_ns)
    msg.child_frame_id = child_frame_id
    p = msg.pose.pose.position
    p.x, p.y, p.z = (float(v) for v in tel.position_map_m)
    o = msg.pose.pose.orientation
    o.w, o.x, o.y, o.z = (float(v) for v in tel.orientation_wxyz)
    v = msg.twist.twist.linear
    v.x, v.y, v.z = (float(c) for c in tel.velocity_map_mps)
    return msg


def matrix_to_multiarray(matrix: npt.ArrayLike) -> Float64MultiArray:
    """An n x m matrix as Float64MultiArray (row-major, dims ``rows`` and ``cols``)."""
    a = np.ascontiguousarray(matrix, dtype=np.float64)
    if a.ndim != 2:
        raise FlightError(f"expected a matrix, got shape {a.shape}")
    msg = Float64MultiArray()
    msg.layout.dim = [
        MultiArrayDimension(label="rows", size=a.shape[0], stride=a.size),
        MultiArrayDimension(label="cols", size=a.shape[1], stride=a.shape[1]),
    ]
    msg.data = a.ravel().tolist()
    return msg


def multiarray_to_matrix(msg: Float64MultiArray) -> npt.NDArray[np.float64]:
    """Inverse of :func:`matrix_to_multiarray`."""
    if len(msg.layout.dim) != 2:
        raise FlightError(f"expected a 2-D layout, got {len(msg.layout.dim)} dimensions")
    rows, cols = msg.layout.dim[0].size, msg.layout.dim[1].size
    data = np.asarray(msg.data, dtype=np.float64)
    if data.size != rows * cols:
        raise FlightError(f"layout {rows} x {cols} does not match {data.size} values")
    return data.reshape(rows, cols)
