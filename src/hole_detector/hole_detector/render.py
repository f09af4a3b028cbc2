"""A picture of the detected loops over the cloud (top and side views), for ``holefill detect --png``."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from hole_detector.errors import DetectorError
from hole_detector.pipeline import Hole

__all__ = ["render_loops_png"]

#: Cloud points drawn at most (a uniform subsample beyond it keeps the picture quick to draw).
MAX_DRAWN_POINTS = 200_000


def render_loops_png(path: str | Path, points_m: np.ndarray, holes: tuple[Hole, ...], *, title: str = "") -> None:
    """Grey cloud, one coloured closed line per hole, top (x-y) and side (x-z) views, to a PNG file."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    pts = np.asarray(points_m, dtype=np.float64)
    if pts.shape[0] > MAX_DRAWN_POINTS:
        pick = np.random.default_rng(0).choice(pts.shape[0], MAX_DRAWN_POINTS, replace=False)
        pts = pts[pick]
    fig, axes = plt.subplots(1, 2, figsize=(14, 7), dpi=110)
    colours = plt.get_cmap("tab20")
    for ax, (a, b), label in zip(axes, ((0, 1), (0, 2)), ("top view (x, y)", "side view (x, z)"), strict=True):
        ax.scatter(pts[:, a], pts[:, b], s=0.2, c="0.75", linewidths=0, rasterized=True)
        for hole in holes:
            loop = np.vstack([hole.boundary_m, hole.boundary_m[:1]])
            ax.plot(loop[:, a], loop[:, b], "-", lw=1.2, color=colours(hole.id % 20))
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_title(label)
        ax.set_xlabel("x [m]")
        ax.set_ylabel("yz"[a + b - 1] + " [m]")
    fig.suptitle(title or f"{len(holes)} holes")
    fig.tight_layout()
    try:
        fig.savefig(path)
    except OSError as exc:
        raise DetectorError(f"{path}: cannot write picture: {exc.strerror or exc}") from exc
    finally:
        plt.close(fig)
