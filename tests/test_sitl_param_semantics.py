"""PARAM_SET as the real firmware takes it, and what a stored value then does.

PX4 v1.16 stores and echoes NaN, inf, -1e38, 1e38 and -5 for COM_OF_LOSS_T (recorded,
../shared/golden/README.md); its offboard check then computes
``now < timestamp + static_cast<hrt_abstime>(COM_OF_LOSS_T * 1_s)`` (offboardCheck.cpp), in
which NaN and -1e38 give a window that never closes and 1e38, inf or -5 one that is shut.
ArduPilot's handle_param_set drops NaN and inf without an answer, and GUIDED's timeout is
MAX(GUID_TIMEOUT, 0.1) s (ModeGuided::get_timeout_ms).
"""

from __future__ import annotations

import math
import struct

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from pymavlink import mavutil

from sitl.personality_px4 import px4_loss_window_us
from sitl.testing import as_received, run_for
from tests.test_sitl_vehicle import (
    CUSTOM,
    PX4_CUSTOM_MAIN_MODE_OFFBOARD,
    command,
    failsafe_events,
    fly_offboard,
    lockstep,
    take_off,
    velocity,
)

M = mavutil.mavlink
REAL32 = M.MAV_PARAM_TYPE_REAL32


def _f32(x: float) -> float:
    return float(struct.unpack("<f", struct.pack("<f", x))[0])


def _param_set(f, name: str, value: float) -> list:
    f.take_sent("v")
    f.deliver("v", as_received(M.MAVLink_param_set_message(1, 1, name.encode(), value, REAL32)))
    return [m for m in f.take_sent("v") if m.get_type() == "PARAM_VALUE"]


@pytest.mark.parametrize("value", [math.nan, math.inf, -1e38, 1e38, -5.0])
def test_px4_stores_and_echoes_what_param_set_sends(value: float) -> None:
    f = lockstep("px4")
    (echo,) = _param_set(f, "COM_OF_LOSS_T", value)
    assert echo.param_id == "COM_OF_LOSS_T" and echo.param_type == REAL32
    stored = f["v"].param("COM_OF_LOSS_T")
    if math.isnan(value):
        assert math.isnan(echo.param_value) and math.isnan(stored)
    else:
        assert echo.param_value == _f32(value) == stored


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_ardupilot_drops_a_non_finite_param_set_without_an_answer(value: float) -> None:
    f = lockstep("ardupilot")
    assert _param_set(f, "GUID_TIMEOUT", value) == []
    assert f["v"].param("GUID_TIMEOUT") == 3.0
    (echo,) = _param_set(f, "GUID_TIMEOUT", -1e38)  # finite: stored, however absurd
    assert echo.param_value == _f32(-1e38)


def _offboard_after_stream(f) -> int:
    velocity(f, 0.5, 0.0, 0.0)
    return command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_CUSTOM_MAIN_MODE_OFFBOARD)


@pytest.mark.parametrize("value", [math.nan, -1e38])
def test_px4_with_nan_or_minus_1e38_enters_offboard_and_never_fails_safe(value: float) -> None:
    f = lockstep("px4")
    take_off(f)
    _param_set(f, "COM_OF_LOSS_T", value)
    assert _offboard_after_stream(f) == M.MAV_RESULT_ACCEPTED
    fly_offboard(f, 0.5, 0.5)
    run_for(f, 20.0)  # no setpoint for 20 s: the real offboard check never sees it stale
    assert f["v"].state().mode == "OFFBOARD"
    assert not failsafe_events(f)


@pytest.mark.parametrize("value", [1e38, math.inf, -5.0, 0.0])
def test_px4_with_a_shut_window_refuses_offboard(value: float) -> None:
    f = lockstep("px4")
    take_off(f)
    run_for(f, 2.0)  # over 5 s after boot: a -5 s window does not wrap round
    _param_set(f, "COM_OF_LOSS_T", value)
    assert _offboard_after_stream(f) == M.MAV_RESULT_TEMPORARILY_REJECTED
    assert f["v"].state().mode != "OFFBOARD"


def test_px4_minus_5_wraps_round_in_the_first_5_s_after_boot() -> None:
    f = lockstep("px4")
    assert f["v"].vehicle.personality.setpoint_fresh(1.0, 1.2, {"COM_OF_LOSS_T": -5.0})
    assert not f["v"].vehicle.personality.setpoint_fresh(6.0, 6.2, {"COM_OF_LOSS_T": -5.0})


def test_px4_default_loss_time_still_fails_safe_after_one_second() -> None:
    f = lockstep("px4", params={"COM_OBL_RC_ACT": 4})
    take_off(f)
    assert _offboard_after_stream(f) == M.MAV_RESULT_ACCEPTED
    fly_offboard(f, 0.5, 0.5)
    run_for(f, 0.9)
    assert f["v"].state().mode == "OFFBOARD"
    run_for(f, 0.3)
    assert f["v"].state().mode == "AUTO_LAND"


@given(st.floats(min_value=0.0, max_value=1e6, allow_nan=False))
@example(1.0)
@example(0.5)
def test_px4_loss_window_is_the_float32_product_for_ordinary_values(seconds: float) -> None:
    assert px4_loss_window_us(seconds) == math.trunc(_f32(_f32(seconds) * 1e6))


@given(st.floats(max_value=-1e-6, allow_nan=False, allow_infinity=False))
@example(-5.0)
@example(-1e38)
def test_px4_negative_window_wraps_or_saturates_to_a_huge_unsigned(seconds: float) -> None:
    w = px4_loss_window_us(seconds)
    assert w >= 1 << 63  # never a small positive window: either stale at once or never stale


def test_ardupilot_guided_timeout_has_a_floor_of_a_tenth_of_a_second() -> None:
    f = lockstep("ardupilot", params={"GUID_TIMEOUT": -1.0})
    take_off(f)
    fly_offboard(f, 0.5, 1.0)
    run_for(f, 0.15)  # over 0.1 s without a velocity target: GUIDED stops it
    assert any("setpoint" in e.text for e in failsafe_events(f))
