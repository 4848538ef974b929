"""Every way a parameter transaction fails says which vehicle, which parameter and why; and the
edges of the protocol: name lengths, a silent vehicle, a list nobody answers, NaN floats.
"""

from __future__ import annotations

import math
import struct

import pytest
from pymavlink import mavutil

from gcs.link import ParamError, ParamPolicy, Vehicle
from gcs.link.params import decode_param, encode_param, is_int_type
from tests.test_link_params import FAST, INT32, REAL32, params_px4, with_vehicle
from tests.test_link_peer import PeerVehicle, ScriptedPeer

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


@pytest.mark.parametrize("nan", [math.nan])
def test_a_nan_float_written_and_read_back_as_nan_is_taken(nan: float) -> None:
    pv = PeerVehicle(30, params={"F": (0.0, REAL32)})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        got = await veh.param_set("F", nan, policy=FAST)
        assert math.isnan(got.value)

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
