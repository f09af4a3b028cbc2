"""``holefill scene --seed S --out DIR [--kind church|hall|chapel | --mesh FILE] [--png]``."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import yaml
from holefill.errors import ConfigError
from holefill.params import flatten, load_config
from holefill.progress import Progress

from uav_sim_bridge.scene.building import KINDS
from uav_sim_bridge.scene.errors import SceneError
from uav_sim_bridge.scene.pipeline import SceneConfig, build_scene, kind_defaults, write_scene

__all__ = ["SceneCommand"]


def _read_yaml(path: Path) -> dict[str, object]:
    """The YAML settings file as a mapping (errors are reported by ``load_config``)."""
    try:
        document = yaml.safe_load(path.read_text(encoding="utf-8"))
    except (OSError, yaml.YAMLError):
        return {}
    return document if isinstance(document, dict) else {}


def _station(text: str) -> tuple[float, float, float]:
    try:
        x, y, z = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"station must be X,Y,Z in metres, got {text!r}") from None
    return x, y, z


class SceneCommand:
    """Build a scene folder: mesh, simulated TLS cloud, truth holes and scene.json."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Declare the options of ``holefill scene``."""
        parser.add_argument("--seed", type=int, default=0, help="seed of the building and the survey noise")
        parser.add_argument("--out", type=Path, required=True, help="output folder")
        parser.add_argument("--kind", choices=KINDS, default="church",
                            help="procedural interior (chapel = small, fast scene for tests)")
        parser.add_argument("--mesh", type=Path, help="survey this mesh (PLY/OBJ/STL/DAE) instead of a procedural one")
        parser.add_argument("--station", type=_station, action="append", metavar="X,Y,Z",
                            help="TLS station in metres (repeat); default: the building's own or automatic")
        parser.add_argument("--config", type=Path,
                            help="YAML with scanner.* / truth.* settings (beats the kind's defaults, --set beats both)")
        parser.add_argument("--set", dest="overrides", action="append", default=[], metavar="KEY=VALUE",
                            help="override a setting, e.g. scanner.angular_step_deg=0.3")
        parser.add_argument("--png", action="store_true", help="also write DIR/scene.png")
        parser.add_argument("--quiet", action="store_true", help="no stage timings on stderr")

    def run(self, args: argparse.Namespace) -> int:
        """Build and write the scene; prints a one-line summary."""
        kind = "mesh" if args.mesh is not None else args.kind
        in_yaml = set(flatten(_read_yaml(args.config))) if args.config is not None else set()
        defaults = [f"{k}={v}" for k, v in kind_defaults(kind).items() if k not in in_yaml]
        try:
            cfg = load_config(SceneConfig, yaml_path=args.config,
                              overrides=[f"kind={kind}", f"seed={args.seed}", *defaults, *args.overrides])
        except (ConfigError, ValueError) as exc:
            raise SceneError(f"bad scene configuration: {exc}") from None
        progress = Progress(enabled=not args.quiet)
        stations = np.array(args.station, dtype=np.float64) if args.station else None
        scene = build_scene(cfg, mesh_path=args.mesh, stations_m=stations, progress=progress)
        with progress.stage("write"):
            write_scene(scene, args.out)
        if args.png:
            from uav_sim_bridge.scene.render import render_scene

            with progress.stage("png"):
                render_scene(scene, args.out / "scene.png")
        meta = scene.metadata()
        print(f"{args.out}: {meta['cloud_points']} points from {len(scene.stations_m)} stations, "
              f"{meta['holes']} truth holes ({meta['reachable_holes']} reachable), spawn {meta['spawn']}",
              file=sys.stdout)
        return 0
