"""``holefill launch --cloud CLOUD --mesh MESH``: the node graph as processes, no ``ros2 launch``.

The nodes, their names and the parameter file are those of ``ros2_ws/launch/holefill.launch.py``.
"""

from __future__ import annotations

import argparse
import os
import random
import socket
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from uav_sim_bridge.evaluation.errors import GraphError
from uav_sim_bridge.evaluation.process_graph import NodeSpec, ProcessGraph, default_params_file

__all__ = ["GraphSettings", "LaunchCommand", "free_udp_ports", "graph_nodes"]

#: Node name (= section of ros2_ws/params/holefill.yaml) -> console script, in start order.
GRAPH: tuple[tuple[str, str], ...] = (
    ("uav_sitl", "uav_sitl"),
    ("mavlink_bridge", "mavlink_bridge_node"),
    ("hole_detector", "hole_detector_node"),
    ("scan_area_planner", "scan_area_planner_node"),
    ("gtsp_solver", "gtsp_solver_node"),
    ("trajectory", "trajectory_node"),
    ("scan_recorder", "scan_recorder_node"),
    ("cloud_publisher", "cloud_publisher"),
)

#: PX4 SITL convention: the vehicle sends to the companion port 14540 from its local port 14580.
SITL_PORT = 14540
SITL_LOCAL_PORT = 14580


#: Ports handed out by :func:`free_udp_ports`: below Linux's ephemeral range (32768-60999), so
#: no other process's outgoing socket takes one between our check and the node's bind.
_PORT_RANGE = (20000, 32000)


def free_udp_ports(count: int, *, seed: int | None = None) -> list[int]:
    """``count`` distinct UDP ports, outside the ephemeral range, that are free on this host right now."""
    rng = random.Random(seed)
    ports: list[int] = []
    for port in rng.sample(range(*_PORT_RANGE), 200):
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            try:
                sock.bind(("0.0.0.0", port))
            except OSError:
                continue
        ports.append(port)
        if len(ports) == count:
            return ports
    raise GraphError(f"no {count} free UDP ports in {_PORT_RANGE[0]}..{_PORT_RANGE[1]} after 200 tries")


@dataclass(frozen=True)
class GraphSettings:
    """Per-run values of the graph: inputs, take-off point, MAVLink link and recording."""

    cloud: Path
    mesh: Path | None
    spawn_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    speed_factor: float = 1.0
    connection: str | None = None
    record: Path | None = None
    sitl_args: tuple[str, ...] = ()
    mavlink_port: int = SITL_PORT
    sitl_port: int = SITL_LOCAL_PORT
    auto_start: bool = False
    lidar_range_m: float = 4.0

    def __post_init__(self) -> None:
        if self.speed_factor <= 0:
            raise ValueError(f"speed_factor must be positive, got {self.speed_factor}")
        if self.lidar_range_m <= 0:
            raise ValueError(f"lidar_range_m must be positive, got {self.lidar_range_m}")
        for name in ("mavlink_port", "sitl_port"):
            if not 1024 <= getattr(self, name) <= 65535:
                raise ValueError(f"{name} must be a UDP port in 1024..65535, got {getattr(self, name)}")
        if self.connection is None and self.mesh is None:
            raise ValueError("without a MAVLink connection the SITL needs a mesh")


def graph_nodes(settings: GraphSettings, *, include: Sequence[str] | None = None) -> list[NodeSpec]:
    """The node processes for ``settings`` (all of :data:`GRAPH`, or only ``include``)."""
    spawn = ",".join(f"{v:g}" for v in settings.spawn_m)
    spawn_m = [float(v) for v in settings.spawn_m]
    specs: dict[str, NodeSpec] = {
        "cloud_publisher": NodeSpec("cloud_publisher", "cloud_publisher", {"cloud_file": str(settings.cloud)}),
        "hole_detector": NodeSpec("hole_detector", "hole_detector_node"),
        "scan_area_planner": NodeSpec("scan_area_planner", "scan_area_planner_node"),
        "gtsp_solver": NodeSpec("gtsp_solver", "gtsp_solver_node", {"start": spawn_m}),
        "trajectory": NodeSpec("trajectory", "trajectory_node", {"start_m": spawn_m}),
        "mavlink_bridge": NodeSpec(
            "mavlink_bridge", "mavlink_bridge_node",
            {"connection": settings.connection or f"udpin:0.0.0.0:{settings.mavlink_port}", "origin_map_m": spawn_m,
             "auto_start": settings.auto_start},
        ),
    }
    if settings.connection is None and settings.mesh is not None:
        specs["uav_sitl"] = NodeSpec(
            "uav_sitl", "uav_sitl",
            args=("--mesh", str(settings.mesh), "--spawn", spawn, "--speed-factor", f"{settings.speed_factor:g}",
                  "--ports", f"{settings.mavlink_port}:{settings.sitl_port}",
                  "--lidar-range-m", f"{settings.lidar_range_m:g}", *settings.sitl_args),
        )
    if settings.record is not None:
        specs["scan_recorder"] = NodeSpec("scan_recorder", "scan_recorder_node", {"output": str(settings.record)})
    wanted = set(include) if include is not None else {name for name, _ in GRAPH}
    return [specs[name] for name, _ in GRAPH if name in specs and name in wanted]


def _spawn(text: str) -> tuple[float, float, float]:
    try:
        x, y, z = (float(v) for v in text.split(","))
    except ValueError:
        raise argparse.ArgumentTypeError(f"expected X,Y,Z in metres, got {text!r}") from None
    return (x, y, z)


class LaunchCommand:
    """Start the node graph for a user's own cloud and mesh, until Ctrl-C."""

    def add_arguments(self, parser: argparse.ArgumentParser) -> None:
        parser.add_argument("--cloud", type=Path, required=True, help="survey point cloud")
        parser.add_argument("--mesh", type=Path, help="building mesh for the SITL (not needed with --connect)")
        parser.add_argument("--spawn", type=_spawn, default=(0.0, 0.0, 0.0), help="take-off point X,Y,Z (map ENU, m)")
        parser.add_argument("--speed-factor", type=float, default=1.0, help="SITL speed factor")
        parser.add_argument("--lidar-range-m", type=float, default=4.0,
                            help="SITL LiDAR range (the planner's d_max_m in ros2_ws/params/holefill.yaml is 3 m)")
        parser.add_argument("--connect", help="MAVLink URL of a real autopilot or PX4 SITL (no built-in SITL)")
        parser.add_argument("--record", type=Path, help="record the flight to this MCAP folder")
        parser.add_argument("--auto-start", action="store_true", help="fly as soon as the trajectory is ready "
                            "(otherwise call the uav/start service)")
        parser.add_argument("--params", type=Path, help="parameter YAML (default ros2_ws/params/holefill.yaml)")
        parser.add_argument("--domain-id", type=int, default=int(os.environ.get("ROS_DOMAIN_ID", "0")))
        parser.add_argument("--log-dir", type=Path, default=Path("holefill_logs"), help="one log file per node")

    def run(self, args: argparse.Namespace) -> int:
        for name, path in (("cloud", args.cloud), ("mesh", args.mesh), ("params", args.params)):
            if path is not None and not path.exists():
                raise GraphError(f"--{name} {path} does not exist")
        try:
            settings = GraphSettings(
                cloud=args.cloud.resolve(), mesh=args.mesh.resolve() if args.mesh else None, spawn_m=args.spawn,
                speed_factor=args.speed_factor, connection=args.connect, lidar_range_m=args.lidar_range_m,
                record=args.record.resolve() if args.record else None, auto_start=args.auto_start,
            )
        except ValueError as exc:
            raise GraphError(str(exc)) from None
        params = args.params.resolve() if args.params else default_params_file()
        nodes = graph_nodes(settings)
        print(f"starting {len(nodes)} nodes in ROS domain {args.domain_id}; logs in {args.log_dir}/ (Ctrl-C stops)")
        with ProcessGraph(nodes, domain_id=args.domain_id, log_dir=args.log_dir, params_file=params) as graph:
            for spec in nodes:
                print(f"  {spec.name:18s} {graph.log_path(spec.name)}")
            try:
                graph.wait()
            except KeyboardInterrupt:
                print("stopping the graph")
        return 0
