"""Validated parameter tables: YAML, --set overrides, nested keys, ROS parameters."""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

import pytest
from holefill.errors import ConfigError
from holefill.params import config_to_dict, declare_config, load_config, parse_overrides


@dataclass(frozen=True)
class Sensor:
    fov_deg: float = 90.0

    def __post_init__(self) -> None:
        if not 0 < self.fov_deg <= 360:
            raise ValueError(f"fov_deg must be in (0, 360], got {self.fov_deg}")


@dataclass(frozen=True)
class Config:
    k: int = 10
    epsilon_m: float | None = None
    weights: tuple[float, float, float] = (0.5, 0.5, 0.0)
    mode: str = "fast"
    sensor: Sensor = field(default_factory=Sensor)


def test_overrides_are_yaml_typed() -> None:
    assert parse_overrides(["a=1", "b=0.5", "c=[1, 2]", "d=text", "e=true", "f="]) == {
        "a": 1, "b": 0.5, "c": [1, 2], "d": "text", "e": True, "f": None}


def test_yaml_then_overrides_with_ros_nesting(tmp_path: Path) -> None:
    yaml_file = tmp_path / "p.yaml"
    yaml_file.write_text("detector:\n  ros__parameters:\n    k: 31\n    sensor:\n      fov_deg: 70\n")
    config = load_config(Config, yaml_path=yaml_file, section="detector", overrides=["epsilon_m=0.1", "weights=[1,0,0]"])
    assert config == Config(k=31, epsilon_m=0.1, weights=(1.0, 0.0, 0.0), sensor=Sensor(fov_deg=70.0))
    assert config_to_dict(config)["weights"] == [1.0, 0.0, 0.0]


@pytest.mark.parametrize(
    ("override", "message"),
    [("kk=3", "unknown parameter"), ("k=1.5", "expected an integer"), ("sensor.fov_deg=-1", "fov_deg must be"),
     ("weights=[1,2]", "expected 3 values"), ("k", "key=value"), ("mode=3", "expected a string")],
)
def test_bad_values_name_the_key(override: str, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        load_config(Config, overrides=[override])


def test_missing_yaml_file_is_a_config_error(tmp_path: Path) -> None:
    with pytest.raises(ConfigError, match="cannot read"):
        load_config(Config, yaml_path=tmp_path / "none.yaml")


def test_declare_config_reads_ros_parameter_overrides(ros_domain: int) -> None:
    import rclpy
    from rclpy.context import Context
    from rclpy.parameter import Parameter

    context = Context()
    rclpy.init(context=context, domain_id=ros_domain)
    try:
        node = rclpy.create_node(
            "params_test", context=context,
            parameter_overrides=[Parameter("k", value=7), Parameter("sensor.fov_deg", value=60)],
        )
        config = declare_config(node, Config)
        assert config.k == 7 and config.sensor.fov_deg == 60.0 and config.epsilon_m is None
        assert node.get_parameter("weights").value == [0.5, 0.5, 0.0]
        node.destroy_node()
    finally:
        context.try_shutdown()
