"""Which COMMAND_ACK answers a request: only one addressed to this GCS, one request at a time.

A COMMAND_ACK names the command but not the request, so two things keep one request from taking
another's answer: the ACK's target system and component (another ground station on the same
vehicle gets ACKs of its own), and one request per command id in flight per vehicle.
"""

from __future__ import annotations

import asyncio
from typing import Any

import pytest
from pymavlink import mavutil

from gcs.link import CommandDenied, CommandTimeout, Vehicle
from tests.test_link_commands import FAST, commands_of, run_with
from tests.test_link_peer import PeerVehicle, ScriptedPeer

_mav = mavutil.mavlink
ARM = _mav.MAV_CMD_COMPONENT_ARM_DISARM


async def _when_sent(pv: PeerVehicle, command: int, count: int) -> None:
    while len(commands_of(pv, command)) < count:
        await asyncio.sleep(0.005)


@pytest.mark.parametrize(
    ("target_system", "target_component"),
    [(254, 190), (255, 1), (254, 1)],
    ids=["other-system", "other-component", "both-other"],
)
def test_an_ack_addressed_to_another_ground_station_is_not_ours(
    target_system: int, target_component: int
) -> None:
    pv = PeerVehicle(11, ack_script={ARM: [None, None, None]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        assert (veh.link.source_system, veh.link.source_component) == (255, 190)
        task = asyncio.create_task(veh.command(ARM, (1,), policy=FAST))
        await _when_sent(pv, ARM, 1)
        # the right vehicle, the right command, accepted: but for someone else's request
        peer.send(
            pv,
            pv.mav.command_ack_encode(
                ARM, _mav.MAV_RESULT_ACCEPTED, 0, 0, target_system, target_component
            ),
        )
        with pytest.raises(CommandTimeout):
            await task

    run_with(pv, body)


def test_an_ack_for_us_after_one_for_another_station_is_taken() -> None:
    pv = PeerVehicle(12, ack_script={ARM: [None, None, None]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        task = asyncio.create_task(veh.command(ARM, (1,), policy=FAST))
        await _when_sent(pv, ARM, 1)
        peer.send(pv, pv.mav.command_ack_encode(ARM, _mav.MAV_RESULT_DENIED, 0, 0, 254, 190))
        peer.send(pv, pv.mav.command_ack_encode(ARM, _mav.MAV_RESULT_ACCEPTED, 0, 0, 255, 190))
        ack = await task
        assert ack.result == _mav.MAV_RESULT_ACCEPTED
        assert (ack.target_system, ack.target_component) == (255, 190)

    run_with(pv, body)


def test_an_ack_without_target_fields_is_taken() -> None:
    # MAVLink 1 senders and some firmwares leave the extension fields at zero
    pv = PeerVehicle(13, ack_script={ARM: [None, None, None]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        task = asyncio.create_task(veh.command(ARM, (1,), policy=FAST))
        await _when_sent(pv, ARM, 1)
        peer.send(pv, pv.mav.command_ack_encode(ARM, _mav.MAV_RESULT_ACCEPTED, 0, 0, 0, 0))
        assert (await task).result == _mav.MAV_RESULT_ACCEPTED

    run_with(pv, body)


def test_concurrent_identical_commands_each_get_their_own_answer() -> None:
    # the first copy is denied, the second accepted: each request must see its own verdict
    pv = PeerVehicle(14, ack_script={ARM: [_mav.MAV_RESULT_DENIED, _mav.MAV_RESULT_ACCEPTED]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        results: list[Any] = await asyncio.gather(
            veh.command(ARM, (1,), policy=FAST),
            veh.command(ARM, (1,), policy=FAST),
            return_exceptions=True,
        )
        denied = [r for r in results if isinstance(r, CommandDenied)]
        accepted = [r for r in results if not isinstance(r, BaseException)]
        assert len(denied) == 1 and denied[0].result == _mav.MAV_RESULT_DENIED
        assert len(accepted) == 1 and accepted[0].result == _mav.MAV_RESULT_ACCEPTED
        assert len(commands_of(pv, ARM)) == 2  # each request sent once, neither retried

    run_with(pv, body)


def test_the_second_identical_command_waits_for_the_first_to_finish() -> None:
    pv = PeerVehicle(15, ack_script={ARM: [None, _mav.MAV_RESULT_ACCEPTED]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        first = asyncio.create_task(veh.command(ARM, (1,), policy=FAST))
        await _when_sent(pv, ARM, 1)
        second = asyncio.create_task(veh.command(ARM, (1,), policy=FAST))
        await first  # its first copy goes unanswered, its retry is accepted
        await second
        # the second request went out only after the first had its answer
        assert [m.confirmation for m in commands_of(pv, ARM)] == [0, 1, 0]

    run_with(pv, body)


def test_different_commands_run_side_by_side() -> None:
    # the lock is per command id: an unanswered arm does not hold up a mode change
    mode = _mav.MAV_CMD_DO_SET_MODE
    pv = PeerVehicle(16, ack_script={ARM: [None, None, None]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        arm = asyncio.create_task(veh.command(ARM, (1,), policy=FAST))
        await _when_sent(pv, ARM, 1)
        ack = await veh.command(mode, (1, 4, 0), policy=FAST)
        assert ack.result == _mav.MAV_RESULT_ACCEPTED
        assert len(commands_of(pv, ARM)) == 1  # the mode change finished inside the first wait
        with pytest.raises(CommandTimeout):
            await arm

    run_with(pv, body)
