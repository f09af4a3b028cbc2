"""Reading recordings: round trip, pose interpolation, and clear reports of what is missing."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from uav_sim_bridge.evaluation.errors import RecordingError
from uav_sim_bridge.evaluation.recording import PoseTrack, read_recording

from .conftest import hover_recording, quat_yaw, write_recording


def test_round_trip_scans_and_poses(tmp_path: Path, wall) -> None:
    bag = hover_recording(tmp_path / "rec", wall.truth_m, scans=4)
    rec = read_recording(bag)
    assert len(rec.scans) == 4
    assert rec.poses is not None and rec.poses.topic == "uav/ground_truth/odometry"
    assert rec.scans[0].points_sensor.shape == (2000, 3)
    assert rec.scans[0].stamp_ns == 10**9
    assert rec.issues == ()


def test_interpolation_is_linear_and_slerped() -> None:
    track = PoseTrack(
        "t", np.array([0, 10**9], np.int64), np.array([[0.0, 0, 0], [2.0, 0, 0]]),
        np.array([quat_yaw(0.0), quat_yaw(np.pi / 2)]),
    )
    pos, quat, valid = track.interpolate([5 * 10**8, 3 * 10**9], max_gap_s=2.0, tolerance_s=0.1)
    assert valid.tolist() == [True, False]
    np.testing.assert_allclose(pos[0], [1.0, 0.0, 0.0])
    np.testing.assert_allclose(quat[0], quat_yaw(np.pi / 4), atol=1e-9)


def test_large_pose_gap_is_not_interpolated() -> None:
    track = PoseTrack("t", np.array([0, 5 * 10**9], np.int64), np.zeros((2, 3)), np.tile([0.0, 0, 0, 1], (2, 1)))
    _, _, valid = track.interpolate([2 * 10**9], max_gap_s=0.5, tolerance_s=0.05)
    assert not valid[0]


def test_no_scans_is_reported(tmp_path: Path) -> None:
    bag = write_recording(tmp_path / "rec", [], [(10**9, [0, 0, 1], [0, 0, 0, 1])])
    rec = read_recording(bag)
    assert rec.scans == ()
    assert any("no LiDAR scans" in i for i in rec.issues)


def test_no_poses_is_reported(tmp_path: Path) -> None:
    bag = write_recording(tmp_path / "rec", [(10**9, np.ones((5, 3)))], [], pose_topic="/other")
    rec = read_recording(bag)
    assert rec.poses is None
    assert any("no poses" in i for i in rec.issues)


def test_falls_back_to_bridge_odometry(tmp_path: Path) -> None:
    bag = write_recording(tmp_path / "rec", [(10**9, np.ones((5, 3)))], [(10**9, [0, 0, 1], [0, 0, 0, 1])], pose_topic="/uav/odometry")
    assert read_recording(bag).poses.topic == "uav/odometry"


def test_truncated_file_reads_what_is_there(tmp_path: Path, wall) -> None:
    bag = hover_recording(tmp_path / "rec", wall.truth_m, scans=120)
    mcap = next(bag.glob("*.mcap"))
    data = mcap.read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    rec = read_recording(cut)
    assert rec.truncated
    assert 0 < len(rec.scans) < 120
    assert any("truncated" in i for i in rec.issues)


def test_directory_without_metadata_is_read(tmp_path: Path, wall) -> None:
    bag = hover_recording(tmp_path / "rec", wall.truth_m, scans=3)
    (bag / "metadata.yaml").unlink()
    rec = read_recording(bag)
    assert len(rec.scans) == 3
    assert any("metadata.yaml" in i for i in rec.issues)


def test_missing_and_empty_files_raise(tmp_path: Path) -> None:
    with pytest.raises(RecordingError, match="does not exist"):
        read_recording(tmp_path / "nothing.mcap")
    (tmp_path / "empty.mcap").write_bytes(b"")
    with pytest.raises(RecordingError, match="empty"):
        read_recording(tmp_path / "empty.mcap")


def test_garbage_file_is_reported_not_raised_as_traceback(tmp_path: Path) -> None:
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"this is not an mcap file at all" * 10)
    rec = read_recording(junk)
    assert rec.scans == ()
    assert any("damaged" in i for i in rec.issues)
