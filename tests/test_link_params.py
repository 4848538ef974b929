"""Parameter protocol: PX4 bytewise vs ArduPilot cast encoding, read/set/list over UDP."""

from __future__ import annotations

import asyncio
import struct
from collections.abc import Awaitable, Callable

import pytest
from hypothesis import given
from hypothesis import strategies as st
from pymavlink import mavutil

from gcs.link import LinkManager, ParamError, ParamPolicy, Vehicle
from gcs.link.param_codec import decode_param, encode_param, encoding_for
from spacetime.clock import ScaledClock
from tests.test_link_peer import PeerVehicle, ScriptedPeer, free_udp_port, running_peer

_mav = mavutil.mavlink
PX4 = _mav.MAV_AUTOPILOT_PX4
APM = _mav.MAV_AUTOPILOT_ARDUPILOTMEGA
INT32 = _mav.MAV_PARAM_TYPE_INT32
REAL32 = _mav.MAV_PARAM_TYPE_REAL32
FAST = ParamPolicy(timeout=1.0, attempts=3, list_quiet=0.5, list_timeout=20.0)

# int32 bit patterns that are signalling NaNs as float32 (documented limit of bytewise)
_SNAN = st.integers(-(2**31), 2**31 - 1).filter(
    lambda i: not (0x7F800001 <= (i & 0x7FFFFFFF) <= 0x7FBFFFFF)
)


BYTEWISE_BIT = _mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_BYTEWISE
C_CAST_BIT = _mav.MAV_PROTOCOL_CAPABILITY_PARAM_ENCODE_C_CAST


@given(st.integers(0, 2**64 - 1), st.sampled_from(["bytewise", "c_cast"]))
def test_the_encoding_is_what_the_capabilities_say_and_else_the_autopilots(
    capabilities: int, fallback: str
) -> None:
    """AUTOPILOT_VERSION's encoding bits decide (bytewise first); without either, or with no
    AUTOPILOT_VERSION heard, the autopilot's own convention does."""
    got = encoding_for(capabilities, fallback)  # type: ignore[arg-type]
    if capabilities & BYTEWISE_BIT:
        assert got == "bytewise"
    elif capabilities & C_CAST_BIT:
        assert got == "c_cast"
    else:
        assert got == fallback
    assert encoding_for(None, fallback) == fallback  # type: ignore[arg-type]
    # Neither bit: the fallback, whichever it is.
    plain = capabilities & ~(BYTEWISE_BIT | C_CAST_BIT)
    assert encoding_for(plain, "bytewise") == "bytewise"
    assert encoding_for(plain, "c_cast") == "c_cast"


@given(_SNAN)
def test_bytewise_int32_round_trips_exactly(value: int) -> None:
    wire = encode_param(value, INT32, "bytewise")
    # the float on the wire carries the integer's bytes, not its value
    assert struct.pack("<f", wire) == struct.pack("<i", value)
    assert decode_param(wire, INT32, "bytewise") == value


@given(st.integers(-(2**24), 2**24))
def test_cast_int32_round_trips_in_float_precision(value: int) -> None:
    wire = encode_param(value, INT32, "c_cast")
    assert wire == float(value)
    assert decode_param(wire, INT32, "c_cast") == value


@given(
    st.sampled_from(
        [
            (_mav.MAV_PARAM_TYPE_UINT8, 0, 255),
            (_mav.MAV_PARAM_TYPE_INT8, -128, 127),
            (_mav.MAV_PARAM_TYPE_UINT16, 0, 65535),
            (_mav.MAV_PARAM_TYPE_INT16, -32768, 32767),
        ]
    ).flatmap(lambda t: st.tuples(st.just(t[0]), st.integers(t[1], t[2]))),
    st.sampled_from(["bytewise", "c_cast"]),
)
def test_small_ints_round_trip(type_and_value: tuple[int, int], encoding: str) -> None:
    ptype, value = type_and_value
    wire = encode_param(value, ptype, encoding)  # type: ignore[arg-type]
    assert decode_param(wire, ptype, encoding) == value  # type: ignore[arg-type]


def test_px4_5_is_not_5_point_0_on_the_wire() -> None:
    assert encode_param(5, INT32, "bytewise") != 5.0
    assert encode_param(5, INT32, "c_cast") == 5.0
    # reading a bytewise 5 as if it were cast gives nonsense: the encodings really differ
    assert decode_param(encode_param(5, INT32, "bytewise"), INT32, "c_cast") != 5
    with pytest.raises(ValueError, match="not an integer"):
        encode_param(1.5, INT32, "bytewise")
    with pytest.raises(ValueError, match="does not fit"):
        encode_param(300, _mav.MAV_PARAM_TYPE_UINT8, "bytewise")


def params_px4() -> dict[str, tuple[float, int]]:
    return {
        "COM_OF_LOSS_T": (1.0, REAL32),
        "COM_OBL_RC_ACT": (0, INT32),
        "MAV_SYS_ID": (1, INT32),
        "EKF2_EV_CTRL": (0, INT32),
        "COM_RC_IN_MODE": (0, INT32),
        "NAV_DLL_ACT": (0, INT32),
    }


def with_vehicle(pv: PeerVehicle, body: Callable[[Vehicle, ScriptedPeer], Awaitable[None]]) -> None:
    async def main() -> None:
        port = free_udp_port()
        mgr = LinkManager(ScaledClock(10.0))
        veh = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{port}", pv.sysid)
        async with mgr, running_peer([pv], connect_to=port) as peer:
            await veh.wait_heartbeat(10)
            await body(veh, peer)

    asyncio.run(main())


@pytest.mark.parametrize("autopilot", [PX4, APM])
def test_read_and_set_int_and_float(autopilot: int) -> None:
    pv = PeerVehicle(1, autopilot=autopilot, params=params_px4())

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        pv_ = await veh.param_read("MAV_SYS_ID", policy=FAST)
        assert pv_.value == 1 and isinstance(pv_.value, int) and pv_.type == INT32
        got = await veh.param_set("COM_OBL_RC_ACT", 5, policy=FAST)
        assert got.value == 5
        assert pv.params["COM_OBL_RC_ACT"][0] == 5  # the vehicle really holds 5, not 1084227584
        # what went over the wire follows the autopilot's convention
        (ps,) = pv.received_of("PARAM_SET")
        expected = "bytewise" if autopilot == PX4 else "c_cast"
        assert ps.param_value == encode_param(5, INT32, expected)  # type: ignore[arg-type]
        got = await veh.param_set("COM_OF_LOSS_T", 0.7, policy=FAST)
        assert got.value == pytest.approx(0.7) and isinstance(got.value, float)

    with_vehicle(pv, body)


def test_unknown_name_and_refused_write_raise_param_error() -> None:
    pv = PeerVehicle(2, params=params_px4())

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        with pytest.raises(ParamError, match=r"'alpha'.*NOPE"):
            await veh.param_read("NOPE", policy=FAST)
        assert len([m for m in pv.received_of("PARAM_REQUEST_READ")]) == FAST.attempts
        # a vehicle that keeps its old value: the write is reported, not retried forever
        original = peer._answer

        def stubborn(v: PeerVehicle, m: object) -> None:
            if getattr(m, "get_type", lambda: "")() == "PARAM_SET":
                peer._param_value(v, "MAV_SYS_ID")  # echoes the unchanged value
                return
            original(v, m)

        peer._answer = stubborn  # type: ignore[method-assign]
        with pytest.raises(ParamError, match="wrote 9, vehicle holds 1"):
            await veh.param_set("MAV_SYS_ID", 9, policy=FAST)
        with pytest.raises(ParamError, match=r"1\.\.16"):
            await veh.param_read("X" * 17, policy=FAST)

    with_vehicle(pv, body)


def test_no_write_to_an_armed_vehicle() -> None:
    pv = PeerVehicle(3, params=params_px4(), armed=True)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        with pytest.raises(ParamError, match="armed"):
            await veh.param_set("MAV_SYS_ID", 4, policy=FAST)
        assert not pv.received_of("PARAM_SET")

    with_vehicle(pv, body)


@pytest.mark.parametrize("autopilot", [PX4, APM])
def test_list_re_requests_missing_indices(autopilot: int) -> None:
    params = {f"P{i:03d}": (float(i), INT32 if i % 2 else REAL32) for i in range(60)}
    params["P007"] = (-123456, INT32)
    dropped = {0, 7, 33, 59}
    pv = PeerVehicle(4, autopilot=autopilot, params=params, drop_first_list=dropped)

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        progress: list[tuple[int, int]] = []
        got = await veh.param_list(progress=lambda n, t: progress.append((n, t)), policy=FAST)
        assert set(got) == set(params)
        assert got["P007"].value == -123456
        assert all(got[n].value == v for n, (v, _) in params.items())
        # the gaps were asked for by index, and only the gaps
        reads = pv.received_of("PARAM_REQUEST_READ")
        assert {m.param_index for m in reads} == dropped
        assert pv.list_requests == 1
        assert progress[-1] == (60, 60)
        assert [n for n, _ in progress] == sorted(n for n, _ in progress)

    with_vehicle(pv, body)


def test_list_that_never_completes_names_the_gap() -> None:
    params = {f"Q{i}": (float(i), REAL32) for i in range(10)}
    pv = PeerVehicle(5, params=params, drop_first_list={3})

    async def body(veh: Vehicle, peer: ScriptedPeer) -> None:
        original = peer._answer

        def deaf_to_index_reads(v: PeerVehicle, m: object) -> None:
            if getattr(m, "get_type", lambda: "")() == "PARAM_REQUEST_READ":
                return
            original(v, m)

        peer._answer = deaf_to_index_reads  # type: ignore[method-assign]
        policy = ParamPolicy(timeout=0.5, list_quiet=0.3, list_timeout=2.0)
        with pytest.raises(ParamError, match="1 of 10 parameters missing"):
            await veh.param_list(policy=policy)

    with_vehicle(pv, body)
