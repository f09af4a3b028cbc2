"""``holefill plan holes.json --cloud CLOUD -o areas.json [--png] [--params P.yaml] [--set k=v]``."""

from __future__ import annotations

import argparse
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import yaml
from holefill.cloud_io import read_points
from holefill.errors import ConfigError
from holefill.params import config_from_mapping, config_to_dict, flatten, parse_overrides
from holefill.progress import Progress

from scan_area_planner.areas_json import read_holes, write_areas
from scan_area_planner.config import PlannerConfig, SensorModel
from scan_area_planner.pipeline import Infeasible, ScanPlan, plan_scan_areas

__all__ = ["PlanCommand", "infeasible_summary", "load_settings"]

SENSOR_PRESETS = {"ouster_os0_64": SensorModel.ouster_os0_64, "camera": SensorModel.camera}


def load_settings(
    yaml_path: str | Path | None, overrides: Sequence[str], preset: str = "ouster_os0_64"
) -> tuple[SensorModel, PlannerConfig]:
    """Sensor and planner settings: preset/defaults, then YAML, then ``--set`` overrides.

    In YAML the sensor lives under ``sensor:`` and the planner keys at the top level (or under
    ``planner:``); ``--set sensor.KEY=V`` reaches the sensor, any other key the planner.
    """
    document: dict[str, Any] = {}
    if yaml_path is not None:
        try:
            loaded = yaml.safe_load(Path(yaml_path).read_text(encoding="utf-8")) or {}
        except OSError as exc:
            raise ConfigError(f"{yaml_path}: cannot read parameters: {exc.strerror or exc}") from exc
        except yaml.YAMLError as exc:
            raise ConfigError(f"{yaml_path}: not valid YAML: {exc}") from exc
        if not isinstance(loaded, dict):
            raise ConfigError(f"{yaml_path}: expected a mapping of parameters")
        document = dict(loaded)
    sensor_values: dict[str, Any] = config_to_dict(SENSOR_PRESETS[preset]())
    sensor_values.update(flatten(document.pop("sensor", None) or {}))
    planner_values: dict[str, Any] = flatten(document.pop("planner", None) or {})
    planner_values.update(flatten(document))
    for key, value in parse_overrides(overrides).items():
        if key.startswith("sensor."):
            sensor_values[key.removeprefix("sensor.")] = value
        else:
            planner_values[key] = value
    sensor = config_from_mapping(SensorModel, sensor_values, prefix="sensor.")
    planner = config_from_mapping(PlannerConfig, planner_values)
    return sensor, planner


class PlanCommand:
    """Plan viewpoint clusters that scan each hole and write areas.json."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Declare the ``plan`` arguments."""
        parser.add_argument("holes", help="holes.json written by `holefill detect`")
        parser.add_argument("--cloud", required=True, help="the scanned point cloud (PLY, PCD, E57, LAS, XYZ, NPY)")
        parser.add_argument("-o", "--output", required=True, help="areas.json to write")
        parser.add_argument("--png", action="store_true", help="also draw the plan next to the output (.png)")
        parser.add_argument("--params", help="YAML parameters (planner keys; sensor under 'sensor:')")
        parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                            help="override a parameter, e.g. d_min_m=1.5 or sensor.vertical_fov_deg=50")
        parser.add_argument("--sensor", choices=sorted(SENSOR_PRESETS), default="ouster_os0_64",
                            help="sensor preset the parameters start from")
        parser.add_argument("--quiet", action="store_true", help="no progress lines on stderr")

    def run(self, args: argparse.Namespace) -> int:
        """Read holes and cloud, plan, write areas.json (and the PNG); print a summary."""
        progress = Progress(enabled=not args.quiet)
        sensor, params = load_settings(args.params, args.overrides, args.sensor)
        with progress.stage("read"):
            holes = read_holes(args.holes)
            cloud = read_points(args.cloud)
        if not holes:
            print(f"holefill plan: {args.holes} lists no holes: nothing to plan", file=sys.stderr)
        with progress.stage("plan"):
            plan = plan_scan_areas(holes, cloud, sensor, params)
        write_areas(args.output, plan, sensor, params)
        if args.png:
            from scan_area_planner.figure import render_plan_png

            with progress.stage("png"):
                render_plan_png(Path(args.output).with_suffix(".png"), plan, cloud)
        non_planar = [r.hole_id for r in plan.planes if not r.planar]
        print(
            f"{len(holes)} holes -> {len(plan.clusters)} clusters, {plan.n_viewpoints} viewpoints "
            f"({plan.n_sampled} sampled; rejected: "
            + ", ".join(f"{k} {v}" for k, v in plan.rejected.items())
            + f"); written to {args.output}"
        )
        if non_planar:
            print(f"non-planar holes split into several planes: {non_planar}")
        for line in infeasible_summary(plan):
            print(line)
        return 0


def infeasible_summary(plan: ScanPlan) -> list[str]:
    """One line per hole with unscannable parts: whole hole or how many of its rectangles."""
    lines = []
    covered = {c.hole_id for c in plan.clusters}
    by_hole: dict[int, list[Infeasible]] = {}
    for f in plan.infeasible:
        by_hole.setdefault(f.hole_id, []).append(f)
    for hole_id, items in by_hole.items():
        parts = [f for f in items if f.rectangle is not None]
        whole = [f for f in items if f.rectangle is None]
        first = (parts or whole)[0].reason
        total = sum(1 for r in plan.rectangles if r.hole_id == hole_id)
        if hole_id in covered:
            lines.append(f"hole {hole_id}: {len(parts)} of {total} rectangles unscannable (first: {first})")
        else:
            noun = "rectangle" if len(parts) == 1 else "rectangles"
            detail = f" ({len(parts)} {noun}; first: {first})" if parts else f": {first}"
            lines.append(f"infeasible hole {hole_id}: no viewpoint can scan it{detail}")
    return lines
