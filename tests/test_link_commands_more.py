"""The command request's remaining edges: COMMAND_INT fields, what a timeout names, a late ACK,
the parameter count, message intervals and REQUEST_MESSAGE, and the policy's own checks.
"""

from __future__ import annotations

import asyncio

import pytest
from pymavlink import mavutil

from gcs.link import CommandPolicy, CommandTimeout, Vehicle
from gcs.link.commands import request_message, set_message_interval
from tests.test_link_commands import FAST, SPEED, run_with
from tests.test_link_peer import PeerVehicle, ScriptedPeer

_mav = mavutil.mavlink
ARM = _mav.MAV_CMD_COMPONENT_ARM_DISARM


def test_command_int_carries_every_field_in_place() -> None:
    cmd = _mav.MAV_CMD_DO_REPOSITION
    pv = PeerVehicle(41)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        params = (1.5, 2.5, 3.5, 4.5, 473977418.0, 85455939.0, 488.25)
        ack = await veh.command(cmd, params, policy=FAST, use_int=True)
        assert ack.result == _mav.MAV_RESULT_ACCEPTED
        (m,) = pv.received_of("COMMAND_INT")
        assert (m.target_system, m.target_component) == (41, _mav.MAV_COMP_ID_AUTOPILOT1)
        assert m.frame == _mav.MAV_FRAME_GLOBAL and m.command == cmd
        assert (m.current, m.autocontinue) == (0, 0)
        assert (m.param1, m.param2, m.param3, m.param4) == (1.5, 2.5, 3.5, 4.5)
        assert (m.x, m.y) == (473977418, 85455939)
        assert m.z == pytest.approx(488.25)
        assert not pv.received_of("COMMAND_LONG")

    run_with(pv, body)


def test_command_long_carries_all_seven_params_and_pads_missing_ones_with_zero() -> None:
    cmd = _mav.MAV_CMD_NAV_TAKEOFF
    pv = PeerVehicle(42)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        await veh.command(cmd, (1, 2, 3, 4, 5, 6, 7), policy=FAST)
        await veh.command(cmd, (9,), policy=FAST)
        full, short = [m for m in pv.received_of("COMMAND_LONG") if m.command == cmd]
        assert [getattr(full, f"param{i}") for i in range(1, 8)] == [1, 2, 3, 4, 5, 6, 7]
        assert [getattr(short, f"param{i}") for i in range(1, 8)] == [9, 0, 0, 0, 0, 0, 0]
        assert (full.target_system, full.target_component) == (42, 1)
        with pytest.raises(ValueError, match="at most 7 parameters, got 8"):
            await veh.command(cmd, (1, 2, 3, 4, 5, 6, 7, 8), policy=FAST)

    run_with(pv, body)


def test_a_timeout_names_the_command_the_vehicle_and_the_attempts() -> None:
    pv = PeerVehicle(43, ack_script={ARM: [None, None]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        with pytest.raises(CommandTimeout) as err:
            await veh.command(ARM, (1,), policy=CommandPolicy(timeout=0.5, attempts=2))
        e = err.value
        assert (e.command, e.vehicle, e.attempts) == (ARM, "alpha", 2)

    run_with(pv, body)


def test_silence_after_in_progress_names_the_attempt_it_happened_on() -> None:
    cmd = _mav.MAV_CMD_PREFLIGHT_CALIBRATION
    pv = PeerVehicle(44, ack_script={cmd: [None, _mav.MAV_RESULT_IN_PROGRESS, None]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        policy = CommandPolicy(timeout=0.5, attempts=3, in_progress_timeout=0.5)
        with pytest.raises(CommandTimeout) as err:
            await veh.command(cmd, policy=policy)
        e = err.value
        assert (e.command, e.vehicle, e.attempts) == (cmd, "alpha", 2)  # the second attempt

    run_with(pv, body)


def test_a_late_ack_within_the_timeout_is_taken_without_resending() -> None:
    pv = PeerVehicle(45, ack_script={ARM: [None]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        task = asyncio.create_task(veh.command(ARM, (1,), policy=CommandPolicy(timeout=3.0)))
        while not pv.received_of("COMMAND_LONG"):
            await asyncio.sleep(0.005)
        await asyncio.sleep(1.0 / SPEED)  # one clock second later
        peer.send(pv, pv.mav.command_ack_encode(ARM, _mav.MAV_RESULT_ACCEPTED, 0, 0, 255, 190))
        assert (await task).result == _mav.MAV_RESULT_ACCEPTED
        assert len(pv.received_of("COMMAND_LONG")) == 1

    run_with(pv, body)


def test_a_long_in_progress_is_waited_for_with_its_own_timeout() -> None:
    cmd = _mav.MAV_CMD_PREFLIGHT_CALIBRATION
    pv = PeerVehicle(46, ack_script={cmd: [_mav.MAV_RESULT_IN_PROGRESS, None]})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        policy = CommandPolicy(timeout=0.5, attempts=1, in_progress_timeout=4.0)
        task = asyncio.create_task(veh.command(cmd, policy=policy))
        while not pv.received_of("COMMAND_LONG"):
            await asyncio.sleep(0.005)
        await asyncio.sleep(1.5 / SPEED)  # past the attempt timeout, inside in_progress_timeout
        peer.send(pv, pv.mav.command_ack_encode(cmd, _mav.MAV_RESULT_ACCEPTED, 0, 0, 255, 190))
        assert (await task).result == _mav.MAV_RESULT_ACCEPTED

    run_with(pv, body)


def test_message_intervals_in_microseconds() -> None:
    pv = PeerVehicle(47)
    lpn = _mav.MAVLINK_MSG_ID_LOCAL_POSITION_NED

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        for hz in (None, 0, 0.5, 4.0):
            await veh.set_message_interval(lpn, hz)
        sent = [m for m in pv.received_of("COMMAND_LONG")]
        assert all(m.command == _mav.MAV_CMD_SET_MESSAGE_INTERVAL for m in sent)
        assert [m.param1 for m in sent] == [lpn] * 4
        assert [m.param2 for m in sent] == [0.0, -1.0, 2e6, 250000.0]  # default, stop, 2 s, 4 Hz
        for bad in (-1.0, float("inf"), float("nan")):
            with pytest.raises(ValueError, match=r"vehicle 'alpha': message rate must be >= 0 Hz"):
                await veh.set_message_interval(lpn, bad)

    run_with(pv, body)


def test_request_message_sends_its_params_and_times_out_naming_the_request() -> None:
    pv = PeerVehicle(48)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        policy = CommandPolicy(timeout=0.3, attempts=2)
        msg_id = _mav.MAVLINK_MSG_ID_AUTOPILOT_VERSION
        with pytest.raises(CommandTimeout) as err:
            # ACKed, but the message never comes
            await request_message(veh.link, veh.state, msg_id, (7,), policy=policy)
        e = err.value
        assert (e.command, e.vehicle, e.attempts) == (_mav.MAV_CMD_REQUEST_MESSAGE, "alpha", 2)
        (m,) = pv.received_of("COMMAND_LONG")
        assert m.command == _mav.MAV_CMD_REQUEST_MESSAGE
        assert (m.param1, m.param2) == (msg_id, 7.0)
        with pytest.raises(ValueError, match="vehicle 'alpha': unknown message id 99999"):
            await veh.request_message(99999)

    run_with(pv, body)


@pytest.mark.parametrize(
    ("kw", "message"),
    [
        ({"attempts": 0}, "attempts must be >= 1, got 0"),
        ({"timeout": 0.0}, "timeouts must be > 0"),
        ({"in_progress_timeout": 0.0}, "timeouts must be > 0"),
        ({"in_progress_timeout": -1.0}, "timeouts must be > 0"),
    ],
)
def test_a_policy_that_cannot_work_is_refused(kw: dict, message: str) -> None:
    with pytest.raises(ValueError, match=message):
        CommandPolicy(**kw)


def test_the_smallest_working_policy_is_accepted() -> None:
    p = CommandPolicy(timeout=0.01, attempts=1, in_progress_timeout=0.5)
    assert (p.timeout, p.attempts, p.in_progress_timeout) == (0.01, 1, 0.5)


def test_request_message_and_message_interval_use_the_policy_given() -> None:
    req = _mav.MAV_CMD_REQUEST_MESSAGE
    rate = _mav.MAV_CMD_SET_MESSAGE_INTERVAL
    pv = PeerVehicle(49, ack_script={req: [None] * 9, rate: [None] * 9})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        one = CommandPolicy(timeout=0.3, attempts=1)
        with pytest.raises(CommandTimeout) as err:
            await request_message(
                veh.link, veh.state, _mav.MAVLINK_MSG_ID_HOME_POSITION, policy=one
            )
        assert err.value.attempts == 1
        with pytest.raises(CommandTimeout) as err:
            await set_message_interval(
                veh.link, veh.state, _mav.MAVLINK_MSG_ID_ATTITUDE, 10.0, policy=one
            )
        assert err.value.attempts == 1
        sent = pv.received_of("COMMAND_LONG")
        assert [m.command for m in sent] == [req, rate]

    run_with(pv, body)


def test_a_requested_message_may_come_late_up_to_every_attempts_worth_of_timeout() -> None:
    pv = PeerVehicle(50)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        async def answer_late() -> None:
            while not pv.received_of("COMMAND_LONG"):
                await asyncio.sleep(0.005)
            await asyncio.sleep(1.0 / SPEED)  # 1 clock s: past one timeout, within three
            peer.send(
                pv,
                pv.mav.home_position_encode(
                    473977418, 85455939, 488000, 0, 0, 0, [1, 0, 0, 0], 0, 0, 0
                ),
            )

        helper = asyncio.create_task(answer_late())
        policy = CommandPolicy(timeout=0.5, attempts=3)
        msg = await request_message(
            veh.link, veh.state, _mav.MAVLINK_MSG_ID_HOME_POSITION, policy=policy
        )
        await helper
        assert msg.get_type() == "HOME_POSITION"

    run_with(pv, body)
