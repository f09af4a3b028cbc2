"""The DDS driver against real stage nodes: the cloud goes out, this round's holes come back."""

from __future__ import annotations

import threading
import time
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from holefill.cloud_io import write_ply
from holefill.qos import LATCHED_QOS
from holefill.stamps import to_time_msg
from nav_msgs.msg import Path as PathMsg
from uav_sim_bridge.evaluation.dds_driver import DdsGraphDriver, _History, _loaded, flight_finished
from uav_sim_bridge.evaluation.errors import GraphError
from uav_sim_bridge.evaluation.launcher import free_udp_ports
from uav_sim_bridge.evaluation.process_graph import NodeSpec, ProcessGraph, default_params_file
from uav_sim_bridge.evaluation.recording import read_recording

from .conftest import in_hole, wall_grid


def test_flight_end_is_read_from_the_bridge_state() -> None:
    assert flight_finished({"state": "flying"}) is None
    assert flight_finished({"state": "landed", "faults": []}) == "done"
    assert flight_finished({"state": "failed", "message": "x"}).startswith("failed")
    assert _loaded({"state": "idle", "duration_s": 12.0})
    assert not _loaded({"state": "idle", "duration_s": 0.0, "message": "no trajectory loaded"})


class _Worker:
    """A graph whose one node burns CPU (``busy``) or sits idle; nothing else of a graph."""

    def __init__(self, busy: bool) -> None:
        self.busy = busy
        self.began = time.monotonic()

    def check(self) -> None:
        """No node ever dies here."""

    def cpu_seconds(self, name: str) -> float:
        return 10.0 * (time.monotonic() - self.began) if self.busy else 3.0

    def log_path(self, name: str) -> Path:
        return Path(f"logs/{name}.log")


def _driver(busy: bool) -> DdsGraphDriver:
    driver = DdsGraphDriver(_Worker(busy), lambda path: NodeSpec("r", "holefill"), idle_s=0.3, busy_factor=4.0)  # type: ignore[arg-type]
    driver._topics["holes/boundaries"] = _History(driver._clock)
    return driver


def test_a_wait_outlasts_its_timeout_while_the_node_works() -> None:
    driver = _driver(busy=True)
    history = driver._topics["holes/boundaries"]
    threading.Timer(0.6, history, args=("late",)).start()
    began = time.monotonic()
    _, msg = driver._wait_new("holes/boundaries", 0, 0.2, "hole_detector")
    assert msg == "late" and time.monotonic() - began >= 0.55


def test_a_wait_ends_when_the_node_sits_idle_past_its_timeout() -> None:
    began = time.monotonic()
    with pytest.raises(GraphError, match=r"hole_detector used 3 s of CPU, idle for the last"):
        _driver(busy=False)._wait_new("holes/boundaries", 0, 0.2, "hole_detector")
    assert 0.25 <= time.monotonic() - began < 0.8


def test_a_busy_node_still_has_a_hard_limit() -> None:
    began = time.monotonic()
    with pytest.raises(GraphError, match="within 1 s"):
        _driver(busy=True)._wait_new("holes/boundaries", 0, 0.2, "hole_detector")
    assert time.monotonic() - began == pytest.approx(0.8, abs=0.2)


def test_republished_cloud_gives_new_holes(tmp_path: Path, ros_domain: int) -> None:
    wall = wall_grid(0.02, (-2.0, 2.0), (0.0, 3.0))
    wall = wall + np.random.default_rng(0).normal(0.0, 0.003, wall.shape)
    write_ply(tmp_path / "holed.ply", wall[~in_hole(wall)])
    write_ply(tmp_path / "full.ply", wall)
    nodes = [NodeSpec("cloud_publisher", "cloud_publisher"), NodeSpec("hole_detector", "hole_detector_node")]
    with (
        ProcessGraph(nodes, domain_id=ros_domain, log_dir=tmp_path / "logs", params_file=default_params_file()) as graph,
        DdsGraphDriver(graph, lambda path: NodeSpec("r", "holefill")) as driver,
    ):
        driver.publish_cloud(tmp_path / "holed.ply")
        first = driver.wait_holes(90.0)
        driver.publish_cloud(tmp_path / "full.ply")
        second = driver.wait_holes(90.0)
    centroids = [loop.mean(axis=0) for _, loop in first]
    assert any(np.linalg.norm(c - [0.0, 2.0, 1.5]) < 0.3 for c in centroids)
    assert not any(np.linalg.norm(loop.mean(axis=0) - [0.0, 2.0, 1.5]) < 0.3 for _, loop in second)


def _straight_path(start_m: tuple[float, float, float], end_m: tuple[float, float, float], duration_s: float) -> PathMsg:
    msg = PathMsg()
    msg.header.frame_id = "map"
    steps = int(duration_s * 10) + 1
    for k in range(steps):
        a = k / (steps - 1)
        pose = PoseStamped()
        pose.header.frame_id = "map"
        pose.header.stamp = to_time_msg(int(k * 1e8))
        s = 0.5 - 0.5 * np.cos(np.pi * a)
        pose.pose.position.x, pose.pose.position.y, pose.pose.position.z = (
            float(start_m[i] + s * (end_m[i] - start_m[i])) for i in range(3)
        )
        pose.pose.orientation.w = 1.0
        msg.poses.append(pose)
    return msg


def test_flight_is_recorded_until_the_bridge_lands(tmp_path: Path, ros_domain: int, ros_probe) -> None:
    companion, local = free_udp_ports(2)
    nodes = [
        NodeSpec("uav_sitl", "uav_sitl", args=("--speed-factor", "4", "--lidar-columns", "512", "--ports", f"{companion}:{local}")),
        NodeSpec("mavlink_bridge", "mavlink_bridge_node", {"connection": f"udpin:0.0.0.0:{companion}"}),
    ]

    def recorder(path: Path) -> NodeSpec:
        return NodeSpec("scan_recorder", "scan_recorder_node", {"output": str(path)})

    with (
        ProcessGraph(nodes, domain_id=ros_domain, log_dir=tmp_path / "logs", params_file=default_params_file()) as graph,
        DdsGraphDriver(graph, recorder) as driver,
    ):
        ros_probe.publish("uav/trajectory", PathMsg, _straight_path((0.0, 0.0, 1.0), (2.0, 0.0, 1.0), 6.0), LATCHED_QOS)
        record = driver.fly(tmp_path / "flight.mcap", 120.0)
    rec = read_recording(record)
    assert len(rec.scans) > 5
    assert rec.poses is not None and rec.poses.topic == "uav/ground_truth/odometry"
    assert rec.poses.positions_m[:, 0].max() > 1.8
    assert 1.8 < rec.poses.length_m < 8.0
    assert rec.issues == ()
