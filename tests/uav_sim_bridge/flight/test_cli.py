"""``holefill fly`` against the SITL it starts itself, and ``holefill replay`` onto ROS topics."""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
from pathlib import Path

import numpy as np
import pytest
from holefill.qos import STATE_QOS
from holefill.testing import RosProbe, ros_environment
from rclpy.serialization import serialize_message
from std_msgs.msg import String
from uav_sim_bridge.flight.cli import FlyCommand, ReplayCommand
from uav_sim_bridge.flight.errors import FlightError
from uav_sim_bridge.flight.qgc_plan import read_plan
from uav_sim_bridge.flight.recorder import ScanRecorder
from uav_sim_bridge.flight.replay import recording_topics
from uav_sim_bridge.scene.mesh_io import write_mesh_ply


def _box_room(path: Path, size_m: tuple[float, float, float] = (10.0, 6.0, 3.0)) -> Path:
    """A closed box (12 triangles) with the origin at one floor corner."""
    x, y, z = size_m
    v = np.array([[0, 0, 0], [x, 0, 0], [x, y, 0], [0, y, 0], [0, 0, z], [x, 0, z], [x, y, z], [0, y, z]], dtype=float)
    quads = [(0, 1, 2, 3), (4, 7, 6, 5), (0, 4, 5, 1), (1, 5, 6, 2), (2, 6, 7, 3), (3, 7, 4, 0)]
    tris = [t for a, b, c, d in quads for t in ((a, b, c), (a, c, d))]
    write_mesh_ply(path, v, tris)
    return path


def _holefill(*args: str, env: dict[str, str] | None = None, timeout_s: float = 150) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "holefill.cli", *args], capture_output=True, text=True,
                          timeout=timeout_s, env=env)


@pytest.mark.slow
def test_fly_starts_the_sitl_flies_records_and_summarises(tmp_path: Path, ros_domain: int) -> None:
    mesh = _box_room(tmp_path / "mesh.ply")
    tour = {"waypoints": [{"cluster_id": k, "position": p, "yaw": y, "target": p}
                          for k, (p, y) in enumerate([([3.0, 2.0, 1.5], 0.0), ([5.0, 4.0, 1.2], 1.5)])],
            "cost": 0.0, "start": [1.5, 1.5, 0.0]}
    (tmp_path / "tour.json").write_text(json.dumps(tour))
    out = tmp_path / "flight"
    env = {**os.environ, **ros_environment(ros_domain)}
    done = _holefill("fly", str(tmp_path / "tour.json"), "--mesh", str(mesh), "--spawn", "1.5,1.5,0",
                     "--record", str(out), "--plan-out", str(tmp_path / "tour.plan"), "--no-progress",
                     "--set", "speed_factor=6", "--set", "trajectory.max_speed_xy_mps=2.0", env=env)
    assert done.returncode == 0, done.stderr[-3000:]
    summary = json.loads(done.stdout)
    assert summary["state"] == "landed" and summary["faults"] == []
    assert summary["distance_m"] > 0.8 * summary["planned_length_m"]
    assert summary["flight_time_s"] > 0.8 * summary["planned_time_s"]
    counts = {t.topic: t.count for t in recording_topics(out)}
    assert counts["uav/lidar/points"] == summary["scans_recorded"] > 0
    assert counts["uav/odometry"] > 0 and counts["uav/trajectory"] == 1 and counts["tour/waypoints"] == 1
    assert len(read_plan(tmp_path / "tour.plan")["mission"]["items"]) >= 4


def test_fly_refuses_a_missing_mesh(tmp_path: Path) -> None:
    (tmp_path / "tour.json").write_text('{"waypoints": [{"position": [1, 1, 1]}]}')
    command = FlyCommand()
    parser = argparse.ArgumentParser()
    command.add_arguments(parser)
    args = parser.parse_args([str(tmp_path / "tour.json"), "--mesh", str(tmp_path / "none.ply"), "--no-progress"])
    with pytest.raises(FlightError, match="does not exist"):
        command.run(args)


@pytest.mark.ros
def test_replay_publishes_the_recording_on_its_topics(
    tmp_path: Path, ros_domain: int, monkeypatch: pytest.MonkeyPatch
) -> None:
    bag = tmp_path / "rec"
    with ScanRecorder(bag) as rec:
        rec.add_topic("uav/state", "std_msgs/msg/String")
        for k in range(5):
            rec.write("uav/state", k * 10_000_000, serialize_message(String(data=f"s{k}")))
    monkeypatch.setenv("ROS_DOMAIN_ID", str(ros_domain))
    command = ReplayCommand()
    parser = argparse.ArgumentParser()
    command.add_arguments(parser)
    args = parser.parse_args([str(bag), "--rate", "1", "--wait-subscribers-s", "3"])
    codes: list[int] = []
    with RosProbe(ros_domain) as probe:
        got = probe.collector("uav/state", String, STATE_QOS)
        replay = threading.Thread(target=lambda: codes.append(command.run(args)))
        replay.start()
        assert probe.spin_until(lambda: len(got) == 5, 30)
        replay.join(timeout=30)
    assert [m.data for m in got] == [f"s{k}" for k in range(5)]
    assert codes == [0]
