"""Reading recordings back: messages of a rosbag2 MCAP in time order, paced for replay."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

from rosbags.rosbag2 import Reader, ReaderError

from uav_sim_bridge.flight.errors import RecordingError
from uav_sim_bridge.flight.recorder import recover_recording

__all__ = ["RecordedMessage", "TopicInfo", "open_messages", "pace", "recording_topics"]


@dataclass(frozen=True)
class RecordedMessage:
    """One message as stored: topic, ROS type, log time (ns) and CDR bytes."""

    topic: str
    msgtype: str
    stamp_ns: int
    data: bytes


@dataclass(frozen=True)
class TopicInfo:
    """A recorded topic, its ROS type and how many messages it holds."""

    topic: str
    msgtype: str
    count: int


def _readable(path: Path) -> Path:
    """The bag itself, or its recovered copy when the writer was killed before metadata.yaml."""
    if not path.is_dir():
        raise RecordingError(f"recording {path} is not a rosbag2 directory")
    if (path / "metadata.yaml").is_file():
        return path
    recovered = path.with_name(path.name + "-recovered")
    if not (recovered / "metadata.yaml").is_file():
        recover_recording(path, recovered)
    return recovered


def recording_topics(path: str | Path) -> list[TopicInfo]:
    """Topics of a recording with their types and message counts."""
    try:
        with Reader(_readable(Path(path))) as reader:
            return [TopicInfo(c.topic, c.msgtype, c.msgcount) for c in reader.connections]
    except ReaderError as exc:
        raise RecordingError(f"cannot read recording {path}: {exc}") from exc


def open_messages(path: str | Path, topics: Iterable[str] | None = None) -> Iterator[RecordedMessage]:
    """Every message of a recording in log-time order, optionally only some topics."""
    wanted = set(topics) if topics is not None else None
    try:
        with Reader(_readable(Path(path))) as reader:
            conns = [c for c in reader.connections if wanted is None or c.topic in wanted]
            for conn, stamp_ns, data in reader.messages(connections=conns):
                yield RecordedMessage(conn.topic, conn.msgtype, int(stamp_ns), bytes(data))
    except ReaderError as exc:
        raise RecordingError(f"cannot read recording {path}: {exc}") from exc


def pace(
    messages: Iterable[RecordedMessage],
    rate: float = 1.0,
    *,
    clock: Callable[[], float] = time.monotonic,
    sleep: Callable[[float], None] = time.sleep,
) -> Iterator[RecordedMessage]:
    """Yield messages when their recorded time offset (divided by ``rate``; 0 = no wait) is due."""
    if rate < 0.0:
        raise RecordingError(f"replay rate must be >= 0, got {rate}")
    t0_wall: float | None = None
    t0_bag = 0
    for msg in messages:
        if t0_wall is None:
            t0_wall, t0_bag = clock(), msg.stamp_ns
        if rate > 0.0:
            due = t0_wall + (msg.stamp_ns - t0_bag) * 1e-9 / rate
            wait = due - clock()
            if wait > 0.0:
                sleep(wait)
        yield msg
