"""Read a flight recording (rosbag2 MCAP): LiDAR scans, odometry, the flown and planned paths.

The recorder writes a rosbag2 directory (``metadata.yaml`` + ``*.mcap``) with the rosbags
writer; a user may also hand over the bare ``.mcap`` file. A recorder that was killed leaves a
directory without ``metadata.yaml`` and a file without its summary: those are read record by
record up to the last complete chunk, and the report says the file was truncated.
"""

from __future__ import annotations

from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from uav_sim_bridge.evaluation.errors import RecordingError

__all__ = [
    "GROUND_TRUTH_TOPIC",
    "LIDAR_TOPIC",
    "ODOMETRY_TOPIC",
    "LidarScan",
    "PoseTrack",
    "Recording",
    "pointcloud2_xyz",
    "read_recording",
]

LIDAR_TOPIC = "uav/lidar/points"
GROUND_TRUTH_TOPIC = "uav/ground_truth/odometry"
ODOMETRY_TOPIC = "uav/odometry"
TRAJECTORY_TOPIC = "uav/trajectory"
WAYPOINTS_TOPIC = "tour/waypoints"

_POINTFIELD_DTYPES = {1: "i1", 2: "u1", 3: "i2", 4: "u2", 5: "i4", 6: "u4", 7: "f4", 8: "f8"}


@dataclass(frozen=True)
class LidarScan:
    """One LiDAR sweep: points (N x 3, metres, float32 as sent) in the sensor frame at ``stamp_ns`` (sim time)."""

    stamp_ns: int
    frame_id: str
    points_sensor: npt.NDArray[np.float32]


@dataclass(frozen=True)
class PoseTrack:
    """Vehicle poses in map ENU: stamps (ns, sorted), positions (M x 3, m), quaternions xyzw."""

    topic: str
    stamps_ns: npt.NDArray[np.int64]
    positions_m: npt.NDArray[np.float64]
    quaternions_xyzw: npt.NDArray[np.float64]

    def __len__(self) -> int:
        return len(self.stamps_ns)

    @property
    def length_m(self) -> float:
        """Length of the flown path, the sum of the distances between consecutive poses."""
        if len(self.positions_m) < 2:
            return 0.0
        return float(np.linalg.norm(np.diff(self.positions_m, axis=0), axis=1).sum())

    def interpolate(
        self, stamps_ns: npt.ArrayLike, *, max_gap_s: float, tolerance_s: float
    ) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
        """Poses at ``stamps_ns``: linear positions, slerped quaternions and which are valid.

        A stamp is valid between two poses at most ``max_gap_s`` apart, or within
        ``tolerance_s`` of the first or last pose (then that pose is used as it is).
        """
        query = np.asarray(stamps_ns, dtype=np.int64)
        n = len(query)
        positions = np.zeros((n, 3))
        quats = np.tile(np.array([0.0, 0.0, 0.0, 1.0]), (n, 1))
        valid = np.zeros(n, dtype=bool)
        if len(self.stamps_ns) == 0 or n == 0:
            return positions, quats, valid
        t = self.stamps_ns
        upper = np.searchsorted(t, query, side="left")
        lower = np.clip(upper - 1, 0, len(t) - 1)
        upper_c = np.clip(upper, 0, len(t) - 1)
        exact = (upper < len(t)) & (t[upper_c] == query)
        lower = np.where(exact, upper_c, lower)
        inside = (upper > 0) & (upper < len(t))
        gap_s = (t[upper_c] - t[lower]) * 1e-9
        valid_inside = (inside & (gap_s <= max_gap_s)) | exact
        span = np.maximum(t[upper_c] - t[lower], 1).astype(np.float64)
        alpha = np.clip((query - t[lower]) / span, 0.0, 1.0)
        alpha = np.where(exact, 0.0, alpha)
        positions = self.positions_m[lower] + alpha[:, None] * (
            self.positions_m[upper_c] - self.positions_m[lower]
        )
        quats = _slerp(self.quaternions_xyzw[lower], self.quaternions_xyzw[upper_c], alpha)
        before = (upper == 0) & ~exact & ((t[0] - query) * 1e-9 <= tolerance_s)
        after = (upper >= len(t)) & ((query - t[-1]) * 1e-9 <= tolerance_s)
        positions[before] = self.positions_m[0]
        quats[before] = self.quaternions_xyzw[0]
        positions[after] = self.positions_m[-1]
        quats[after] = self.quaternions_xyzw[-1]
        valid = valid_inside | before | after
        return positions, quats, valid


def _slerp(
    q0: npt.NDArray[np.float64], q1: npt.NDArray[np.float64], alpha: npt.NDArray[np.float64]
) -> npt.NDArray[np.float64]:
    """Spherical linear interpolation of unit quaternions (rows), shortest arc."""
    dot = np.sum(q0 * q1, axis=1)
    q1 = np.where(dot[:, None] < 0.0, -q1, q1)
    dot = np.abs(dot)
    theta = np.arccos(np.clip(dot, -1.0, 1.0))
    sin_theta = np.sin(theta)
    small = sin_theta < 1e-6
    safe = np.where(small, 1.0, sin_theta)
    w0 = np.where(small, 1.0 - alpha, np.sin((1.0 - alpha) * theta) / safe)
    w1 = np.where(small, alpha, np.sin(alpha * theta) / safe)
    q = w0[:, None] * q0 + w1[:, None] * q1
    return q / np.linalg.norm(q, axis=1, keepdims=True)


@dataclass(frozen=True)
class Recording:
    """What a recording holds, and what it is missing (``issues``, in plain words)."""

    path: str
    scans: tuple[LidarScan, ...]
    poses: PoseTrack | None
    planned_path_m: npt.NDArray[np.float64]
    waypoints_m: npt.NDArray[np.float64]
    topic_counts: dict[str, int]
    truncated: bool
    issues: tuple[str, ...] = field(default=())

    @property
    def scan_point_count(self) -> int:
        """Total number of LiDAR returns over all scans."""
        return int(sum(len(s.points_sensor) for s in self.scans))


def pointcloud2_xyz(msg: Any) -> npt.NDArray[np.float32]:
    """Finite x, y, z (N x 3 float32) of a deserialized ``sensor_msgs/PointCloud2`` of any layout."""
    names = {f.name: f for f in msg.fields}
    if not {"x", "y", "z"} <= names.keys():
        raise RecordingError(f"PointCloud2 has fields {sorted(names)}, needs x, y and z")
    count = int(msg.width) * int(msg.height)
    step = int(msg.point_step)
    order = ">" if msg.is_bigendian else "<"
    formats = {}
    for axis in ("x", "y", "z"):
        f = names[axis]
        if f.datatype not in _POINTFIELD_DTYPES:
            raise RecordingError(f"PointCloud2 field {axis} has unknown datatype {f.datatype}")
        formats[axis] = (order + _POINTFIELD_DTYPES[f.datatype], int(f.offset))
    raw = np.asarray(msg.data, dtype=np.uint8)
    row_step = int(msg.row_step)
    if int(msg.height) > 1 and row_step != step * int(msg.width):
        rows = raw[: row_step * int(msg.height)].reshape(int(msg.height), row_step)
        raw = np.ascontiguousarray(rows[:, : step * int(msg.width)]).ravel()
    if len(raw) < count * step:
        raise RecordingError(f"PointCloud2 data holds {len(raw)} bytes for {count} points of {step}")
    dtype = np.dtype(
        {
            "names": list(formats),
            "formats": [v[0] for v in formats.values()],
            "offsets": [v[1] for v in formats.values()],
            "itemsize": step,
        }
    )
    arr = np.frombuffer(raw, dtype=dtype, count=count)
    xyz = np.empty((count, 3), dtype=np.float32)
    for column, axis in enumerate(("x", "y", "z")):
        xyz[:, column] = arr[axis]
    if np.isfinite(xyz).all():
        return xyz
    return xyz[np.isfinite(xyz).all(axis=1)]


def _stamp_ns(header: Any, fallback_ns: int) -> int:
    stamp = int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
    return stamp if stamp > 0 else int(fallback_ns)


def _storage_files(path: Path) -> tuple[list[Path], bool]:
    """The MCAP files of a recording and whether its bag metadata is present."""
    if not path.exists():
        raise RecordingError(f"{path}: recording does not exist")
    if path.is_dir():
        files = sorted(path.glob("*.mcap"))
        if not files:
            raise RecordingError(f"{path}: directory holds no .mcap file")
        return files, (path / "metadata.yaml").exists()
    if path.stat().st_size == 0:
        raise RecordingError(f"{path}: recording is empty (0 bytes)")
    return [path], False


def _iter_rosbags(path: Path) -> Iterator[tuple[str, str, int, bytes]]:
    from rosbags.rosbag2 import Reader

    with Reader(path) as reader:
        for connection, log_ns, raw in reader.messages():
            yield connection.topic, connection.msgtype, int(log_ns), bytes(raw)


def _iter_stream(path: Path, issues: list[str]) -> Iterator[tuple[str, str, int, bytes]]:
    """Messages of a (possibly truncated) MCAP file read record by record."""
    from mcap.exceptions import McapError
    from mcap.records import Channel, Message, Schema
    from mcap.stream_reader import StreamReader

    schemas: dict[int, str] = {}
    channels: dict[int, tuple[str, str]] = {}
    with path.open("rb") as stream:
        try:
            for record in StreamReader(stream, skip_magic=False).records:
                if isinstance(record, Schema):
                    schemas[record.id] = record.name
                elif isinstance(record, Channel):
                    channels[record.id] = (record.topic, schemas.get(record.schema_id, ""))
                elif isinstance(record, Message) and record.channel_id in channels:
                    topic, msgtype = channels[record.channel_id]
                    yield topic, msgtype, int(record.log_time), bytes(record.data)
        except (McapError, EOFError, ValueError, OSError) as exc:
            issues.append(
                f"{path.name}: truncated or damaged MCAP ({type(exc).__name__}: {exc or 'end of file'}); "
                "read the messages before the damage"
            )


def read_recording(
    path: str | Path,
    *,
    lidar_topic: str = LIDAR_TOPIC,
    pose_topics: tuple[str, ...] = (GROUND_TRUTH_TOPIC, ODOMETRY_TOPIC),
) -> Recording:
    """Read the scans, the first available pose topic of ``pose_topics``, and the planned paths."""
    from rosbags.rosbag2 import ReaderError
    from rosbags.serde import SerdeError
    from rosbags.typesys import Stores, get_typestore

    typestore = get_typestore(Stores.ROS2_JAZZY)
    bag = Path(path)
    files, has_metadata = _storage_files(bag)
    issues: list[str] = []
    truncated = False
    wanted = {lidar_topic, TRAJECTORY_TOPIC, WAYPOINTS_TOPIC, *pose_topics}
    counts: dict[str, int] = {}
    scans: list[LidarScan] = []
    last_path: dict[str, Any] = {}
    bad_messages = 0

    def sources() -> Iterator[tuple[str, str, int, bytes]]:
        nonlocal truncated
        if bag.is_dir() and has_metadata:
            try:
                yield from _iter_rosbags(bag)
                return
            except ReaderError as exc:
                issues.append(f"{bag}: bag metadata unusable ({exc}); reading the MCAP files directly")
        elif bag.is_dir():
            issues.append(f"{bag}: no metadata.yaml (recorder did not close); reading the MCAP files directly")
        for file in files:
            try:
                yield from _iter_rosbags(file)
            except ReaderError:
                truncated = True
                yield from _iter_stream(file, issues)

    raw_poses: dict[str, list[tuple[int, str, bytes]]] = {t: [] for t in pose_topics}
    for topic_raw, msgtype, log_ns, raw in sources():
        topic = topic_raw.lstrip("/")
        counts[topic] = counts.get(topic, 0) + 1
        if topic in raw_poses:
            raw_poses[topic].append((log_ns, msgtype, raw))
            continue
        if topic not in wanted:
            continue
        try:
            msg: Any = typestore.deserialize_cdr(raw, msgtype)
        except (SerdeError, KeyError, ValueError, IndexError) as exc:
            bad_messages += 1
            if bad_messages == 1:
                issues.append(f"{topic}: message that cannot be decoded as {msgtype!r}: {exc}")
            continue
        if topic == lidar_topic:
            try:
                xyz = pointcloud2_xyz(msg)
            except RecordingError as exc:
                bad_messages += 1
                issues.append(f"{topic}: {exc}")
                continue
            scans.append(LidarScan(_stamp_ns(msg.header, log_ns), str(msg.header.frame_id), xyz))
        else:
            last_path[topic] = msg
    chosen = next((t for t in pose_topics if raw_poses[t]), "")
    pose_rows: list[tuple[int, list[float]]] = []
    for log_ns, msgtype, raw in raw_poses.get(chosen, []):
        try:
            msg = typestore.deserialize_cdr(raw, msgtype)
        except (SerdeError, KeyError, ValueError, IndexError) as exc:
            bad_messages += 1
            if bad_messages == 1:
                issues.append(f"{chosen}: message that cannot be decoded as {msgtype!r}: {exc}")
            continue
        p, q = msg.pose.pose.position, msg.pose.pose.orientation
        pose_rows.append((_stamp_ns(msg.header, log_ns), [p.x, p.y, p.z, q.x, q.y, q.z, q.w]))
    if bad_messages > 1:
        issues.append(f"{bad_messages} messages could not be decoded in all")

    track = _track(chosen, pose_rows) if pose_rows else None
    if not scans:
        issues.append(f"no LiDAR scans on {lidar_topic!r} (topics recorded: {_topic_list(counts)})")
    if track is None:
        issues.append(f"no poses on any of {', '.join(repr(t) for t in pose_topics)}: scans cannot be placed in the map")
    scans.sort(key=lambda s: s.stamp_ns)
    return Recording(
        path=str(bag),
        scans=tuple(scans),
        poses=track,
        planned_path_m=_path_positions(last_path.get(TRAJECTORY_TOPIC)),
        waypoints_m=_path_positions(last_path.get(WAYPOINTS_TOPIC)),
        topic_counts=counts,
        truncated=truncated,
        issues=tuple(issues),
    )


def _topic_list(counts: dict[str, int]) -> str:
    return ", ".join(f"{t} x{n}" for t, n in sorted(counts.items())) or "none"


def _track(topic: str, rows: list[tuple[int, list[float]]]) -> PoseTrack:
    rows.sort(key=lambda r: r[0])
    stamps = np.array([r[0] for r in rows], dtype=np.int64)
    values = np.array([r[1] for r in rows], dtype=np.float64)
    keep = np.concatenate([[True], np.diff(stamps) > 0])
    quats = values[keep, 3:]
    norms = np.linalg.norm(quats, axis=1, keepdims=True)
    quats = np.where(norms > 1e-9, quats / np.maximum(norms, 1e-12), [0.0, 0.0, 0.0, 1.0])
    return PoseTrack(topic, stamps[keep], values[keep, :3], quats)


def _path_positions(msg: Any) -> npt.NDArray[np.float64]:
    if msg is None:
        return np.zeros((0, 3))
    return np.array(
        [[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in msg.poses], dtype=np.float64
    ).reshape(-1, 3)
