"""Flight test fixtures: a synthetic box room split by a wall with one door, its grid and planner."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import pytest

from uav_sim_bridge.flight.occupancy_grid import GridConfig, OccupancyGrid
from uav_sim_bridge.flight.path_planner import PathPlanner


#: The door in the wall at x = 5 m spans these y values (metres).
DOOR_Y_M = (3.6, 5.4)


def room_with_wall(step_m: float = 0.1) -> npt.NDArray[np.float64]:
    """Points of a 10 x 6 x 3 m room (floor, ceiling, walls) with an inner wall at x = 5 m and a door."""
    g = np.arange(0.0, 10.0 + 1e-9, step_m)
    h = np.arange(0.0, 6.0 + 1e-9, step_m)
    v = np.arange(0.0, 3.0 + 1e-9, step_m)
    pts = []
    gx, hy = np.meshgrid(g, h, indexing="ij")
    for z in (0.0, 3.0):
        pts.append(np.c_[gx.ravel(), hy.ravel(), np.full(gx.size, z)])
    hy2, vz = np.meshgrid(h, v, indexing="ij")
    for x in (0.0, 10.0):
        pts.append(np.c_[np.full(hy2.size, x), hy2.ravel(), vz.ravel()])
    gx2, vz2 = np.meshgrid(g, v, indexing="ij")
    for y in (0.0, 6.0):
        pts.append(np.c_[gx2.ravel(), np.full(gx2.size, y), vz2.ravel()])
    wall = np.c_[np.full(hy2.size, 5.0), hy2.ravel(), vz.ravel()]
    wall = wall[~((wall[:, 1] > DOOR_Y_M[0]) & (wall[:, 1] < DOOR_Y_M[1]))]
    pts.append(wall)
    return np.vstack(pts)


@pytest.fixture(scope="session")
def room_cloud() -> npt.NDArray[np.float64]:
    """The room's scan points."""
    return room_with_wall()


@pytest.fixture(scope="session")
def room_grid(room_cloud: npt.NDArray[np.float64]) -> OccupancyGrid:
    """The room at 0.2 m with 0.4 m clearance."""
    return OccupancyGrid.from_points(room_cloud, GridConfig(resolution_m=0.2, clearance_m=0.4))


@pytest.fixture(scope="session")
def room_planner(room_grid: OccupancyGrid) -> PathPlanner:
    """A roadmap over the room."""
    return PathPlanner(room_grid)
