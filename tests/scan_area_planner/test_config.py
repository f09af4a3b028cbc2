import math

import pytest
from scan_area_planner.config import PlannerConfig, SensorModel


def test_lidar_footprint_is_capped_by_incidence_and_vertical_fov():
    width, height = SensorModel.ouster_os0_64().footprint_m(1.0, 30.0)
    assert width == pytest.approx(2.0 * math.tan(math.radians(60.0)))
    assert height == pytest.approx(2.0)


def test_camera_footprint_follows_its_fov():
    width, height = SensorModel.camera(70.0, 50.0).footprint_m(2.0, 10.0)
    assert width == pytest.approx(4.0 * math.tan(math.radians(35.0)))
    assert height == pytest.approx(4.0 * math.tan(math.radians(25.0)))


@pytest.mark.parametrize(
    "kwargs",
    [{"d_min_m": 3.0, "d_max_m": 2.0}, {"min_incidence_deg": 95.0}, {"geofence_m": (0.0, 1.0)},
     {"clearance_m": -0.1}, {"geofence_m": (1, 0, 0, 0, 1, 1)}],
)
def test_invalid_planner_values_are_rejected(kwargs):
    with pytest.raises(ValueError):
        PlannerConfig(**kwargs)


def test_invalid_sensor_fov_is_rejected():
    with pytest.raises(ValueError, match="vertical_fov_deg"):
        SensorModel(vertical_fov_deg=180.0)
