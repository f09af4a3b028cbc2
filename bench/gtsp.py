"""GTSP-LIB benchmark: our solver against PyVRP (ClientGroup) and OR-Tools routing (one
disjunction per cluster) at the same time limit.

Prints a table and writes JSON to bench/results/<name>.json. The full run of the issue is
``--limit 30 --seeds 3`` over all 45 instances (hours); ``--subset`` picks instances by name or
``n<=200``; ``--to-optimum`` stops our runs at the best known cost (time to optimum).
``--viewpoints`` runs synthetic viewpoint instances instead, against the best of long runs of
ours and, with the peer, PyVRP at the same limit; ``--planned SEEDS`` adds the planner's own
viewpoint clusters of the default church at those seeds (``holefill scene``, ``detect`` and
``plan``, cached under ``--work`` as by ``bench/plan.py``), with the scene's spawn point as
the take-off, on Euclidean costs or (``--planned-costs flown``) the flown leg lengths.
"""

from __future__ import annotations

import argparse
import csv
import dataclasses
import itertools
import json
import os
import statistics
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
from gtsp_solver.instance import GtspInstance
from gtsp_solver.solver import SEARCHES, SolverConfig, solve, warm_up
from gtsp_solver.tsplib import read_gtsp
from gtsp_solver.viewpoints import load_areas, viewpoint_instance
from scipy.spatial.distance import cdist

ROOT = Path(__file__).resolve().parents[1]
GTSPLIB = ROOT.parent / "shared" / "gtsplib"


#: The peers take integer distances: coordinates go to them in thousandths (millimetres for
#: viewpoints in metres), and their tours are costed exactly on the instance.
PEER_SCALE = 1000.0


def peer_matrix(instance: GtspInstance) -> np.ndarray:
    """The integer costs the peers get: an integral cost matrix as it is; otherwise the costs
    (the matrix, or the Euclidean distances of the coordinates) times ``PEER_SCALE``, rounded."""
    if instance.cost_matrix is not None and instance.integral:
        return np.rint(instance.cost_matrix).astype(np.int64)
    dist = (instance.cost_matrix.copy() if instance.cost_matrix is not None
            else cdist(instance.coords, instance.coords))
    dist *= PEER_SCALE
    return np.rint(dist, out=dist).astype(np.int64)


def pyvrp_solve(instance: GtspInstance, limit_s: float, seed: int,
                matrix: np.ndarray | None = None) -> tuple[float, float]:
    """Best closed-tour cost PyVRP finds with one vehicle and one required group per cluster,
    on ``matrix`` (default :func:`peer_matrix`), costed on the instance; depots as in
    :func:`best_over_depots`. Returns (cost, seconds), cost inf when it found no tour."""
    import pyvrp
    from pyvrp.stop import MaxRuntime

    def solve_one(sub: np.ndarray, groups: list[range],
                  limit: float) -> tuple[list[int], int] | None:
        clients = [pyvrp.Client(location=i + 1, required=False, group=g)
                   for g, members in enumerate(groups) for i in members]
        data = pyvrp.ProblemData(locations=[pyvrp.Location(0.0, 0.0) for _ in range(len(sub))],
                                 clients=clients, depots=[pyvrp.Depot(location=0)],
                                 vehicle_types=[pyvrp.VehicleType(num_available=1)],
                                 distance_matrices=[sub], duration_matrices=[np.zeros_like(sub)],
                                 groups=[pyvrp.ClientGroup(clients=list(members), required=True)
                                         for members in groups])
        res = pyvrp.solve(data, stop=MaxRuntime(limit), seed=seed, display=False,
                          collect_stats=False)
        if not res.is_feasible():
            return None
        route = [a.idx + 1 for r in res.best.routes() for a in r if a.is_client()]
        return [0, *route], res.best.distance()

    return best_over_depots(instance, limit_s, "PyVRP", solve_one, matrix)


#: OR-Tools takes its costs as a Python list of lists, some 36 bytes an entry (8 GB for the
#: 15001 nodes of 150 x 100 viewpoints): above this many nodes it is not run.
ORTOOLS_MAX_NODES = 4000


def ortools_solve(instance: GtspInstance, limit_s: float,
                  matrix: np.ndarray | None = None) -> tuple[float, float] | None:
    """Best closed-tour cost OR-Tools routing finds with one mandatory disjunction per cluster
    (guided local search from the cheapest-arc path), on ``matrix`` (default
    :func:`peer_matrix`), costed on the instance; depots as in :func:`best_over_depots`.
    The search has no seed, so one run per instance stands for every seed. Returns (cost,
    seconds), cost inf when it found no tour, or None above ``ORTOOLS_MAX_NODES`` nodes."""
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    if instance.n_nodes > ORTOOLS_MAX_NODES:
        return None

    def solve_one(sub: np.ndarray, groups: list[range],
                  limit: float) -> tuple[list[int], int] | None:
        manager = pywrapcp.RoutingIndexManager(len(sub), 1, 0)
        routing = pywrapcp.RoutingModel(manager)
        routing.SetArcCostEvaluatorOfAllVehicles(routing.RegisterTransitMatrix(sub.tolist()))
        for members in groups:
            routing.AddDisjunction([manager.NodeToIndex(i + 1) for i in members])
        params = pywrapcp.DefaultRoutingSearchParameters()
        params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
        params.local_search_metaheuristic = (
            routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH)
        params.time_limit.FromMilliseconds(max(1, round(1000 * limit)))
        solution = routing.SolveWithParameters(params)
        if solution is None:
            return None
        positions, index = [], routing.Start(0)
        while not routing.IsEnd(index):
            positions.append(manager.IndexToNode(index))
            index = solution.Value(routing.NextVar(index))
        return positions, solution.ObjectiveValue()

    return best_over_depots(instance, limit_s, "OR-Tools", solve_one, matrix)


def best_over_depots(instance: GtspInstance, limit_s: float, peer: str,
                     solve_one: Callable[[np.ndarray, list[range], float],
                                         tuple[list[int], int] | None],
                     matrix: np.ndarray | None = None) -> tuple[float, float]:
    """A peer's best tour over its depots, costed on the instance: the fixed start, or else
    each node of the smallest cluster with ``limit_s`` / its size seconds.

    ``solve_one(sub, groups, limit)`` gets the integer costs among the depot (row 0) and the
    other clusters' nodes, those nodes' positions among them by cluster, and returns the tour as
    row indices from the depot with the peer's own cost of it, or None. Returns (cost,
    seconds), cost inf when no depot gave a tour."""
    if matrix is None:
        matrix = peer_matrix(instance)
    k0 = (int(np.argmin([c.size for c in instance.clusters])) if instance.start is None
          else next(k for k, c in enumerate(instance.clusters) if instance.start in c))
    others = [k for k in range(instance.n_clusters) if k != k0]
    nodes = [int(v) for k in others for v in instance.clusters[k]]
    ends = np.cumsum([instance.clusters[k].size for k in others]).tolist()
    groups = [range(a, b) for a, b in itertools.pairwise([0, *ends])]
    depots = instance.clusters[k0] if instance.start is None else [instance.start]
    best = float("inf")
    t0 = time.perf_counter()
    for depot in depots:
        order = [int(depot), *nodes]
        sub = matrix[np.ix_(order, order)]
        np.fill_diagonal(sub, 0)
        found = solve_one(sub, groups, limit_s / len(depots))
        if found is None:
            continue
        tour = [order[i] for i in found[0]]
        instance.check_tour(tour)
        own = int(matrix[tour, np.roll(tour, -1)].sum())
        if own != found[1]:
            raise RuntimeError(f"{peer} tour cost {own} != its own {found[1]}")
        best = min(best, instance.tour_cost(tour))
    return best, time.perf_counter() - t0


def viewpoint_instance_like(m: int, size: int, seed: int) -> GtspInstance:
    """m clusters of ``size`` 3D viewpoints (blobs of 0.8 m around hole centres in a
    30 x 15 x 3 m room) plus a take-off point as the fixed start; named ``vpMxS``, with
    ``sSEED`` appended unless ``seed`` is the size's own (:func:`own_seed`)."""
    rng = np.random.default_rng(seed)
    centres = rng.random((m, 3)) * np.array([30.0, 15.0, 3.0])
    pos = (centres[:, None, :] + rng.normal(0.0, 0.8, (m, size, 3))).reshape(-1, 3)
    coords = np.vstack([pos, [[0.0, 0.0, 1.0]]])
    clusters = tuple(np.arange(k * size, (k + 1) * size) for k in range(m))
    return GtspInstance(clusters=(*clusters, np.array([m * size])), coords=coords,
                        start=m * size,
                        name=f"vp{m}x{size}" + ("" if seed == own_seed(m, size) else f"s{seed}"))


def planned_instance(seed: int, work: Path | None = None, costs: str = "euclidean"
                     ) -> GtspInstance:
    """The planner's viewpoint clusters of the default church at ``seed``: the scene and its
    detected holes from the cache of ``bench/plan.py`` under ``work`` (default its own),
    planned with the planner's defaults once (again when the holes are newer), with the
    scene's spawn point as the fixed start; named ``planSEED``. ``costs="flown"`` takes the
    matrix the trajectory node gives the solver (the flown collision-free leg lengths on the
    grid of the survey cloud, with the node's defaults; edges from the take-off Euclidean)
    and appends ``f`` to the name."""
    from plan import WORK, prepare, run_holefill

    work = WORK if work is None else work
    prepare(seed, "church", work)
    folder = work / f"church_{seed}"
    holes, areas = folder / "holes.json", folder / "areas.json"
    if not areas.exists() or areas.stat().st_mtime < holes.stat().st_mtime:
        run_holefill(["plan", str(holes), "--cloud", str(folder / "cloud.ply"), "-o",
                      str(areas), "--quiet"])
    spawn = json.loads((folder / "scene.json").read_text(encoding="utf-8"))["spawn"]
    views = load_areas(areas)
    matrix = flown_lengths(folder / "cloud.ply", views.positions_m) if costs == "flown" else None
    instance, _ = viewpoint_instance(views, start_m=tuple(spawn), cost_matrix=matrix)
    return dataclasses.replace(instance, name=f"plan{seed}" + ("f" if costs == "flown" else ""))


def flown_lengths(cloud: Path, positions_m: np.ndarray) -> np.ndarray:
    """The trajectory node's cost matrix for ``positions_m``: flown leg lengths on the
    occupancy grid of ``cloud``, with the node's default grid and roadmap (the defaults of
    its ``grid`` and ``planner``)."""
    from holefill.cloud_io import read_points
    from holefill.occupancy import GridConfig, OccupancyGrid
    from uav_sim_bridge.flight.path_planner import pairwise_path_lengths

    return pairwise_path_lengths(OccupancyGrid.from_points(read_points(cloud), GridConfig()),
                                 positions_m)


def viewpoint_cases(args: argparse.Namespace) -> list[tuple[GtspInstance, dict]]:
    """The instances of ``--viewpoints``, each with the fields its rows record."""
    sizes = [tuple(int(v) for v in spec.split("x")) for spec in args.viewpoint_sizes.split(",")
             if spec]
    cases = [(viewpoint_instance_like(m, size, seed=seed),
              {"m": m, "cluster_size": size, "instance_seed": seed})
             for m, size in sizes for seed in viewpoint_seeds(m, size, args.instances)]
    for seed in (int(v) for v in args.planned.split(",") if v):
        instance = planned_instance(seed, args.work and Path(args.work), args.planned_costs)
        sizes_of = [len(c) for c in instance.clusters if instance.start not in c]
        cases.append((instance, {"m": len(sizes_of), "cluster_size": statistics.fmean(sizes_of),
                                 "instance_seed": seed, "planned": True,
                                 "costs": args.planned_costs}))
    return cases


def own_seed(m: int, size: int) -> int:
    """The generator seed of a size's first instance, the one measured in every session."""
    return m * 1000 + size


def viewpoint_seeds(m: int, size: int, count: int) -> list[int]:
    """Generator seeds of ``count`` instances of one size: the size's own, then 1, 2, ..."""
    return [own_seed(m, size), *range(1, count)]


def time_to_reach(trace: tuple[tuple[float, float], ...], cost: float) -> float | None:
    """Seconds until the run's best cost first came within 1e-9 (relative) of ``cost``."""
    return next((t for t, c in trace if c <= cost * (1.0 + 1e-9)), None)


def run_viewpoints(args: argparse.Namespace) -> int:
    """Viewpoint-sized instances: short runs against the best of ``--long-runs`` long runs."""
    rows = []
    references = []
    earlier = {}
    if args.reference_from:
        doc = json.loads(Path(args.reference_from).read_text())
        for ref in doc["references"]:
            # its reference already bounds the file's own earlier references
            earlier[ref["instance"]] = [*ref["long_run_costs"], ref["reference"]]
        for run in doc["runs"]:
            earlier.setdefault(run["instance"], []).append(run["cost"])
    print(f"viewpoint instances: {args.limit:g} s runs on {args.workers} worker(s) vs best of {args.long_runs} runs of "
          f"{args.long_limit:g} s" + (f" and the runs of {args.reference_from}" if earlier else "")
          + f"; load average {os.getloadavg()}")
    print(f"{'instance':12s} {'reference':>10s} {'seed':>4s} {'cost':>10s} {'gap%':>7s} "
          f"{'ttb_s':>6s} {'to_ref_s':>8s} {'cpu_s':>6s}"
          + (f" {'pyvrp':>10s} {'gap%':>7s}" if args.peer else "")
          + (f" {'ortools':>10s} {'gap%':>7s}" if args.ortools else ""))
    for instance, fields in viewpoint_cases(args):
        long_costs = []
        for s in range(args.long_runs):
            long_costs.append(solve(instance, SolverConfig(time_limit_s=args.long_limit,
                                                           seed=100 + s)).cost)
            write_partial(args.name, args, rows,
                          [*references, {"instance": instance.name,
                                         "long_run_costs": long_costs}])
        before = earlier.get(instance.name, [])
        ref = min(long_costs + before)
        references.append({"instance": instance.name, "reference": ref,
                           "long_run_costs": long_costs,
                           "best_earlier_cost": min(before) if before else None,
                           "load_avg": os.getloadavg()})
        matrix = peer_matrix(instance) if args.peer or args.ortools else None
        ortools = ortools_solve(instance, args.limit, matrix) if args.ortools else None
        for seed in range(args.seeds):
            cpu0 = time.process_time()
            res = solve(instance, SolverConfig(time_limit_s=args.limit, seed=seed,
                                                 workers=args.workers, search=args.search))
            cpu_s = time.process_time() - cpu0
            gap = 100.0 * (res.cost / ref - 1.0)
            to_ref = time_to_reach(res.trace, ref)
            rows.append({"instance": instance.name, **fields, "seed": seed,
                         "reference": ref, "cost": res.cost, "gap_pct": gap,
                         "time_to_best_s": res.time_to_best_s, "time_to_reference_s": to_ref,
                         "seconds": res.seconds, "cpu_s": cpu_s,
                         "generations": res.generations, "workers": args.workers,
                         "search": res.search, "load_avg": os.getloadavg()})
            line = (f"{instance.name:12s} {ref:10.3f} {seed:4d} {res.cost:10.3f} {gap:7.3f} "
                    f"{res.time_to_best_s:6.2f} "
                    f"{'-' if to_ref is None else f'{to_ref:.2f}':>8s} {cpu_s:6.2f}")
            if args.peer:
                peer_cost, peer_s = pyvrp_solve(instance, args.limit, seed, matrix)
                rows[-1].update({"pyvrp_cost": peer_cost, "pyvrp_seconds": peer_s,
                                 "pyvrp_gap_pct": 100.0 * (peer_cost / ref - 1.0)})
                line += f" {peer_cost:10.3f} {rows[-1]['pyvrp_gap_pct']:7.3f}"
            if args.ortools:
                rows[-1].update(ortools_fields(ortools, ref))
                line += (f" {ortools[0]:10.3f} {rows[-1]['ortools_gap_pct']:7.3f}" if ortools
                         else f" {'-':>10s} {'-':>7s}")
            print(line, flush=True)
            write_partial(args.name, args, rows, references)
    summary = {"limit_s": args.limit, "workers": args.workers, "search": args.search,
               "instances": args.instances,
               "long_runs": args.long_runs,
               "long_limit_s": args.long_limit, "reference_from": args.reference_from and Path(args.reference_from).name,
               **_at_reference(rows),
               "per_instance": {ref["instance"]: _at_reference([r for r in rows
                                                                if r["instance"] == ref["instance"]])
                                for ref in references},
               **machine(), "load_avg_end": os.getloadavg()}
    print(json.dumps(summary, indent=2))
    out = ROOT / "bench" / "results" / f"{args.name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"summary": summary, "references": references, "runs": rows},
                              indent=2) + "\n")
    (out.parent / f"{args.name}.partial.json").unlink(missing_ok=True)
    return 0


def _at_reference(rows: list[dict]) -> dict:
    """Runs at the reference, runs, and mean and worst gap of one instance's short runs; with
    the peer also its mean gap and the runs where ours is at or below it."""
    gaps = [r["gap_pct"] for r in rows]
    out = {"runs_at_reference": sum(1 for g in gaps if g <= 1e-9), "runs": len(gaps),
           "mean_gap_pct": statistics.fmean(gaps), "worst_gap_pct": max(gaps)}
    if rows and "pyvrp_cost" in rows[0]:
        out["pyvrp_mean_gap_pct"] = statistics.fmean(r["pyvrp_gap_pct"] for r in rows)
        out["runs_ours_at_or_below_pyvrp"] = sum(1 for r in rows
                                                 if at_or_below(r["cost"], r["pyvrp_cost"]))
    out.update(ortools_summary(rows))
    return out


def ortools_fields(result: tuple[float, float] | None, reference: float) -> dict:
    """A row's OR-Tools fields: its cost, seconds and gap to ``reference``, or None for
    each when it was not run (an instance above ``ORTOOLS_MAX_NODES``)."""
    if result is None:
        return {"ortools_cost": None, "ortools_seconds": None, "ortools_gap_pct": None}
    return {"ortools_cost": result[0], "ortools_seconds": result[1],
            "ortools_gap_pct": 100.0 * (result[0] / reference - 1.0)}


def ortools_summary(rows: list[dict]) -> dict:
    """OR-Tools' mean gap and the runs where ours is at or below it, over the rows it ran on."""
    ran = [r for r in rows if r.get("ortools_cost") is not None]
    if not ran:
        return {}
    return {"ortools_runs": len(ran),
            "ortools_mean_gap_pct": statistics.fmean(r["ortools_gap_pct"] for r in ran),
            "runs_ours_at_or_below_ortools": sum(1 for r in ran
                                                 if at_or_below(r["cost"], r["ortools_cost"]))}


def at_or_below(cost: float, other: float) -> bool:
    """Whether ``cost`` is at most ``other`` up to 1e-9 (relative): one tour summed from
    another node or in another order differs in the last bits."""
    return cost <= other * (1.0 + 1e-9)


def machine() -> dict:
    """The CPU of the runs and its widest vector extension: the solver's kernels are SIMD, so
    their speed, and the gaps a time limit leaves, differ by machine."""
    model, flags = "unknown", set()
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.exists():
        for line in cpuinfo.read_text().splitlines():
            key, _, value = line.partition(":")
            if key.strip() == "model name":
                model = value.strip()
            elif key.strip() == "flags":
                flags = set(value.split())
            if model != "unknown" and flags:
                break
    simd = next((f for f in ("avx512f", "avx2", "avx", "sse4_2") if f in flags), "unknown")
    return {"cpu": model, "simd": simd, "cpus": sorted(os.sched_getaffinity(0))}


def write_partial(name: str, args: argparse.Namespace, rows: list[dict],
                  references: list[dict] | None = None) -> None:
    """Save the runs so far, so an interrupted multi-hour run keeps what it measured."""
    out = ROOT / "bench" / "results" / f"{name}.partial.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    doc: dict = {"limit_s": args.limit, "seeds": args.seeds, "runs": rows}
    if references is not None:
        doc["references"] = references
    out.write_text(json.dumps(doc, indent=2) + "\n")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--limit", type=float, default=None,
                        help="seconds per run (default 30, or 1 with --viewpoints)")
    parser.add_argument("--seeds", type=int, default=3, help="seeds per instance (default 3)")
    parser.add_argument("--subset", default="all",
                        help="'all', 'n<=N', or comma-separated instance names")
    parser.add_argument("--peer", action=argparse.BooleanOptionalAction, default=True,
                        help="also run PyVRP at the same limit, one thread (default on)")
    parser.add_argument("--ortools", action=argparse.BooleanOptionalAction, default=True,
                        help="also run OR-Tools routing at the same limit, one thread, once "
                             "per instance (it takes no seed), on instances of at most "
                             f"{ORTOOLS_MAX_NODES} nodes (default on)")
    parser.add_argument("--to-optimum", action="store_true",
                        help="stop our runs once the best known cost is reached")
    parser.add_argument("--name", default="gtsp", help="results file bench/results/NAME.json")
    parser.add_argument("--gtsplib", default=str(GTSPLIB), help="folder of the instances")
    parser.add_argument("--viewpoints", action="store_true",
                        help="run synthetic viewpoint-sized instances instead of GTSP-LIB")
    parser.add_argument("--viewpoint-sizes", default="30x20,60x50,100x60,150x100",
                        help="MxS list: M clusters of S viewpoints ('' for none)")
    parser.add_argument("--planned", default="",
                        help="comma-separated default-scene seeds whose planned viewpoint "
                             "clusters to add; implies --viewpoints (default none)")
    parser.add_argument("--planned-costs", choices=("euclidean", "flown"), default="euclidean",
                        help="costs of the --planned instances: Euclidean, or the flown leg "
                             "lengths the trajectory node gives the solver (default euclidean)")
    parser.add_argument("--work", default=None,
                        help="folder of the --planned scenes, detections and plans, kept "
                             "between runs (default: bench/plan.py's)")
    parser.add_argument("--instances", type=int, default=1,
                        help="instances per --viewpoint-sizes entry: the size's own generator "
                             "seed, then seeds 1, 2, ... (default 1)")
    parser.add_argument("--workers", type=int, default=1,
                        help="solver threads of the short --viewpoints runs (default 1)")
    parser.add_argument("--search", choices=SEARCHES, default="auto",
                        help="the solver's search family in our runs (the reference runs of "
                             "--viewpoints keep auto; default auto)")
    parser.add_argument("--long-runs", type=int, default=10, help="reference runs (default 10)")
    parser.add_argument("--long-limit", type=float, default=20.0,
                        help="seconds per reference run (default 20)")
    parser.add_argument("--reference-from", default=None,
                        help="earlier --viewpoints JSON whose long and short runs also bound the "
                             "reference (best of all)")
    args = parser.parse_args()
    args.viewpoints = args.viewpoints or bool(args.planned)
    if args.limit is None:
        args.limit = 1.0 if args.viewpoints else 30.0
    if args.viewpoints:
        warm_up()
        return run_viewpoints(args)

    folder = Path(args.gtsplib)
    best_known = {r["name"]: (int(r["n"]), float(r["best_known"]))
                  for r in csv.DictReader((folder / "best_known.csv").open())}
    names = sorted(best_known, key=lambda k: (best_known[k][0], k))
    if args.subset.startswith("n<="):
        names = [k for k in names if best_known[k][0] <= int(args.subset[3:])]
    elif args.subset != "all":
        names = args.subset.split(",")
    warm_up()
    rows = []
    header = (f"{'instance':12s} {'best':>9s} {'ours':>9s} {'gap%':>7s} {'ttb_s':>6s}"
              + (f" {'pyvrp':>9s} {'gap%':>7s}" if args.peer else "")
              + (f" {'ortools':>9s} {'gap%':>7s}" if args.ortools else ""))
    print(f"limit {args.limit:g} s, seeds {args.seeds}, {len(names)} instances, "
          f"search {args.search}")
    print(header)
    for name in names:
        n, bk = best_known[name]
        instance = read_gtsp(folder / f"{name}.gtsp")
        matrix = peer_matrix(instance) if args.peer or args.ortools else None
        ortools = ortools_solve(instance, args.limit, matrix) if args.ortools else None
        for seed in range(args.seeds):
            cfg = SolverConfig(time_limit_s=args.limit, seed=seed, search=args.search,
                               target_cost=bk if args.to_optimum else None)
            res = solve(instance, cfg)
            row = {"instance": name, "n": n, "m": instance.n_clusters, "seed": seed,
                   "best_known": bk, "cost": res.cost, "gap_pct": 100.0 * (res.cost / bk - 1.0),
                   "time_to_best_s": res.time_to_best_s, "seconds": res.seconds,
                   "generations": res.generations, "search": res.search,
                   "load_avg": os.getloadavg()}
            line = (f"{name:12s} {bk:9.0f} {res.cost:9.0f} {row['gap_pct']:7.3f} "
                    f"{res.time_to_best_s:6.2f}")
            if args.peer:
                peer_cost, peer_s = pyvrp_solve(instance, args.limit, seed, matrix)
                row.update({"pyvrp_cost": peer_cost, "pyvrp_seconds": peer_s,
                            "pyvrp_gap_pct": 100.0 * (peer_cost / bk - 1.0)})
                line += f" {peer_cost:9.0f} {row['pyvrp_gap_pct']:7.3f}"
            if args.ortools:
                row.update(ortools_fields(ortools, bk))
                line += (f" {ortools[0]:9.0f} {row['ortools_gap_pct']:7.3f}" if ortools
                         else f" {'-':>9s} {'-':>7s}")
            rows.append(row)
            print(line, flush=True)
            write_partial(args.name, args, rows)
    gaps = [r["gap_pct"] for r in rows]
    summary = {"limit_s": args.limit, "seeds": args.seeds, "search": args.search,
               "instances": len(names),
               "runs": len(rows), "mean_gap_pct": statistics.fmean(gaps),
               "max_gap_pct": max(gaps),
               "runs_at_best_known": sum(1 for r in rows if r["cost"] <= r["best_known"]),
               "mean_time_to_best_s": statistics.fmean(r["time_to_best_s"] for r in rows),
               **machine()}
    if args.peer:
        summary["pyvrp_mean_gap_pct"] = statistics.fmean(r["pyvrp_gap_pct"] for r in rows)
        summary["runs_ours_at_or_below_pyvrp"] = sum(1 for r in rows
                                                     if at_or_below(r["cost"], r["pyvrp_cost"]))
    summary.update(ortools_summary(rows))
    print(json.dumps(summary, indent=2))
    out = ROOT / "bench" / "results" / f"{args.name}.json"
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(json.dumps({"summary": summary, "runs": rows}, indent=2) + "\n")
    (out.parent / f"{args.name}.partial.json").unlink(missing_ok=True)
    print(f"wrote {out}", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
