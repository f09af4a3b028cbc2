"""ENU/NED, FLU/FRD, quaternion and geodetic conversions."""

from __future__ import annotations

import math

import numpy as np
import pytest
from uav_sim_bridge.sitl.frames import (
    GeodeticReference,
    MapFrame,
    enu_to_ned,
    flu_to_frd,
    ned_to_enu,
    quat_enu_flu_to_ned_frd,
    quat_from_euler,
    quat_from_yaw,
    quat_ned_frd_to_enu_flu,
    quat_to_euler,
    quat_to_matrix,
    yaw_enu_to_ned,
    yaw_ned_to_enu,
)


def test_enu_ned_swap_axes_and_round_trip():
    v = np.array([[1.0, 2.0, 3.0], [-4.0, 0.5, -6.0]])
    assert enu_to_ned(v)[0].tolist() == [2.0, 1.0, -3.0]
    np.testing.assert_array_equal(ned_to_enu(enu_to_ned(v)), v)


def test_flu_frd_flip_y_and_z():
    assert flu_to_frd([1.0, 2.0, 3.0]).tolist() == [1.0, -2.0, -3.0]


def test_yaw_conversion_points_the_same_way():
    # facing east: ENU yaw 0, NED yaw +90 deg; facing north: ENU 90 deg, NED 0
    assert yaw_enu_to_ned(0.0) == pytest.approx(math.pi / 2)
    assert yaw_enu_to_ned(math.pi / 2) == pytest.approx(0.0)
    for yaw in np.linspace(-3.0, 3.0, 7):
        assert yaw_ned_to_enu(yaw_enu_to_ned(yaw)) == pytest.approx(yaw)


@pytest.mark.parametrize("rpy", [(0.0, 0.0, 0.0), (0.3, -0.2, 1.1), (-0.5, 0.4, -2.5)])
def test_attitude_conversion_maps_body_axes_consistently(rpy):
    q_ned = quat_from_euler(*rpy)
    q_enu = quat_ned_frd_to_enu_flu(q_ned)
    body_flu = np.array([0.3, -1.2, 0.7])
    via_ned = ned_to_enu(quat_to_matrix(q_ned) @ flu_to_frd(body_flu))
    via_enu = quat_to_matrix(q_enu) @ body_flu
    np.testing.assert_allclose(via_enu, via_ned, atol=1e-12)
    np.testing.assert_allclose(quat_enu_flu_to_ned_frd(q_enu), q_ned * np.sign(q_ned[0]), atol=1e-12)


def test_level_yaw_converts_like_the_yaw_formula():
    q_enu = quat_ned_frd_to_enu_flu(quat_from_yaw(0.4))
    assert quat_to_euler(q_enu)[2] == pytest.approx(yaw_ned_to_enu(0.4))
    assert quat_to_euler(quat_from_euler(0.1, 0.2, 0.3)) == pytest.approx((0.1, 0.2, 0.3))


def test_map_frame_origin_is_the_spawn_point():
    frame = MapFrame((10.0, 20.0, 1.0))
    np.testing.assert_allclose(frame.map_to_ned([10.0, 20.0, 1.0]), [0.0, 0.0, 0.0])
    np.testing.assert_allclose(frame.map_to_ned([11.0, 22.0, 4.0]), [2.0, 1.0, -3.0])
    np.testing.assert_allclose(frame.ned_to_map(frame.map_to_ned([3.0, -4.0, 5.0])), [3.0, -4.0, 5.0])
    with pytest.raises(ValueError):
        MapFrame((0.0, math.nan, 0.0))


def test_geodetic_round_trip_and_scale():
    geo = GeodeticReference(47.397742, 8.545594, 488.0)
    lat, lon, alt = geo.ned_to_geodetic(1000.0, -250.0, -30.0)
    assert alt == pytest.approx(518.0)
    # one degree of latitude on PX4's sphere is R * pi / 180 metres
    north_lat, north_lon, _ = geo.ned_to_geodetic(1000.0, 0.0, 0.0)
    assert (north_lat - 47.397742) * math.pi / 180 * 6_371_000 == pytest.approx(1000.0, rel=1e-9)
    assert north_lon == pytest.approx(8.545594, abs=1e-12)
    assert lon < 8.545594
    np.testing.assert_allclose(geo.geodetic_to_ned(lat, lon, alt), (1000.0, -250.0, -30.0), atol=1e-6)
    with pytest.raises(ValueError):
        GeodeticReference(95.0, 0.0, 0.0)
