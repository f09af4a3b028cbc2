"""``holefill launch``: the graph it builds and its input checks."""

from __future__ import annotations

from pathlib import Path

import pytest
from holefill.cli import main
from uav_sim_bridge.evaluation.launcher import GRAPH, GraphSettings, graph_nodes


def test_full_graph_with_sitl(tmp_path: Path) -> None:
    nodes = graph_nodes(GraphSettings(cloud=tmp_path / "c.ply", mesh=tmp_path / "m.ply", spawn_m=(1, 2, 0), record=tmp_path / "r"))
    assert [n.name for n in nodes] == [name for name, _ in GRAPH]
    sitl = nodes[0]
    assert sitl.args[:4] == ("--mesh", str(tmp_path / "m.ply"), "--spawn", "1,2,0")
    bridge = next(n for n in nodes if n.name == "mavlink_bridge")
    assert bridge.params["origin_map_m"] == [1, 2, 0]
    assert next(n for n in nodes if n.name == "trajectory").params["start_m"] == [1, 2, 0]
    assert nodes[-1].params["cloud_file"] == str(tmp_path / "c.ply")


def test_external_autopilot_has_no_sitl() -> None:
    nodes = graph_nodes(GraphSettings(cloud=Path("c.ply"), mesh=None, connection="udpin:0.0.0.0:14550"))
    names = [n.name for n in nodes]
    assert "uav_sitl" not in names and "scan_recorder" not in names
    assert next(n for n in nodes if n.name == "mavlink_bridge").params["connection"] == "udpin:0.0.0.0:14550"


def test_every_graph_node_has_a_params_section() -> None:
    text = (Path(__file__).resolve().parents[3] / "ros2_ws" / "params" / "holefill.yaml").read_text()
    for name, _ in GRAPH:
        assert f"\n{name}:\n" in "\n" + text


def test_missing_cloud_exits_2(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["launch", "--cloud", str(tmp_path / "none.ply"), "--mesh", str(tmp_path)]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_free_udp_ports_are_distinct_bindable_and_outside_the_ephemeral_range() -> None:
    import socket

    from uav_sim_bridge.evaluation.launcher import free_udp_ports

    ports = free_udp_ports(3, seed=1)
    assert len(set(ports)) == 3 and all(p < 32768 for p in ports)
    for port in ports:
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as sock:
            sock.bind(("0.0.0.0", port))
