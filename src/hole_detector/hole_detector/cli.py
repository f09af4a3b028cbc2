"""``holefill detect CLOUD -o holes.json [--params P.yaml] [--set key=value ...] [--png [PNG]]``."""

from __future__ import annotations

import argparse
import sys
import warnings
from pathlib import Path

import yaml
from holefill.cloud_io import read_cloud
from holefill.params import load_config
from holefill.progress import Progress

from hole_detector.config import DetectorConfig
from hole_detector.errors import DetectorError
from hole_detector.holes_json import write_holes_json

__all__ = ["PROGRESS_MIN_POINTS", "DetectCommand", "load_detector_config"]

#: Clouds above this many points show the stage-by-stage progress display.
PROGRESS_MIN_POINTS = 200_000
#: Section of a ROS parameter file (``hole_detector_node: ros__parameters:``) the CLI accepts too.
NODE_SECTION = "hole_detector_node"


def load_detector_config(params_path: str | None, overrides: list[str]) -> DetectorConfig:
    """DetectorConfig from defaults, a plain or ROS-style YAML file, then ``--set`` overrides."""
    section = None
    if params_path is not None:
        try:
            document = yaml.safe_load(Path(params_path).read_text(encoding="utf-8"))
        except (OSError, yaml.YAMLError):
            document = None  # load_config reports the problem with the file name
        if isinstance(document, dict) and NODE_SECTION in document:
            section = NODE_SECTION
    return load_config(DetectorConfig, yaml_path=params_path, overrides=overrides, section=section)


class DetectCommand:
    """Find the boundary loops of holes in a point cloud and write holes.json."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Declare the cloud, output, parameter and picture options."""
        parser.add_argument("cloud", help="point cloud file (PLY, PCD, XYZ/TXT, E57, LAS/LAZ, NPY)")
        parser.add_argument("-o", "--output", required=True, help="holes.json to write")
        parser.add_argument("--params", metavar="P.yaml", help="detector parameters (YAML)")
        parser.add_argument(
            "--set", action="append", default=[], metavar="KEY=VALUE", help="override one parameter (repeatable)"
        )
        parser.add_argument(
            "--png", nargs="?", const="", default=None, metavar="PNG",
            help="also draw the loops over the cloud (default path: the output with .png)",
        )
        parser.add_argument("--quiet", action="store_true", help="no progress display or summary")

    def run(self, args: argparse.Namespace) -> int:
        """Read, detect, write; the summary goes to stdout, warnings and progress to stderr."""
        from hole_detector.pipeline import detect_holes

        warnings.filterwarnings("ignore", message="The TBB threading layer")
        cfg = load_detector_config(args.params, list(args.set))
        progress = Progress(enabled=False)
        with progress.stage("read"):
            cloud = read_cloud(args.cloud)
        progress.enabled = not args.quiet and len(cloud) > PROGRESS_MIN_POINTS
        progress.note(f"read {len(cloud)} points from {args.cloud} in {progress.timings_s['read']:.2f} s")
        result = detect_holes(cloud.points_m, cfg, progress=progress)
        output = Path(args.output)
        if output.parent and not output.parent.exists():
            raise DetectorError(f"{output}: the output folder does not exist")
        write_holes_json(output, result)
        if args.png is not None:
            from hole_detector.render import render_loops_png

            png = Path(args.png) if args.png else output.with_suffix(".png")
            render_loops_png(png, cloud.points_m, result.holes, title=f"{Path(args.cloud).name}: {len(result.holes)} holes")
        if not args.quiet:
            for text in result.warnings:
                print(f"holefill detect: warning: {text}", file=sys.stderr)
            total = sum(result.timings_s.values())
            print(
                f"{len(result.holes)} holes in {len(cloud)} points ({total:.2f} s; spacing "
                f"{result.params['spacing_m']:.4g} m, epsilon {result.params['epsilon_m']:.4g} m, "
                f"min hole radius {result.params['min_hole_radius_m']:.4g} m) -> {output}"
            )
        return 0
