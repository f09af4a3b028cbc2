import math

import numpy as np
from scan_area_planner.config import SensorModel
from scan_area_planner.visibility import in_field_of_view, pointing


def test_pointing_turns_towards_the_target():
    yaw, pitch = pointing(np.array([[0.0, 0.0, 1.0]]), np.array([0.0, 2.0, 3.0]), SensorModel.camera())
    assert math.isclose(yaw[0], math.pi / 2) and math.isclose(pitch[0], math.pi / 4)


def test_level_lidar_keeps_zero_pitch():
    _, pitch = pointing(np.array([[0.0, 0.0, 1.0]]), np.array([0.0, 2.0, 3.0]), SensorModel.ouster_os0_64())
    assert pitch[0] == 0.0


def test_camera_fov_limits_azimuth_and_lidar_does_not():
    pos = np.zeros((1, 3))
    pts = np.array([[2.0, 1.0, 0.0], [2.0, -1.0, 0.0]])  # +-26.6 deg azimuth
    yaw, pitch = np.zeros(1), np.zeros(1)
    assert in_field_of_view(pos, yaw, pitch, pts, SensorModel.camera(70.0, 50.0))[0]
    assert not in_field_of_view(pos, yaw, pitch, pts, SensorModel.camera(40.0, 50.0))[0]
    behind = np.array([[-2.0, 0.0, 0.0], [2.0, 0.0, 0.0]])
    assert in_field_of_view(pos, yaw, pitch, behind, SensorModel.ouster_os0_64())[0]


def test_lidar_vertical_fov_rejects_steep_targets():
    pos = np.zeros((1, 3))
    steep = np.array([[1.0, 0.0, 1.5]])  # 56 deg up, beyond +-45
    assert not in_field_of_view(pos, np.zeros(1), np.zeros(1), steep, SensorModel.ouster_os0_64())[0]
