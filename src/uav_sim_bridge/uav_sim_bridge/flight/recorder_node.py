"""``scan_recorder_node``: records the flight's topics into a rosbag2 MCAP as they arrive (raw CDR, no re-encoding).

Parameter ``output`` names the bag directory (it must not exist); ``topics`` lists
``name=pkg/msg/Type`` entries. Latched topics are subscribed transient-local so a trajectory or
tour published before the recorder started is still recorded. SIGTERM closes the bag cleanly;
a SIGKILL leaves every chunk flushed so far readable (see :func:`recover_recording`).
"""

from __future__ import annotations

import importlib
import signal
import time
from collections.abc import Sequence
from dataclasses import dataclass
from types import FrameType
from typing import Any

from holefill.node import run_node
from holefill.params import declare_config
from holefill.qos import LATCHED_QOS, STATE_QOS, STREAM_QOS
from rclpy.node import Node

from uav_sim_bridge.flight.errors import RecordingError
from uav_sim_bridge.flight.recorder import RecorderConfig, ScanRecorder, tune_allocator_for_large_messages

__all__ = ["DEFAULT_TOPICS", "LATCHED_TOPICS", "RecorderNode", "RecorderNodeConfig", "main", "message_class"]

DEFAULT_TOPICS = (
    "uav/lidar/points=sensor_msgs/msg/PointCloud2",
    "uav/odometry=nav_msgs/msg/Odometry",
    "uav/ground_truth/odometry=nav_msgs/msg/Odometry",
    "uav/trajectory=nav_msgs/msg/Path",
    "tour/waypoints=nav_msgs/msg/Path",
    "uav/state=std_msgs/msg/String",
)
#: Topics published latched (transient local) in the node graph.
LATCHED_TOPICS = frozenset({"uav/trajectory", "tour/waypoints", "cloud", "scan_areas/clusters", "holes/boundaries"})


@dataclass(frozen=True)
class RecorderNodeConfig:
    """Bag directory (empty: ``flight_YYYYmmdd_HHMMSS`` here), topics (``name=type``), chunk flush period."""

    output: str = ""
    topics: tuple[str, ...] = DEFAULT_TOPICS
    chunk_period_s: float = 1.0

    def __post_init__(self) -> None:
        if not self.chunk_period_s > 0.0:
            raise ValueError(f"chunk_period_s must be > 0, got {self.chunk_period_s}")
        for entry in self.topics:
            name, _, msgtype = entry.partition("=")
            if not name or msgtype.count("/") != 2:
                raise ValueError(f"topics entries are name=pkg/msg/Type, got {entry!r}")


def message_class(msgtype: str) -> Any:
    """The rclpy message class of ``pkg/msg/Type``."""
    package, _, name = msgtype.split("/")
    try:
        return getattr(importlib.import_module(f"{package}.msg"), name)
    except (ImportError, AttributeError) as exc:
        raise RecordingError(f"unknown message type {msgtype}") from exc


def qos_for(topic: str) -> Any:
    """Subscription QoS matching how the graph publishes ``topic``."""
    if topic in LATCHED_TOPICS:
        return LATCHED_QOS
    if topic == "uav/state":
        return STATE_QOS
    return STREAM_QOS


class RecorderNode(Node):
    """Raw subscriptions feeding a :class:`ScanRecorder`, stamped with the receive time."""

    def __init__(self) -> None:
        super().__init__("scan_recorder_node")
        self.config = declare_config(self, RecorderNodeConfig)
        output = self.config.output or time.strftime("flight_%Y%m%d_%H%M%S")
        self.recorder = ScanRecorder(output, RecorderConfig(chunk_period_s=self.config.chunk_period_s))
        self.recorder.open()
        for entry in self.config.topics:
            topic, _, msgtype = entry.partition("=")
            self.recorder.add_topic(topic, msgtype)
            self.create_subscription(
                message_class(msgtype), topic, self._writer(topic), qos_for(topic), raw=True
            )
        self.create_timer(self.config.chunk_period_s, self.recorder.flush)
        self.get_logger().info(f"recording {len(self.config.topics)} topics to {output}")

    def _writer(self, topic: str) -> Any:
        def write(data: bytes) -> None:
            self.recorder.write(topic, self.get_clock().now().nanoseconds, data)

        return write

    def destroy_node(self) -> None:
        """Close the bag (summary and metadata.yaml) before the node goes."""
        self.recorder.close()
        counts = ", ".join(f"{t}: {n}" for t, n in self.recorder.stats.messages.items())
        self.get_logger().info(f"recording closed ({counts})")
        super().destroy_node()


def _sigterm(_signum: int, _frame: FrameType | None) -> None:
    raise KeyboardInterrupt


def main(args: Sequence[str] | None = None) -> int:
    """Console entry point ``scan_recorder_node``."""
    signal.signal(signal.SIGTERM, _sigterm)
    tune_allocator_for_large_messages()
    return run_node(RecorderNode, args)
