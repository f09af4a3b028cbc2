"""Every src/ package is a real ament_python package that colcon builds for ``ros2 run``."""

from __future__ import annotations

import ast
import os
import shutil
import subprocess
import sys
import xml.etree.ElementTree as ET
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
PACKAGES = sorted(p.parent.name for p in (ROOT / "src").glob("*/package.xml"))


def _console_scripts(package: str) -> list[str]:
    tree = ast.parse((ROOT / "src" / package / "setup.py").read_text())
    for node in ast.walk(tree):
        if isinstance(node, ast.Dict):
            for key, value in zip(node.keys, node.values, strict=True):
                if isinstance(key, ast.Constant) and key.value == "console_scripts":
                    return [ast.literal_eval(e).split("=")[0].strip() for e in value.elts]  # type: ignore[attr-defined]
    return []


def test_the_five_packages_are_laid_out() -> None:
    assert PACKAGES == ["gtsp_solver", "hole_detector", "holefill", "scan_area_planner", "uav_sim_bridge"]
    assert (ROOT / "ros2_ws" / "src").resolve() == (ROOT / "src").resolve()


@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_is_format_3_ament_python(package: str) -> None:
    root = ET.parse(ROOT / "src" / package / "package.xml").getroot()
    assert root.get("format") == "3"
    assert root.findtext("name") == package
    assert root.find("export/build_type").text == "ament_python"  # type: ignore[union-attr]
    assert (ROOT / "src" / package / "resource" / package).is_file()
    assert f"$base/lib/{package}" in (ROOT / "src" / package / "setup.cfg").read_text()


@pytest.mark.parametrize("package", PACKAGES)
def test_package_xml_declares_the_holefill_packages_it_imports(package: str) -> None:
    declared = {e.text for e in ET.parse(ROOT / "src" / package / "package.xml").getroot().iter("exec_depend")}
    imported: set[str] = set()
    for source in (ROOT / "src" / package / package).rglob("*.py"):
        for node in ast.walk(ast.parse(source.read_text())):
            if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
                imported.add(node.module.split(".")[0])
            elif isinstance(node, ast.Import):
                imported.update(alias.name.split(".")[0] for alias in node.names)
    ours = (imported & set(PACKAGES)) - {package}
    assert ours <= declared, f"{package} imports {sorted(ours - declared)} without an exec_depend"


@pytest.mark.slow
def test_colcon_builds_the_workspace_with_scripts_where_ros2_run_looks(tmp_path: Path) -> None:
    colcon = shutil.which("colcon", path=os.pathsep.join([str(Path(sys.executable).parent), os.environ.get("PATH", "")]))
    if colcon is None:
        pytest.skip("colcon is not installed")
    result = subprocess.run(
        [colcon, "build", "--base-paths", str(ROOT / "ros2_ws" / "src"), "--build-base", str(tmp_path / "build"),
         "--install-base", str(tmp_path / "install"), "--event-handlers", "console_direct-"],
        capture_output=True, text=True, timeout=240, cwd=tmp_path,
    )
    assert result.returncode == 0, result.stdout[-3000:] + result.stderr[-3000:]
    for package in PACKAGES:
        share = tmp_path / "install" / package / "share"
        assert (share / "ament_index" / "resource_index" / "packages" / package).is_file()
        assert (share / package / "package.xml").is_file()
        for script in _console_scripts(package):
            assert (tmp_path / "install" / package / "lib" / package / script).is_file(), script
