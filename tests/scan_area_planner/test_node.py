import numpy as np
import pytest
from holefill.pointcloud2 import to_pointcloud2
from holefill.qos import LATCHED_QOS
from holefill.testing import NodeProcess
from scan_area_planner.messages import boundaries_to_pointcloud2, clusters_from_pointcloud2
from scan_area_planner.pipeline import HoleInput
from sensor_msgs.msg import PointCloud2
from visualization_msgs.msg import MarkerArray

pytestmark = pytest.mark.ros


def test_node_plans_and_replans_when_the_holes_change(tmp_path, ros_domain, ros_probe, default_room):
    params = {"ransac_iterations": 100, "voxel_size_m": 0.1}
    with NodeProcess("scan_area_planner_node", domain_id=ros_domain, params=params, log_dir=tmp_path) as node:
        clusters = ros_probe.collector("scan_areas/clusters", PointCloud2, LATCHED_QOS)
        markers = ros_probe.collector("scan_areas/markers", MarkerArray, LATCHED_QOS)
        ros_probe.publish("cloud", PointCloud2, to_pointcloud2(default_room.points_m), LATCHED_QOS)
        ros_probe.publish("holes/boundaries", PointCloud2,
                          boundaries_to_pointcloud2([HoleInput(0, default_room.boundaries[0])]), LATCHED_QOS)
        assert ros_probe.spin_until(lambda: len(clusters) >= 1, 60), node.output()
        points, fields = clusters_from_pointcloud2(clusters[-1])
        assert len(points) > 5 and (fields["hole_id"] == 0).all()
        assert np.all(points[:, 0] < 10.0)
        np.testing.assert_allclose(fields["target_x"], 10.0, atol=1e-5)
        assert ros_probe.spin_until(lambda: len(markers) >= 1, 10), node.output()
        assert {"planes", "rectangles", "regions", "samples"} <= {m.ns for m in markers[-1].markers}
        # a second hole on the opposite wall: the node re-plans with two clusters
        second = default_room.boundaries[0].copy()
        second[:, 0] = 0.0
        ros_probe.publish("holes/boundaries", PointCloud2,
                          boundaries_to_pointcloud2([HoleInput(0, default_room.boundaries[0]), HoleInput(1, second)]),
                          LATCHED_QOS)
        assert ros_probe.spin_until(lambda: len(clusters) >= 2, 60), node.output()
        _, fields = clusters_from_pointcloud2(clusters[-1])
        assert set(fields["hole_id"].tolist()) == {0, 1}
        assert node.alive(), node.output()


def test_node_survives_a_malformed_boundaries_message(tmp_path, ros_domain, ros_probe):
    with NodeProcess("scan_area_planner_node", domain_id=ros_domain, log_dir=tmp_path) as node:
        ros_probe.publish("holes/boundaries", PointCloud2, to_pointcloud2(np.zeros((4, 3))), LATCHED_QOS)
        assert node.wait_for_output("hole_id", timeout_s=30), node.output()
        assert node.alive()
