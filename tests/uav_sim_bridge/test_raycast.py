"""MeshRaycaster: first hits, range, normals, visibility, occlusion and distances on a box."""

from __future__ import annotations

import numpy as np
import pytest
import trimesh
from uav_sim_bridge.errors import SimError
from uav_sim_bridge.raycast import MeshRaycaster


@pytest.fixture
def cube() -> MeshRaycaster:
    box = trimesh.creation.box(extents=(2.0, 2.0, 2.0))
    return MeshRaycaster(box.vertices, box.faces)


def test_cast_from_centre_hits_each_face_at_one_metre(cube: MeshRaycaster) -> None:
    d = np.vstack([np.eye(3), -np.eye(3)])
    hits = cube.cast(np.zeros((1, 3)), d)
    np.testing.assert_allclose(hits.distance_m, 1.0, atol=1e-6)
    np.testing.assert_allclose(np.abs(np.einsum("ij,ij->i", hits.normal, d)), 1.0, atol=1e-6)
    assert np.all(hits.triangle_id >= 0)


def test_cast_beyond_max_range_is_a_miss(cube: MeshRaycaster) -> None:
    hits = cube.cast(np.zeros((1, 3)), np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]), max_range_m=0.5)
    assert not hits.hit.any()
    assert np.all(hits.triangle_id == -1)
    assert np.all(hits.normal == 0.0)


def test_ray_pointing_away_from_the_box_misses(cube: MeshRaycaster) -> None:
    hits = cube.cast(np.array([[5.0, 0.0, 0.0]]), np.array([[1.0, 0.0, 0.0]]))
    assert not hits.hit[0]


def test_occluded_and_visible_agree_with_the_geometry(cube: MeshRaycaster) -> None:
    origin = np.array([[-5.0, 0.0, 0.0]])
    blocked = cube.occluded(origin, np.array([[5.0, 0.0, 0.0]]))
    free = cube.occluded(origin, np.array([[-5.0, 3.0, 0.0]]))
    assert blocked[0] and not free[0]
    on_near_face = np.array([[-1.0, 0.2, 0.1]])
    on_far_face = np.array([[1.0, 0.2, 0.1]])
    assert cube.visible(origin, on_near_face)[0]
    assert not cube.visible(origin, on_far_face)[0]


def test_distance_to_the_surface(cube: MeshRaycaster) -> None:
    d = cube.distance(np.array([[0.0, 0.0, 0.0], [3.0, 0.0, 0.0], [0.5, 0.0, 0.0]]))
    np.testing.assert_allclose(d, [1.0, 2.0, 0.5], atol=1e-5)


def test_bad_meshes_and_rays_are_rejected() -> None:
    with pytest.raises(SimError):
        MeshRaycaster(np.zeros((0, 3)), np.zeros((0, 3)))
    with pytest.raises(SimError):
        MeshRaycaster(np.zeros((3, 3)), np.array([[0, 1, 5]]))
    box = trimesh.creation.box()
    caster = MeshRaycaster(box.vertices, box.faces)
    with pytest.raises(SimError):
        caster.cast(np.zeros((2, 3)), np.ones((3, 3)))
