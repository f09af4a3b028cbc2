"""MCAP recorder: rosbag2 round trip with rclpy CDR, chunk flushing, recovery after kill -9."""

from __future__ import annotations

import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest
from holefill.pointcloud2 import pointcloud2_to_arrays, to_pointcloud2
from rclpy.serialization import deserialize_message, serialize_message
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import String
from uav_sim_bridge.flight.errors import RecordingError
from uav_sim_bridge.flight.recorder import ScanRecorder, recover_recording
from uav_sim_bridge.flight.replay import RecordedMessage, open_messages, pace, recording_topics


def test_pointclouds_round_trip_through_a_rosbag2_mcap(tmp_path: Path) -> None:
    rng = np.random.default_rng(1)
    clouds = [rng.normal(size=(500, 3)) for _ in range(3)]
    bag = tmp_path / "rec"
    with ScanRecorder(bag) as rec:
        rec.add_topic("uav/lidar/points", "sensor_msgs/msg/PointCloud2")
        for k, pts in enumerate(clouds):
            msg = to_pointcloud2(pts, frame_id="lidar", stamp_ns=1_000 + k)
            rec.write("uav/lidar/points", 1_000 + k, serialize_message(msg))
    assert (bag / "metadata.yaml").is_file()
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        assert reader.message_count == 3
        assert [c.msgtype for c in reader.connections] == ["sensor_msgs/msg/PointCloud2"]
        for k, (conn, stamp, data) in enumerate(reader.messages()):
            decoded = store.deserialize_cdr(data, conn.msgtype)
            assert stamp == 1_000 + k and decoded.header.frame_id == "lidar"
            assert decoded.width == 500
    back = [deserialize_message(m.data, PointCloud2) for m in open_messages(bag)]
    for pts, msg in zip(clouds, back, strict=True):
        got, _ = pointcloud2_to_arrays(msg)
        assert np.allclose(got, pts.astype(np.float32))


def test_refuses_to_overwrite_a_recording(tmp_path: Path) -> None:
    (tmp_path / "rec").mkdir()
    with pytest.raises(RecordingError, match="cannot record"):
        ScanRecorder(tmp_path / "rec").open()


def test_unknown_topic_is_refused(tmp_path: Path) -> None:
    with ScanRecorder(tmp_path / "rec") as rec, pytest.raises(RecordingError, match="not added"):
        rec.write("nope", 0, b"\x00\x01\x00\x00")


_KILLED_WRITER = textwrap.dedent(
    """
    import sys, time
    from rclpy.serialization import serialize_message
    from std_msgs.msg import String
    from uav_sim_bridge.flight.recorder import RecorderConfig, ScanRecorder
    rec = ScanRecorder(sys.argv[1], RecorderConfig(chunk_period_s=0.05))
    rec.open()
    rec.add_topic("chatter", "std_msgs/msg/String")
    k = 0
    while True:
        rec.write("chatter", k, serialize_message(String(data=f"m{k}")))
        k += 1
        if rec.stats.flushes and k % 50 == 0:
            print(f"flushed {rec.stats.flushes} written {k}", flush=True)
        time.sleep(0.001)
    """
)


def test_a_killed_recorder_leaves_every_flushed_chunk_recoverable(tmp_path: Path) -> None:
    bag = tmp_path / "killed"
    proc = subprocess.Popen([sys.executable, "-c", _KILLED_WRITER, str(bag)], stdout=subprocess.PIPE, text=True)
    lines = []
    try:
        deadline = time.monotonic() + 30
        while time.monotonic() < deadline and len(lines) < 6:
            lines.append(proc.stdout.readline())
    finally:
        proc.kill()
        proc.wait()
    written_before_kill = int(lines[-1].split()[-1])
    assert not (bag / "metadata.yaml").exists()
    report = recover_recording(bag)
    assert report.truncated or report.messages["chatter"] > 0
    # Everything up to the last flush before the final report line is on disk; the messages come
    # back in order and intact.
    assert report.messages["chatter"] >= written_before_kill - 60
    texts = [deserialize_message(m.data, String).data for m in open_messages(report.path)]
    assert texts == [f"m{k}" for k in range(len(texts))]
    assert recording_topics(bag)[0].count == len(texts)


def test_pace_waits_for_recorded_offsets() -> None:
    now = [0.0]
    slept: list[float] = []

    def sleep(dt: float) -> None:
        slept.append(dt)
        now[0] += dt

    msgs = [RecordedMessage("t", "std_msgs/msg/String", int(s * 1e9), b"") for s in (10.0, 10.5, 12.0)]
    list(pace(msgs, rate=2.0, clock=lambda: now[0], sleep=sleep))
    assert slept == pytest.approx([0.25, 0.75])



def test_recording_decodes_with_the_mcap_reference_reader(tmp_path: Path) -> None:
    """What ros2 bag's MCAP storage and Foxglove read: ros2msg schemas, CDR, one channel per topic."""
    from mcap.reader import make_reader
    from mcap_ros2.decoder import DecoderFactory

    bag = tmp_path / "rec"
    points = np.random.default_rng(4).normal(size=(64, 3))
    with ScanRecorder(bag) as rec:
        rec.add_topic("uav/lidar/points", "sensor_msgs/msg/PointCloud2")
        rec.add_topic("uav/state", "std_msgs/msg/String")
        rec.write("uav/lidar/points", 5_000, serialize_message(to_pointcloud2(points, frame_id="lidar", stamp_ns=5_000)))
        rec.write("uav/state", 6_000, serialize_message(String(data='{"state": "landed"}')))
    files = list(bag.glob("*.mcap"))
    assert len(files) == 1
    with files[0].open("rb") as stream:
        reader = make_reader(stream, decoder_factories=[DecoderFactory()])
        schemas = {s.name: s.encoding for s in reader.get_summary().schemas.values()}
        assert schemas == {"sensor_msgs/msg/PointCloud2": "ros2msg", "std_msgs/msg/String": "ros2msg"}
        decoded = {channel.topic: (channel.message_encoding, message.log_time, msg)
                   for _, channel, message, msg in reader.iter_decoded_messages()}
    encoding, log_time, cloud = decoded["uav/lidar/points"]
    assert encoding == "cdr" and log_time == 5_000
    assert cloud.header.frame_id == "lidar" and cloud.width == 64 and cloud.point_step == 12
    assert np.allclose(np.frombuffer(bytes(cloud.data), dtype="<f4").reshape(-1, 3), points.astype(np.float32))
    assert decoded["uav/state"][2].data == '{"state": "landed"}'
