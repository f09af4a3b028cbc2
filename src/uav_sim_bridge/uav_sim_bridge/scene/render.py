"""Picture of a scene: mesh, survey cloud and truth holes (matplotlib, offscreen)."""

from __future__ import annotations

from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from mpl_toolkits.mplot3d.art3d import Poly3DCollection

from uav_sim_bridge.scene.pipeline import Scene

__all__ = ["render_scene"]


def _stride(n: int, limit: int) -> slice:
    return slice(None, None, max(n // limit, 1))


def render_scene(scene: Scene, path: str | Path, *, max_points: int = 60000) -> Path:
    """Plan, long section and a 3D view: grey cloud, holes coloured (black = unreachable)."""
    cloud = scene.survey.points_m[_stride(len(scene.survey.points_m), max_points)]
    truth = scene.truth
    reach = {h.id: h.reachable for h in truth.holes}
    hole_pts = truth.samples_m
    reachable = np.array([reach[int(i)] for i in truth.sample_hole], dtype=bool) if len(hole_pts) else np.zeros(0, bool)
    colour = plt.get_cmap("tab20")(truth.sample_hole % 20) if len(hole_pts) else np.zeros((0, 4))
    colour[~reachable] = (0.0, 0.0, 0.0, 1.0)
    sub = _stride(len(hole_pts), max_points)
    fig = plt.figure(figsize=(16, 10), dpi=100)
    extent = np.ptp(scene.vertices_m, axis=0)
    long_axis = 0 if extent[0] >= extent[1] else 1
    views = ((0, 1, "plan (x, y)"), (long_axis, 2, f"long section ({'xy'[long_axis]}, z)"))
    for k, (a, b, title) in enumerate(views):
        ax = fig.add_subplot(2, 2, k + 1)
        ax.scatter(cloud[:, a], cloud[:, b], s=0.05, c="0.7", linewidths=0, rasterized=True)
        ax.scatter(hole_pts[sub, a], hole_pts[sub, b], s=0.4, c=colour[sub], linewidths=0, rasterized=True)
        ax.scatter(scene.stations_m[:, a], scene.stations_m[:, b], marker="^", c="red", s=30, label="TLS station")
        ax.scatter([scene.spawn_m[a]], [scene.spawn_m[b]], marker="*", c="green", s=80, label="spawn")
        ax.set_aspect("equal")
        ax.set_title(title)
        ax.set_xlabel("xyz"[a] + " [m]")
        ax.set_ylabel("xyz"[b] + " [m]")
        if k == 0:
            ax.legend(loc="upper right", fontsize=8)
    ax3 = fig.add_subplot(2, 2, (3, 4), projection="3d")
    tri = scene.vertices_m[scene.triangles]
    ax3.add_collection3d(Poly3DCollection(tri, facecolor=(0.6, 0.6, 0.8, 0.04), edgecolor=(0.3, 0.3, 0.5, 0.08), linewidths=0.2))
    ax3.scatter(cloud[::4, 0], cloud[::4, 1], cloud[::4, 2], s=0.05, c="0.6", linewidths=0, rasterized=True)
    ax3.scatter(hole_pts[sub, 0], hole_pts[sub, 1], hole_pts[sub, 2], s=0.5, c=colour[sub], linewidths=0, rasterized=True)
    lo, hi = scene.vertices_m.min(axis=0), scene.vertices_m.max(axis=0)
    ax3.set_xlim(lo[0], hi[0])
    ax3.set_ylim(lo[1], hi[1])
    ax3.set_zlim(lo[2], hi[2])
    ax3.set_box_aspect(tuple(np.maximum(hi - lo, 1e-3)))
    ax3.view_init(elev=28, azim=-60)
    ax3.set_title("mesh, survey cloud and truth holes")
    n_reach = sum(h.reachable for h in truth.holes)
    fig.suptitle(f"{scene.config.kind} seed {scene.config.seed}: {len(scene.survey.points_m):,} points, "
                 f"{len(truth.holes)} truth holes ({n_reach} reachable, black = unreachable), "
                 f"{truth.summary['unseen_area_m2']:.1f} m^2 unseen")
    fig.tight_layout()
    out = Path(path)
    fig.savefig(out, metadata={"Software": None})
    plt.close(fig)
    return out
