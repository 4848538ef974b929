"""Autopilot strategies: chosen from HEARTBEAT, mode encoding, procedures against a scripted peer."""

from __future__ import annotations

import asyncio
import contextlib
import math
from collections.abc import Awaitable, Callable
from typing import Any

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink import mavutil

from gcs.link import (
    STRATEGIES,
    ArduPilotStrategy,
    LinkManager,
    PreconditionFailed,
    Px4Strategy,
    UnknownStrategy,
    Vehicle,
    WrongAutopilot,
    strategy_for,
)
from gcs.link.autopilot import PRESTREAM_MIN_HZ, PRESTREAM_S
from gcs.link.setpoints import VELOCITY_TYPE_MASK, velocity_setpoint
from spacetime.clock import ScaledClock
from tests.test_link_peer import PeerVehicle, ScriptedPeer, free_udp_port, running_peer

_mav = mavutil.mavlink
PX4 = _mav.MAV_AUTOPILOT_PX4
APM = _mav.MAV_AUTOPILOT_ARDUPILOTMEGA
CUSTOM = _mav.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED


def test_velocity_type_mask_is_3527() -> None:
    assert VELOCITY_TYPE_MASK == 3527 == 0x0DC7


def test_registry_keys_match_each_strategys_autopilot() -> None:
    assert set(STRATEGIES) == {PX4, APM}
    for key, cls in STRATEGIES.items():
        assert cls.autopilot == key
        s = strategy_for(key)
        assert isinstance(s, cls)
    unknown = strategy_for(_mav.MAV_AUTOPILOT_GENERIC)
    assert isinstance(unknown, UnknownStrategy) and not isinstance(
        unknown, tuple(STRATEGIES.values())
    )
    assert not unknown.flyable and all(cls.flyable for cls in STRATEGIES.values())


def test_setpoint_timeouts_are_the_firmware_defaults() -> None:
    assert Px4Strategy().setpoint_timeout == 1.0
    assert ArduPilotStrategy().setpoint_timeout == 3.0


@given(st.sampled_from(sorted(Px4Strategy.MODES)))
def test_px4_mode_round_trip(mode: str) -> None:
    s = Px4Strategy()
    cm = s.custom_mode(mode)
    assert s.decode_mode(CUSTOM, cm) == mode
    # the DO_SET_MODE parameters land on the same custom_mode PX4 will report
    _, main, sub = s.set_mode_params(mode)
    assert Px4Strategy.pack(int(main), int(sub)) == cm
    # without the custom-mode flag the number means nothing
    assert s.decode_mode(0, cm) == "UNKNOWN"


@given(st.integers(0, 255), st.integers(0, 255), st.integers(0, 0xFFFF))
def test_px4_decode_never_fails_and_reads_bytes_2_and_3(main: int, sub: int, low: int) -> None:
    s = Px4Strategy()
    cm = Px4Strategy.pack(main, sub) | low  # the low 16 bits are reserved, must not matter
    name = s.decode_mode(CUSTOM, cm)
    assert name == s.decode_mode(CUSTOM, Px4Strategy.pack(main, sub))
    assert Px4Strategy.unpack(cm) == (main, sub)
    if name in Px4Strategy.MODES:
        m, sb = Px4Strategy.MODES[name]
        assert m == main and (sb == sub or m != Px4Strategy.MAIN_AUTO)


@given(st.sampled_from(sorted(ArduPilotStrategy.MODES)))
def test_ardupilot_mode_round_trip(mode: str) -> None:
    s = ArduPilotStrategy()
    assert s.decode_mode(CUSTOM, s.custom_mode(mode)) == mode


def test_named_px4_and_ardupilot_modes() -> None:
    px4, apm = Px4Strategy(), ArduPilotStrategy()
    assert px4.custom_mode("OFFBOARD") == 6 << 16
    assert px4.custom_mode("AUTO.LAND") == (4 << 16) | (6 << 24)
    assert {apm.custom_mode(m) for m in ("GUIDED", "LAND", "RTL", "LOITER", "BRAKE")} == {
        4,
        9,
        6,
        5,
        17,
    }
    with pytest.raises(ValueError, match="unknown mode 'GUIDED'"):
        px4.custom_mode("GUIDED")


def test_velocity_setpoint_fields() -> None:
    from gcs.link import Link

    class _FakeLink:
        mav = _mav.MAVLink(None, 255, 190)

    state = Link("udpin:127.0.0.1:1", clock=ScaledClock(1)).attach(3, "c")
    msg = velocity_setpoint(_FakeLink(), state, (1.0, -2.0, 0.5))  # type: ignore[arg-type]
    assert msg.type_mask == 3527 and msg.coordinate_frame == _mav.MAV_FRAME_LOCAL_NED
    assert (msg.vx, msg.vy, msg.vz) == (1.0, -2.0, 0.5) and msg.target_system == 3
    with_rate = velocity_setpoint(_FakeLink(), state, (0, 0, 0), yaw_rate_rad_s=0.3)  # type: ignore[arg-type]
    assert not with_rate.type_mask & _mav.POSITION_TARGET_TYPEMASK_YAW_RATE_IGNORE
    assert with_rate.yaw_rate == pytest.approx(0.3)
    with pytest.raises(ValueError, match="'c'"):
        velocity_setpoint(_FakeLink(), state, (math.nan, 0, 0))  # type: ignore[arg-type]
    with pytest.raises(ValueError, match=r"shape \(3,\)"):
        velocity_setpoint(_FakeLink(), state, np.zeros((3, 1)))  # type: ignore[arg-type]
    arr = velocity_setpoint(_FakeLink(), state, np.array([0.1, 0.2, 0.3]))  # type: ignore[arg-type]
    assert (arr.vx, arr.vy, arr.vz) == pytest.approx((0.1, 0.2, 0.3))


# -- procedures against the peer ---------------------------------------------------------------
def fly(
    pv: PeerVehicle,
    autopilot: str | None,
    body: Callable[[Vehicle, ScriptedPeer], Awaitable[None]],
) -> None:
    async def main() -> None:
        port = free_udp_port()
        mgr = LinkManager(ScaledClock(10.0))
        veh = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{port}", pv.sysid, autopilot)
        async with mgr, running_peer([pv], connect_to=port) as peer:
            await mgr.wait_connected(10)
            await body(veh, peer)

    asyncio.run(main())


def sent(pv: PeerVehicle, command: int) -> list[Any]:
    return [m for m in pv.received_of("COMMAND_LONG") if m.command == command]


def send_home(peer: ScriptedPeer, pv: PeerVehicle, amsl_m: float) -> None:
    peer.send(
        pv,
        pv.mav.home_position_encode(
            473977418, 85455939, int(amsl_m * 1000), 0, 0, 0, [1, 0, 0, 0], 0, 0, 0
        ),
    )


def test_wrong_autopilot_is_named() -> None:
    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        pass

    with pytest.raises(WrongAutopilot, match=r"'alpha'.*expected autopilot px4.*ardupilot"):
        fly(PeerVehicle(1, autopilot=APM), "px4", body)


def test_px4_arm_takeoff_offboard_land() -> None:
    pv = PeerVehicle(1, autopilot=PX4)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        with pytest.raises(PreconditionFailed, match="not armed"):
            await veh.takeoff(2.0)
        await veh.arm()
        assert veh.state.armed
        send_home(peer, pv, 488.0)
        await veh.wait_until(lambda s: s.home is not None, 5)
        await veh.takeoff(2.0)
        (cmd,) = sent(pv, _mav.MAV_CMD_NAV_TAKEOFF)
        assert cmd.param7 == pytest.approx(490.0)  # AMSL: home + 2 m
        await veh.takeoff(None)
        assert math.isnan(sent(pv, _mav.MAV_CMD_NAV_TAKEOFF)[-1].param7)

        # OFFBOARD refuses without a setpoint stream ...
        with pytest.raises(PreconditionFailed, match="setpoint stream"):
            await veh.start_offboard()
        assert not sent(pv, _mav.MAV_CMD_DO_SET_MODE)

        # ... and switches once the stream has run long enough
        async def stream() -> None:
            while True:
                veh.send_velocity((0.0, 0.0, 0.0))
                await veh.link.clock.sleep(0.1)  # 10 Hz clock

        task = asyncio.create_task(stream())
        try:
            await veh.start_offboard()
            assert veh.state.mode == "OFFBOARD"
            # the mode switch came only after >= 1 s of >= 2 Hz setpoints had reached the peer
            (switch,) = sent(pv, _mav.MAV_CMD_DO_SET_MODE)
            before = pv.received[: pv.received.index(switch)]
            n_before = sum(m.get_type() == "SET_POSITION_TARGET_LOCAL_NED" for m in before)
            assert n_before >= PRESTREAM_S * PRESTREAM_MIN_HZ
            await veh.hold()
            assert veh.state.mode == "AUTO.LOITER"
            await veh.return_to_launch()
            assert veh.state.mode == "AUTO.RTL"
            await veh.land()
            assert veh.state.mode == "AUTO.LAND"
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task
        await veh.disarm()
        assert not veh.state.armed

    fly(pv, "px4", body)


def test_ardupilot_arm_sets_guided_and_takeoff_is_relative() -> None:
    pv = PeerVehicle(2, autopilot=APM)  # custom_mode 0 = STABILIZE

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        assert veh.state.mode == "STABILIZE"
        await veh.arm()
        assert veh.state.mode == "GUIDED" and veh.state.armed
        modes = sent(pv, _mav.MAV_CMD_DO_SET_MODE)
        arms = sent(pv, _mav.MAV_CMD_COMPONENT_ARM_DISARM)
        assert modes[0].param2 == 4 and pv.received.index(modes[0]) < pv.received.index(arms[0])
        await veh.takeoff(1.5)
        assert sent(pv, _mav.MAV_CMD_NAV_TAKEOFF)[0].param7 == pytest.approx(1.5)
        await veh.start_offboard()  # already GUIDED: nothing to send
        assert len(sent(pv, _mav.MAV_CMD_DO_SET_MODE)) == 1
        await veh.hold()
        assert veh.state.mode == "BRAKE"
        await veh.land()
        assert veh.state.mode == "LAND"
        assert veh.setpoint_timeout == 3.0

    fly(pv, "ardupilot", body)


def test_mode_not_shown_by_heartbeat_is_an_error() -> None:
    pv = PeerVehicle(3, autopilot=APM)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        from gcs.link import ModeChangeFailed

        # the peer ACKs but never applies the mode
        peer._apply = lambda v, m: None  # type: ignore[method-assign]
        with pytest.raises(ModeChangeFailed, match=r"'alpha'.*RTL.*STABILIZE"):
            await veh.return_to_launch()

    fly(pv, "ardupilot", body)
