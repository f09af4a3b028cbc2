"""``uav_sitl`` as a real process: MAVLink over UDP, ROS 2 topics, clean shutdown, bad input."""

from __future__ import annotations

import json
import time

import numpy as np
import pytest
import trimesh
from holefill.pointcloud2 import pointcloud2_to_arrays
from holefill.qos import STREAM_QOS
from holefill.stamps import from_time_msg
from holefill.testing import NodeProcess
from nav_msgs.msg import Odometry
from pymavlink import mavutil
from sensor_msgs.msg import PointCloud2
from uav_sim_bridge.sitl.__main__ import main


def _udp_port():
    import socket

    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _scene(tmp_path):
    box = trimesh.creation.box(extents=(6.0, 4.0, 3.0))
    box.apply_translation((1.0, 1.0, 1.5))
    box.export(tmp_path / "mesh.ply")
    (tmp_path / "scene.json").write_text(json.dumps({"spawn": [1.0, 1.0, 0.0]}))
    return tmp_path / "mesh.ply"


def test_process_serves_mavlink_and_stops_cleanly_on_sigint(ros_domain, tmp_path):
    port = _udp_port()
    stats = tmp_path / "stats.json"
    args = ["--no-ros", "--no-lidar", "--ports", f"{port}:0", "--speed-factor", "4", "--stats-json", str(stats)]
    client = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=245)
    try:
        with NodeProcess("uav_sitl", domain_id=ros_domain, args=args, ros=False) as proc:
            hb = client.wait_heartbeat(timeout=20)
            assert hb is not None and hb.autopilot == mavutil.mavlink.MAV_AUTOPILOT_PX4
            code = proc.stop()
        assert code == 0, proc.output()
        assert "SITL stopped" in proc.output()
        assert json.loads(stats.read_text())["messages_sent"] > 0
    finally:
        client.close()


def test_bad_arguments_exit_2(capsys):
    assert main(["--no-ros", "--home", "47.0,8.0"]) == 2
    assert "--home wants 3" in capsys.readouterr().err
    assert main(["--no-ros", "--mesh", "/nonexistent/mesh.ply", "--spawn", "0,0,0"]) == 2


@pytest.mark.ros
def test_lidar_and_ground_truth_topics_share_the_sim_clock(ros_domain, ros_probe, tmp_path):
    mesh = _scene(tmp_path)
    args = ["--mesh", str(mesh), "--ports", f"{_udp_port()}:0", "--speed-factor", "2", "--lidar-columns", "512",
            "--lidar-range-m", "5"]
    with NodeProcess("uav_sitl", domain_id=ros_domain, args=args) as proc:
        odometry = ros_probe.collector("uav/ground_truth/odometry", Odometry, STREAM_QOS)
        clouds = ros_probe.collector("uav/lidar/points", PointCloud2, STREAM_QOS)

        def paired():
            stamps = {from_time_msg(o.header.stamp) for o in odometry}
            return [c for c in clouds if from_time_msg(c.header.stamp) in stamps]

        # discovery matches topics one by one: look for a scan whose odometry was also received
        assert ros_probe.spin_until(lambda: bool(paired()), 30.0), proc.output()
        cloud = paired()[0]
        stamp = from_time_msg(cloud.header.stamp)
        pose = next(o for o in odometry if from_time_msg(o.header.stamp) == stamp).pose.pose
        assert cloud.header.frame_id == "lidar"
        points, fields = pointcloud2_to_arrays(cloud)
        assert {"intensity", "ring"} <= set(fields)
        assert fields["ring"].dtype == np.uint16
        # spawned from scene.json at (1, 1, 0) in a room whose walls are 3 m and 2 m away
        assert (pose.position.x, pose.position.y) == pytest.approx((1.0, 1.0), abs=1e-6)
        assert len(points) > 100
        assert np.linalg.norm(points, axis=1).max() <= 5.0 + 0.1
        assert abs(stamp - time.time_ns()) < 600e9


def test_arguments_build_the_config_and_scene_spawn_is_the_default(tmp_path):
    from uav_sim_bridge.sitl.__main__ import build_parser, config_from_args

    mesh = _scene(tmp_path)
    args = build_parser().parse_args(["--mesh", str(mesh), "--speed-factor", "7", "--home", "50,14.4,300",
                                      "--ports", "14540:14580,14550", "--param", "COM_OF_LOSS_T=2.5",
                                      "--lidar-columns", "512", "--lidar-range-m", "3", "--wind-ned", "1,2,0"])
    cfg = config_from_args(args)
    assert cfg.spawn_map_m == (1.0, 1.0, 0.0)
    assert (cfg.home_lat_deg, cfg.home_lon_deg, cfg.home_alt_m) == (50.0, 14.4, 300.0)
    assert [(link.remote_port, link.local_port) for link in cfg.links] == [(14540, 14580), (14550, 0)]
    assert cfg.param_overrides == (("COM_OF_LOSS_T", 2.5),)
    assert cfg.lidar is not None and cfg.lidar.columns == 512 and cfg.lidar.max_range_m == 3.0
    assert cfg.vehicle.wind_ned_mps == (1.0, 2.0, 0.0)
    assert cfg.speed_factor == 7.0
    explicit = config_from_args(build_parser().parse_args(["--mesh", str(mesh), "--spawn", "2,3,0"]))
    assert explicit.spawn_map_m == (2.0, 3.0, 0.0)
