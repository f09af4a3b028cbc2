import math

import numpy as np
from scan_area_planner.config import SensorModel
from scan_area_planner.visibility import in_field_of_view, near_field_blocked, pointing
from scipy.spatial import cKDTree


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


def _near_field(starts, points, **kw):
    targets = np.zeros((len(starts), 3))
    normals = np.tile([0.0, 0.0, 1.0], (len(starts), 1))
    return near_field_blocked(np.asarray(starts, float), targets, normals, cKDTree(points),
                              near_m=0.05, slab_m=0.25, radius_m=0.05, **kw)


def test_a_ledge_face_just_in_front_of_the_plane_blocks_the_lines_through_it():
    # a vertical face at x = -0.2, 0.05..0.25 m in front of the plane z = 0 (a cornice's front face
    # seen from the side the hole does not face): finer than the voxels the walk uses
    ys, zs = np.meshgrid(np.linspace(-0.5, 0.5, 41), np.linspace(0.06, 0.25, 8))
    face = np.stack([np.full(ys.size, -0.2), ys.ravel(), zs.ravel()], axis=1)
    through = [[-2.0, 0.0, 1.2]]  # 31 deg up: crosses x = -0.2 at z = 0.12
    clear = [[2.0, 0.0, 1.2], [0.0, 2.0, 1.2]]
    assert _near_field(through + clear, face).tolist() == [True, False, False]


def test_the_holes_own_rim_and_points_behind_the_plane_never_block():
    ys = np.linspace(-0.5, 0.5, 41)
    rim = np.stack([np.full(ys.size, -0.2), ys, np.full(ys.size, 0.03)], axis=1)
    behind = rim - np.array([0.0, 0.0, 0.2])
    far = rim + np.array([0.0, 0.0, 0.5])  # beyond the slab: the voxel walk's business
    assert not _near_field([[-2.0, 0.0, 0.2], [-2.0, 0.0, 1.2]], np.vstack([rim, behind, far])).any()
