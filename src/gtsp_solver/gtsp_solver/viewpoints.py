"""GTSP instances over drone viewpoints: one cluster per scan-area cluster, one node per
candidate viewpoint, 3D Euclidean flight costs (map ENU, metres) or a supplied matrix, and the
take-off point as a fixed start node in a cluster of its own."""

from __future__ import annotations

import json
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gtsp_solver.errors import GtspError
from gtsp_solver.instance import GtspInstance
from gtsp_solver.solver import SolverConfig, SolveResult, solve

__all__ = [
    "ViewpointSet",
    "ViewpointTour",
    "Waypoint",
    "load_areas",
    "plan_tour",
    "viewpoint_instance",
]


@dataclass(frozen=True, eq=False)
class ViewpointSet:
    """Candidate viewpoints in map ENU: positions (N, 3) m, yaw (N,) rad, targets (N, 3) m,
    the scan-area cluster id of each, and the ids of clusters that have no viewpoint."""

    positions_m: np.ndarray
    yaw_rad: np.ndarray
    targets_m: np.ndarray
    cluster_ids: np.ndarray
    empty_clusters: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        n = len(self.cluster_ids)
        for name, arr, shape in (("positions_m", self.positions_m, (n, 3)),
                                 ("yaw_rad", self.yaw_rad, (n,)),
                                 ("targets_m", self.targets_m, (n, 3))):
            if np.shape(arr) != shape:
                raise GtspError(f"{name} has shape {np.shape(arr)}, expected {shape}")
        if not np.isfinite(self.positions_m).all():
            raise GtspError("viewpoint positions contain NaN or inf")


@dataclass(frozen=True)
class Waypoint:
    """One chosen viewpoint: its cluster, position (m, map ENU), yaw (rad) and target (m)."""

    cluster_id: int
    position_m: tuple[float, float, float]
    yaw_rad: float
    target_m: tuple[float, float, float]


@dataclass(frozen=True)
class ViewpointTour:
    """Waypoints in flight order, the flight cost (m, or the supplied matrix's unit) and the
    take-off point; ``skipped_clusters`` had no viewpoint to visit."""

    waypoints: tuple[Waypoint, ...]
    cost: float
    start_m: tuple[float, float, float] | None
    closed: bool
    skipped_clusters: tuple[int, ...] = ()
    result: SolveResult | None = None


def _vec3(value: object, what: str) -> tuple[float, float, float]:
    try:
        x, y, z = (float(v) for v in value)  # type: ignore[attr-defined]
    except (TypeError, ValueError) as exc:
        raise GtspError(f"{what} must be three numbers, got {value!r}") from exc
    return (x, y, z)


def load_areas(path: str | os.PathLike[str]) -> ViewpointSet:
    """Read the viewpoints of every cluster from an ``areas.json`` file."""
    file = Path(path)
    try:
        doc = json.loads(file.read_text(encoding="utf-8"))
    except OSError as exc:
        raise GtspError(f"{file}: cannot read: {exc.strerror}") from exc
    except json.JSONDecodeError as exc:
        raise GtspError(f"{file}: not valid JSON: {exc}") from exc
    if not isinstance(doc, dict) or not isinstance(doc.get("clusters"), list):
        raise GtspError(f"{file}: expected an object with a 'clusters' list")
    pos, yaw, tgt, ids, empty = [], [], [], [], []
    for k, cluster in enumerate(doc["clusters"]):
        try:
            cid = int(cluster["id"])
            views = cluster["viewpoints"]
        except (KeyError, TypeError, ValueError) as exc:
            raise GtspError(f"{file}: cluster {k} lacks 'id' or 'viewpoints'") from exc
        if not views:
            empty.append(cid)
        for v in views:
            try:
                p = _vec3(v["position"], f"cluster {cid} viewpoint position")
                t = _vec3(v["target"], f"cluster {cid} viewpoint target")
                heading = float(v["yaw"]) if v.get("yaw") is not None else math.atan2(
                    t[1] - p[1], t[0] - p[0])
            except (KeyError, TypeError) as exc:
                raise GtspError(f"{file}: cluster {cid} has a viewpoint without position, "
                                "yaw or target") from exc
            pos.append(p)
            yaw.append(heading)
            tgt.append(t)
            ids.append(cid)
    return ViewpointSet(positions_m=np.array(pos, dtype=np.float64).reshape(-1, 3),
                        yaw_rad=np.array(yaw, dtype=np.float64),
                        targets_m=np.array(tgt, dtype=np.float64).reshape(-1, 3),
                        cluster_ids=np.array(ids, dtype=np.int64), empty_clusters=tuple(empty))


def viewpoint_instance(views: ViewpointSet, *, start_m: tuple[float, float, float] | None = None,
                       cost_matrix: np.ndarray | None = None,
                       closed: bool = True) -> tuple[GtspInstance, np.ndarray]:
    """The GTSP over ``views`` and the cluster id of each instance cluster.

    Node i is viewpoint i; with ``start_m`` node N is the take-off point (its own cluster, the
    fixed start). ``cost_matrix`` is N x N over the viewpoints (edges to and from the start are
    then Euclidean) or (N+1) x (N+1) with the start last.
    """
    n = len(views.cluster_ids)
    if n == 0:
        raise GtspError("no viewpoint to visit")
    cluster_ids, inverse = np.unique(views.cluster_ids, return_inverse=True)
    clusters = [np.flatnonzero(inverse == k) for k in range(cluster_ids.size)]
    coords = views.positions_m
    start = None
    if start_m is not None:
        coords = np.vstack([coords, np.asarray(start_m, dtype=np.float64)[None]])
        clusters.append(np.array([n]))
        start = n
    if cost_matrix is None:
        return GtspInstance(clusters=tuple(clusters), coords=coords, start=start,
                            closed=closed), cluster_ids
    matrix = np.asarray(cost_matrix, dtype=np.float64)
    size = coords.shape[0]
    if start is not None and matrix.shape == (n, n):
        # only the start's row and column are Euclidean: no n x n x 3 temporary
        full = np.empty((n + 1, n + 1))
        full[:n, :n] = matrix
        full[n, :] = full[:, n] = np.linalg.norm(coords - coords[n], axis=1)
        matrix = full
    if matrix.shape != (size, size):
        raise GtspError(f"cost matrix is {matrix.shape}, expected ({n}, {n})"
                        + (f" or ({size}, {size})" if start is not None else ""))
    return GtspInstance(clusters=tuple(clusters), cost_matrix=matrix, start=start,
                        closed=closed), cluster_ids


def plan_tour(views: ViewpointSet, config: SolverConfig, *,
              start_m: tuple[float, float, float] | None = None,
              cost_matrix: np.ndarray | None = None, closed: bool = True) -> ViewpointTour:
    """Choose one viewpoint per cluster and their order: the shortest flight from ``start_m``."""
    instance, _ = viewpoint_instance(views, start_m=start_m, cost_matrix=cost_matrix,
                                               closed=closed)
    result = solve(instance, config)
    n = len(views.cluster_ids)
    waypoints = tuple(
        Waypoint(cluster_id=int(views.cluster_ids[v]),
                 position_m=tuple(float(c) for c in views.positions_m[v]),  # type: ignore[arg-type]
                 yaw_rad=float(views.yaw_rad[v]),
                 target_m=tuple(float(c) for c in views.targets_m[v]))  # type: ignore[arg-type]
        for v in result.tour.nodes if v < n)
    return ViewpointTour(waypoints=waypoints, cost=result.cost, start_m=start_m, closed=closed,
                         skipped_clusters=views.empty_clusters, result=result)
