"""The holefill command: every subcommand listed, clear errors, exit codes."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

from holefill.cli import COMMANDS


def _holefill(*args: str) -> subprocess.CompletedProcess[str]:
    return subprocess.run([sys.executable, "-m", "holefill.cli", *args], capture_output=True, text=True, timeout=120)


def test_help_lists_every_subcommand() -> None:
    result = _holefill("--help")
    assert result.returncode == 0
    for name, _ in COMMANDS:
        assert f"    {name}" in result.stdout


def test_detect_missing_file_says_so_and_exits_2(tmp_path: Path) -> None:
    result = _holefill("detect", str(tmp_path / "missing.ply"), "-o", str(tmp_path / "holes.json"))
    assert result.returncode == 2, result.stderr
    assert "missing.ply" in result.stderr and "no such file" in result.stderr
    assert "Traceback" not in result.stderr


def test_detect_garbage_file_is_a_parse_error_not_a_traceback(tmp_path: Path) -> None:
    garbage = tmp_path / "garbage.ply"
    garbage.write_bytes(b"\x89PNG not a cloud at all" * 20)
    result = _holefill("detect", str(garbage), "-o", str(tmp_path / "holes.json"))
    assert result.returncode == 2
    assert "garbage.ply" in result.stderr and "Traceback" not in result.stderr


def test_unknown_subcommand_is_a_usage_error() -> None:
    result = _holefill("teleport")
    assert result.returncode == 2 and "invalid choice" in result.stderr
