"""The SITL parameter set: ranges and PX4's bytewise INT32 encoding."""

from __future__ import annotations

import pytest
from uav_sim_bridge.sitl.errors import SitlError
from uav_sim_bridge.sitl.params import PARAM_TYPE_INT32, PARAM_TYPE_REAL32, ParameterSet


def test_int32_values_travel_bytewise_and_round_trip():
    params = ParameterSet()
    wire = params.encode("COM_OBL_RC_ACT")
    assert wire != 4.0  # bytewise, not a float cast
    assert ParameterSet.decode(wire, PARAM_TYPE_INT32) == 4.0
    assert ParameterSet.decode(params.encode("MPC_XY_VEL_MAX"), PARAM_TYPE_REAL32) == 12.0


def test_set_refuses_unknown_out_of_range_and_fractional_int():
    params = ParameterSet()
    assert params.set("MPC_XY_VEL_MAX", 3.0) and params["MPC_XY_VEL_MAX"] == 3.0
    assert not params.set("MPC_XY_VEL_MAX", 100.0)
    assert not params.set("NO_SUCH_PARAM", 1.0)
    assert not params.set("COM_OBL_RC_ACT", 2.5)
    assert params["MPC_XY_VEL_MAX"] == 3.0
    assert params.name_at(params.index_of("COM_OF_LOSS_T")) == "COM_OF_LOSS_T"
    with pytest.raises(SitlError):
        ParameterSet(overrides={"COM_OF_LOSS_T": -5.0})
