"""End to end against the simulator (``sitl.fleet.Fleet``) over UDP on 127.0.0.1.

A PX4 and an ArduPilot vehicle behind one GCS socket (routed by system id): arm, take off,
fly a velocity setpoint stream in offboard/guided control, land, disarm; the simulator's true
positions must agree with what the link layer reports. Also the parameter protocol and
AUTOPILOT_VERSION against the simulated firmware.
"""

from __future__ import annotations

import asyncio
import contextlib

import numpy as np
import pytest
from pymavlink import mavutil

from gcs.link import LinkManager, Vehicle
from sitl.config import VehicleSim
from sitl.fleet import Fleet, VehicleSpec
from spacetime.clock import ScaledClock
from tests.test_link_peer import free_udp_port

_mav = mavutil.mavlink
pytestmark = pytest.mark.slow
SPEED = 8.0
ALT = 1.5
CRUISE = np.array([0.5, 0.0, 0.0])


def _fleet_and_manager(clock: ScaledClock) -> tuple[Fleet, LinkManager]:
    url = f"udpin:127.0.0.1:{free_udp_port()}"
    specs = [
        VehicleSpec("alpha", "px4", 1, url, (0.0, 0.0), VehicleSim(local_port=free_udp_port())),
        VehicleSpec(
            "bravo", "ardupilot", 2, url, (0.0, 2.0), VehicleSim(local_port=free_udp_port())
        ),
    ]
    mgr = LinkManager(clock)
    for s in specs:
        mgr.add_vehicle(s.name, s.link, s.sysid, s.autopilot)
    return Fleet(specs, clock=clock), mgr


async def _mission(veh: Vehicle) -> tuple[np.ndarray, np.ndarray]:
    """Arm, take off, 2 s of velocity setpoints north, land; (position before, after cruise)."""
    clock = veh.link.clock
    await veh.wait_until(lambda s: s.position is not None and s.home is not None, 10)
    await veh.arm()
    await veh.takeoff(ALT)
    assert await veh.wait_until(
        lambda s: s.position is not None and -s.position.position[2] > 0.85 * ALT, 30
    ), f"{veh.name} did not climb"
    streaming = True

    async def stream() -> None:
        # well above the autopilot's need: 1 / setpoint_timeout, and PX4's 2 Hz floor
        period = min(0.05, veh.setpoint_timeout / 10)
        while streaming:
            veh.send_velocity(CRUISE if veh.state.mode in ("OFFBOARD", "GUIDED") else (0, 0, 0))
            await clock.sleep(period)

    task = asyncio.create_task(stream())
    try:
        await veh.start_offboard()
        assert veh.state.position is not None
        before = veh.state.position.position.copy()
        await clock.sleep(2.0)
        after = veh.state.position.position.copy()
        await veh.land()
    finally:
        streaming = False
        with contextlib.suppress(asyncio.CancelledError):
            await task
    assert await veh.wait_until(lambda s: s.landed, 60), f"{veh.name} did not land"
    if veh.state.armed:  # ArduPilot disarms itself on landing; PX4 after a delay
        await veh.disarm()
    assert not veh.state.armed
    return before, after


def test_px4_and_ardupilot_fly_arm_takeoff_offboard_land() -> None:
    async def main() -> None:
        clock = ScaledClock(SPEED)
        fleet, mgr = _fleet_and_manager(clock)
        with fleet:
            async with mgr:
                await mgr.wait_connected(10)
                alpha, bravo = mgr.vehicle("alpha"), mgr.vehicle("bravo")
                assert alpha.strategy.name == "px4" and bravo.strategy.name == "ardupilot"
                results = await asyncio.gather(_mission(alpha), _mission(bravo))
                truth = fleet.true_poses()
                for veh, (before, after) in zip((alpha, bravo), results, strict=True):
                    moved = after - before
                    # 2 s at 0.5 m/s north, allowing for acceleration: north, not east, level
                    assert 0.4 < moved[0] < 1.2, (veh.name, moved)
                    assert abs(moved[1]) < 0.2 and abs(moved[2]) < 0.3, (veh.name, moved)
                    assert veh.state.landed and not veh.state.armed
                    assert veh.state.position is not None
                    # in the vehicle's own frame, which starts where it booted (a GPS EKF)
                    true_pos = fleet[veh.name].vehicle.to_local(truth[veh.name][0])
                    assert np.allclose(veh.state.position.position, true_pos, atol=0.3)
                    assert veh.state.stats.received > 100 and veh.state.stats.loss_pct < 1.0

    asyncio.run(main())


def test_parameters_and_version_against_the_simulator() -> None:
    async def main() -> None:
        clock = ScaledClock(SPEED)
        fleet, mgr = _fleet_and_manager(clock)
        with fleet:
            async with mgr:
                await mgr.wait_connected(10)
                for name, param, timeout_param in (
                    ("alpha", "COM_OBL_RC_ACT", "COM_OF_LOSS_T"),
                    ("bravo", "FS_GCS_ENABLE", "GUID_TIMEOUT"),
                ):
                    veh = mgr.vehicle(name)
                    seen: list[int] = []

                    def progress(n: int, total: int, seen: list[int] = seen) -> None:
                        seen.append(n)

                    params = await veh.param_list(progress=progress)
                    assert param in params and timeout_param in params
                    assert seen[-1] == len(params)
                    old = params[param].value
                    new = 1 if old != 1 else 2
                    got = await veh.param_set(param, new)
                    assert got.value == new and isinstance(got.value, int)
                    # the simulated firmware really holds the integer (no bytewise mix-up)
                    assert fleet[name].param(param) == new
                    t = await veh.strategy.refresh_setpoint_timeout(veh.link, veh.state)
                    assert t == pytest.approx(float(params[timeout_param].value))
                    await veh.request_message(_mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION)
                    assert veh.state.version is not None
                    assert veh.state.version.firmware.count(".") == 2

    asyncio.run(main())


@pytest.mark.parametrize("same_key", [True, False])
def test_signed_link_against_a_signing_vehicle(same_key: bool) -> None:
    from gcs.config.signing import SigningKey
    from gcs.link import CommandPolicy, CommandTimeout

    secret = bytes(range(32))
    ours = SigningKey(secret if same_key else bytes(range(1, 33)))

    async def main() -> None:
        clock = ScaledClock(SPEED)
        url = f"udpin:127.0.0.1:{free_udp_port()}"
        sim = VehicleSim(local_port=free_udp_port(), signing_key="hex:" + secret.hex())
        fleet = Fleet([VehicleSpec("alpha", "px4", 1, url, (0.0, 0.0), sim)], clock=clock)
        mgr = LinkManager(clock)
        veh = mgr.add_vehicle("alpha", url, 1, "px4")
        with fleet:
            async with mgr:
                mgr.enable_signing(ours)
                heard = await veh.wait_until(lambda s: s.heartbeat is not None, 3.0)
                link = veh.link
                if same_key:
                    assert heard and link.bad_signatures == 0
                    await veh.arm()  # the vehicle took our signed command
                    assert veh.state.armed
                else:
                    # its packets fail our check, so its address is never pinned and nothing
                    # of ours ever reaches it (a GCS talks only to vehicles it authenticated)
                    assert not heard and link.bad_signatures > 0
                    assert link.peers is not None and link.peers.address == {}
                    with pytest.raises(CommandTimeout):
                        await veh.command(
                            _mav.MAV_CMD_COMPONENT_ARM_DISARM,
                            (1,),
                            policy=CommandPolicy(timeout=0.5, attempts=2),
                        )
                    assert not fleet["alpha"].state().armed
                    assert fleet["alpha"].signing_rejected == 0

    asyncio.run(main())
