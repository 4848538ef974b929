"""The setpoint stream's own frame packer against pymavlink's, byte for byte."""

from __future__ import annotations

import asyncio
import math

import numpy as np
from hypothesis import example, given, settings
from hypothesis import strategies as st
from pymavlink import mavutil

from gcs.link import LinkManager
from gcs.link.connection import Link
from gcs.link.frame_encoding import pack_v2
from gcs.link.setpoints import MSG_ID, VelocitySetpoint
from gcs.link.timesync import answer_requests
from sitl.testing import free_udp_ports
from spacetime.clock import ManualClock, ScaledClock
from tests.test_link_peer import PeerVehicle, free_udp_port, running_peer

_mav = mavutil.mavlink
u8 = st.integers(0, 255)
speeds = st.floats(-20.0, 20.0, allow_nan=False) | st.just(0.0) | st.just(-0.0)


def _pymavlink_frame(seq: int, sysid: int, compid: int, msg: object) -> bytes:
    mav = _mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    return bytes(msg.pack(mav))  # type: ignore[attr-defined]


@given(seq=u8, sysid=u8, compid=u8, payload=st.binary(min_size=1, max_size=255))
@example(seq=0, sysid=255, compid=190, payload=b"\x00" * 51)  # all zeros: one byte is kept
@example(seq=255, sysid=1, compid=1, payload=b"\x01" + b"\x00" * 40)
def test_any_payload_packs_as_pymavlink_packs_it(
    seq: int, sysid: int, compid: int, payload: bytes
) -> None:
    mav = _mav.MAVLink(None, srcSystem=sysid, srcComponent=compid)
    mav.seq = seq
    msg = _mav.MAVLink_set_position_target_local_ned_message(0, 0, 0, 0, 0, *[0.0] * 11)
    want = bytes(msg._pack(mav, msg.crc_extra, payload))
    assert pack_v2(seq, sysid, compid, MSG_ID, msg.crc_extra, payload) == want


@given(
    seq=u8,
    target=st.integers(1, 255),
    compid=u8,
    v=st.tuples(speeds, speeds, speeds),
    yaw_rate=st.none() | st.floats(-3.0, 3.0, allow_nan=False),
    boot_ms=st.integers(0, 2**40),
)
@example(seq=7, target=1, compid=1, v=(0.0, 0.0, 0.0), yaw_rate=None, boot_ms=0)
def test_setpoint_payload_is_the_encoded_message(
    seq: int,
    target: int,
    compid: int,
    v: tuple[float, float, float],
    yaw_rate: float | None,
    boot_ms: int,
) -> None:
    sp = VelocitySetpoint.from_ned("alpha", np.array(v), yaw_rate)
    mav = _mav.MAVLink(None, srcSystem=255, srcComponent=190)
    want = _pymavlink_frame(seq, 255, 190, sp.encode(mav, target, compid, boot_ms))
    extra = _mav.MAVLink_set_position_target_local_ned_message.crc_extra
    got = pack_v2(seq, 255, 190, MSG_ID, extra, sp.payload(target, compid, boot_ms))
    assert got == want
    back = _mav.MAVLink(None).parse_char(got)
    assert (back.vx, back.vy, back.vz) == tuple(np.float32(v))
    assert back.type_mask == sp.type_mask and back.target_system == target


def test_stream_keeps_the_sequence_counters_and_tap_of_the_link() -> None:
    """Setpoints packed by the link and messages packed by pymavlink share one sequence: the
    peer receives every frame the tap saw, in order, numbered without a gap."""

    async def main() -> None:
        seen: list[tuple[str, bytes]] = []
        mgr = LinkManager(ScaledClock(10.0), heartbeat_hz=0)
        mgr.add_tap(lambda d, raw, t: seen.append((d, raw)))
        port = free_udp_port()
        veh = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{port}", 1, "px4")
        async with mgr, running_peer([PeerVehicle(1)], connect_to=port) as peer:
            await veh.wait_heartbeat(10)
            mav = veh.link.mav
            sent0, bytes0, seq0 = mav.total_packets_sent, mav.total_bytes_sent, mav.seq
            for i in range(20):
                veh.send_velocity(np.array([0.1 * i, -0.5, 0.25]))
                if i % 5 == 0:
                    veh.link.send_heartbeat()
            n = 20 + 4
            await veh.wait_until(lambda s: len([r for r in peer.raw_in if r[5] == 255]) >= n, 10)
            outs = [raw for d, raw in seen if d == "out"][-n:]
            ours = [raw for raw in peer.raw_in if raw[5] == 255][-n:]
            assert ours == outs  # byte for byte, in order
            assert [r[4] for r in outs] == [(seq0 + k) % 256 for k in range(n)]
            assert mav.total_packets_sent - sent0 == n
            assert mav.total_bytes_sent - bytes0 == sum(len(r) for r in outs)
            assert len(veh.state.setpoints_sent) >= 20
            parser = _mav.MAVLink(None)
            vx = [m.vx for m in map(parser.parse_char, outs) if m.get_type().startswith("SET_")]
            assert all(math.isclose(a, 0.1 * i, abs_tol=1e-6) for i, a in enumerate(vx))

    asyncio.run(main())


@settings(max_examples=20, deadline=None)
@given(ts1=st.lists(st.integers(-(2**63), 2**63 - 1), min_size=1, max_size=6), seq=u8)
@example(ts1=[0], seq=255)  # an all-zero answer's payload: trailing zeros cut as pymavlink cuts
def test_timesync_answers_are_the_frames_pymavlink_would_send(ts1: list[int], seq: int) -> None:
    """A vehicle's TIMESYNC requests are answered through ``send_packed``: the frame pymavlink
    would have packed for ``timesync_encode(tc1, ts1)``, with the link's sequence number."""

    async def main() -> None:
        clock = ManualClock(wall_origin=0.0)  # tc1 = 0 ns on the first answer
        (port,) = free_udp_ports(1)
        link = Link(f"udpin:127.0.0.1:{port}", clock=clock, heartbeat_hz=0)
        await link.open()
        try:
            link.attach(1, "alpha")
            vehicle = _mav.MAVLink(None, srcSystem=1, srcComponent=1)
            at = ("127.0.0.1", 41001)
            link.receive(
                _pymavlink_frame(0, 1, 1, _mav.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)), at
            )
            out: list[bytes] = []
            link.add_tap(lambda d, raw, t: out.append(raw) if d == "out" else None)
            answer_requests(link, clock)
            link.mav.seq = seq
            want = []
            for k, t in enumerate(ts1):
                clock.advance(0.25 * k)
                link.receive(bytes(_mav.MAVLink_timesync_message(0, t).pack(vehicle)), at)
                tc1 = int(clock.wall() * 1e9)
                enc = _mav.MAVLink(None, srcSystem=255, srcComponent=190)
                enc.seq = (seq + k) % 256
                want.append(bytes(_mav.MAVLink_timesync_message(tc1, t).pack(enc)))
            assert out == want
            assert link.vehicle(1).stats.sent == len(ts1)
        finally:
            await link.close()

    asyncio.run(main())
