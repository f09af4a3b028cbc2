"""``uav_sitl``: run the PX4-style SITL quadrotor (MAVLink over UDP, LiDAR and truth over ROS 2).

Exit codes: 0 after a clean stop (SIGINT, SIGTERM, ``--duration-s``), 1 if the vehicle crashed
or the loop failed, 2 for bad arguments or input.
"""

from __future__ import annotations

import argparse
import json
import logging
import math
import signal
import sys
import threading
from collections.abc import Sequence
from contextlib import ExitStack
from dataclasses import asdict
from pathlib import Path
from types import FrameType
from typing import TYPE_CHECKING

from uav_sim_bridge.errors import SimError
from uav_sim_bridge.sitl.errors import SitlError

if TYPE_CHECKING:
    from uav_sim_bridge.sitl.simulator import Sitl, SitlConfig

# The simulator (numpy, Open3D, pymavlink) is imported inside main() after the signal handlers
# are in place, so a SIGINT/SIGTERM during start-up ends the run cleanly.

__all__ = ["build_parser", "config_from_args", "main"]

_LOG = logging.getLogger("uav_sitl")


def _floats(text: str, count: int, what: str) -> tuple[float, ...]:
    try:
        values = tuple(float(v) for v in text.split(","))
    except ValueError as exc:
        raise SitlError(f"{what} wants {count} comma-separated numbers, got {text!r}") from exc
    if len(values) != count or not all(math.isfinite(v) for v in values):
        raise SitlError(f"{what} wants {count} finite comma-separated numbers, got {text!r}")
    return values


def build_parser() -> argparse.ArgumentParser:
    """The ``uav_sitl`` argument parser."""
    p = argparse.ArgumentParser(prog="uav_sitl", description=__doc__.splitlines()[0])
    p.add_argument("--mesh", help="scene mesh (e.g. DIR/mesh.ply from `holefill scene`); none: open space")
    p.add_argument("--speed-factor", type=float, default=1.0, help="sim seconds per wall second (0: unpaced)")
    p.add_argument("--home", default="47.397742,8.545594,488.0", help="LAT,LON,ALT_M of the local origin")
    p.add_argument("--spawn", help="X,Y,Z map ENU take-off point = local NED origin (default: scene.json "
                                   "spawn beside the mesh, else 0,0,0)")
    p.add_argument("--spawn-yaw-deg", type=float, default=0.0, help="initial ENU yaw")
    p.add_argument("--ports", default="14540:14580,14550:18570",
                   help="MAVLink links REMOTE[:LOCAL],... (vehicle sends to REMOTE from LOCAL; 0 = any)")
    p.add_argument("--mavlink-host", default="127.0.0.1", help="host the links send to")
    p.add_argument("--no-ros", action="store_true", help="no ROS 2 output (MAVLink only)")
    p.add_argument("--no-lidar", action="store_true", help="do not simulate the LiDAR")
    p.add_argument("--lidar-columns", type=int, default=1024, choices=(512, 1024, 2048))
    p.add_argument("--lidar-range-m", type=float, default=2.0, help="maximum LiDAR range (thesis: 2 m)")
    p.add_argument("--lidar-noise-m", type=float, default=0.01, help="range noise standard deviation")
    p.add_argument("--physics-rate-hz", type=float, default=250.0)
    p.add_argument("--odometry-rate-hz", type=float, default=50.0)
    p.add_argument("--wind-ned", default="0,0,0", help="steady wind VN,VE,VD m/s")
    p.add_argument("--gust-std-mps", type=float, default=0.0)
    p.add_argument("--position-noise-m", type=float, default=0.0)
    p.add_argument("--param", action="append", default=[], metavar="NAME=VALUE", help="PX4 parameter override")
    p.add_argument("--duration-s", type=float, default=0.0, help="stop after this much sim time (0: never)")
    p.add_argument("--exit-on-crash", action="store_true", help="end the run when the vehicle crashes")
    p.add_argument("--stats-json", help="write run statistics here at exit")
    p.add_argument("--log-level", default="INFO", choices=("DEBUG", "INFO", "WARNING", "ERROR"))
    return p


def config_from_args(args: argparse.Namespace) -> SitlConfig:
    """A validated :class:`SitlConfig` from parsed arguments (SitlError on bad input)."""
    from uav_sim_bridge.sitl.lidar import LidarConfig
    from uav_sim_bridge.sitl.mavlink_server import parse_links
    from uav_sim_bridge.sitl.simulator import SitlConfig, spawn_from_scene
    from uav_sim_bridge.sitl.vehicle import VehicleConfig

    lat, lon, alt = _floats(args.home, 3, "--home")
    if args.spawn is not None:
        spawn = _floats(args.spawn, 3, "--spawn")
    elif args.mesh is not None:
        spawn = spawn_from_scene(args.mesh) or (0.0, 0.0, 0.0)
    else:
        spawn = (0.0, 0.0, 0.0)
    overrides = []
    for item in args.param:
        name, sep, value = item.partition("=")
        if not sep:
            raise SitlError(f"--param wants NAME=VALUE, got {item!r}")
        overrides.append((name.strip(), _floats(value, 1, f"--param {name}")[0]))
    try:
        lidar = None if args.no_lidar else LidarConfig(columns=args.lidar_columns, max_range_m=args.lidar_range_m,
                                                        range_noise_std_m=args.lidar_noise_m)
        vehicle = VehicleConfig(wind_ned_mps=_floats(args.wind_ned, 3, "--wind-ned"),  # type: ignore[arg-type]
                                gust_std_mps=args.gust_std_mps, position_noise_std_m=args.position_noise_m)
        return SitlConfig(
            mesh_path=args.mesh, spawn_map_m=spawn, spawn_yaw_enu_rad=math.radians(args.spawn_yaw_deg),  # type: ignore[arg-type]
            home_lat_deg=lat, home_lon_deg=lon, home_alt_m=alt, speed_factor=args.speed_factor,
            physics_rate_hz=args.physics_rate_hz, odometry_rate_hz=args.odometry_rate_hz,
            links=parse_links(args.ports, args.mavlink_host), lidar=lidar, vehicle=vehicle,
            param_overrides=tuple(overrides), exit_on_crash=args.exit_on_crash,
        )
    except ValueError as exc:
        raise SitlError(str(exc)) from exc


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``uav_sitl`` console script."""
    raw = list(sys.argv[1:] if argv is None else argv)
    ros_args = raw
    try:
        from rclpy.utilities import remove_ros_args

        raw = remove_ros_args(["uav_sitl", *raw])[1:]
    except ImportError:
        pass
    args = build_parser().parse_args(raw)
    logging.basicConfig(level=args.log_level, stream=sys.stderr,
                        format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    stop = threading.Event()
    running: list[Sitl] = []

    def _stop(signum: int, _frame: FrameType | None) -> None:
        _LOG.info("signal %d: stopping", signum)
        stop.set()
        for sim in running:
            sim.stop()

    # installed first, so a signal during start-up (imports, DDS) still ends the run cleanly
    signal.signal(signal.SIGINT, _stop)
    signal.signal(signal.SIGTERM, _stop)
    try:
        from uav_sim_bridge.sitl.simulator import Sitl

        config = config_from_args(args)
        with ExitStack() as stack:
            output = None
            if not args.no_ros:
                from uav_sim_bridge.sitl.ros_output import RosOutput

                output = stack.enter_context(RosOutput(["uav_sitl", *ros_args]))
                signal.signal(signal.SIGINT, _stop)  # rclpy.init installs its own handlers
                signal.signal(signal.SIGTERM, _stop)
            if stop.is_set():
                return 0
            sim = stack.enter_context(Sitl(config, output=output))
            running.append(sim)
            _LOG.info("uav_sitl ready: MAVLink on local UDP ports %s", sim.local_ports)
            while not sim.wait(0.2):
                if stop.is_set() or (args.duration_s > 0 and sim.sim_time_s >= args.duration_s):
                    sim.stop()
        stats = sim.stats
    except KeyboardInterrupt:
        return 0  # a second Ctrl-C during start-up or shutdown
    except SimError as exc:
        print(f"uav_sitl: error: {exc}", file=sys.stderr)
        return 2
    if args.stats_json:
        Path(args.stats_json).write_text(json.dumps({**asdict(stats), "real_time_factor": stats.real_time_factor},
                                                    indent=2))
    if stats.crashed:
        _LOG.error("run ended with a crash: %s", stats.crash_reason)
        return 1
    return 1 if sim.error is not None else 0


if __name__ == "__main__":
    sys.exit(main())
