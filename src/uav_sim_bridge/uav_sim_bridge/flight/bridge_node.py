"""``mavlink_bridge_node``: the vehicle on ROS. Flies ``uav/trajectory`` over MAVLink, reports odometry and state.

Publishes ``uav/odometry`` (nav_msgs/Odometry, map ENU, from LOCAL_POSITION_NED and
ATTITUDE_QUATERNION) and ``uav/state`` (std_msgs/String, JSON of the executor status);
services ``uav/start``, ``uav/pause``, ``uav/resume``, ``uav/abort`` (std_srvs/Trigger).
"""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

from holefill.node import guarded_callback, run_node
from holefill.params import declare_config
from holefill.qos import LATCHED_QOS, STATE_QOS, STREAM_QOS
from nav_msgs.msg import Odometry, Path
from rclpy.node import Node
from std_msgs.msg import String
from std_srvs.srv import Trigger

from uav_sim_bridge.flight.autopilot import Autopilot
from uav_sim_bridge.flight.mavlink_link import LinkConfig, MavlinkLink
from uav_sim_bridge.flight.messages import path_to_trajectory, telemetry_to_odometry
from uav_sim_bridge.flight.mission import mission_from_trajectory
from uav_sim_bridge.flight.mission_executor import ExecutionStyle, ExecutorConfig, MissionExecutor
from uav_sim_bridge.sitl.frames import MapFrame

__all__ = ["BridgeConfig", "BridgeNode", "main"]


@dataclass(frozen=True)
class BridgeConfig:
    """Connection, execution style, the local NED origin in the map, fault thresholds, rates."""

    connection: str = "udpin:0.0.0.0:14540"
    style: Literal["offboard", "mission"] = "offboard"
    origin_map_m: tuple[float, float, float] = (0.0, 0.0, 0.0)
    auto_start: bool = False
    link_timeout_s: float = 3.0
    low_battery_pct: float = 20.0
    geofence_min_m: tuple[float, float, float] | None = None
    geofence_max_m: tuple[float, float, float] | None = None
    odometry_rate_hz: float = 50.0
    state_rate_hz: float = 2.0
    mission_spacing_m: float = 1.0
    dwell_s: float = 0.0

    def __post_init__(self) -> None:
        for name in ("link_timeout_s", "odometry_rate_hz", "state_rate_hz", "mission_spacing_m"):
            if not getattr(self, name) > 0.0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")


class BridgeNode(Node):
    """Owns one :class:`MavlinkLink`; builds a :class:`MissionExecutor` per received trajectory."""

    def __init__(self) -> None:
        super().__init__("mavlink_bridge_node")
        self.config = declare_config(self, BridgeConfig)
        cfg = self.config
        self.link = MavlinkLink(LinkConfig(url=cfg.connection, link_timeout_s=cfg.link_timeout_s))
        self.link.open()
        self.autopilot = Autopilot(self.link, MapFrame(cfg.origin_map_m))
        self.flight: MissionExecutor | None = None
        self._last_boot_ms = -1
        self._odom_pub = self.create_publisher(Odometry, "uav/odometry", STREAM_QOS)
        self._state_pub = self.create_publisher(String, "uav/state", STATE_QOS)
        self.create_subscription(Path, "uav/trajectory", self._on_trajectory, LATCHED_QOS)
        for name, handler in (("start", self._start), ("pause", self._pause), ("resume", self._resume), ("abort", self._abort)):
            self.create_service(Trigger, f"uav/{name}", handler)
        self.create_timer(1.0 / cfg.odometry_rate_hz, self._publish_odometry)
        self.create_timer(1.0 / cfg.state_rate_hz, self._publish_state)
        self.get_logger().info(f"MAVLink bridge on {cfg.connection} ({cfg.style})")

    def _executor_config(self) -> ExecutorConfig:
        cfg = self.config
        return ExecutorConfig(
            style=ExecutionStyle(cfg.style),
            low_battery_pct=cfg.low_battery_pct,
            geofence_min_m=cfg.geofence_min_m,
            geofence_max_m=cfg.geofence_max_m,
        )

    @guarded_callback
    def _on_trajectory(self, msg: Path) -> None:
        if self.flight is not None and self.flight.status().state.value not in ("idle", "landed", "aborted", "failed"):
            self.get_logger().warning("trajectory received during a flight: ignored until the flight ends")
            return
        traj = path_to_trajectory(msg)
        mission = ()
        if self.config.style == "mission":
            mission = mission_from_trajectory(
                traj, self.autopilot.frame, spacing_m=self.config.mission_spacing_m, dwell_s=self.config.dwell_s
            )
        if self.flight is not None:
            self.flight.__exit__(None, None, None)
        self.flight = MissionExecutor(self.autopilot, traj, self._executor_config(), mission=mission)
        self.flight.__enter__()
        self.get_logger().info(f"trajectory of {traj.duration_s:.1f} s loaded")
        if self.config.auto_start:
            self.flight.start()

    def _trigger(self, response: Trigger.Response, action: str) -> Trigger.Response:
        if self.flight is None:
            response.success, response.message = False, "no trajectory loaded"
        else:
            response.success, response.message = getattr(self.flight, action)()
        self.get_logger().info(f"{action}: {response.message}")
        return response

    def _start(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        return self._trigger(res, "start")

    def _pause(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        return self._trigger(res, "pause")

    def _resume(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        return self._trigger(res, "resume")

    def _abort(self, _req: Trigger.Request, res: Trigger.Response) -> Trigger.Response:
        return self._trigger(res, "abort")

    @guarded_callback
    def _publish_odometry(self) -> None:
        tel = self.autopilot.telemetry()
        if tel is None or tel.time_boot_ms == self._last_boot_ms:
            return
        self._last_boot_ms = tel.time_boot_ms
        self._odom_pub.publish(telemetry_to_odometry(tel, stamp_ns=self.get_clock().now().nanoseconds))

    @guarded_callback
    def _publish_state(self) -> None:
        if self.flight is not None:
            doc = self.flight.status().as_dict()
        else:
            doc = _idle_state(self)
        self._state_pub.publish(String(data=json.dumps(doc)))

    def destroy_node(self) -> None:
        """Stop the flight threads and release the link."""
        if self.flight is not None:
            self.flight.__exit__(None, None, None)
        self.link.close()
        super().destroy_node()


def _idle_state(node: BridgeNode) -> dict[str, object]:
    hb = node.link.vehicle_heartbeat()
    return {
        "state": "idle",
        "mode": node.autopilot.mode_name() if hb is not None else "UNKNOWN",
        "armed": node.autopilot.armed if hb is not None else False,
        "link_alive": node.link.alive,
        "link_losses": node.link.link_losses,
        "faults": [],
        "message": "no trajectory loaded",
    }


def main(args: Sequence[str] | None = None) -> int:
    """Console entry point ``mavlink_bridge_node``."""
    return run_node(BridgeNode, args)


