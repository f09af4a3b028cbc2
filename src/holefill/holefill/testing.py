"""ROS test harness: real node processes in an isolated domain, and an in-test probe node.

Each test claims its own ``ROS_DOMAIN_ID`` (:mod:`holefill.ros_domain`) with
``ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST`` so parallel test runs and demos never see each other. Node processes start with this interpreter (the
venv's), so the ROS wheels' environment hook is inherited, and are always torn down.
"""

from __future__ import annotations

import os
import subprocess
import sys
import tempfile
import time
from collections.abc import Callable, Mapping, Sequence
from importlib.metadata import entry_points
from pathlib import Path
from types import TracebackType
from typing import Any

from holefill.processes import parameter_text, ros_environment, stop_process_group

__all__ = ["NodeProcess", "RosProbe", "ros_environment"]


def _entry_point_target(name: str) -> tuple[str, str]:
    matches = [ep for ep in entry_points(group="console_scripts") if ep.name == name]
    if not matches:
        raise LookupError(f"no console script {name!r} is installed")
    module, _, attr = matches[0].value.partition(":")
    return module, attr


class NodeProcess:
    """A node run as a real process; stopped with SIGINT, then SIGTERM, then SIGKILL.

    ``entry_point`` is an installed console script name or a ``module:function`` target
    (found on ``pythonpath``), run with this interpreter.
    """

    def __init__(
        self,
        entry_point: str,
        *,
        domain_id: int,
        params: Mapping[str, Any] | None = None,
        args: Sequence[str] = (),
        remaps: Mapping[str, str] | None = None,
        log_dir: str | Path | None = None,
        ros: bool = True,
        pythonpath: Sequence[str | Path] = (),
    ) -> None:
        if ":" in entry_point:
            module, _, attr = entry_point.partition(":")
        else:
            module, attr = _entry_point_target(entry_point)
        code = f"import sys; from {module} import {attr} as main; sys.exit(main())"
        command = [sys.executable, "-c", code, *args]
        ros_args = [a for k, v in (params or {}).items() for a in ("-p", f"{k}:={parameter_text(v)}")]
        ros_args += [a for k, v in (remaps or {}).items() for a in ("-r", f"{k}:={v}")]
        if ros and ros_args:
            command += ["--ros-args", *ros_args]
        self.name = entry_point.replace(":", ".")
        self.command = command
        self.env = ros_environment(domain_id)
        if pythonpath:
            extra = os.pathsep.join(str(p) for p in pythonpath)
            self.env["PYTHONPATH"] = extra + os.pathsep + self.env.get("PYTHONPATH", "")
        folder = Path(log_dir) if log_dir is not None else Path(tempfile.mkdtemp(prefix="holefill-node-"))
        self.log_path = folder / f"{self.name}.log"
        self._process: subprocess.Popen[bytes] | None = None

    def __enter__(self) -> NodeProcess:
        self.start()
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.stop()

    def start(self) -> None:
        """Start the process with its output going to ``log_path``."""
        log = open(self.log_path, "wb")
        self._process = subprocess.Popen(
            self.command, env=self.env, stdout=log, stderr=subprocess.STDOUT, start_new_session=True
        )
        log.close()

    @property
    def returncode(self) -> int | None:
        """Exit code, or ``None`` while the process runs."""
        return None if self._process is None else self._process.poll()

    def alive(self) -> bool:
        """Whether the process is still running."""
        return self._process is not None and self._process.poll() is None

    def output(self) -> str:
        """Everything the process has printed so far."""
        return self.log_path.read_text(errors="replace") if self.log_path.exists() else ""

    def wait_for_output(self, text: str, timeout_s: float) -> bool:
        """Wait until ``text`` appears in the output (False on timeout or early exit)."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if text in self.output():
                return True
            if not self.alive():
                return text in self.output()
            time.sleep(0.05)
        return False

    def stop(self, timeout_s: float = 5.0) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL to the whole process group; the exit code."""
        process = self._process
        if process is None:
            return None
        return stop_process_group(process, timeout_s)


class RosProbe:
    """An rclpy context and node inside the test process, to publish to and listen on nodes."""

    def __init__(self, domain_id: int, name: str = "holefill_probe") -> None:
        self.domain_id = domain_id
        self._name = name
        self._publishers: dict[tuple[str, type], Any] = {}
        self._keep: list[Any] = []

    def __enter__(self) -> RosProbe:
        import rclpy
        from rclpy.context import Context
        from rclpy.executors import SingleThreadedExecutor

        os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
        self.context = Context()
        rclpy.init(context=self.context, domain_id=self.domain_id)
        self.node = rclpy.create_node(self._name, context=self.context)
        self.executor = SingleThreadedExecutor(context=self.context)
        self.executor.add_node(self.node)
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.executor.shutdown()
        self.node.destroy_node()
        self.context.try_shutdown()

    def spin_until(self, predicate: Callable[[], bool], timeout_s: float) -> bool:
        """Spin until ``predicate()`` is true; False on timeout."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            if predicate():
                return True
            self.executor.spin_once(timeout_sec=0.05)
        return predicate()

    def publish(self, topic: str, msg_type: type, msg: Any, qos: Any, *, wait_for_subscribers_s: float = 10.0) -> None:
        """Publish ``msg`` once, after waiting for at least one subscriber to match."""
        key = (topic, msg_type)
        if key not in self._publishers:
            self._publishers[key] = self.node.create_publisher(msg_type, topic, qos)
        publisher = self._publishers[key]
        self.spin_until(lambda: publisher.get_subscription_count() > 0, wait_for_subscribers_s)
        publisher.publish(msg)

    def collector(self, topic: str, msg_type: type, qos: Any) -> list[Any]:
        """Subscribe and return the live list the messages are appended to."""
        received: list[Any] = []
        self._keep.append(self.node.create_subscription(msg_type, topic, received.append, qos))
        return received

    def wait_for(
        self,
        topic: str,
        msg_type: type,
        qos: Any,
        timeout_s: float,
        predicate: Callable[[Any], bool] | None = None,
    ) -> Any:
        """The first message on ``topic`` (matching ``predicate``); TimeoutError otherwise."""
        received = self.collector(topic, msg_type, qos)
        accept = predicate or (lambda _msg: True)
        found: list[Any] = []

        def done() -> bool:
            found.extend(m for m in received if accept(m))
            received.clear()
            return bool(found)

        if not self.spin_until(done, timeout_s):
            raise TimeoutError(f"no message on {topic!r} within {timeout_s} s")
        return found[0]
