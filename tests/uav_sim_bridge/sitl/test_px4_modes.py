"""PX4 custom_mode encoding."""

from __future__ import annotations

import pytest
from uav_sim_bridge.sitl.px4_modes import (
    FlightMode,
    decode_custom_mode,
    encode_custom_mode,
    mode_from_numbers,
)


@pytest.mark.parametrize(("mode", "main", "sub"), [
    (FlightMode.OFFBOARD, 6, 0), (FlightMode.AUTO_MISSION, 4, 4), (FlightMode.AUTO_LOITER, 4, 3),
    (FlightMode.AUTO_LAND, 4, 6), (FlightMode.AUTO_RTL, 4, 5), (FlightMode.POSCTL, 3, 0),
])
def test_custom_mode_is_main_shifted_16_and_sub_shifted_24(mode, main, sub):
    assert mode.custom_mode == (main << 16) | (sub << 24)
    assert decode_custom_mode(mode.custom_mode) is mode


def test_unknown_modes_decode_to_none_and_labels_match_px4():
    assert decode_custom_mode(encode_custom_mode(4, 99)) is None
    assert mode_from_numbers(42, 0) is None
    assert mode_from_numbers(6, 7) is FlightMode.OFFBOARD  # sub mode ignored outside AUTO
    assert FlightMode.AUTO_LOITER.label == "AUTO.LOITER"
    with pytest.raises(ValueError):
        encode_custom_mode(300)
