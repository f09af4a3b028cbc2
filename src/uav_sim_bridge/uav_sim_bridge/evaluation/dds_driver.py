"""Drive the running node graph over DDS: the :class:`GraphDriver` of the demo and the loop.

An rclpy node of its own (own context, the graph's domain) listens on the latched stage
topics, republishes the cloud through ``cloud_publisher``'s ``cloud_file`` parameter, starts
the recorder for each flight, starts the flight (``uav/start``) and waits for it to end
(``uav/state``). "New" results are those received after the request that caused them.
"""

from __future__ import annotations

import itertools
import json
import threading
import time
from collections import deque
from collections.abc import Callable
from pathlib import Path
from types import TracebackType
from typing import Any

import numpy as np

from uav_sim_bridge.evaluation.closed_loop import PlanSummary
from uav_sim_bridge.evaluation.errors import GraphError
from uav_sim_bridge.evaluation.evaluator import DetectedLoop
from uav_sim_bridge.evaluation.holes_io import loops_from_boundary_arrays
from uav_sim_bridge.evaluation.process_graph import NodeSpec, ProcessGraph

__all__ = ["DdsGraphDriver", "flight_finished"]

#: ``uav/state`` values (of "state", "phase", "mode" or "status") that mean the flight is over.
_DONE = {"done", "complete", "completed", "finished", "landed", "mission_complete", "idle_after_mission"}
_FAILED = {"aborted", "abort", "failed", "crashed", "crash", "error"}


def flight_finished(state: dict[str, Any]) -> str | None:
    """``"done"`` or ``"failed: ..."`` when a ``uav/state`` JSON says the flight ended, else ``None``."""
    for key in ("state", "phase", "mission_state", "status"):
        value = str(state.get(key, "")).lower()
        if value in _DONE:
            return "done"
        if value in _FAILED:
            return f"failed: {state.get('reason') or state.get('fault') or value}"
    if state.get("mission_complete") is True or state.get("finished") is True:
        return "done"
    return None


def _loaded(state: dict[str, Any]) -> bool:
    """Whether a ``uav/state`` says a trajectory is loaded and not yet flown."""
    return str(state.get("state")) == "idle" and float(state.get("duration_s") or 0.0) > 0.0


class _History:
    """The last messages on a topic with their global arrival numbers, filled by the spin thread."""

    def __init__(self, clock: itertools.count[int], keep: int = 8) -> None:
        self._clock = clock
        self.items: deque[tuple[int, Any]] = deque(maxlen=keep)

    def __call__(self, msg: Any) -> None:
        self.items.append((next(self._clock), msg))

    @property
    def last(self) -> int:
        """Arrival number of the newest message (0: none yet)."""
        return self.items[-1][0] if self.items else 0


class DdsGraphDriver:
    """The loop's view of a :class:`ProcessGraph`; a context manager for its rclpy node.

    A flight takes off ``start_delay_s`` after the recorder's subscriptions are seen, a margin
    for the other nodes to match them."""

    def __init__(
        self,
        graph: ProcessGraph,
        recorder: Callable[[Path], NodeSpec],
        *,
        start_delay_s: float = 0.5,
        cost_matrix: bool = True,
        idle_s: float = 60.0,
        busy_factor: float = 4.0,
    ) -> None:
        self.graph = graph
        self._idle_s = idle_s
        self._busy_factor = busy_factor
        self._cost_matrix = cost_matrix
        self._recorder = recorder
        self._start_delay_s = start_delay_s
        self._clock = itertools.count(1)
        self._topics: dict[str, _History] = {}
        self._stop = threading.Event()
        self._cloud_sent = 0
        self._loaded_mark = 0
        self.states: list[tuple[int, dict[str, Any]]] = []
        self._holes_at = 0

    def __enter__(self) -> DdsGraphDriver:
        import rclpy
        from holefill.qos import LATCHED_QOS
        from nav_msgs.msg import Path as PathMsg
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor
        from rclpy.qos import QoSProfile, ReliabilityPolicy
        from sensor_msgs.msg import PointCloud2
        from std_msgs.msg import Float64MultiArray, String

        self._context = Context()
        rclpy.init(context=self._context, domain_id=self.graph.domain_id)
        self.node = rclpy.create_node("holefill_conductor", context=self._context)
        for topic, kind in (
            ("holes/boundaries", PointCloud2),
            ("scan_areas/clusters", PointCloud2),
            ("tour/waypoints", PathMsg),
            ("uav/trajectory", PathMsg),
            ("scan_areas/cost_matrix", Float64MultiArray),
        ):
            self._topics[topic] = _History(self._clock)
            self.node.create_subscription(kind, topic, self._topics[topic], LATCHED_QOS)
        self.node.create_subscription(
            String, "uav/state", self._on_state, QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE)
        )
        self._executor = SingleThreadedExecutor(context=self._context)
        self._executor.add_node(self.node)
        self._thread = threading.Thread(target=self._spin, daemon=True)
        self._thread.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self._stop.set()
        self._thread.join(timeout=5.0)
        self._executor.shutdown()
        self.node.destroy_node()
        self._context.try_shutdown()

    def _spin(self) -> None:
        while not self._stop.is_set() and self._context.ok():
            self._executor.spin_once(timeout_sec=0.05)

    def _on_state(self, msg: Any) -> None:
        try:
            state = json.loads(msg.data)
        except ValueError:
            state = {"state": msg.data}
        if isinstance(state, dict):
            self.states.append((next(self._clock), state))

    def _wait_new(
        self, topic: str, after: int, timeout_s: float, worker: str, accept: Callable[[Any], bool] = lambda msg: True
    ) -> tuple[int, Any]:
        """The first message on ``topic`` that arrived after arrival number ``after`` and that ``accept`` takes.

        ``timeout_s`` is how long ``worker`` (the node that publishes it) may sit idle: while its
        process keeps using CPU (a slow or loaded machine, a big cloud) the wait goes on, up to
        ``busy_factor`` times ``timeout_s`` in all.
        """
        began = time.monotonic()
        history = self._topics[topic]
        checked = after
        cpu, cpu_at = self.graph.cpu_seconds(worker), began
        while True:
            self.graph.check()
            for number, msg in list(history.items):
                if number > checked:
                    checked = number
                    if accept(msg):
                        return number, msg
            now = time.monotonic()
            used = self.graph.cpu_seconds(worker)
            if used > cpu + 0.5:
                cpu, cpu_at = used, now
            idle_s = now - cpu_at
            if now - began > self._busy_factor * timeout_s or (now - began > timeout_s and idle_s > self._idle_s):
                raise GraphError(
                    f"no new message on {topic} within {now - began:.0f} s ({worker} used {used:.0f} s of CPU, "
                    f"idle for the last {idle_s:.0f} s; see {self.graph.log_path(worker)})"
                )
            time.sleep(0.05)

    def publish_cloud(self, path: Path) -> None:
        """Point ``cloud_publisher`` at ``path`` (its ``cloud_file`` parameter) and remember the counts."""
        from rcl_interfaces.msg import Parameter, ParameterType, ParameterValue
        from rcl_interfaces.srv import SetParameters

        self._cloud_sent = next(self._clock)
        client = self.node.create_client(SetParameters, "cloud_publisher/set_parameters")
        try:
            if not client.wait_for_service(timeout_sec=30.0):
                raise GraphError("cloud_publisher/set_parameters is not offered (is cloud_publisher running?)")
            value = ParameterValue(type=ParameterType.PARAMETER_STRING, string_value=str(path))
            future = client.call_async(SetParameters.Request(parameters=[Parameter(name="cloud_file", value=value)]))
            deadline = time.monotonic() + 120.0
            while not future.done():
                self.graph.check()
                if time.monotonic() > deadline:
                    raise GraphError("cloud_publisher did not answer set_parameters within 120 s")
                time.sleep(0.05)
            result = future.result().results[0]
            if not result.successful:
                raise GraphError(f"cloud_publisher refused {path}: {result.reason}")
        finally:
            self.node.destroy_client(client)

    def wait_holes(self, timeout_s: float) -> list[DetectedLoop]:
        """The loops of the first ``holes/boundaries`` received after the last cloud."""
        from holefill.pointcloud2 import pointcloud2_to_arrays

        self._holes_at, msg = self._wait_new("holes/boundaries", self._cloud_sent, timeout_s, "hole_detector")
        points, fields = pointcloud2_to_arrays(msg)
        if len(points) == 0:
            return []
        return loops_from_boundary_arrays(points, fields["hole_id"], fields["order"])

    def wait_plan(self, timeout_s: float) -> PlanSummary:
        """The first plan after the holes, its cost matrix, then the tour solved on it and its trajectory.

        A tour counts only when it arrived after the plan's cost matrix (when the graph has
        one) and each waypoint (but a start point) is a viewpoint of that plan; a trajectory
        only when it arrived after that tour and passes each waypoint (within 0.3 m). Results
        still on their way from the previous cloud are never taken for this round's.
        """
        from holefill.pointcloud2 import pointcloud2_to_arrays

        at, msg = self._wait_new("scan_areas/clusters", self._holes_at, timeout_s, "scan_area_planner")
        points, fields = pointcloud2_to_arrays(msg)
        clusters = len(np.unique(fields["cluster_id"])) if len(points) else 0
        if clusters == 0:
            return PlanSummary(0, 0, np.zeros((0, 3)))
        planned = frozenset(int(h) for h in np.unique(fields["hole_id"]))
        n = len(points)
        if self._cost_matrix:
            at, _ = self._wait_new(
                "scan_areas/cost_matrix", at, timeout_s, "trajectory", lambda m: len(m.data) == n * n
            )

        def positions(path: Any) -> np.ndarray:
            return np.array([[p.pose.position.x, p.pose.position.y, p.pose.position.z] for p in path.poses],
                            dtype=np.float64).reshape(-1, 3)

        def near_all(query: np.ndarray, pool: np.ndarray, tol_m: float, extra: int = 0) -> bool:
            if len(query) == 0 or len(pool) == 0:
                return False
            from scipy.spatial import cKDTree

            distance, _ = cKDTree(pool).query(query, k=1)
            return int(np.sum(distance > tol_m)) <= min(extra, len(query) - 1)

        at, tour = self._wait_new(
            "tour/waypoints", at, timeout_s, "gtsp_solver", lambda m: near_all(positions(m), points, 1e-3, extra=1)
        )
        waypoints = positions(tour)
        self._loaded_mark, _ = self._wait_new(
            "uav/trajectory", at, timeout_s, "trajectory", lambda m: near_all(waypoints, positions(m), 0.3)
        )
        return PlanSummary(clusters, n, waypoints, planned)

    def _wait_subscribed(self, name: str, timeout_s: float) -> None:
        """Wait until this node sees node ``name``'s subscriptions (the recorder makes all of
        them at start), so that the flight begins once the recorder is there; under load its
        start-up can take longer than a climb to the first viewpoint."""
        deadline = time.monotonic() + timeout_s
        while (name, "/") not in self.node.get_node_names_and_namespaces() or not (
            self.node.get_subscriber_names_and_types_by_node(name, "/")
        ):
            self.graph.check()
            if time.monotonic() > deadline:
                raise GraphError(f"{name} did not subscribe within {timeout_s:.0f} s; see {self.graph.log_path(name)}")
            time.sleep(0.05)

    def fly(self, record_path: Path, timeout_s: float) -> Path:
        """Start the recorder, start the flight, wait until ``uav/state`` says it ended, stop recording."""
        from std_srvs.srv import Trigger

        deadline = time.monotonic() + 60.0
        while not any(_loaded(s) for number, s in self.states if number > self._loaded_mark):
            self.graph.check()
            if time.monotonic() > deadline:
                raise GraphError("the bridge did not load the new trajectory within 60 s (uav/state stays busy)")
            time.sleep(0.1)
        spec = self._recorder(record_path)
        self.graph.start(spec.name, spec)
        try:
            self._wait_subscribed(spec.name, 30.0)
            time.sleep(self._start_delay_s)
            client = self.node.create_client(Trigger, "uav/start")
            try:
                if not client.wait_for_service(timeout_sec=30.0):
                    raise GraphError("uav/start is not offered (is mavlink_bridge running?)")
                seen = next(self._clock)
                future = client.call_async(Trigger.Request())
                deadline = time.monotonic() + 60.0
                while not future.done():
                    self.graph.check()
                    if time.monotonic() > deadline:
                        raise GraphError("uav/start did not answer within 60 s")
                    time.sleep(0.05)
                answer = future.result()
                if not answer.success:
                    raise GraphError(f"the bridge refused to start the flight: {answer.message}")
            finally:
                self.node.destroy_client(client)
            deadline = time.monotonic() + timeout_s
            while True:
                self.graph.check()
                ended = next((flight_finished(s) for n, s in self.states if n > seen and flight_finished(s)), None)
                if ended == "done":
                    break
                if ended is not None:
                    raise GraphError(f"the flight ended badly ({ended}); see {self.graph.log_path('mavlink_bridge')}")
                if time.monotonic() > deadline:
                    raise GraphError(f"the flight did not finish within {timeout_s:.0f} s")
                time.sleep(0.1)
            time.sleep(1.0)
        finally:
            self.graph.stop(spec.name)
        return record_path
