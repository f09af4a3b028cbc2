"""Placing scans in the map frame and merging them with the original cloud."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from uav_sim_bridge.evaluation.merge import MergeConfig, merge_with_cloud, scans_to_map, voxel_thin
from uav_sim_bridge.evaluation.recording import read_recording

from .conftest import hover_recording, in_hole, write_recording


def test_scans_land_on_the_wall(tmp_path: Path, wall) -> None:
    rec = read_recording(hover_recording(tmp_path / "rec", wall.truth_m, scans=3))
    mapped = scans_to_map(rec, MergeConfig())
    assert mapped.scans_used == 3
    np.testing.assert_allclose(mapped.points_map[:, 1], 2.0, atol=1e-5)
    assert in_hole(mapped.points_map).all()


def test_mount_offset_is_applied(tmp_path: Path) -> None:
    bag = write_recording(tmp_path / "rec", [(10**9, np.array([[1.0, 0.0, 0.0]]))], [(10**9, [5.0, 0.0, 0.0], [0, 0, 0, 1])])
    config = MergeConfig(mount_xyz_m=(0.0, 0.0, -0.1), mount_rpy_deg=(0.0, 0.0, 90.0), min_range_m=0.0)
    mapped = scans_to_map(read_recording(bag), config)
    np.testing.assert_allclose(mapped.points_map, [[5.0, 1.0, -0.1]], atol=1e-9)


def test_scans_without_pose_are_counted(tmp_path: Path) -> None:
    bag = write_recording(
        tmp_path / "rec",
        [(10**9, np.ones((4, 3))), (9 * 10**9, np.ones((4, 3)))],
        [(10**9, [0, 0, 0], [0, 0, 0, 1]), (10**9 + 10**7, [0, 0, 0], [0, 0, 0, 1])],
    )
    mapped = scans_to_map(read_recording(bag), MergeConfig())
    assert (mapped.scans_used, mapped.scans_without_pose) == (1, 1)
    assert "1 of 2 scans have no pose" in mapped.issues[0]


def test_voxel_thin_keeps_one_point_per_voxel() -> None:
    pts = np.array([[0.001, 0, 0], [0.002, 0, 0], [0.5, 0, 0]])
    assert voxel_thin(pts, 0.1).tolist() == [0, 2]


def test_merge_keeps_original_and_adds_only_empty_voxels(wall) -> None:
    added = np.concatenate([wall.truth_m, wall.cloud_m[:100]])
    merged = merge_with_cloud(wall.cloud_m, added, 0.02)
    assert len(merged.points_m) - merged.added_count == len(wall.cloud_m)
    assert 0 < merged.added_count <= len(wall.truth_m)
    assert in_hole(merged.points_m[merged.added_mask]).mean() > 0.95


def test_voxel_thin_keeps_the_first_point_of_every_voxel_as_a_sort_would() -> None:
    points = np.random.default_rng(3).uniform(0.0, 1.0, (300_000, 3))
    cells = np.floor((points - points.min(axis=0)) / 0.02).astype(np.int64)
    _, first = np.unique(cells, axis=0, return_index=True)
    assert voxel_thin(points, 0.02).tolist() == np.sort(first).tolist()
