"""Synthetic recordings for the evaluation tests: a wall with a square hole and a drone facing it."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
import pytest
from rosbags.rosbag2 import StoragePlugin, Writer
from rosbags.typesys import Stores, get_typestore
from scipy.spatial.transform import Rotation

TYPESTORE = get_typestore(Stores.ROS2_JAZZY)
T = TYPESTORE.types

#: The wall is the plane y = 2 (x in [-2, 2], z in [0, 3]); the hole is x in [-0.5, 0.5], z in [1, 2].
HOLE_X = (-0.5, 0.5)
HOLE_Z = (1.0, 2.0)
WALL_Y_M = 2.0


def wall_grid(spacing_m: float, x: tuple[float, float], z: tuple[float, float]) -> npt.NDArray[np.float64]:
    """Points of the wall plane on a square grid."""
    gx = np.arange(x[0], x[1] + 1e-9, spacing_m)
    gz = np.arange(z[0], z[1] + 1e-9, spacing_m)
    xx, zz = np.meshgrid(gx, gz, indexing="ij")
    return np.column_stack([xx.ravel(), np.full(xx.size, WALL_Y_M), zz.ravel()])


def in_hole(points: npt.NDArray[np.float64]) -> npt.NDArray[np.bool_]:
    """Which wall points fall inside the hole."""
    return (
        (points[:, 0] > HOLE_X[0]) & (points[:, 0] < HOLE_X[1]) & (points[:, 2] > HOLE_Z[0]) & (points[:, 2] < HOLE_Z[1])
    )


def hole_loop(step_m: float = 0.02) -> npt.NDArray[np.float64]:
    """The ordered boundary loop of the hole (on the wall, just outside the hole)."""
    x0, x1 = HOLE_X[0] - step_m, HOLE_X[1] + step_m
    z0, z1 = HOLE_Z[0] - step_m, HOLE_Z[1] + step_m
    bottom = [(x, z0) for x in np.arange(x0, x1, step_m)]
    right = [(x1, z) for z in np.arange(z0, z1, step_m)]
    top = [(x, z1) for x in np.arange(x1, x0, -step_m)]
    left = [(x0, z) for z in np.arange(z1, z0, -step_m)]
    xz = np.array(bottom + right + top + left)
    return np.column_stack([xz[:, 0], np.full(len(xz), WALL_Y_M), xz[:, 1]])


@dataclass(frozen=True)
class Wall:
    """The survey cloud (wall minus hole) and the truth samples of the hole."""

    cloud_m: npt.NDArray[np.float64]
    truth_m: npt.NDArray[np.float64]


@pytest.fixture
def wall() -> Wall:
    points = wall_grid(0.02, (-2.0, 2.0), (0.0, 3.0))
    truth = wall_grid(0.01, (HOLE_X[0] + 0.005, HOLE_X[1] - 0.005), (HOLE_Z[0] + 0.005, HOLE_Z[1] - 0.005))
    return Wall(points[~in_hole(points)], truth)


def quat_yaw(yaw_rad: float) -> npt.NDArray[np.float64]:
    """Quaternion xyzw of a rotation about +z."""
    return Rotation.from_euler("z", yaw_rad).as_quat()


def to_sensor(points_map: npt.NDArray[np.float64], position_m: npt.ArrayLike, quat_xyzw: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Map points expressed in a sensor frame at the given pose (no mount offset)."""
    return Rotation.from_quat(quat_xyzw).inv().apply(np.asarray(points_map) - np.asarray(position_m))


def _header(stamp_ns: int, frame: str):  # type: ignore[no-untyped-def]
    return T["std_msgs/msg/Header"](
        stamp=T["builtin_interfaces/msg/Time"](sec=stamp_ns // 10**9, nanosec=stamp_ns % 10**9), frame_id=frame
    )


def cloud_msg(stamp_ns: int, points: npt.NDArray[np.float64]):  # type: ignore[no-untyped-def]
    pf = T["sensor_msgs/msg/PointField"]
    data = np.ascontiguousarray(points, dtype=np.float32)
    return T["sensor_msgs/msg/PointCloud2"](
        header=_header(stamp_ns, "lidar"), height=1, width=len(data),
        fields=[pf(name=n, offset=4 * k, datatype=7, count=1) for k, n in enumerate("xyz")],
        is_bigendian=False, point_step=12, row_step=12 * len(data), data=data.view(np.uint8).ravel(), is_dense=True,
    )


def odom_msg(stamp_ns: int, position: Sequence[float], quat: Sequence[float]):  # type: ignore[no-untyped-def]
    g = T["geometry_msgs/msg/Point"](x=float(position[0]), y=float(position[1]), z=float(position[2]))
    q = T["geometry_msgs/msg/Quaternion"](x=float(quat[0]), y=float(quat[1]), z=float(quat[2]), w=float(quat[3]))
    pose = T["geometry_msgs/msg/PoseWithCovariance"](pose=T["geometry_msgs/msg/Pose"](position=g, orientation=q), covariance=np.zeros(36))
    v = T["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    twist = T["geometry_msgs/msg/TwistWithCovariance"](twist=T["geometry_msgs/msg/Twist"](linear=v, angular=v), covariance=np.zeros(36))
    return T["nav_msgs/msg/Odometry"](header=_header(stamp_ns, "map"), child_frame_id="base_link", pose=pose, twist=twist)


def write_recording(
    path: Path,
    scans: Sequence[tuple[int, npt.NDArray[np.float64]]],
    poses: Sequence[tuple[int, Sequence[float], Sequence[float]]],
    *,
    pose_topic: str = "/uav/ground_truth/odometry",
) -> Path:
    """A rosbag2 MCAP directory with the given scans and poses, as the recorder writes it."""
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        lidar = writer.add_connection("/uav/lidar/points", "sensor_msgs/msg/PointCloud2", typestore=TYPESTORE)
        odom = writer.add_connection(pose_topic, "nav_msgs/msg/Odometry", typestore=TYPESTORE)
        events = [(s, 0, pts) for s, pts in scans] + [(s, 1, (p, q)) for s, p, q in poses]
        for stamp, kind, payload in sorted(events, key=lambda e: (e[0], e[1])):
            if kind == 0:
                writer.write(lidar, stamp, TYPESTORE.serialize_cdr(cloud_msg(stamp, payload), "sensor_msgs/msg/PointCloud2"))
            else:
                writer.write(odom, stamp, TYPESTORE.serialize_cdr(odom_msg(stamp, *payload), "nav_msgs/msg/Odometry"))
    return path


def hover_recording(path: Path, truth_m: npt.NDArray[np.float64], *, fill: float = 1.0, scans: int = 10) -> Path:
    """A drone hovering at (0, 0, 1.5) facing the wall (yaw 90 deg), scanning ``fill`` of the hole (left part)."""
    position = np.array([0.0, 0.0, 1.5])
    quat = quat_yaw(np.pi / 2)
    limit = HOLE_X[0] + fill * (HOLE_X[1] - HOLE_X[0])
    seen = truth_m[truth_m[:, 0] <= limit] if fill < 1.0 else truth_m
    rng = np.random.default_rng(0)
    scan_list = []
    for k in range(scans):
        pts = seen[rng.choice(len(seen), min(len(seen), 2000), replace=False)] if len(seen) else seen
        scan_list.append((10**9 + k * 10**8, to_sensor(pts, position, quat)))
    pose_list = [(10**9 + k * 2 * 10**7 - 10**8, position.tolist(), quat.tolist()) for k in range(scans * 5 + 10)]
    return write_recording(path, scan_list, pose_list)
