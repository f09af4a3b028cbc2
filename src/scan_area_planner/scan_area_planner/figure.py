"""PNG of a plan: top (x-y) and side (x-z) views of the cloud, rectangles and viewpoints."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import numpy.typing as npt

from scan_area_planner.errors import PlannerError
from scan_area_planner.pipeline import ScanPlan

__all__ = ["render_plan_png"]

_MAX_CLOUD_POINTS = 40_000


def render_plan_png(path: str | Path, plan: ScanPlan, cloud_m: npt.NDArray[np.float64]) -> None:
    """Draw the plan over a subsample of the cloud and save it as a PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(0)
    cloud = cloud_m if len(cloud_m) <= _MAX_CLOUD_POINTS else cloud_m[rng.choice(len(cloud_m), _MAX_CLOUD_POINTS, replace=False)]
    fig, axes = plt.subplots(1, 2, figsize=(16, 7))
    colours = plt.get_cmap("tab20")
    for ax, (i, j), name in zip(axes, ((0, 1), (0, 2)), ("top view (x-y)", "side view (x-z)"), strict=True):
        ax.scatter(cloud[:, i], cloud[:, j], s=0.2, c="0.75", rasterized=True)
        for c in plan.clusters:
            colour = colours(c.cluster_id % 20)
            loop = np.vstack([c.rectangle.corners_m, c.rectangle.corners_m[:1]])
            ax.plot(loop[:, i], loop[:, j], color=colour, lw=1.5)
            ax.scatter(c.positions_m[:, i], c.positions_m[:, j], s=6, color=colour)
        for f in plan.infeasible:
            if f.rectangle is not None:
                loop = np.vstack([f.rectangle.corners_m, f.rectangle.corners_m[:1]])
                ax.plot(loop[:, i], loop[:, j], color="red", lw=2.0, ls="--")
        ax.set_aspect("equal")
        ax.set_title(name)
        ax.set_xlabel("xyz"[i] + " [m]")
        ax.set_ylabel("xyz"[j] + " [m]")
    fig.suptitle(
        f"{len(plan.clusters)} clusters, {plan.n_viewpoints} viewpoints, {len(plan.infeasible)} infeasible (red dashed)"
    )
    fig.tight_layout()
    try:
        fig.savefig(path, dpi=110)
    except OSError as exc:
        raise PlannerError(f"{path}: cannot write the figure: {exc.strerror or exc}") from exc
    finally:
        plt.close(fig)
