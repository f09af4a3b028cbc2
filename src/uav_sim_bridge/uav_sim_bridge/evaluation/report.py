"""Report outputs: ``report.json``, a PNG overview and a self-contained, offline HTML 3D view."""

from __future__ import annotations

import json
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt
from holefill.jsonable import to_jsonable

__all__ = ["SceneLayers", "write_html", "write_json", "write_png"]


@dataclass(frozen=True)
class SceneLayers:
    """What a picture shows, all in map ENU metres.

    ``hole_points_m``/``hole_fill`` are per-sample positions and fill values in [0, 1] (a
    sample's hole fraction, or 0/1 for a truth sample); ``rounds`` separates the flights.
    """

    cloud_m: npt.NDArray[np.float64]
    added_m: npt.NDArray[np.float64]
    hole_points_m: npt.NDArray[np.float64]
    hole_fill: npt.NDArray[np.float64]
    viewpoints_m: npt.NDArray[np.float64]
    flown_paths_m: tuple[npt.NDArray[np.float64], ...] = field(default=())
    title: str = "holefill"


def write_json(path: str | Path, report: Mapping[str, Any]) -> Path:
    """Write the report as indented JSON (numpy values converted, NaN/inf as null)."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps(to_jsonable(report), indent=2, allow_nan=False) + "\n")
    return out


def _subsample(points: npt.NDArray[np.float64], limit: int, seed: int = 0) -> npt.NDArray[np.float64]:
    if len(points) <= limit:
        return points
    return points[np.random.default_rng(seed).choice(len(points), limit, replace=False)]


def write_png(path: str | Path, layers: SceneLayers, *, cloud_limit: int = 120_000) -> Path:
    """Top and side views: cloud grey, new scans blue, holes red-to-green by fill, viewpoints, path.

    The views are stacked on one x axis at true scale, each as tall as the scene is deep or high.
    """
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cloud = _subsample(layers.cloud_m, cloud_limit)
    added = _subsample(layers.added_m, cloud_limit // 2, seed=1)
    extent = [p for p in (cloud, added, layers.hole_points_m) if len(p)]
    both = np.vstack(extent) if extent else np.zeros((1, 3))
    span = np.maximum(both.max(axis=0) - both.min(axis=0), 1.0)
    height_in = float(np.clip(10.0 * (span[1] + span[2]) / span[0] + 1.5, 5.0, 16.0))
    fig, axes = plt.subplots(2, 1, figsize=(12, height_in), sharex=True,
                             gridspec_kw={"height_ratios": [span[1], span[2]]}, layout="constrained")
    for ax, (a, b, names) in zip(axes, ((0, 1, ("x [m]", "y [m]")), (0, 2, ("x [m]", "z [m]"))), strict=True):
        if len(cloud):
            ax.scatter(cloud[:, a], cloud[:, b], s=0.05, c="0.65", linewidths=0, rasterized=True)
        if len(added):
            ax.scatter(added[:, a], added[:, b], s=0.08, c="tab:blue", alpha=0.4, linewidths=0, rasterized=True)
        if len(layers.hole_points_m):
            sc = ax.scatter(
                layers.hole_points_m[:, a], layers.hole_points_m[:, b], s=2.0, c=layers.hole_fill,
                cmap="RdYlGn", vmin=0.0, vmax=1.0, linewidths=0, rasterized=True,
            )
        for k, path_m in enumerate(layers.flown_paths_m):
            if len(path_m):
                ax.plot(path_m[:, a], path_m[:, b], lw=0.9, color=f"C{(k + 3) % 10}", label=f"flight {k + 1}")
        if len(layers.viewpoints_m):
            ax.scatter(layers.viewpoints_m[:, a], layers.viewpoints_m[:, b], marker="^", s=18, c="k", label="viewpoints")
        ax.set_xlabel(names[0])
        ax.set_ylabel(names[1])
        ax.set_aspect("equal", adjustable="box")
    if len(layers.hole_points_m):
        fig.colorbar(sc, ax=axes, shrink=0.8, label="hole fill (0 = open, 1 = filled)")
    handles, labels = axes[0].get_legend_handles_labels()
    if handles:
        axes[0].legend(handles, labels, loc="upper right", fontsize=8, markerscale=1.5)
    axes[0].set_title("top view")
    axes[1].set_title("side view")
    fig.suptitle(layers.title)
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def write_html(
    path: str | Path, layers: SceneLayers, *, summary: Sequence[str] = (), cloud_limit: int = 60_000
) -> Path:
    """A rotatable 3D view as one HTML file with plotly.js inlined (works offline)."""
    import plotly.graph_objects as go

    cloud = _subsample(layers.cloud_m, cloud_limit)
    added = _subsample(layers.added_m, cloud_limit // 2, seed=1)
    traces: list[Any] = []

    def points(p: npt.NDArray[np.float64], name: str, **marker: Any) -> None:
        if len(p):
            traces.append(
                go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="markers", name=name, marker=marker, hoverinfo="skip")
            )

    points(cloud, "survey cloud", size=1.2, color="rgb(160,160,160)", opacity=0.5)
    points(added, "drone scans", size=1.2, color="rgb(31,119,180)", opacity=0.5)
    if len(layers.hole_points_m):
        h = _subsample(layers.hole_points_m, cloud_limit, seed=2)
        fill = layers.hole_fill if len(h) == len(layers.hole_points_m) else layers.hole_fill[
            np.random.default_rng(2).choice(len(layers.hole_points_m), len(h), replace=False)
        ]
        traces.append(
            go.Scatter3d(
                x=h[:, 0], y=h[:, 1], z=h[:, 2], mode="markers", name="holes (by fill)",
                marker={"size": 2.0, "color": fill, "colorscale": "RdYlGn", "cmin": 0, "cmax": 1,
                        "colorbar": {"title": "fill"}},
            )
        )
    for k, path_m in enumerate(layers.flown_paths_m):
        if len(path_m):
            p = path_m[:: max(1, len(path_m) // 5000)]
            traces.append(go.Scatter3d(x=p[:, 0], y=p[:, 1], z=p[:, 2], mode="lines", name=f"flight {k + 1}", line={"width": 4}))
    points(layers.viewpoints_m, "viewpoints", size=4, color="black", symbol="diamond")
    fig = go.Figure(traces)
    title = layers.title + ("<br><sub>" + " · ".join(summary) + "</sub>" if summary else "")
    fig.update_layout(title=title, scene={"aspectmode": "data"}, margin={"l": 0, "r": 0, "b": 0, "t": 60})
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.write_html(out, include_plotlyjs=True, full_html=True)
    return out
