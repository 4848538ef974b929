"""The command request primitive against a scripted peer: accepted, denied, silent, in progress."""

from __future__ import annotations

import asyncio
from collections.abc import Awaitable, Callable
from typing import Any

import pytest
from pymavlink import mavutil

from gcs.link import CommandDenied, CommandPolicy, CommandTimeout, LinkManager, Vehicle
from spacetime.clock import ScaledClock
from tests.test_link_peer import PeerVehicle, ScriptedPeer, free_udp_port, running_peer

_mav = mavutil.mavlink
SPEED = 10.0
FAST = CommandPolicy(timeout=1.0, attempts=3, in_progress_timeout=2.0)


def run_with(pv: PeerVehicle, body: Callable[[Vehicle, ScriptedPeer], Awaitable[None]]) -> None:
    async def main() -> None:
        port = free_udp_port()
        mgr = LinkManager(ScaledClock(SPEED))
        veh = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{port}", pv.sysid)
        async with mgr, running_peer([pv], connect_to=port) as peer:
            await veh.wait_heartbeat(10)
            await body(veh, peer)

    asyncio.run(main())


def commands_of(pv: PeerVehicle, command: int) -> list[Any]:
    return [m for m in pv.received_of("COMMAND_LONG") if m.command == command]


def test_accepted_returns_the_ack() -> None:
    pv = PeerVehicle(1)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        ack = await veh.command(_mav.MAV_CMD_COMPONENT_ARM_DISARM, (1,), policy=FAST)
        assert ack.result == _mav.MAV_RESULT_ACCEPTED
        assert ack.command == _mav.MAV_CMD_COMPONENT_ARM_DISARM
        sent = commands_of(pv, _mav.MAV_CMD_COMPONENT_ARM_DISARM)
        assert len(sent) == 1 and sent[0].confirmation == 0 and sent[0].param1 == 1.0
        assert sent[0].target_system == 1

    run_with(pv, body)


@pytest.mark.parametrize(
    "result",
    [
        _mav.MAV_RESULT_DENIED,
        _mav.MAV_RESULT_FAILED,
        _mav.MAV_RESULT_UNSUPPORTED,
        _mav.MAV_RESULT_TEMPORARILY_REJECTED,
    ],
)
def test_denied_carries_the_result(result: int) -> None:
    pv = PeerVehicle(2, ack_script={_mav.MAV_CMD_NAV_TAKEOFF: [result]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        with pytest.raises(CommandDenied) as err:
            await veh.command(_mav.MAV_CMD_NAV_TAKEOFF, policy=FAST)
        e = err.value
        assert e.result == result and e.command == _mav.MAV_CMD_NAV_TAKEOFF
        assert e.vehicle == "alpha"
        name = _mav.enums["MAV_RESULT"][result].name
        assert name in str(e) and "MAV_CMD_NAV_TAKEOFF" in str(e) and "'alpha'" in str(e)
        assert len(commands_of(pv, _mav.MAV_CMD_NAV_TAKEOFF)) == 1  # a final answer: no retry

    run_with(pv, body)


@pytest.mark.parametrize("attempts", [1, 3])
def test_silence_times_out_after_every_retry(attempts: int) -> None:
    cmd = _mav.MAV_CMD_DO_SET_MODE
    pv = PeerVehicle(3, ack_script={cmd: [None] * 10})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        policy = CommandPolicy(timeout=0.5, attempts=attempts)
        with pytest.raises(CommandTimeout) as err:
            await veh.command(cmd, (1, 4, 0), policy=policy)
        assert err.value.attempts == attempts and "'alpha'" in str(err.value)
        sent = commands_of(pv, cmd)
        assert [m.confirmation for m in sent] == list(range(attempts))

    run_with(pv, body)


def test_retry_succeeds_when_a_later_attempt_is_answered() -> None:
    cmd = _mav.MAV_CMD_COMPONENT_ARM_DISARM
    pv = PeerVehicle(4, ack_script={cmd: [None, _mav.MAV_RESULT_ACCEPTED]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        ack = await veh.command(cmd, (1,), policy=FAST)
        assert ack.result == _mav.MAV_RESULT_ACCEPTED
        assert [m.confirmation for m in commands_of(pv, cmd)] == [0, 1]

    run_with(pv, body)


@pytest.mark.parametrize(
    ("final", "raises"),
    [(_mav.MAV_RESULT_ACCEPTED, None), (_mav.MAV_RESULT_FAILED, CommandDenied)],
)
def test_in_progress_keeps_waiting_for_the_final_answer(final: int, raises: Any) -> None:
    cmd = _mav.MAV_CMD_PREFLIGHT_CALIBRATION
    script: list[int | None] = [_mav.MAV_RESULT_IN_PROGRESS, _mav.MAV_RESULT_IN_PROGRESS, final]
    pv = PeerVehicle(5, ack_script={cmd: script})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        if raises is None:
            ack = await veh.command(cmd, policy=FAST)
            assert ack.result == final
        else:
            with pytest.raises(raises) as err:
                await veh.command(cmd, policy=FAST)
            assert err.value.result == final
        assert len(commands_of(pv, cmd)) == 1  # in progress is not a reason to resend

    run_with(pv, body)


def test_in_progress_then_silence_is_a_timeout_without_resend() -> None:
    cmd = _mav.MAV_CMD_PREFLIGHT_CALIBRATION
    pv = PeerVehicle(6, ack_script={cmd: [_mav.MAV_RESULT_IN_PROGRESS, None]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        with pytest.raises(CommandTimeout):
            await veh.command(cmd, policy=FAST)
        assert len(commands_of(pv, cmd)) == 1

    run_with(pv, body)


def test_ack_for_another_command_or_vehicle_is_ignored() -> None:
    cmd = _mav.MAV_CMD_COMPONENT_ARM_DISARM
    pv = PeerVehicle(7, ack_script={cmd: [None, None, None]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        other = PeerVehicle(8)
        task = asyncio.create_task(veh.command(cmd, (1,), policy=FAST))
        await asyncio.sleep(0.01)
        # right command from the wrong system id, and the wrong command from the right one
        peer.send(
            other, other.mav.command_ack_encode(cmd, _mav.MAV_RESULT_ACCEPTED, 0, 0, 255, 190)
        )
        peer.send(
            pv,
            pv.mav.command_ack_encode(
                _mav.MAV_CMD_NAV_LAND, _mav.MAV_RESULT_ACCEPTED, 0, 0, 255, 190
            ),
        )
        with pytest.raises(CommandTimeout):
            await task

    run_with(pv, body)


def test_set_message_interval_and_request_message() -> None:
    pv = PeerVehicle(9)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        await veh.set_message_interval(_mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED, 50.0)
        await veh.set_message_interval(_mav.MAVLINK_MSG_ID_ATTITUDE, 0)
        sent = commands_of(pv, _mav.MAV_CMD_SET_MESSAGE_INTERVAL)
        assert sent[0].param1 == _mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED
        assert sent[0].param2 == pytest.approx(1e6 / 50.0)
        assert sent[1].param2 == -1.0  # 0 Hz = stop the stream
        with pytest.raises(ValueError, match="alpha"):
            await veh.set_message_interval(_mav.MAVLINK_MSG_ID_ATTITUDE, -5.0)

        async def answer() -> None:
            # the peer answers the request with the message itself, after the ACK
            while not commands_of(pv, _mav.MAV_CMD_REQUEST_MESSAGE):
                await asyncio.sleep(0.005)
            peer.send(
                pv,
                pv.mav.home_position_encode(
                    473977418, 85455939, 488000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0
                ),
            )

        helper = asyncio.create_task(answer())
        msg = await veh.request_message(_mav.MAVLINK_MSG_ID_HOME_POSITION)
        await helper
        assert msg.get_type() == "HOME_POSITION"
        assert veh.state.home is not None
        assert veh.state.home.altitude_amsl_m == pytest.approx(488.0)

    run_with(pv, body)
