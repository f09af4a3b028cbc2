"""The process graph: a real node process over DDS, per-node logs, clean teardown."""

from __future__ import annotations

import time
from pathlib import Path

import numpy as np
import pytest
from holefill.cloud_io import write_ply
from holefill.pointcloud2 import pointcloud2_to_arrays
from holefill.qos import LATCHED_QOS
from sensor_msgs.msg import PointCloud2
from uav_sim_bridge.evaluation.errors import GraphError
from uav_sim_bridge.evaluation.process_graph import NodeSpec, ProcessGraph, default_params_file


def test_node_runs_with_the_shared_params_and_stops(tmp_path: Path, ros_domain: int, ros_probe) -> None:
    points = np.random.default_rng(0).random((1000, 3))
    write_ply(tmp_path / "c.ply", points)
    spec = NodeSpec("cloud_publisher", "cloud_publisher", {"cloud_file": str(tmp_path / "c.ply")})
    with ProcessGraph([spec], domain_id=ros_domain, log_dir=tmp_path / "logs", params_file=default_params_file()) as graph:
        msg = ros_probe.wait_for("cloud", PointCloud2, LATCHED_QOS, timeout_s=30.0)
        assert graph.alive("cloud_publisher")
    got, _ = pointcloud2_to_arrays(msg)
    np.testing.assert_allclose(got, points, atol=1e-6)
    assert msg.header.frame_id == "map"
    assert not graph.alive("cloud_publisher")
    assert "--params-file" in (tmp_path / "logs" / "cloud_publisher.log").read_text()


def test_dead_node_is_reported_with_its_log(tmp_path: Path) -> None:
    spec = NodeSpec("version", "holefill", args=("--version",), ros=False)
    graph = ProcessGraph([spec], domain_id=1, log_dir=tmp_path)
    with graph:
        deadline = time.monotonic() + 60.0
        while graph.alive("version") and time.monotonic() < deadline:
            time.sleep(0.05)
        with pytest.raises(GraphError, match="node version exited with code 0"):
            graph.check()


def test_unknown_script_and_duplicate_names_are_rejected(tmp_path: Path) -> None:
    with pytest.raises(GraphError, match="no console script"):
        NodeSpec("x", "no_such_script_anywhere").command(None)
    with pytest.raises(GraphError, match="unique"):
        ProcessGraph([NodeSpec("a", "holefill"), NodeSpec("a", "holefill")], domain_id=1, log_dir=tmp_path)
