"""The detector's result as holes.json, in the one format of :mod:`holefill.holes_json`."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from hole_detector.pipeline import HoleSet
from holefill import holes_json

__all__ = ["holes_to_dict", "write_holes_json"]


def holes_to_dict(result: HoleSet) -> dict[str, Any]:
    """The holes.json document of a detection: loops, the parameters chosen, stage timings."""
    return holes_json.holes_to_dict(result.holes, result.params, result.timings_s)


def write_holes_json(path: str | Path, result: HoleSet) -> None:
    """Write a detection to ``path``; read it back with :func:`holefill.holes_json.read_holes_json`."""
    holes_json.write_holes_json(path, result.holes, result.params, result.timings_s)
