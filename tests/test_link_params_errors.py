"""Every way a parameter transaction fails says which vehicle, which parameter and why; and the
edges of the protocol: name lengths, a silent vehicle, a list nobody answers, NaN floats.
"""

from __future__ import annotations

import asyncio
import math
import struct

import pytest
from pymavlink import mavutil

from gcs.link import LinkManager, ParamError, ParamPolicy, Vehicle, VehicleState
from gcs.link.param_codec import decode_param, encode_param, is_int_type
from gcs.link.params import param_set
from gcs.link.vehicle_state import AutopilotVersion
from spacetime.clock import ScaledClock
from tests.test_link_params import FAST, INT32, REAL32, params_px4, with_vehicle
from tests.test_link_peer import PeerVehicle, ScriptedPeer, free_udp_port, running_peer

SPEED = 10.0  # the clock of with_vehicle

_mav = mavutil.mavlink
QUICK = ParamPolicy(timeout=0.3, attempts=2, list_quiet=0.2, list_timeout=3.0)


def deaf_to(peer: ScriptedPeer, *types: str) -> None:
    original = peer._answer

    def answer(v: PeerVehicle, m: object) -> None:
        if getattr(m, "get_type", lambda: "")() in types:
            return
        original(v, m)

    peer._answer = answer  # type: ignore[method-assign]


def test_names_of_1_and_16_characters_are_asked_for_and_0_or_17_are_refused() -> None:
    params = {"A": (1.0, REAL32), "B" * 16: (2.0, REAL32)}
    pv = PeerVehicle(21, params=params)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        assert (await veh.param_read("A", policy=FAST)).value == 1.0
        assert (await veh.param_read("B" * 16, policy=FAST)).value == 2.0
        for bad in ("", "C" * 17):
            with pytest.raises(ParamError) as err:
                await veh.param_read(bad, policy=FAST)
            assert err.value.vehicle == "alpha" and err.value.name == bad
            assert "names are 1..16 ASCII characters" in str(err.value)
            with pytest.raises(ParamError, match=r"1\.\.16"):
                await veh.param_set(bad, 1.0, policy=FAST)
        with pytest.raises(UnicodeEncodeError):
            await veh.param_read("GRÜN", policy=FAST)
        assert len(pv.received_of("PARAM_REQUEST_READ")) == 2  # the bad names never went out

    with_vehicle(pv, body)


def test_an_unanswered_read_names_the_vehicle_the_parameter_and_the_attempts() -> None:
    pv = PeerVehicle(22, params=params_px4())

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        with pytest.raises(ParamError) as err:
            await veh.param_read("NOPE", policy=QUICK)
        e = err.value
        assert (e.vehicle, e.name) == ("alpha", "NOPE")
        assert e.detail == "no PARAM_VALUE after 2 requests (unknown name?)"
        reads = pv.received_of("PARAM_REQUEST_READ")
        assert len(reads) == 2 and all(m.param_index == -1 for m in reads)  # by name, not index

    with_vehicle(pv, body)


def test_a_read_takes_only_the_value_of_the_name_asked_for() -> None:
    pv = PeerVehicle(23, params=params_px4())

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        original = peer._answer

        def also_another(v: PeerVehicle, m: object) -> None:
            if getattr(m, "get_type", lambda: "")() == "PARAM_REQUEST_READ":
                peer._param_value(v, "MAV_SYS_ID")  # an unrelated value arrives first
            original(v, m)

        peer._answer = also_another  # type: ignore[method-assign]
        got = await veh.param_read("NAV_DLL_ACT", policy=FAST)
        assert got.name == "NAV_DLL_ACT" and got.value == 0

    with_vehicle(pv, body)


def test_an_unanswered_write_names_the_attempts_and_a_refused_one_both_values() -> None:
    pv = PeerVehicle(24, params=params_px4())

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        await veh.param_read("COM_OF_LOSS_T", policy=FAST)  # type known: set goes out at once
        deaf_to(peer, "PARAM_SET")
        with pytest.raises(ParamError) as err:
            await veh.param_set("COM_OF_LOSS_T", 0.5, policy=QUICK)
        assert (err.value.vehicle, err.value.name) == ("alpha", "COM_OF_LOSS_T")
        assert err.value.detail == "no PARAM_VALUE after 2 writes"
        assert len(pv.received_of("PARAM_SET")) == 2

    with_vehicle(pv, body)


def test_a_write_reads_the_type_first_when_it_is_not_known() -> None:
    pv = PeerVehicle(25, params=params_px4())

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        got = await veh.param_set("NAV_DLL_ACT", 3, policy=FAST)
        assert got.value == 3 and got.type == INT32
        assert len(pv.received_of("PARAM_REQUEST_READ")) == 1
        (ps,) = pv.received_of("PARAM_SET")
        assert ps.param_type == INT32
        assert ps.param_value == encode_param(3, INT32, "bytewise")
        await veh.param_set("NAV_DLL_ACT", 1, policy=FAST)  # now cached: no second read
        assert len(pv.received_of("PARAM_REQUEST_READ")) == 1

    with_vehicle(pv, body)


def test_a_value_the_type_cannot_hold_is_refused_before_sending() -> None:
    pv = PeerVehicle(26, params=params_px4())

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        with pytest.raises(ParamError) as err:
            await veh.param_set("NAV_DLL_ACT", 1.5, policy=FAST)
        assert (err.value.vehicle, err.value.name) == ("alpha", "NAV_DLL_ACT")
        assert "1.5 is not an integer" in err.value.detail
        assert not pv.received_of("PARAM_SET")

    with_vehicle(pv, body)


def test_an_armed_vehicle_is_written_only_when_allowed() -> None:
    pv = PeerVehicle(27, params=params_px4(), armed=True)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        with pytest.raises(ParamError) as err:
            await veh.param_set("NAV_DLL_ACT", 3, policy=FAST)
        assert (err.value.vehicle, err.value.name) == ("alpha", "NAV_DLL_ACT")
        assert err.value.detail == "refusing to write a parameter on an armed vehicle"
        got = await veh.param_set("NAV_DLL_ACT", 3, allow_armed=True, policy=FAST)
        assert got.value == 3

    with_vehicle(pv, body)


def test_a_list_nobody_answers_names_the_requests() -> None:
    pv = PeerVehicle(28, params=params_px4())

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        deaf_to(peer, "PARAM_REQUEST_LIST")
        with pytest.raises(ParamError) as err:
            await veh.param_list(policy=QUICK)
        assert (err.value.vehicle, err.value.name) == ("alpha", "*")
        assert err.value.detail == "no PARAM_VALUE after 2 list requests"
        assert len(pv.received_of("PARAM_REQUEST_LIST")) == 2

    with_vehicle(pv, body)


def test_a_list_ignores_values_answering_reads_by_name() -> None:
    # index 65535 (a read by name outside the list) does not count towards the list
    params = {f"R{i}": (float(i), REAL32) for i in range(5)}
    pv = PeerVehicle(29, params=params)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        original = peer._param_value

        def stray_first(v: PeerVehicle, name: str) -> None:
            value, ptype = v.params[name]
            peer.send(
                v, v.mav.param_value_encode(name.encode(), value, ptype, len(v.params), 65535)
            )
            original(v, name)

        peer._param_value = stray_first  # type: ignore[method-assign]
        got = await veh.param_list(policy=FAST)
        assert list(got) == [f"R{i}" for i in range(5)]

    with_vehicle(pv, body)


def test_a_nan_float_echoed_back_is_what_the_vehicle_holds() -> None:
    # PX4 v1.16 stores a NaN written by PARAM_SET and echoes it (golden README): the echo
    # confirms the write, and the state holds the NaN the audit must then fail
    pv = PeerVehicle(30, params={"F": (0.0, REAL32)})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        got = await veh.param_set("F", math.nan, policy=QUICK)
        assert math.isnan(got.value)
        assert len(pv.received_of("PARAM_SET")) == 1

    with_vehicle(pv, body)


def test_a_float_written_as_nan_but_held_as_a_number_is_refused() -> None:
    pv = PeerVehicle(31, params={"F": (0.0, REAL32)})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        original = peer._answer

        def keeps_zero(v: PeerVehicle, m: object) -> None:
            if getattr(m, "get_type", lambda: "")() == "PARAM_SET":
                peer._param_value(v, "F")
                return
            original(v, m)

        peer._answer = keeps_zero  # type: ignore[method-assign]
        with pytest.raises(ParamError, match=r"wrote nan, vehicle holds 0\.0"):
            await veh.param_set("F", math.nan, policy=FAST)

    with_vehicle(pv, body)


def test_type_tables() -> None:
    assert is_int_type(_mav.MAV_PARAM_TYPE_INT64) and is_int_type(_mav.MAV_PARAM_TYPE_UINT8)
    assert not is_int_type(REAL32) and not is_int_type(_mav.MAV_PARAM_TYPE_REAL64)
    assert not is_int_type(99)
    with pytest.raises(ValueError, match="unknown MAV_PARAM_TYPE 99"):
        encode_param(1, 99, "bytewise")
    assert decode_param(2.5, 99, "bytewise") == 2.5  # unknown types pass through as floats
    assert decode_param(math.inf, INT32, "c_cast") == 0
    assert decode_param(7.0, _mav.MAV_PARAM_TYPE_INT64, "bytewise") == 7  # no 8-byte bytewise
    assert encode_param(7, _mav.MAV_PARAM_TYPE_INT64, "bytewise") == 7.0
    # bytewise small ints fill the rest of the 4 bytes with zeros

    wire = encode_param(200, _mav.MAV_PARAM_TYPE_UINT8, "bytewise")
    assert struct.pack("<f", wire) == bytes([200, 0, 0, 0])


# -- which PARAM_VALUE answers, and when -------------------------------------------------------
def test_a_read_waits_for_its_own_name_even_when_another_arrives_alone() -> None:
    pv = PeerVehicle(32, params=params_px4())

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        original = peer._answer
        reads = {"n": 0}

        def stray_then_answer(v: PeerVehicle, m: object) -> None:
            if getattr(m, "get_type", lambda: "")() == "PARAM_REQUEST_READ":
                reads["n"] += 1
                if reads["n"] == 1:
                    peer._param_value(v, "MAV_SYS_ID")  # only an unrelated value this time
                    return
            original(v, m)

        peer._answer = stray_then_answer  # type: ignore[method-assign]
        got = await veh.param_read("NAV_DLL_ACT", policy=QUICK)
        assert got.name == "NAV_DLL_ACT" and reads["n"] == 2

    with_vehicle(pv, body)


def _late(peer: ScriptedPeer, kind: str, delay_s: float) -> None:
    original = peer._answer

    def later(v: PeerVehicle, m: object) -> None:
        if getattr(m, "get_type", lambda: "")() == kind:
            asyncio.get_running_loop().call_later(delay_s, original, v, m)
            return
        original(v, m)

    peer._answer = later  # type: ignore[method-assign]


def test_late_answers_within_the_timeout_are_taken_without_asking_again() -> None:
    pv = PeerVehicle(33, params=params_px4())
    slow = ParamPolicy(timeout=3.0, attempts=3)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        _late(peer, "PARAM_REQUEST_READ", 1.0 / SPEED)  # one clock second
        assert (await veh.param_read("NAV_DLL_ACT", policy=slow)).value == 0
        assert len(pv.received_of("PARAM_REQUEST_READ")) == 1
        _late(peer, "PARAM_SET", 1.0 / SPEED)
        assert (await veh.param_set("NAV_DLL_ACT", 3, policy=slow)).value == 3
        assert len(pv.received_of("PARAM_SET")) == 1

    with_vehicle(pv, body)


def test_the_protocol_function_refuses_an_armed_vehicle_by_default() -> None:
    pv = PeerVehicle(34, params=params_px4(), armed=True)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        with pytest.raises(ParamError, match="armed"):
            await param_set(veh.link, veh.state, "NAV_DLL_ACT", 3, policy=FAST)
        assert not pv.received_of("PARAM_SET")

    with_vehicle(pv, body)


def test_an_integer_the_vehicle_holds_differently_is_refused_even_if_float32_agrees() -> None:
    # 2**24 + 1 and 2**24 are the same float32, but not the same INT32
    params = {"BIG": (float(2**24), INT32)}
    pv = PeerVehicle(35, params=params)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        original = peer._answer

        def keeps(v: PeerVehicle, m: object) -> None:
            if getattr(m, "get_type", lambda: "")() == "PARAM_SET":
                peer._param_value(v, "BIG")  # unchanged
                return
            original(v, m)

        peer._answer = keeps  # type: ignore[method-assign]
        with pytest.raises(ParamError) as err:
            await veh.param_set("BIG", 2**24 + 1, policy=FAST)
        assert (err.value.vehicle, err.value.name) == ("alpha", "BIG")
        assert err.value.detail == f"wrote {2**24 + 1}, vehicle holds {2**24}"

    with_vehicle(pv, body)


def test_a_list_takes_only_its_own_vehicles_values() -> None:
    a = PeerVehicle(36, params={"A0": (0.0, REAL32), "A1": (1.0, REAL32)})
    b = PeerVehicle(37, params={"B0": (5.0, REAL32)})

    async def main() -> dict:
        port = free_udp_port()
        mgr = LinkManager(ScaledClock(SPEED))
        va = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{port}", a.sysid)
        mgr.add_vehicle("bravo", f"udpin:127.0.0.1:{port}", b.sysid)
        async with mgr, running_peer([a, b], connect_to=port) as peer:
            await va.wait_heartbeat(10)
            original = peer._answer

            def both_answer(v: PeerVehicle, m: object) -> None:
                original(v, m)
                if getattr(m, "get_type", lambda: "")() == "PARAM_REQUEST_LIST":
                    original(b, m)  # bravo answers alpha's list request too

            peer._answer = both_answer  # type: ignore[method-assign]
            return await va.param_list(policy=FAST)

    got = asyncio.run(main())
    assert list(got) == ["A0", "A1"]


def test_an_incomplete_list_names_the_vehicle() -> None:
    params = {f"Q{i}": (float(i), REAL32) for i in range(4)}
    pv = PeerVehicle(38, params=params, drop_first_list={2})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        deaf_to(peer, "PARAM_REQUEST_READ")
        with pytest.raises(ParamError) as err:
            await veh.param_list(policy=ParamPolicy(timeout=0.5, list_quiet=0.3, list_timeout=2.0))
        assert (err.value.vehicle, err.value.name) == ("alpha", "*")
        assert err.value.detail == "list incomplete: 1 of 4 parameters missing after 2 s"

    with_vehicle(pv, body)


def test_a_value_with_an_index_past_the_count_is_not_part_of_the_list() -> None:
    params = {f"R{i}": (float(i), REAL32) for i in range(3)}
    pv = PeerVehicle(39, params=params, drop_first_list={2})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        original = peer._param_value

        def index_equal_to_count_first(v: PeerVehicle, name: str) -> None:
            if name == "R2":  # first as index 3 of 3 (out of the list), then properly
                value, ptype = v.params[name]
                peer.send(v, v.mav.param_value_encode(name.encode(), value, ptype, 3, 3))
            original(v, name)

        peer._param_value = index_equal_to_count_first  # type: ignore[method-assign]
        got = await veh.param_list(policy=FAST)
        assert [(p.name, p.index) for p in got.values()] == [("R0", 0), ("R1", 1), ("R2", 2)]

    with_vehicle(pv, body)


@pytest.mark.parametrize(
    ("capability", "encoding"),
    [
        (_mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE, "bytewise"),
        (_mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST, "c_cast"),
        (0, "c_cast"),
    ],
)
def test_the_encoding_follows_the_vehicles_capabilities(capability: int, encoding: str) -> None:
    state = VehicleState("alpha", 1)
    state.version = AutopilotVersion(capability, 0, 0, 0, 0, 0, 0.0)
    assert state.param_encoding == encoding


def test_a_write_waits_for_its_own_name_even_when_another_arrives_alone() -> None:
    pv = PeerVehicle(40, params=params_px4())

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        await veh.param_read("NAV_DLL_ACT", policy=FAST)  # type cached: the set goes out at once
        original = peer._answer
        sets = {"n": 0}

        def stray_then_answer(v: PeerVehicle, m: object) -> None:
            if getattr(m, "get_type", lambda: "")() == "PARAM_SET":
                sets["n"] += 1
                if sets["n"] == 1:
                    peer._param_value(v, "MAV_SYS_ID")  # only an unrelated value this time
                    return
            original(v, m)

        peer._answer = stray_then_answer  # type: ignore[method-assign]
        got = await veh.param_set("NAV_DLL_ACT", 3, policy=QUICK)
        assert got.name == "NAV_DLL_ACT" and got.value == 3 and sets["n"] == 2

    with_vehicle(pv, body)


def test_missing_indices_are_asked_again_once_per_quiet_period() -> None:
    # The list waits list_quiet for more values before each round of index reads, so a vehicle
    # that never answers them is asked about list_timeout / list_quiet times, not once per poll.
    params = {f"Q{i}": (float(i), REAL32) for i in range(4)}
    pv = PeerVehicle(40, params=params, drop_first_list={2})
    # a long list_timeout in clock time (1 s of wall time at the test clock's 10x): even on a
    # loaded machine the list polls many more times than it has rounds
    policy = ParamPolicy(timeout=0.5, list_quiet=2.0, list_timeout=10.0)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        deaf_to(peer, "PARAM_REQUEST_READ")
        with pytest.raises(ParamError, match="1 of 4 parameters missing"):
            await veh.param_list(policy=policy)
        reads = pv.received_of("PARAM_REQUEST_READ")
        assert {m.param_index for m in reads} == {2}
        rounds = policy.list_timeout / policy.list_quiet  # 5, against ~200 polls
        assert 1 <= len(reads) <= rounds, len(reads)

    with_vehicle(pv, body)
