"""Ray casting against a triangle mesh, shared by the TLS survey and the onboard LiDAR."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import open3d as o3d

from uav_sim_bridge.errors import SimError

__all__ = ["MeshRaycaster", "RayHits"]


@dataclass(frozen=True)
class RayHits:
    """Per-ray results; a ray that hit nothing within range has ``distance_m = inf``."""

    distance_m: npt.NDArray[np.float64]
    normal: npt.NDArray[np.float64]
    triangle_id: npt.NDArray[np.int64]

    @property
    def hit(self) -> npt.NDArray[np.bool_]:
        """Which rays hit the mesh within range."""
        return np.isfinite(self.distance_m)


class MeshRaycaster:
    """Open3D ``RaycastingScene`` over one mesh (metres), built once and cast many times."""

    def __init__(self, vertices: npt.ArrayLike, triangles: npt.ArrayLike) -> None:
        vertices_m = np.ascontiguousarray(vertices, dtype=np.float32)
        faces = np.ascontiguousarray(triangles, dtype=np.uint32)
        if vertices_m.ndim != 2 or vertices_m.shape[1] != 3 or len(vertices_m) == 0:
            raise SimError(f"mesh needs N x 3 vertices, got shape {vertices_m.shape}")
        if faces.ndim != 2 or faces.shape[1] != 3 or len(faces) == 0:
            raise SimError(f"mesh needs M x 3 triangles, got shape {faces.shape}")
        if int(faces.max()) >= len(vertices_m):
            raise SimError("mesh triangles index vertices that do not exist")
        self._vertices_m, self._faces = vertices_m, faces  # keep the buffers the tensors view alive
        self._scene = o3d.t.geometry.RaycastingScene()
        self._scene.add_triangles(o3d.core.Tensor.from_numpy(vertices_m), o3d.core.Tensor.from_numpy(faces))
        self.triangle_count = len(faces)

    def cast(
        self,
        origins: npt.ArrayLike,
        directions: npt.ArrayLike,
        max_range_m: float = np.inf,
    ) -> RayHits:
        """Cast rays (origins and unit directions, N x 3) and return the first hits in range."""
        o = np.asarray(origins, dtype=np.float32).reshape(-1, 3)
        d = np.asarray(directions, dtype=np.float32).reshape(-1, 3)
        if len(o) == 1 and len(d) > 1:
            o = np.broadcast_to(o, d.shape)
        if o.shape != d.shape:
            raise SimError(f"{len(o)} ray origins for {len(d)} directions")
        rays = o3d.core.Tensor.from_numpy(np.ascontiguousarray(np.hstack([o, d])))
        answer = self._scene.cast_rays(rays)
        distance = answer["t_hit"].numpy().astype(np.float64)
        distance[distance > max_range_m] = np.inf
        normal = answer["primitive_normals"].numpy().astype(np.float64)
        triangle = answer["primitive_ids"].numpy().astype(np.int64)
        miss = ~np.isfinite(distance)
        triangle[miss] = -1
        normal[miss] = 0.0
        return RayHits(distance_m=distance, normal=normal, triangle_id=triangle)

    def distance(self, points: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Unsigned distance in metres from each point (N x 3) to the nearest triangle."""
        q = np.ascontiguousarray(np.asarray(points, dtype=np.float32).reshape(-1, 3))
        return self._scene.compute_distance(o3d.core.Tensor.from_numpy(q)).numpy().astype(np.float64)

    def visible(
        self,
        origins: npt.ArrayLike,
        targets: npt.ArrayLike,
        tolerance_m: float = 0.01,
    ) -> npt.NDArray[np.bool_]:
        """Whether each target (a point on the mesh) is the first surface seen from its origin."""
        o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        t = np.asarray(targets, dtype=np.float64).reshape(-1, 3)
        if len(o) == 1 and len(t) > 1:
            o = np.broadcast_to(o, t.shape)
        delta = t - o
        length = np.linalg.norm(delta, axis=1)
        hits = self.cast(o, delta / np.maximum(length, 1e-12)[:, None])
        return hits.distance_m >= length - tolerance_m

    def occluded(self, origins: npt.ArrayLike, targets: npt.ArrayLike, margin_m: float = 1e-3) -> npt.NDArray[np.bool_]:
        """Whether the mesh blocks the segment from each origin to its target (N x 3 each)."""
        o = np.asarray(origins, dtype=np.float64).reshape(-1, 3)
        t = np.asarray(targets, dtype=np.float64).reshape(-1, 3)
        delta = t - o
        length = np.linalg.norm(delta, axis=1)
        direction = delta / np.maximum(length, 1e-12)[:, None]
        hits = self.cast(o, direction)
        return hits.distance_m < length - margin_m
