"""Shared fixtures: isolated ROS domains, an in-test probe node, and the shared data folder."""

from __future__ import annotations

import os
import sys
from collections.abc import Iterator
from pathlib import Path

import pytest

os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)
os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

from holefill.ros_domain import claim_free_domain
from holefill.testing import RosProbe

#: ``../shared`` beside the project root: real scans, meshes and GTSP-LIB (absent on a user's clone).
SHARED_DIR = Path(__file__).resolve().parents[1].parent / "shared"


@pytest.fixture
def ros_domain() -> Iterator[int]:
    """A ROS domain id no other holefill process on this host uses, held for the whole test."""
    with claim_free_domain() as claim:
        yield claim.domain_id


@pytest.fixture
def ros_probe(ros_domain: int) -> Iterator[RosProbe]:
    """An rclpy node inside the test, in the test's domain."""
    with RosProbe(ros_domain) as probe:
        yield probe


@pytest.fixture
def shared_data() -> Path:
    """``../shared/data``; the test is skipped when the shared folder is absent."""
    folder = SHARED_DIR / "data"
    if not folder.is_dir():
        pytest.skip(f"shared data folder {folder} is absent")
    return folder


@pytest.fixture
def gtsplib_dir() -> Path:
    """``../shared/gtsplib``; the test is skipped when it is absent."""
    folder = SHARED_DIR / "gtsplib"
    if not folder.is_dir():
        pytest.skip(f"GTSP-LIB folder {folder} is absent")
    return folder
