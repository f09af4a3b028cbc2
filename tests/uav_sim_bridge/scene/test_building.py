"""Procedural interiors: seeded variety, determinism, dimensions, normals facing free space."""

from __future__ import annotations

import numpy as np
import pytest
from uav_sim_bridge.raycast import MeshRaycaster
from uav_sim_bridge.scene.building import KINDS, build_building, plan_building
from uav_sim_bridge.scene.errors import SceneError
from uav_sim_bridge.scene.survey import check_stations, fibonacci_directions


def test_two_seeds_give_different_churches() -> None:
    a, b = plan_building("church", 0), plan_building("church", 1)
    assert a != b
    assert a.nave_length_m != b.nave_length_m


def test_same_seed_gives_the_same_mesh() -> None:
    a, b = build_building(plan_building("church", 5)), build_building(plan_building("church", 5))
    np.testing.assert_array_equal(a.vertices_m, b.vertices_m)
    np.testing.assert_array_equal(a.triangles, b.triangles)
    np.testing.assert_array_equal(a.stations_m, b.stations_m)


@pytest.mark.parametrize("seed", range(6))
def test_church_dimensions_follow_the_brief(seed: int) -> None:
    plan = plan_building("church", seed)
    assert 15.0 <= plan.nave_length_m <= 40.0
    assert 0.3 <= plan.niche_depth_m <= 1.0
    assert plan.vault in ("barrel", "pointed")
    assert plan.apse and plan.gallery_depth_m > 0 and len(plan.pillar_x_m) >= 3
    mesh = build_building(plan).to_trimesh()
    assert mesh.bounds[0][2] == pytest.approx(0.0)
    assert mesh.bounds[1][2] > plan.springline_m


@pytest.mark.parametrize("kind", KINDS)
def test_normals_face_the_free_space_of_every_station(kind: str) -> None:
    building = build_building(plan_building(kind, 2))
    caster = MeshRaycaster(building.vertices_m, building.triangles)
    check_stations(caster, building.stations_m)
    probe = fibonacci_directions(4000)
    for station in building.stations_m:
        hits = caster.cast(np.broadcast_to(station, probe.shape), probe)
        assert hits.hit.mean() > 0.999  # the shell is closed
        back = np.einsum("ij,ij->i", probe[hits.hit], hits.normal[hits.hit]) > 0
        assert back.mean() < 0.01


def test_spawn_is_on_the_floor_with_room_to_take_off() -> None:
    building = build_building(plan_building("church", 0))
    caster = MeshRaycaster(building.vertices_m, building.triangles)
    assert building.spawn_m[2] == pytest.approx(0.0)
    above = building.spawn_m + np.array([0.0, 0.0, 1.0])
    assert caster.distance(above[None, :])[0] > 0.9  # nothing but the floor within 0.9 m


def test_unknown_kind_is_an_error() -> None:
    with pytest.raises(SceneError, match="unknown building kind"):
        plan_building("castle", 0)
