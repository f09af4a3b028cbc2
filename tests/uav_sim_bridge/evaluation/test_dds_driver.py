"""The DDS driver against real stage nodes: the cloud goes out, this round's holes come back."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from holefill.cloud_io import write_ply
from uav_sim_bridge.evaluation.dds_driver import DdsGraphDriver, _loaded, flight_finished
from uav_sim_bridge.evaluation.process_graph import NodeSpec, ProcessGraph, default_params_file

from .conftest import in_hole, wall_grid


def test_flight_end_is_read_from_the_bridge_state() -> None:
    assert flight_finished({"state": "flying"}) is None
    assert flight_finished({"state": "landed", "faults": []}) == "done"
    assert flight_finished({"state": "failed", "message": "x"}).startswith("failed")
    assert _loaded({"state": "idle", "duration_s": 12.0})
    assert not _loaded({"state": "idle", "duration_s": 0.0, "message": "no trajectory loaded"})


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
