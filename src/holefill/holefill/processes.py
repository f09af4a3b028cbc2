"""Node processes, written once for the test harness, ``holefill launch`` and the demo."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
from collections.abc import Mapping
from typing import Any

__all__ = ["parameter_text", "ros_environment", "stop_process_group"]


def ros_environment(
    domain_id: int, base: Mapping[str, str] | None = None, *, force_localhost: bool = True
) -> dict[str, str]:
    """Environment of a node process in ``domain_id``, discovering peers on this host only.

    With ``force_localhost=False`` a ``ROS_AUTOMATIC_DISCOVERY_RANGE`` the user set is kept
    (a graph that must reach a companion computer); tests always force LOCALHOST.
    """
    env = dict(os.environ if base is None else base)
    env["ROS_DOMAIN_ID"] = str(domain_id)
    if force_localhost:
        env["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"
    else:
        env.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
    env.setdefault("AMENT_PREFIX_PATH", sys.prefix)
    env["PYTHONUNBUFFERED"] = "1"
    return env


def parameter_text(value: Any) -> str:
    """A value as ``--ros-args -p name:=TEXT`` expects it (YAML: true/false, [a,b])."""
    if isinstance(value, bool):
        return "true" if value else "false"
    if isinstance(value, (list, tuple)):
        return "[" + ",".join(parameter_text(v) for v in value) + "]"
    return str(value)


def stop_process_group(process: subprocess.Popen[bytes], timeout_s: float = 5.0) -> int:
    """SIGINT, then SIGTERM, then SIGKILL to the process group started with it; its exit code."""
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGKILL):
        if process.poll() is not None:
            break
        try:
            os.killpg(process.pid, sig)
        except ProcessLookupError:
            break
        try:
            process.wait(timeout=timeout_s)
        except subprocess.TimeoutExpired:
            continue
    return process.wait()
