"""ROS message conversions of the planner: hole boundaries in, viewpoint clusters and markers out.

``holes/boundaries``: PointCloud2 with x, y, z, hole_id, order (loop order per hole).
``scan_areas/clusters``: PointCloud2 with x, y, z, cluster_id, hole_id, yaw, target_x/y/z and
pitch, one row per viewpoint; the row order is the viewpoint index downstream stages use.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from geometry_msgs.msg import Point
from holefill.errors import MessageError
from holefill.pointcloud2 import pointcloud2_to_arrays, to_pointcloud2
from holefill.stamps import to_time_msg
from sensor_msgs.msg import PointCloud2
from std_msgs.msg import ColorRGBA, Header
from visualization_msgs.msg import Marker, MarkerArray

from scan_area_planner.pipeline import HoleInput, ScanPlan
from scan_area_planner.scan_region import RegionLimits, region_outline

__all__ = [
    "CLUSTER_FIELDS",
    "boundaries_from_pointcloud2",
    "boundaries_to_pointcloud2",
    "clusters_from_pointcloud2",
    "clusters_to_pointcloud2",
    "plan_markers",
]

CLUSTER_FIELDS = ("cluster_id", "hole_id", "yaw", "target_x", "target_y", "target_z", "pitch")


def boundaries_to_pointcloud2(holes: list[HoleInput], *, frame_id: str = "map", stamp_ns: int = 0) -> PointCloud2:
    """Hole boundary loops as one PointCloud2 (x, y, z, hole_id, order)."""
    pts = [h.boundary_m for h in holes]
    points = np.vstack(pts) if pts else np.empty((0, 3))
    hole_id = np.concatenate([np.full(len(h.boundary_m), h.hole_id, dtype=np.int32) for h in holes]) if holes else np.empty(0, np.int32)
    order = np.concatenate([np.arange(len(h.boundary_m), dtype=np.int32) for h in holes]) if holes else np.empty(0, np.int32)
    return to_pointcloud2(points, frame_id=frame_id, stamp_ns=stamp_ns, fields={"hole_id": hole_id, "order": order})


def boundaries_from_pointcloud2(msg: PointCloud2) -> list[HoleInput]:
    """Hole loops from a ``holes/boundaries`` cloud, each sorted by its ``order`` field."""
    points, fields = pointcloud2_to_arrays(msg)
    if "hole_id" not in fields:
        raise MessageError(f"holes/boundaries needs a hole_id field (fields: {sorted(fields)})")
    hole_id = fields["hole_id"].astype(np.int64)
    order = fields["order"].astype(np.int64) if "order" in fields else np.arange(len(points))
    holes = []
    for hid in np.unique(hole_id):
        sel = np.flatnonzero(hole_id == hid)
        sel = sel[np.argsort(order[sel], kind="stable")]
        holes.append(HoleInput(hole_id=int(hid), boundary_m=points[sel]))
    return holes


def clusters_to_pointcloud2(plan: ScanPlan, *, frame_id: str = "map", stamp_ns: int = 0) -> PointCloud2:
    """All viewpoints of the plan, cluster by cluster, as ``scan_areas/clusters``."""
    rows = [len(c.positions_m) for c in plan.clusters]
    positions = np.vstack([c.positions_m for c in plan.clusters]) if plan.clusters else np.empty((0, 3))
    targets = np.repeat(np.array([c.target_m for c in plan.clusters]).reshape(-1, 3), rows, axis=0)
    fields: dict[str, npt.NDArray[np.generic]] = {
        "cluster_id": np.repeat(np.array([c.cluster_id for c in plan.clusters], dtype=np.int32), rows),
        "hole_id": np.repeat(np.array([c.hole_id for c in plan.clusters], dtype=np.int32), rows),
        "yaw": np.concatenate([c.yaw_rad for c in plan.clusters]).astype(np.float32) if plan.clusters else np.empty(0, np.float32),
        "target_x": targets[:, 0].astype(np.float32),
        "target_y": targets[:, 1].astype(np.float32),
        "target_z": targets[:, 2].astype(np.float32),
        "pitch": np.concatenate([c.pitch_rad for c in plan.clusters]).astype(np.float32) if plan.clusters else np.empty(0, np.float32),
    }
    return to_pointcloud2(positions, frame_id=frame_id, stamp_ns=stamp_ns, fields=fields)


def clusters_from_pointcloud2(msg: PointCloud2) -> tuple[npt.NDArray[np.float64], dict[str, npt.NDArray[np.generic]]]:
    """Positions and the per-viewpoint fields of a ``scan_areas/clusters`` cloud."""
    points, fields = pointcloud2_to_arrays(msg, skip_invalid=False)
    missing = [f for f in CLUSTER_FIELDS[:6] if f not in fields]
    if missing:
        raise MessageError(f"scan_areas/clusters lacks field(s) {missing}")
    return points, fields


def _colour(index: int, alpha: float = 1.0) -> ColorRGBA:
    hue = (index * 0.618033988749895) % 1.0
    r, g, b = (float(0.5 + 0.5 * np.cos(2 * np.pi * (hue + k / 3.0))) for k in range(3))
    return ColorRGBA(r=r, g=g, b=b, a=alpha)


def _points(arr: npt.NDArray[np.float64]) -> list[Point]:
    return [Point(x=float(p[0]), y=float(p[1]), z=float(p[2])) for p in arr]


def _marker(ns: str, marker_id: int, kind: int, header: Header, scale: float, colour: ColorRGBA) -> Marker:
    m = Marker(header=header, ns=ns, id=marker_id, type=kind, action=Marker.ADD)
    m.pose.orientation.w = 1.0
    m.scale.x = m.scale.y = m.scale.z = scale
    m.color = colour
    return m


def plan_markers(plan: ScanPlan, limits: RegionLimits, *, frame_id: str = "map", stamp_ns: int = 0) -> MarkerArray:
    """RViz markers: plane normals, rectangles, region cross-sections and viewpoint samples."""
    header = Header(frame_id=frame_id, stamp=to_time_msg(stamp_ns))
    out = MarkerArray()
    clear = Marker(header=header, action=Marker.DELETEALL)
    out.markers.append(clear)
    normals = _marker("planes", 0, Marker.LINE_LIST, header, 0.03, ColorRGBA(r=1.0, g=1.0, b=0.0, a=1.0))
    for report in plan.planes:
        for p in report.planes:
            normals.points.extend(_points(np.array([p.point_m, p.point_m + 0.5 * p.normal])))
    out.markers.append(normals)
    for k, r in enumerate(plan.rectangles):
        colour = _colour(r.cluster_id) if r.cluster_id is not None else ColorRGBA(r=1.0, g=0.0, b=0.0, a=1.0)
        rect = _marker("rectangles", k, Marker.LINE_STRIP, header, 0.02, colour)
        rect.points = _points(np.vstack([r.rectangle.corners_m, r.rectangle.corners_m[:1]]))
        out.markers.append(rect)
        for j, outline in enumerate(region_outline(r.rectangle, limits)):
            region = _marker("regions", 2 * k + j, Marker.LINE_STRIP, header, 0.01, _colour(k, 0.5))
            region.points = _points(outline)
            out.markers.append(region)
    for c in plan.clusters:
        samples = _marker("samples", c.cluster_id, Marker.SPHERE_LIST, header, 0.08, _colour(c.cluster_id))
        samples.points = _points(c.positions_m)
        out.markers.append(samples)
    return out
