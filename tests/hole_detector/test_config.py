"""DetectorConfig validation."""

from __future__ import annotations

import pytest
from hole_detector.config import DetectorConfig
from holefill.errors import ConfigError
from holefill.params import load_config


def test_defaults_are_valid_and_weights_sum_to_one() -> None:
    cfg = DetectorConfig()
    assert cfg.weight_angle + cfg.weight_halfdisc + cfg.weight_shape == pytest.approx(1.0)
    assert cfg.epsilon_m is None and cfg.min_hole_radius_m is None


def test_weights_not_summing_to_one_are_rejected() -> None:
    with pytest.raises(ConfigError, match="sum to 1"):
        DetectorConfig(weight_angle=0.5, weight_halfdisc=0.5, weight_shape=0.5)


def test_negative_epsilon_is_rejected() -> None:
    with pytest.raises(ConfigError, match="epsilon_m"):
        DetectorConfig(epsilon_m=-0.1)


def test_ball_cap_below_k_is_rejected() -> None:
    with pytest.raises(ConfigError, match="max_ball_neighbours"):
        DetectorConfig(k_neighbours=30, max_ball_neighbours=20)


def test_threshold_outside_unit_interval_is_rejected() -> None:
    with pytest.raises(ConfigError, match="probability_threshold"):
        DetectorConfig(probability_threshold=1.5)


def test_overrides_reach_every_field_through_load_config() -> None:
    cfg = load_config(DetectorConfig, overrides=["k_neighbours=12", "epsilon_m=0.05", "exclude_outer_boundaries=false"])
    assert (cfg.k_neighbours, cfg.epsilon_m, cfg.exclude_outer_boundaries) == (12, 0.05, False)


def test_unknown_override_key_is_rejected() -> None:
    with pytest.raises(ConfigError):
        load_config(DetectorConfig, overrides=["k_nieghbours=12"])


def test_unknown_coherence_rule_is_rejected() -> None:
    with pytest.raises(ConfigError, match="coherence_rule"):
        DetectorConfig(coherence_rule="most")


@pytest.mark.parametrize(
    ("field", "value"),
    [("bridge_spacing_factor", -1.0), ("outer_boundary_cosine", 1.5), ("chain_closure_perimeters", float("nan"))],
)
def test_out_of_range_loop_parameters_are_rejected(field: str, value: float) -> None:
    with pytest.raises(ConfigError, match=field):
        DetectorConfig(**{field: value})
