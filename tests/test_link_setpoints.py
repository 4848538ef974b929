"""Velocity setpoints (``gcs.link.setpoints``): what goes on the wire is what was asked for."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from pymavlink import mavutil

from gcs.link.setpoints import (
    VELOCITY_TYPE_MASK,
    VELOCITY_YAW_RATE_TYPE_MASK,
    VelocitySetpoint,
)

_mav = mavutil.mavlink
SPEED = st.floats(-20, 20, allow_nan=False, width=32)


@given(vn=SPEED, ve=SPEED, vd=SPEED, rate=st.none() | SPEED, t_ms=st.integers(0, 2**40))
@example(vn=0.0, ve=0.0, vd=0.0, rate=None, t_ms=2**32)  # the boot clock wraps, never raises
def test_a_setpoint_survives_the_wire(
    vn: float, ve: float, vd: float, rate: float | None, t_ms: int
) -> None:
    sp = VelocitySetpoint.from_ned("alpha", np.array([vn, ve, vd]), rate)
    assert (sp.north_m_s, sp.east_m_s, sp.down_m_s, sp.yaw_rate_rad_s) == (vn, ve, vd, rate)
    sender = _mav.MAVLink(None, 255, 190)
    raw = sp.encode(sender, 7, 1, t_ms).pack(sender)
    got = _mav.MAVLink(None).parse_char(raw)
    assert got.get_type() == "SET_POSITION_TARGET_LOCAL_NED"
    assert (got.target_system, got.target_component) == (7, 1)
    assert got.coordinate_frame == _mav.MAV_FRAME_LOCAL_NED
    assert (got.vx, got.vy, got.vz) == (vn, ve, vd)  # float32 inputs: exact
    assert got.time_boot_ms == t_ms & 0xFFFFFFFF
    # position, acceleration and yaw are always ignored; yaw rate exactly when none is given
    assert got.type_mask == (VELOCITY_TYPE_MASK if rate is None else VELOCITY_YAW_RATE_TYPE_MASK)
    assert bool(got.type_mask & _mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE) == (rate is None)
    assert got.yaw_rate == (0.0 if rate is None else rate)


def test_the_velocity_only_mask_is_3527() -> None:
    assert VELOCITY_TYPE_MASK == 3527
    assert VELOCITY_YAW_RATE_TYPE_MASK == 3527 - _mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE


@pytest.mark.parametrize("bad", [(math.nan, 0, 0), (0, math.inf, 0), (0, 0, -math.inf)])
def test_a_non_finite_velocity_never_becomes_a_setpoint(bad: tuple[float, ...]) -> None:
    with pytest.raises(ValueError, match=r"vehicle 'bravo': non-finite"):
        VelocitySetpoint.from_ned("bravo", bad, None)
