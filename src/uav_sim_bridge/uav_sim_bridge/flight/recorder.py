"""rosbag2 MCAP recording (rosbags writer: metadata.yaml, ros2msg schemas, CDR) that survives ``kill -9``.

The rosbags MCAP writer keeps the open chunk in memory until it exceeds 1 MiB; the recorder
also closes the chunk every ``chunk_period_s`` and flushes the file, so a killed process loses
at most that much. Schemas and channels go into the first chunk, so everything up to the last
complete chunk can be read back; :func:`recover_recording` rebuilds such a truncated bag
(no summary, no ``metadata.yaml``) into a complete one.
"""

from __future__ import annotations

import ctypes
import os
import shutil
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path
from types import TracebackType

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Schema
from mcap.stream_reader import StreamReader
from rosbags.rosbag2 import StoragePlugin, Writer, WriterError
from rosbags.typesys import Stores, get_typestore

from uav_sim_bridge.flight.errors import RecordingError

__all__ = [
    "RecorderConfig",
    "RecordingStats",
    "RecoveryReport",
    "ScanRecorder",
    "recover_recording",
    "tune_allocator_for_large_messages",
]

_TYPESTORE = get_typestore(Stores.ROS2_JAZZY)


@dataclass(frozen=True)
class RecorderConfig:
    """Chunking: close and flush a chunk at least this often; fsync after each flush if asked."""

    chunk_period_s: float = 1.0
    fsync: bool = False

    def __post_init__(self) -> None:
        if not self.chunk_period_s > 0.0:
            raise ValueError(f"chunk_period_s must be > 0, got {self.chunk_period_s}")


@dataclass
class RecordingStats:
    """Messages and payload bytes written per topic, and chunk flushes."""

    messages: dict[str, int] = field(default_factory=dict)
    bytes_written: int = 0
    flushes: int = 0
    started_s: float = field(default_factory=time.monotonic)

    @property
    def total_messages(self) -> int:
        """All messages written."""
        return sum(self.messages.values())


def tune_allocator_for_large_messages(threshold_bytes: int = 256 << 20) -> bool:
    """Keep multi-megabyte buffers on the glibc heap instead of fresh mmaps (process-wide).

    The rosbags writer copies each message through several new BytesIO buffers; above glibc's
    mmap threshold every one of them is a fresh mapping that page-faults on first touch, which
    made 1.3 MB LiDAR scans write at ~80/s here instead of ~300/s. Returns False off glibc.
    """
    try:
        libc = ctypes.CDLL("libc.so.6")
        m_trim_threshold, m_mmap_threshold = -1, -3
        return bool(libc.mallopt(m_mmap_threshold, threshold_bytes)) and bool(
            libc.mallopt(m_trim_threshold, threshold_bytes)
        )
    except (OSError, AttributeError):
        return False


def _mcap_file(bag_dir: Path) -> Path:
    files = sorted(bag_dir.glob("*.mcap"))
    if not files:
        raise RecordingError(f"no .mcap file in {bag_dir}")
    return files[0]


class ScanRecorder:
    """Context manager writing serialized (CDR) messages into a new rosbag2 MCAP directory (thread-safe)."""

    def __init__(self, path: str | Path, config: RecorderConfig | None = None) -> None:
        self.path = Path(path)
        self.config = config or RecorderConfig()
        self.stats = RecordingStats()
        self._writer: Writer | None = None
        self._connections: dict[str, object] = {}
        self._last_flush = time.monotonic()
        self._lock = threading.RLock()

    def __enter__(self) -> ScanRecorder:
        self.open()
        return self

    def __exit__(
        self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None
    ) -> None:
        self.close()

    def open(self) -> None:
        """Create the bag directory and its MCAP file."""
        try:
            self._writer = Writer(self.path, version=9, storage_plugin=StoragePlugin.MCAP)
            self._writer.open()
        except WriterError as exc:
            raise RecordingError(f"cannot record to {self.path}: {exc}") from exc
        self._flush_file()

    def add_topic(self, topic: str, msgtype: str) -> None:
        """Declare a topic and its ROS type (``sensor_msgs/msg/PointCloud2``) before writing it."""
        with self._lock:
            if self._writer is None:
                raise RecordingError("recorder is not open")
            if topic in self._connections:
                return
            try:
                self._connections[topic] = self._writer.add_connection(topic, msgtype, typestore=_TYPESTORE)
            except (WriterError, KeyError) as exc:
                raise RecordingError(f"cannot record {topic} as {msgtype}: {exc}") from exc
            self.stats.messages[topic] = 0

    def write(self, topic: str, stamp_ns: int, data: bytes | memoryview) -> None:
        """Append one CDR-serialized message (with its 4-byte encapsulation header) at ``stamp_ns``."""
        with self._lock:
            if self._writer is None:
                raise RecordingError("recorder is not open")
            connection = self._connections.get(topic)
            if connection is None:
                raise RecordingError(f"topic {topic} was not added to the recording")
            self._writer.write(connection, int(stamp_ns), data)  # type: ignore[arg-type]
            self.stats.messages[topic] += 1
            self.stats.bytes_written += len(data)
            if time.monotonic() - self._last_flush >= self.config.chunk_period_s:
                self.flush()

    def flush(self) -> None:
        """Close the open chunk and push it to disk so it survives a crash."""
        with self._lock:
            storage = self._writer.storage if self._writer is not None else None
            if storage is None:
                return
            if storage.chunk.bio.tell():  # type: ignore[attr-defined]
                storage.close_chunk()  # type: ignore[attr-defined]
            self._flush_file()
            self.stats.flushes += 1
            self._last_flush = time.monotonic()

    def _flush_file(self) -> None:
        storage = self._writer.storage if self._writer is not None else None
        bio = getattr(storage, "bio", None)
        if bio is not None:
            bio.flush()
            if self.config.fsync:
                os.fsync(bio.fileno())

    def close(self) -> None:
        """Write the summary and ``metadata.yaml``; the bag is complete afterwards."""
        with self._lock:
            if self._writer is not None:
                writer, self._writer = self._writer, None
                writer.close()


@dataclass(frozen=True)
class RecoveryReport:
    """What a recovery salvaged from a truncated bag."""

    path: Path
    messages: dict[str, int]
    truncated: bool


def recover_recording(path: str | Path, output: str | Path | None = None) -> RecoveryReport:
    """Rebuild a bag whose writer was killed: read every complete chunk, write a complete bag.

    ``output`` defaults to ``PATH-recovered``; the damaged bag is left as it is.
    """
    src = Path(path)
    dst = Path(output) if output is not None else src.with_name(src.name + "-recovered")
    mcap_path = _mcap_file(src)
    schemas: dict[int, Schema] = {}
    channels: dict[int, Channel] = {}
    messages: list[Message] = []
    truncated = False
    with mcap_path.open("rb") as stream:
        reader = StreamReader(stream, skip_magic=False)
        try:
            for record in reader.records:
                if isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                elif isinstance(record, Message):
                    messages.append(record)
        except (McapError, EOFError, ValueError, OSError):
            truncated = True
    if dst.exists():
        shutil.rmtree(dst)
    counts: dict[str, int] = {}
    with ScanRecorder(dst) as out:
        for channel in channels.values():
            schema = schemas.get(channel.schema_id)
            if schema is None:
                continue
            out.add_topic(channel.topic, schema.name)
            counts[channel.topic] = 0
        for msg in sorted(messages, key=lambda m: m.log_time):
            channel = channels.get(msg.channel_id)
            if channel is None or channel.topic not in counts:
                continue
            out.write(channel.topic, msg.log_time, msg.data)
            counts[channel.topic] += 1
    return RecoveryReport(path=dst, messages=counts, truncated=truncated)
