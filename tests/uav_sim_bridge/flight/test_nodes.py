"""Real-process tests of the flight nodes: trajectory_node, and a 5-waypoint SITL flight through the bridge, recorded."""

from __future__ import annotations

import json
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest
from geometry_msgs.msg import PoseStamped
from holefill.occupancy import GridConfig, OccupancyGrid
from holefill.pointcloud2 import to_pointcloud2
from holefill.qos import LATCHED_QOS, STATE_QOS
from holefill.testing import NodeProcess, RosProbe
from nav_msgs.msg import Path as PathMsg
from rosbags.rosbag2 import Reader
from rosbags.typesys import Stores, get_typestore
from std_msgs.msg import Float64MultiArray, String
from std_srvs.srv import Trigger
from uav_sim_bridge.flight.messages import multiarray_to_matrix, path_to_poses, trajectory_to_path
from uav_sim_bridge.flight.path_planner import PathPlanner
from uav_sim_bridge.flight.trajectory import TrajectoryConfig, plan_flight
from uav_sim_bridge.sitl.frames import quat_from_yaw

pytestmark = [pytest.mark.ros, pytest.mark.slow]

VIEWPOINTS = np.array([[2.0, 1.5, 1.5], [8.0, 1.5, 1.2], [8.0, 4.5, 2.0], [2.0, 4.5, 1.0], [3.0, 3.0, 1.5]])
YAWS = np.array([0.0, 1.5, 3.0, -3.0, 2.0])


def _tour_path(points: np.ndarray, yaws: np.ndarray) -> PathMsg:
    msg = PathMsg()
    msg.header.frame_id = "map"
    for p, yaw in zip(points, yaws, strict=True):
        ps = PoseStamped()
        ps.header.frame_id = "map"
        ps.pose.position.x, ps.pose.position.y, ps.pose.position.z = (float(v) for v in p)
        q = quat_from_yaw(float(yaw))
        ps.pose.orientation.w, ps.pose.orientation.z = float(q[0]), float(q[3])
        msg.poses.append(ps)
    return msg


def test_trajectory_node_publishes_cost_matrix_and_trajectory(
    ros_domain: int, ros_probe: RosProbe, room_cloud: np.ndarray, room_planner: PathPlanner
) -> None:
    params = {"start_m": [1.0, 1.0, 0.0], "grid.resolution_m": 0.2, "grid.clearance_m": 0.4}
    with NodeProcess("trajectory_node", domain_id=ros_domain, params=params) as node:
        ros_probe.publish("cloud", type(to_pointcloud2(room_cloud[:1])), to_pointcloud2(room_cloud), LATCHED_QOS)
        clusters = to_pointcloud2(VIEWPOINTS, fields={"cluster_id": np.arange(5, dtype=np.int32)})
        ros_probe.publish("scan_areas/clusters", type(clusters), clusters, LATCHED_QOS)
        ros_probe.publish("tour/waypoints", PathMsg, _tour_path(VIEWPOINTS, YAWS), LATCHED_QOS)
        cost_msg = ros_probe.wait_for("scan_areas/cost_matrix", Float64MultiArray, LATCHED_QOS, 60)
        traj_msg = ros_probe.wait_for("uav/trajectory", PathMsg, LATCHED_QOS, 60)
        assert node.alive(), node.output()
    cost = multiarray_to_matrix(cost_msg)
    assert cost.shape == (5, 5)
    # The node saw the cloud as float32 (PointCloud2), so build the expected planner from that.
    grid = OccupancyGrid.from_points(room_cloud.astype(np.float32), GridConfig(resolution_m=0.2, clearance_m=0.4))
    assert np.allclose(cost, PathPlanner(grid).pairwise_lengths(VIEWPOINTS), rtol=1e-6)
    positions, _, stamps = path_to_poses(traj_msg)
    assert np.all(np.diff(stamps) > 0)
    for vp in VIEWPOINTS:
        assert np.linalg.norm(positions - vp, axis=1).min() < 1e-6
    assert grid.is_free(positions).all()


def test_five_waypoint_flight_in_the_sitl_through_the_bridge_is_recorded(
    ros_domain: int,
    ros_probe: RosProbe,
    room_planner: PathPlanner,
    udp_port: Callable[[], int],
    tmp_path: Path,
) -> None:
    port = udp_port()
    spawn = (1.0, 1.0, 0.0)
    cfg = TrajectoryConfig(max_speed_xy_mps=2.0, max_accel_xy_mps2=2.0)
    plan = plan_flight(room_planner, spawn, VIEWPOINTS, YAWS, cfg)
    bag = tmp_path / "flight"
    sitl_args = ["--speed-factor", "6", "--ports", str(port), "--spawn", "1,1,0", "--lidar-columns", "512",
                 "--lidar-range-m", "5", "--log-level", "WARNING"]
    bridge_params = {"connection": f"udpin:127.0.0.1:{port}", "origin_map_m": list(spawn), "auto_start": False}
    with (
        NodeProcess("scan_recorder_node", domain_id=ros_domain, params={"output": str(bag), "chunk_period_s": 0.5}) as recorder,
        NodeProcess("uav_sitl", domain_id=ros_domain, args=sitl_args) as sitl,
        NodeProcess("mavlink_bridge_node", domain_id=ros_domain, params=bridge_params) as bridge,
    ):
        states = ros_probe.collector("uav/state", String, STATE_QOS)
        ros_probe.publish("uav/trajectory", PathMsg, trajectory_to_path(plan.trajectory), LATCHED_QOS)
        assert bridge.wait_for_output("loaded", 30), bridge.output()
        # take off only once the recorder's subscriptions and the streams' publishers are
        # known: under load, discovery can take longer than the climb to the first viewpoint
        assert ros_probe.spin_until(lambda: _recorded(ros_probe, RECORDED_STREAMS), 30), recorder.output()
        client = ros_probe.node.create_client(Trigger, "uav/start")
        assert client.wait_for_service(timeout_sec=10)
        future = client.call_async(Trigger.Request())
        assert ros_probe.spin_until(future.done, 10)
        assert future.result().success, future.result().message

        def landed() -> bool:
            return any(json.loads(m.data)["state"] in ("landed", "failed") for m in states)

        assert ros_probe.spin_until(landed, 120), [m.data for m in states[-3:]] + [bridge.output()[-2000:]]
        final = next(json.loads(m.data) for m in states if json.loads(m.data)["state"] in ("landed", "failed"))
        assert sitl.alive() and bridge.alive(), sitl.output()[-2000:]
        time.sleep(1.0)
        assert recorder.stop() == 0, recorder.output()[-2000:]
    assert final["state"] == "landed", final
    assert final["faults"] == []
    assert final["distance_m"] > 0.8 * plan.trajectory.length_m
    store = get_typestore(Stores.ROS2_JAZZY)
    with Reader(bag) as reader:
        counts = {c.topic: c.msgcount for c in reader.connections}
        assert counts["uav/lidar/points"] >= 0.8 * plan.trajectory.duration_s * 10
        assert counts["uav/odometry"] > 100 and counts["uav/ground_truth/odometry"] > 100
        assert counts["uav/trajectory"] == 1
        conns = [c for c in reader.connections if c.topic == "uav/ground_truth/odometry"]
        track = np.array(
            [
                [m.pose.pose.position.x, m.pose.pose.position.y, m.pose.pose.position.z]
                for m in (store.deserialize_cdr(d, c.msgtype) for c, _, d in reader.messages(connections=conns))
            ]
        )
        scan_conn = [c for c in reader.connections if c.topic == "uav/lidar/points"]
        _, _, raw = next(reader.messages(connections=scan_conn))
        scan = store.deserialize_cdr(raw, "sensor_msgs/msg/PointCloud2")
        assert scan.header.frame_id == "lidar" and scan.width * scan.height > 0
    for vp in VIEWPOINTS:
        assert _distance_to_polyline(np.asarray(vp, dtype=float), track) < 0.3


RECORDED_STREAMS = ("uav/ground_truth/odometry", "uav/lidar/points", "uav/odometry")


def _recorded(probe: RosProbe, topics: tuple[str, ...]) -> bool:
    """Whether the probe sees, on every topic, a publisher and the recorder's subscription."""
    return all(
        probe.node.get_publishers_info_by_topic(topic)
        and any(info.node_name == "scan_recorder_node" for info in probe.node.get_subscriptions_info_by_topic(topic))
        for topic in topics
    )


def _distance_to_polyline(point: np.ndarray, track: np.ndarray) -> float:
    """Distance from ``point`` to the flown track between its samples (the odometry comes at
    a wall-clock rate, so under load the samples of a 6x SITL lie farther apart than 0.3 m)."""
    a, b = track[:-1], track[1:]
    ab = b - a
    t = np.clip(np.einsum("ij,ij->i", point - a, ab) / np.maximum((ab * ab).sum(axis=1), 1e-12),
                0.0, 1.0)
    return float(np.linalg.norm(a + t[:, None] * ab - point, axis=1).min())

