"""What a reboot does to the simulated autopilot, in lock-step.

One that reboots in the air (a brown-out, ``sim.faults.reboot_at_s``) stops its motors: while
it boots the flight controller runs nothing, no motor output and no telemetry, so the vehicle
falls like any unpowered body and comes back disarmed on the ground in its boot mode (a
simulator that kept the motors spinning through the boot would let it hover instead). After a
reboot, PX4's timers count from the new boot.
"""

from __future__ import annotations

import pytest
from pymavlink import mavutil

from sitl.fleet import Fleet
from sitl.personality_px4 import PX4_CUSTOM_MAIN_MODE_OFFBOARD as PX4_OFFBOARD
from sitl.testing import run_for
from tests.test_sitl_refusals import (  # the autouse fixture fails a test on simulator errors
    events_of,
    lockstep,
    no_simulator_errors,  # noqa: F401
)
from tests.test_sitl_vehicle import CUSTOM, command, failsafe_events, take_off, velocity

M = mavutil.mavlink
REBOOT_AT_S = 6.0  # after the 2 m takeoff (about 4 s)
BOOT_S = 2.0  # sitl.config: the silence after a reboot
G = 9.81
BOOT_MODE = {"px4": "AUTO_LOITER", "ardupilot": "STABILIZE"}


def booted_in_the_air(autopilot: str) -> Fleet:
    f = lockstep(autopilot, faults={"reboot_at_s": REBOOT_AT_S})
    take_off(f)
    now = f["v"].vehicle._last_update
    run_for(f, REBOOT_AT_S - now - 0.05)
    st = f["v"].state()
    assert st.armed and st.position[2] == pytest.approx(-2.0, abs=0.15)
    f.take_sent("v")
    run_for(f, 0.1)
    (e,) = events_of(f, "reboot")
    assert e.time == pytest.approx(REBOOT_AT_S, abs=0.02)
    f.take_sent("v")  # what went out before the reboot, and its "Rebooting"
    return f


def rebooted_and_flying(params: dict[str, float]) -> Fleet:
    """A PX4 vehicle rebooted 10 s into the run, then taken off and sent one zero setpoint."""
    f = lockstep("px4", params=params)
    run_for(f, 10.0)
    assert command(f, M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, 1) == M.MAV_RESULT_ACCEPTED
    run_for(f, BOOT_S + 0.5)
    assert f["v"].vehicle.boot_time > 9.0, "booted again"
    take_off(f)
    velocity(f, 0.0, 0.0, 0.0)
    return f


@pytest.mark.parametrize("autopilot", ["px4", "ardupilot"])
def test_a_vehicle_rebooting_in_the_air_falls_unpowered_and_boots_on_the_ground(
    autopilot: str,
) -> None:
    f = booted_in_the_air(autopilot)
    body = f["v"].vehicle.body
    t0 = f["v"].vehicle._last_update
    z0, vz0 = float(body.pos[2]), float(body.vel[2])
    fall = 0.3
    run_for(f, fall)
    # free fall from where the reboot left it: about the drop in vacuum (drag slows it a little,
    # the physics' step-wise integration adds a few per cent)
    dt = f["v"].vehicle._last_update - t0
    vacuum = vz0 * dt + 0.5 * G * dt * dt
    dropped = float(body.pos[2]) - z0
    assert 0.8 * vacuum < dropped < 1.1 * vacuum
    assert float(body.vel[2]) > 0.8 * G * fall
    run_for(f, 0.6)  # 2 m falls in about 0.64 s
    assert float(body.pos[2]) == pytest.approx(0.0, abs=1e-6), "on the ground while booting"
    assert not f.take_sent("v"), "silent while booting"
    run_for(f, BOOT_S)
    st = f["v"].state()
    assert not st.armed and st.mode == BOOT_MODE[autopilot]
    assert st.position[2] == pytest.approx(0.0, abs=1e-6)
    assert any(m.get_type() == "HEARTBEAT" for m in f.take_sent("v")), "back after the boot"


@pytest.mark.parametrize(("age_s", "accepted"), [(0.2, True), (0.4, False)])
def test_after_a_reboot_offboard_still_wants_a_setpoint_younger_than_com_of_loss_t(
    age_s: float, accepted: bool
) -> None:
    # PX4 compares the setpoint's stamp with the time since boot: a reboot 10 s into the run
    # restarts both, so a setpoint 0.4 s old is stale for a 0.3 s COM_OF_LOSS_T (though younger
    # than the 0.5 s period of a 2 Hz stream) and one 0.2 s old is fresh.
    f = rebooted_and_flying({"COM_OF_LOSS_T": 0.3})
    run_for(f, age_s)
    result = command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD)
    expected = M.MAV_RESULT_ACCEPTED if accepted else M.MAV_RESULT_TEMPORARILY_REJECTED
    assert result == expected
    assert (f["v"].state().mode == "OFFBOARD") is accepted


def test_after_a_reboot_the_offboard_loss_fires_com_of_loss_t_after_the_last_setpoint() -> None:
    f = rebooted_and_flying({"COM_OF_LOSS_T": 1.0, "COM_OBL_RC_ACT": 4})  # 4 = Land
    assert command(f, M.MAV_CMD_DO_SET_MODE, CUSTOM, PX4_OFFBOARD) == M.MAV_RESULT_ACCEPTED
    for _ in range(40):  # 2 s of a 20 Hz stream: no loss while it flows
        velocity(f, 0.0, 0.0, 0.0)
        run_for(f, 0.05)
    assert f["v"].state().mode == "OFFBOARD" and not failsafe_events(f)
    last = f["v"].vehicle.last_setpoint_time
    run_for(f, 0.9)
    assert f["v"].state().mode == "OFFBOARD"
    run_for(f, 0.2)
    assert f["v"].state().mode == "AUTO_LAND"
    (fs,) = failsafe_events(f)
    assert fs.time - last == pytest.approx(1.0, abs=0.02)
