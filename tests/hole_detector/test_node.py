"""hole_detector_node as a real process: a cloud through DDS, the loops back."""

from __future__ import annotations

import numpy as np
import pytest
from holefill.pointcloud2 import pointcloud2_to_arrays, to_pointcloud2
from holefill.qos import LATCHED_QOS
from holefill.testing import NodeProcess
from sensor_msgs.msg import PointCloud2, PointField
from visualization_msgs.msg import Marker, MarkerArray

pytestmark = pytest.mark.ros


def garbage_cloud() -> PointCloud2:
    msg = PointCloud2(height=1, width=3, point_step=4, row_step=12, is_dense=True)
    msg.fields = [PointField(name="intensity", offset=0, datatype=PointField.FLOAT32, count=1)]
    msg.data = bytes(12)
    return msg


def test_cloud_in_loops_out_after_a_bad_cloud(ros_domain: int, ros_probe, make_annulus) -> None:
    points = make_annulus() + np.array([10.0, -4.0, 1.5])
    with NodeProcess("hole_detector_node", domain_id=ros_domain, params={"k_neighbours": 20}) as node:
        ros_probe.publish("cloud", PointCloud2, garbage_cloud(), LATCHED_QOS, wait_for_subscribers_s=30.0)
        assert node.wait_for_output("failed", 30.0), node.output()
        ros_probe.publish("cloud", PointCloud2, to_pointcloud2(points, frame_id="map", stamp_ns=42), LATCHED_QOS)
        msg = ros_probe.wait_for(
            "holes/boundaries", PointCloud2, LATCHED_QOS, 60.0, predicate=lambda m: m.width > 0
        )
        markers = ros_probe.wait_for("holes/markers", MarkerArray, LATCHED_QOS, 10.0)
        assert node.alive(), node.output()
    xyz, fields = pointcloud2_to_arrays(msg)
    assert msg.header.frame_id == "map"
    assert set(np.unique(fields["hole_id"])) == {0}
    assert np.array_equal(fields["order"], np.arange(len(xyz)))
    r = np.linalg.norm(xyz[:, :2] - np.array([10.5, -3.5]), axis=1)
    assert np.all(np.abs(r - 0.15) < 0.02)
    strips = [m for m in markers.markers if m.type == Marker.LINE_STRIP]
    assert len(strips) == 1 and len(strips[0].points) == len(xyz) + 1
