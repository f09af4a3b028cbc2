"""``holefill solve`` (areas.json -> tour.json) and ``holefill gtsp`` (solve a GTSP-LIB file)."""

from __future__ import annotations

import argparse
import json
import sys

import numpy as np

from gtsp_solver.errors import GtspError
from gtsp_solver.solver import SEARCHES, SolverConfig, solve, warm_up
from gtsp_solver.tour_json import write_tour_json
from gtsp_solver.tsplib import read_gtsp
from gtsp_solver.viewpoints import load_areas, plan_tour

__all__ = ["GtspCommand", "SolveCommand", "parse_point"]


def parse_point(text: str) -> tuple[float, float, float]:
    """``"X,Y,Z"`` -> (x, y, z) in metres."""
    parts = text.split(",")
    try:
        values = tuple(float(p) for p in parts)
    except ValueError as exc:
        raise GtspError(f"--start must be X,Y,Z numbers, got {text!r}") from exc
    if len(values) != 3 or not all(np.isfinite(values)):
        raise GtspError(f"--start must be three finite numbers X,Y,Z, got {text!r}")
    return values  # type: ignore[return-value]


def _config(args: argparse.Namespace) -> SolverConfig:
    try:
        return SolverConfig(time_limit_s=args.time_limit, seed=args.seed,
                            workers=args.workers, search=args.search)
    except ValueError as exc:
        raise GtspError(str(exc)) from exc


def _add_solver_arguments(parser: argparse.ArgumentParser, default_limit_s: float) -> None:
    parser.add_argument("--time-limit", type=float, default=default_limit_s, metavar="S",
                        help=f"solver time limit in seconds (default {default_limit_s:g})")
    parser.add_argument("--seed", type=int, default=0, metavar="N",
                        help="random seed (default 0)")
    parser.add_argument("--workers", type=int, default=1, metavar="N",
                        help="solver threads, one per core to give it (default 1)")
    parser.add_argument("--search", choices=SEARCHES, default="auto",
                        help="search family: a population of random local optima, or a seed "
                             "tour annealed by ruin and recreate, its trajectories' bests then "
                             "recombined by edge assembly; auto takes the seed tour "
                             "when clusters average more than 5 nodes or number 130 or more "
                             "(default auto)")


class SolveCommand:
    """``holefill solve areas.json -o tour.json``: one viewpoint per cluster, shortest order."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Declare the arguments of ``holefill solve``."""
        parser.add_argument("areas", help="areas.json from holefill plan")
        parser.add_argument("-o", "--output", required=True, help="tour.json to write")
        parser.add_argument("--start", type=str, default=None, metavar="X,Y,Z",
                            help="take-off point in map ENU metres (the tour begins there)")
        parser.add_argument("--open", action="store_true",
                            help="do not return to the first waypoint / take-off point")
        parser.add_argument("--cost-matrix", default=None, metavar="FILE.npy",
                            help="N x N flight costs between the viewpoints in areas.json "
                                 "order (default: 3D Euclidean)")
        _add_solver_arguments(parser, 2.0)

    def run(self, args: argparse.Namespace) -> int:
        """Solve and write tour.json; print a one-line summary."""
        views = load_areas(args.areas)
        start = parse_point(args.start) if args.start is not None else None
        matrix = None
        if args.cost_matrix is not None:
            try:
                matrix = np.load(args.cost_matrix)
            except (OSError, ValueError) as exc:
                raise GtspError(f"{args.cost_matrix}: cannot load a matrix: {exc}") from exc
        config = _config(args)
        warm_up()
        tour = plan_tour(views, config, start_m=start, cost_matrix=matrix,
                         closed=not args.open)
        write_tour_json(args.output, tour)
        if tour.skipped_clusters:
            print(f"holefill solve: clusters without viewpoints skipped: "
                  f"{list(tour.skipped_clusters)}", file=sys.stderr)
        print(f"{len(tour.waypoints)} waypoints, cost {tour.cost:.3f} -> {args.output}")
        return 0


class GtspCommand:
    """``holefill gtsp FILE.gtsp``: solve a GTSP-LIB / TSPLIB instance."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        """Declare the arguments of ``holefill gtsp``."""
        parser.add_argument("file", help="GTSP-LIB (.gtsp) or TSPLIB (.tsp/.atsp) file")
        _add_solver_arguments(parser, 10.0)
        parser.add_argument("--json", action="store_true",
                            help='print {"name", "cost", "tour", "seconds"} '
                                 "(tour: 1-based TSPLIB node ids)")

    def run(self, args: argparse.Namespace) -> int:
        """Solve and print the cost (and the tour with ``--json``)."""
        instance = read_gtsp(args.file)
        config = _config(args)
        warm_up()
        result = solve(instance, config)
        cost: float | int = int(result.cost) if instance.integral else result.cost
        if args.json:
            print(json.dumps({"name": instance.name, "cost": cost,
                              "tour": [v + 1 for v in result.tour.nodes],
                              "seconds": round(result.seconds, 3),
                              "time_to_best_s": round(result.time_to_best_s, 3),
                              "search": result.search}))
        else:
            print(f"{instance.name}: cost {cost} in {result.seconds:.2f} s "
                  f"(best found at {result.time_to_best_s:.2f} s)")
        return 0
