"""Start and stop the node graph as separate processes (for machines without ``ros2 launch``).

Every node runs with this interpreter (the venv's) from its console-script entry point, in
one ``ROS_DOMAIN_ID`` (claimed for the graph's life, :mod:`holefill.ros_domain`), with the shared parameter YAML (``--params-file``) plus per-node
overrides, its node name remapped to the YAML key, and its output in ``LOG_DIR/NAME.log``.
Teardown sends SIGINT, then SIGTERM, then SIGKILL to each node's own process group.
"""

from __future__ import annotations

import os
import subprocess
import sys
import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from importlib.metadata import entry_points
from pathlib import Path
from types import TracebackType
from typing import Any

from holefill.errors import DomainInUseError
from holefill.processes import parameter_text, ros_environment, stop_process_group
from holefill.ros_domain import DomainClaim

from uav_sim_bridge.evaluation.errors import GraphError

__all__ = ["NodeSpec", "ProcessGraph", "default_params_file", "graph_environment"]


def default_params_file() -> Path:
    """``ros2_ws/params/holefill.yaml`` of this checkout: the one parameter table of the graph."""
    here = Path(__file__).resolve()
    for parent in here.parents:
        candidate = parent / "ros2_ws" / "params" / "holefill.yaml"
        if candidate.is_file():
            return candidate
    raise GraphError("cannot find ros2_ws/params/holefill.yaml above " + str(here))


def graph_environment(domain_id: int) -> dict[str, str]:
    """Environment of a node process: its domain, discovery on this host unless the user chose otherwise."""
    return ros_environment(domain_id, force_localhost=False)


def _console_target(script: str) -> tuple[str, str]:
    for ep in entry_points(group="console_scripts"):
        if ep.name == script:
            module, _, attr = ep.value.partition(":")
            return module, attr
    raise GraphError(f"no console script {script!r} is installed (is its package pip-installed?)")


@dataclass(frozen=True)
class NodeSpec:
    """One node process: console script, node name (= YAML key), overrides, extra CLI args."""

    name: str
    script: str
    params: Mapping[str, Any] = field(default_factory=dict)
    args: Sequence[str] = ()
    ros: bool = True

    def command(self, params_file: Path | None) -> list[str]:
        """The argv that runs this node with this interpreter."""
        module, attr = _console_target(self.script)
        code = f"import sys; from {module} import {attr} as main; sys.exit(main())"
        argv = [sys.executable, "-c", code, *self.args]
        if self.ros:
            argv += ["--ros-args", "-r", f"__node:={self.name}"]
            if params_file is not None:
                argv += ["--params-file", str(params_file)]
            for key, value in self.params.items():
                argv += ["-p", f"{key}:={parameter_text(value)}"]
        return argv


class ProcessGraph:
    """The running graph; a context manager that always stops every process it started."""

    def __init__(
        self,
        nodes: Sequence[NodeSpec],
        *,
        domain_id: int,
        log_dir: str | Path,
        params_file: Path | None = None,
    ) -> None:
        names = [n.name for n in nodes]
        if len(set(names)) != len(names):
            raise GraphError(f"node names must be unique, got {names}")
        self.nodes = {n.name: n for n in nodes}
        self.domain_id = domain_id
        self.log_dir = Path(log_dir)
        self.params_file = params_file
        self._procs: dict[str, subprocess.Popen[bytes]] = {}
        self._claim = DomainClaim(domain_id)

    def __enter__(self) -> ProcessGraph:
        try:
            self._claim.acquire()
        except DomainInUseError as exc:
            raise GraphError(str(exc)) from None
        try:
            for name in self.nodes:
                self.start(name)
        except BaseException:
            self.stop_all()
            self._claim.release()
            raise
        return self

    def __exit__(self, exc_type: type[BaseException] | None, exc: BaseException | None, tb: TracebackType | None) -> None:
        self.stop_all()
        self._claim.release()

    def log_path(self, name: str) -> Path:
        """Where the node's stdout and stderr go."""
        return self.log_dir / f"{name}.log"

    def start(self, name: str, spec: NodeSpec | None = None) -> None:
        """Start (or restart with a new spec) one node."""
        if spec is not None:
            self.nodes[name] = spec
        if name in self._procs and self._procs[name].poll() is None:
            raise GraphError(f"node {name} is already running")
        self.log_dir.mkdir(parents=True, exist_ok=True)
        command = self.nodes[name].command(self.params_file)
        with self.log_path(name).open("ab") as log:
            log.write(("$ " + " ".join(command) + "\n").encode())
            log.flush()
            self._procs[name] = subprocess.Popen(
                command, env=graph_environment(self.domain_id), stdout=log, stderr=subprocess.STDOUT,
                stdin=subprocess.DEVNULL, start_new_session=True,
            )

    def alive(self, name: str) -> bool:
        """Whether the node's process runs."""
        proc = self._procs.get(name)
        return proc is not None and proc.poll() is None

    def cpu_seconds(self, name: str) -> float:
        """CPU time (user + system, s) the node's process has used so far; 0 when it does not run."""
        proc = self._procs.get(name)
        if proc is None or proc.poll() is not None:
            return 0.0
        try:
            fields = Path(f"/proc/{proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        except OSError:
            return 0.0
        return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")

    def check(self) -> None:
        """Raise :class:`GraphError` naming any node that died, with the end of its log."""
        for name, proc in self._procs.items():
            code = proc.poll()
            if code is not None:
                tail = self.log_tail(name)
                raise GraphError(f"node {name} exited with code {code}; end of {self.log_path(name)}:\n{tail}")

    def log_tail(self, name: str, lines: int = 15) -> str:
        """The last lines a node printed."""
        path = self.log_path(name)
        if not path.exists():
            return ""
        return "\n".join(path.read_text(errors="replace").splitlines()[-lines:])

    def stop(self, name: str, timeout_s: float = 8.0) -> int | None:
        """SIGINT, then SIGTERM, then SIGKILL to the node's process group; its exit code."""
        proc = self._procs.pop(name, None)
        if proc is None:
            return None
        return stop_process_group(proc, timeout_s)

    def stop_all(self) -> None:
        """Stop every node, the last started first."""
        for name in reversed(list(self._procs)):
            self.stop(name)

    def wait(self, poll_s: float = 0.5) -> None:
        """Block until a node dies (raises) or the user interrupts."""
        while True:
            self.check()
            time.sleep(poll_s)
