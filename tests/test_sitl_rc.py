"""The safety pilot's transmitter (``sim.rc``) as each firmware takes it, in lock-step.

A mode switch hands the vehicle to the pilot (PX4 Position, ArduPilot Loiter). Moving the sticks
takes over only where the firmware lets it: PX4 per ``COM_RC_OVERRIDE`` (bit 0 the auto modes,
bit 1 Offboard), ArduPilot never in Guided. The kill switch stops the motors. A lost
transmitter runs PX4's ``NAV_RCL_ACT`` after ``COM_RC_LOSS_T`` (unless ``COM_RC_IN_MODE`` takes
no RC or ``COM_RCL_EXCEPT`` bit 2 exempts Offboard) and ArduPilot's ``FS_THR_ENABLE`` after its
1 s RC timeout (unless ``FS_OPTIONS`` bit 2 lets Guided continue); once, and only when armed.
"""

from __future__ import annotations

import pytest
from pymavlink import mavutil

from sitl.fleet import Fleet
from sitl.personality_px4 import PX4_CUSTOM_MAIN_MODE_OFFBOARD as PX4_OFFBOARD
from sitl.personality_px4 import PX4_CUSTOM_MAIN_MODE_POSCTL as PX4_POSCTL
from sitl.testing import run_for
from tests.test_sitl_refusals import (  # the autouse fixture fails a test on simulator errors
    events_of,
    lockstep,
    no_simulator_errors,  # noqa: F401
)
from tests.test_sitl_vehicle import CUSTOM, command, failsafe_events, take_off, velocity

M = mavutil.mavlink
AT_S = 6.0  # the pilot acts 6 s into the run: after the 2 m takeoff (about 4 s)
PX4_RC = {"COM_RC_IN_MODE": 0}  # a transmitter is the manual control (SITL's default is 1)
PILOT_MODE = {"px4": "POSCTL", "ardupilot": "LOITER"}
BOTH = ["px4", "ardupilot"]


def rc_vehicle(autopilot: str, params: dict | None = None, **rc: float) -> Fleet:
    base = dict(PX4_RC) if autopilot == "px4" else {}
    return lockstep(autopilot, params={**base, **(params or {})}, rc=rc)


def until(f: Fleet, t: float) -> None:
    """Run the lock-step fleet to sim time ``t``."""
    now = f["v"].vehicle._last_update
    assert now <= t, f"already at {now:.2f} s, past {t:.2f} s"
    run_for(f, t - now)


def into_offboard(f: Fleet) -> None:
    velocity(f, 0.0, 0.0, 0.0)
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD) == M.MAV_RESULT_ACCEPTED


def hover_offboard(f: Fleet, t: float) -> None:
    """Hold a zero-velocity Offboard stream at 20 Hz up to sim time ``t``."""
    while f["v"].vehicle._last_update < t - 1e-9:
        velocity(f, 0.0, 0.0, 0.0)
        run_for(f, 0.05)


# -- the mode switch ---------------------------------------------------------------------------
@pytest.mark.parametrize("autopilot", BOTH)
def test_the_mode_switch_hands_the_flying_vehicle_to_the_pilot_at_its_time(autopilot: str) -> None:
    f = rc_vehicle(autopilot, mode_switch_at_s=AT_S)
    take_off(f)
    until(f, AT_S - 0.05)
    before = f["v"].state().mode
    assert before != PILOT_MODE[autopilot]
    until(f, AT_S + 0.05)
    st = f["v"].state()
    assert st.mode == PILOT_MODE[autopilot] and st.armed
    (e,) = [e for e in events_of(f, "mode") if "RC" in e.text]
    assert e.text == f"mode {PILOT_MODE[autopilot]} (RC mode switch)"
    assert e.time == pytest.approx(AT_S, abs=0.02)


@pytest.mark.parametrize("autopilot", BOTH)
def test_the_pilot_is_ignored_while_the_vehicle_is_disarmed(autopilot: str) -> None:
    # the transmitter's actions reach an armed vehicle's failsafe checks only
    f = rc_vehicle(autopilot, mode_switch_at_s=1.0, kill_at_s=1.0, loss_at_s=1.0)
    before = f["v"].state().mode
    run_for(f, 4.0)
    st = f["v"].state()
    assert st.mode == before and not st.armed
    assert not failsafe_events(f) and not events_of(f, "rc")


# -- the sticks --------------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("override", "takes_over"),
    [(0, False), (1, False), (2, True), (3, True)],  # bit 1: Offboard may be overridden
)
def test_px4_sticks_leave_offboard_only_with_com_rc_override_bit_1(
    override: int, takes_over: bool
) -> None:
    f = rc_vehicle("px4", {"COM_RC_OVERRIDE": override}, sticks_at_s=AT_S)
    take_off(f)
    into_offboard(f)
    hover_offboard(f, AT_S + 0.5)
    st = f["v"].state()
    assert st.mode == ("POSCTL" if takes_over else "OFFBOARD") and st.armed
    said = [e.text for e in events_of(f, "mode") if "RC" in e.text]
    assert said == (["mode POSCTL (RC stick override)"] if takes_over else [])


@pytest.mark.parametrize(
    ("override", "takes_over"),
    [(0, False), (1, True), (2, False), (3, True)],  # bit 0: the auto modes
)
def test_px4_sticks_leave_an_auto_mode_only_with_com_rc_override_bit_0(
    override: int, takes_over: bool
) -> None:
    f = rc_vehicle("px4", {"COM_RC_OVERRIDE": override}, sticks_at_s=AT_S)
    take_off(f)
    until(f, AT_S - 0.05)
    auto = f["v"].state().mode
    assert auto.startswith("AUTO_")
    until(f, AT_S + 0.1)
    assert f["v"].state().mode == ("POSCTL" if takes_over else auto)


def test_ardupilot_ignores_the_sticks_in_guided() -> None:
    f = rc_vehicle("ardupilot", sticks_at_s=AT_S)
    take_off(f)
    until(f, AT_S + 0.5)
    st = f["v"].state()
    assert st.mode == "GUIDED" and st.armed
    assert not [e for e in events_of(f, "mode") if "RC" in e.text]


# -- the kill switch ---------------------------------------------------------------------------
@pytest.mark.parametrize("autopilot", BOTH)
def test_the_kill_switch_stops_the_motors_and_the_vehicle_falls(autopilot: str) -> None:
    f = rc_vehicle(autopilot, kill_at_s=AT_S)
    take_off(f)
    until(f, AT_S - 0.05)
    assert f["v"].state().armed
    until(f, AT_S + 0.3)
    st = f["v"].state()
    assert not st.armed
    # unpowered: falling faster than any commanded descent, and still in the air
    assert st.position[2] < -1.0 and st.velocity[2] > 1.5
    (e,) = events_of(f, "rc")
    assert e.text == "Kill switch engaged" and e.severity == M.MAV_SEVERITY_CRITICAL
    (d,) = events_of(f, "disarmed")
    assert d.text == "Disarmed (kill switch)"
    until(f, AT_S + 3.0)
    assert f["v"].state().position[2] == pytest.approx(0.0, abs=1e-6)


# -- a lost transmitter ------------------------------------------------------------------------
@pytest.mark.parametrize(
    ("autopilot", "params", "delay_s", "mode"),
    [
        ("px4", {"NAV_RCL_ACT": 2, "COM_RC_LOSS_T": 0.5}, 0.5, "AUTO_RTL"),
        ("px4", {"NAV_RCL_ACT": 3, "COM_RC_LOSS_T": 2.0}, 2.0, "AUTO_LAND"),
        ("px4", {"NAV_RCL_ACT": 1, "COM_RC_LOSS_T": 1.0}, 1.0, "AUTO_LOITER"),
        ("ardupilot", {"FS_THR_ENABLE": 1}, 1.0, "RTL"),
        ("ardupilot", {"FS_THR_ENABLE": 3}, 1.0, "LAND"),
    ],
)
def test_rc_loss_runs_the_firmwares_action_after_its_timeout_once(
    autopilot: str, params: dict, delay_s: float, mode: str
) -> None:
    f = rc_vehicle(autopilot, params, loss_at_s=AT_S)
    take_off(f)
    if autopilot == "px4" and mode == "AUTO_LOITER":
        # Hold would not show from a hover in Hold: fly Position first
        assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_POSCTL) == M.MAV_RESULT_ACCEPTED
    until(f, AT_S + 0.05)
    (lost,) = events_of(f, "rc")
    assert lost.text == "Manual control lost" and lost.severity == M.MAV_SEVERITY_WARNING
    assert not failsafe_events(f)
    until(f, AT_S + delay_s - 0.05)
    assert not failsafe_events(f), "not before the timeout"
    until(f, AT_S + delay_s + 0.05)
    (fs,) = failsafe_events(f)
    assert fs.text.startswith("Failsafe: RC lost: ")
    assert lost.time == pytest.approx(AT_S, abs=0.05)
    assert fs.time - lost.time == pytest.approx(delay_s, abs=0.02)
    assert f["v"].state().mode == mode
    until(f, AT_S + delay_s + 2.0)
    assert len(failsafe_events(f)) == 1, "the loss acts once"


@pytest.mark.parametrize("act", [5, 6])  # Terminate, Disarm
def test_px4_rc_loss_terminate_or_disarm_stops_the_motors_in_the_air(act: int) -> None:
    f = rc_vehicle("px4", {"NAV_RCL_ACT": act, "COM_RC_LOSS_T": 0.5}, loss_at_s=AT_S)
    take_off(f)
    until(f, AT_S + 0.6)
    assert not f["v"].state().armed
    assert [e.text for e in events_of(f, "disarmed")] == [
        f"Disarmed (failsafe {'terminate' if act == 5 else 'disarm'})"
    ]


@pytest.mark.parametrize(
    ("autopilot", "params"),
    [
        ("px4", {"COM_RC_IN_MODE": 1}),  # MAVLink only: the transmitter is not manual control
        ("px4", {"COM_RC_IN_MODE": 4}),  # manual control off
        ("ardupilot", {"FS_THR_ENABLE": 0}),
    ],
)
def test_rc_loss_does_nothing_where_rc_is_not_used(autopilot: str, params: dict) -> None:
    f = rc_vehicle(autopilot, params, loss_at_s=AT_S)
    take_off(f)
    before = f["v"].state().mode
    until(f, AT_S + 3.0)
    assert not failsafe_events(f)
    st = f["v"].state()
    assert st.mode == before and st.armed


@pytest.mark.parametrize("exempt", [False, True])
def test_px4_com_rcl_except_bit_2_lets_offboard_fly_on_without_rc(exempt: bool) -> None:
    params = {"NAV_RCL_ACT": 3, "COM_RC_LOSS_T": 0.5, "COM_RCL_EXCEPT": 4 if exempt else 0}
    f = rc_vehicle("px4", params, loss_at_s=AT_S)
    take_off(f)
    into_offboard(f)
    hover_offboard(f, AT_S + 1.5)
    st = f["v"].state()
    assert st.mode == ("OFFBOARD" if exempt else "AUTO_LAND")
    assert bool(failsafe_events(f)) is not exempt


@pytest.mark.parametrize("exempt", [False, True])
def test_ardupilot_fs_options_bit_2_lets_guided_fly_on_without_rc(exempt: bool) -> None:
    params = {"FS_THR_ENABLE": 3, "FS_OPTIONS": 16 | (4 if exempt else 0)}
    f = rc_vehicle("ardupilot", params, loss_at_s=AT_S)
    take_off(f)
    until(f, AT_S + 1.5)
    assert f["v"].state().mode == ("GUIDED" if exempt else "LAND")
    assert bool(failsafe_events(f)) is not exempt
