"""Hand-made scenes whose truth is known exactly: a box room, a pillar, a low slab."""

from __future__ import annotations

import numpy as np
import pytest
from uav_sim_bridge.scene.geometry import Material, MeshBuilder

#: The box room [0, 10] x [0, 10] x [0, 3] m and its square pillar [4.7, 5.3]^2, floor to ceiling.
ROOM_M = 10.0
HEIGHT_M = 3.0
PILLAR = (4.7, 5.3)
STATION = np.array([3.0, 4.0, 1.5])


def room(builder: MeshBuilder) -> None:
    """The six inward faces of the box room."""
    s, h = ROOM_M, HEIGHT_M
    builder.rect((0, 0, 0), (s, 0, 0), (0, s, 0), (0, 0, 1), Material.FLOOR)
    builder.rect((0, 0, h), (s, 0, 0), (0, s, 0), (0, 0, -1), Material.PLASTER)
    builder.rect((0, 0, 0), (0, s, 0), (0, 0, h), (1, 0, 0), Material.PLASTER)
    builder.rect((s, 0, 0), (0, s, 0), (0, 0, h), (-1, 0, 0), Material.PLASTER)
    builder.rect((0, 0, 0), (s, 0, 0), (0, 0, h), (0, 1, 0), Material.PLASTER)
    builder.rect((0, s, 0), (s, 0, 0), (0, 0, h), (0, -1, 0), Material.PLASTER)


@pytest.fixture
def pillar_room() -> tuple[np.ndarray, np.ndarray]:
    """Box room with one floor-to-ceiling square pillar (open ends, closed by floor and ceiling)."""
    return pillar_room_mesh()


def pillar_room_mesh() -> tuple[np.ndarray, np.ndarray]:
    """The pillar room's vertices and triangles."""
    mb = MeshBuilder()
    room(mb)
    lo, hi = PILLAR
    mb.box((lo, lo, 0.0), (hi, hi, HEIGHT_M), Material.STONE, skip=("-z", "+z"))
    v, f, _ = mb.build()
    return v, f


@pytest.fixture
def slab_room() -> tuple[np.ndarray, np.ndarray]:
    """Box room with a 2.4 m square slab 6 cm above the floor: no drone sees under it."""
    mb = MeshBuilder()
    room(mb)
    mb.box((1.3, 6.3, 0.06), (3.7, 8.7, 0.14), Material.WOOD)
    v, f, _ = mb.build()
    return v, f


def empty_room() -> tuple[np.ndarray, np.ndarray]:
    """The bare box room."""
    mb = MeshBuilder()
    room(mb)
    v, f, _ = mb.build()
    return v, f
