"""Real node processes over DDS: a 1M-point cloud crosses two processes unchanged."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from holefill.cloud_io import write_ply
from holefill.pointcloud2 import pointcloud2_to_arrays
from holefill.qos import LATCHED_QOS
from holefill.testing import NodeProcess, RosProbe
from sensor_msgs.msg import PointCloud2

pytestmark = pytest.mark.ros

HERE = Path(__file__).parent


def test_million_point_cloud_crosses_two_node_processes_unchanged(tmp_path: Path, ros_domain: int, ros_probe: RosProbe) -> None:
    rng = np.random.default_rng(3)
    points = (rng.random((1_000_000, 3)) * [40, 20, 12]).astype(np.float32).astype(np.float64)
    write_ply(tmp_path / "big.ply", points)
    with NodeProcess("tests.holefill.relay_node:main".replace("tests.holefill.", ""), domain_id=ros_domain,
                     pythonpath=[HERE], log_dir=tmp_path) as relay, \
         NodeProcess("cloud_publisher", domain_id=ros_domain, params={"cloud_file": str(tmp_path / "big.ply")},
                     log_dir=tmp_path) as publisher:
        msg = ros_probe.wait_for("cloud_echo", PointCloud2, LATCHED_QOS, timeout_s=90)
        assert relay.alive() and publisher.alive(), relay.output() + publisher.output()
    received, _ = pointcloud2_to_arrays(msg, skip_invalid=False)
    assert received.shape == points.shape
    np.testing.assert_array_equal(received, points)


def test_cloud_publisher_survives_a_bad_file_and_reports_it(tmp_path: Path, ros_domain: int) -> None:
    bad = tmp_path / "bad.pcd"
    bad.write_text("this is not a cloud")
    with NodeProcess("cloud_publisher", domain_id=ros_domain, params={"cloud_file": str(bad)}, log_dir=tmp_path) as node:
        assert node.wait_for_output("not a PCD file", timeout_s=30), node.output()
        assert node.alive()
