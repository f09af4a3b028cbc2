"""The OS0-64 class LiDAR over flat ground and over a mesh room."""

from __future__ import annotations

import math

import numpy as np
import pytest
from uav_sim_bridge.sitl.frames import quat_from_euler, quat_to_matrix
from uav_sim_bridge.sitl.lidar import GroundPlane, LidarConfig, LidarScanner


def test_level_scan_over_flat_ground_sees_the_ground_at_its_height():
    scanner = LidarScanner(LidarConfig(max_range_m=10.0, range_noise_std_m=0.0), GroundPlane(0.0))
    scan = scanner.scan(123, (1.0, 2.0, 1.5), np.eye(3))
    assert scan.stamp_ns == 123
    assert scan.rays_cast == 64 * 1024
    np.testing.assert_allclose(scan.points_sensor_m[:, 2], -1.5, atol=1e-5)
    ranges = np.linalg.norm(scan.points_sensor_m, axis=1)
    assert ranges.max() <= 10.0 + 1e-5
    assert scan.ring.min() >= 32  # only beams below the horizon reach the ground
    assert scan.ring.max() == 63


def test_mesh_scan_returns_wall_points_in_the_sensor_frame(box_world):
    cfg = LidarConfig(columns=512, max_range_m=5.0, range_noise_std_m=0.0)
    position = np.array([0.5, -0.5, 1.5])
    rotation = quat_to_matrix(quat_from_euler(0.1, -0.05, 0.8))
    scan = LidarScanner(cfg, box_world).scan(0, position, rotation)
    points_map = scan.points_sensor_m.astype(np.float64) @ rotation.T + position
    # every return lies on the room's boundary: |x| = 4, |y| = 3, z = 0 or z = 3
    on_face = np.minimum.reduce([np.abs(np.abs(points_map[:, 0]) - 4.0), np.abs(np.abs(points_map[:, 1]) - 3.0),
                                 np.abs(points_map[:, 2]), np.abs(points_map[:, 2] - 3.0)])
    assert len(points_map) > 1000
    assert on_face.max() < 1e-3
    assert np.linalg.norm(scan.points_sensor_m, axis=1).max() <= 5.0 + 1e-4


def test_range_limit_and_noise():
    cfg = LidarConfig(max_range_m=2.0, range_noise_std_m=0.02, seed=3)
    scan = LidarScanner(cfg, GroundPlane(0.0)).scan(0, (0.0, 0.0, 1.0), np.eye(3))
    ranges = np.linalg.norm(scan.points_sensor_m, axis=1)
    assert ranges.max() < 2.0 + 0.1
    assert np.std(scan.points_sensor_m[:, 2] + 1.0) == pytest.approx(0.02, rel=0.5)
    far = LidarScanner(LidarConfig(max_range_m=0.9), GroundPlane(0.0)).scan(0, (0.0, 0.0, 1.0), np.eye(3))
    assert len(far.points_sensor_m) == 0  # the ground is 1 m below: out of range


def test_config_validates_ouster_modes():
    with pytest.raises(ValueError):
        LidarConfig(columns=1000)
    with pytest.raises(ValueError):
        LidarConfig(min_range_m=3.0, max_range_m=2.0)
    assert LidarConfig().rays_per_scan == 65536
    assert math.isclose(LidarConfig().vertical_fov_deg, 90.0)
