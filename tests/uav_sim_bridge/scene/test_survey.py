"""TLS survey simulator: returns on the surfaces, noise, grazing dropout, blind cone, thinning."""

from __future__ import annotations

import numpy as np
import pytest
from uav_sim_bridge.raycast import MeshRaycaster
from uav_sim_bridge.scene.errors import SceneError
from uav_sim_bridge.scene.survey import ScannerConfig, check_stations, simulate_survey, thin_to_spacing

from .conftest import STATION, empty_room

CENTRE = np.array([[5.0, 5.0, 1.5]])
COARSE = ScannerConfig(angular_step_deg=1.0, spacing_m=0.0, range_noise_m=0.0)


@pytest.fixture
def caster() -> MeshRaycaster:
    return MeshRaycaster(*empty_room())


def test_noise_free_returns_lie_on_the_walls(caster: MeshRaycaster) -> None:
    survey = simulate_survey(caster, CENTRE, COARSE)
    assert len(survey.points_m) > 1000
    assert np.max(caster.distance(survey.points_m)) < 1e-3


def test_range_noise_has_the_configured_spread(caster: MeshRaycaster) -> None:
    survey = simulate_survey(caster, CENTRE, ScannerConfig(angular_step_deg=1.0, spacing_m=0.0, range_noise_m=0.01))
    spread = caster.distance(survey.points_m)
    assert 0.004 < np.mean(spread) < 0.012  # mean |N(0, 1 cm)| is 8 mm


def test_grazing_returns_are_dropped(caster: MeshRaycaster) -> None:
    cfg = ScannerConfig(angular_step_deg=0.5, spacing_m=0.0, range_noise_m=0.0, max_incidence_deg=60.0,
                        min_elevation_deg=-90.0)
    survey = simulate_survey(caster, CENTRE, cfg)
    p = survey.points_m
    off_walls = np.min(np.column_stack([p[:, 0], 10 - p[:, 0], p[:, 1], 10 - p[:, 1]]), axis=1) > 0.05
    floor = p[(p[:, 2] < 1e-3) & off_walls]
    reach = np.max(np.linalg.norm(floor[:, :2] - CENTRE[0, :2], axis=1))
    assert reach == pytest.approx(1.5 * np.tan(np.deg2rad(60.0)), abs=0.08)  # one 0.5 deg ring


def test_blind_cone_below_the_scanner_has_no_returns(caster: MeshRaycaster) -> None:
    cfg = ScannerConfig(angular_step_deg=0.5, spacing_m=0.0, range_noise_m=0.0, min_elevation_deg=-60.0)
    survey = simulate_survey(caster, CENTRE, cfg)
    floor = survey.points_m[survey.points_m[:, 2] < 1e-3]
    nearest = np.min(np.linalg.norm(floor[:, :2] - CENTRE[0, :2], axis=1))
    assert nearest == pytest.approx(1.5 / np.tan(np.deg2rad(60.0)), abs=0.05)


def test_station_index_and_intensity_per_point(caster: MeshRaycaster) -> None:
    stations = np.vstack([CENTRE, STATION[None, :]])
    survey = simulate_survey(caster, stations, COARSE, albedo=np.full(12, 0.8))
    assert set(np.unique(survey.station)) == {0, 1}
    assert survey.intensity.dtype == np.float32
    assert 0.0 < survey.intensity.min() and survey.intensity.max() <= 0.8


def test_thinning_keeps_at_most_one_point_per_voxel() -> None:
    pts = np.random.default_rng(0).uniform(0, 1, (20000, 3))
    keep = thin_to_spacing(pts, 0.1)
    cells = np.floor(pts[keep] / 0.1).astype(int) - np.floor(pts.min(axis=0) / 0.1).astype(int)
    assert len(np.unique(cells, axis=0)) == len(keep)
    assert len(keep) == len(np.unique(np.floor(pts / 0.1), axis=0))


def test_same_seed_same_cloud_other_seed_other_noise(caster: MeshRaycaster) -> None:
    cfg = ScannerConfig(angular_step_deg=1.0, spacing_m=0.05)
    a = simulate_survey(caster, CENTRE, cfg, seed=3)
    b = simulate_survey(caster, CENTRE, cfg, seed=3)
    c = simulate_survey(caster, CENTRE, cfg, seed=4)
    np.testing.assert_array_equal(a.points_m, b.points_m)
    assert a.points_m.shape != c.points_m.shape or not np.array_equal(a.points_m, c.points_m)


def test_zero_stations_is_an_error(caster: MeshRaycaster) -> None:
    with pytest.raises(SceneError, match="no survey stations"):
        check_stations(caster, np.zeros((0, 3)))


def test_station_inside_a_pillar_is_an_error(pillar_room) -> None:
    with pytest.raises(SceneError, match="inside a wall or solid"):
        check_stations(MeshRaycaster(*pillar_room), np.array([[5.0, 5.0, 1.5]]))


def test_station_in_a_wall_surface_is_an_error(caster: MeshRaycaster) -> None:
    with pytest.raises(SceneError, match="inside a wall"):
        check_stations(caster, np.array([[0.02, 5.0, 1.5]]))


def test_station_outside_the_building_is_an_error(caster: MeshRaycaster) -> None:
    with pytest.raises(SceneError, match="outside the building"):
        check_stations(caster, np.array([[20.0, 5.0, 1.5]]))


def test_bad_scanner_settings_name_the_value() -> None:
    with pytest.raises(ValueError, match="angular_step_deg"):
        ScannerConfig(angular_step_deg=0.0)
    with pytest.raises(ValueError, match="max_incidence_deg"):
        ScannerConfig(max_incidence_deg=95.0)
