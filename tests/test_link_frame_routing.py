"""Routing frames by message id before decoding (``gcs.link.frame_routing``) changes nothing a
vehicle's state, its link statistics, the counters or the tlog see.

Differential: the same datagrams go to two links, one routing (nothing subscribes to every
type) and one decoding every frame (a ``"*"`` subscriber turns routing off), and both must end
in the same state with the same bytes tapped. The datagrams are a real PX4's traffic
(``../shared/golden``), hostile frames (``sitl.fuzz``) and single-byte corruptions of both.
"""

from __future__ import annotations

import asyncio
import math
import tempfile
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from pymavlink import mavutil

from gcs.link.connection import Link
from gcs.link.frame_routing import MAX_FRAMES, crc_ok, whole_v2_frames
from gcs.link.vehicle_state import HANDLERS, SANE, VehicleState
from gcs.record.mavframe import single_frame_msgid, split_frames
from gcs.record.tlog import TlogWriter, read_tlog_raw
from sitl.fuzz import HostileFrames
from sitl.testing import free_udp_ports
from spacetime.clock import ManualClock

M = mavutil.mavlink
GOLDEN = Path(__file__).resolve().parents[2] / "shared" / "golden" / "px4-1.16.0-sih"
ALPHA_AT, STRANGER_AT = ("127.0.0.1", 41001), ("127.0.0.1", 41999)


def packed(msg: Any, sysid: int = 1, seq: int = 0) -> bytes:
    enc = M.MAVLink(None, srcSystem=sysid, srcComponent=1)
    enc.seq = seq
    return bytes(msg.pack(enc))


def golden_frames(limit: int = 6000) -> list[bytes]:
    """The first ``limit`` frames PX4 instance 1 sent in a recorded one-vehicle flight."""
    path = GOLDEN / "flight-one-vehicle.tlog"
    if not path.is_file():
        pytest.skip(f"{path}: recording not available")
    conn = mavutil.mavlink_connection(str(path), robust_parsing=True)
    out: list[bytes] = []
    while len(out) < limit and (m := conn.recv_match(blocking=False)) is not None:
        if m.get_type() != "BAD_DATA" and m.get_srcSystem() == 1:
            out.append(bytes(m.get_msgbuf()))
    conn.close()
    return out


def datagrams(frames: list[bytes], rng: np.random.Generator) -> Iterator[bytes]:
    """Frames grouped 1..6 to a datagram, as PX4 batches its output."""
    i = 0
    while i < len(frames):
        k = int(rng.integers(1, 7))
        yield b"".join(frames[i : i + k])
        i += k


# -- the frame walk -----------------------------------------------------------------------------
MESSAGES = st.sampled_from(
    [
        M.MAVLink_local_position_ned_message(1, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3),
        M.MAVLink_attitude_message(2, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0),
        M.MAVLink_heartbeat_message(2, 12, 145, 6 << 16, 4, 3),
        M.MAVLink_vfr_hud_message(0.0, 0.0, 0, 0, 0.0, 0.0),
        M.MAVLink_highres_imu_message(1, *([0.5] * 13), 0xFFFF, 0),
    ]
)


@given(st.lists(MESSAGES, min_size=1, max_size=8), st.integers(0, 255))
def test_whole_frames_are_tiled_and_checked(msgs: list[Any], seq: int) -> None:
    frames = [packed(m, seq=(seq + i) % 256) for i, m in enumerate(msgs)]
    data = b"".join(frames)
    walked = whole_v2_frames(data)
    assert walked is not None
    assert [data[o : o + n] for o, n, _ in walked] == frames
    assert [mid for _, _, mid in walked] == [m.get_msgId() for m in msgs]
    assert all(crc_ok(data, f) for f in walked)


@given(st.lists(MESSAGES, min_size=1, max_size=4), st.data())
def test_a_corrupted_byte_never_passes_as_a_frame_that_was_not_sent(
    msgs: list[Any], data: st.DataObject
) -> None:
    frames = [packed(m, seq=i) for i, m in enumerate(msgs)]
    good = b"".join(frames)
    at = data.draw(st.integers(0, len(good) - 1))
    flip = data.draw(st.integers(1, 255))
    bad = bytearray(good)
    bad[at] ^= flip
    walked = whole_v2_frames(bytes(bad))
    if walked is None:
        return  # the full parser takes it, as before
    accepted = [bytes(bad[o : o + n]) for o, n, mid in walked if crc_ok(bytes(bad), (o, n, mid))]
    assert all(f in frames for f in accepted)


def test_what_the_walk_leaves_to_the_full_parser() -> None:
    lp = packed(M.MAVLink_local_position_ned_message(1, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3))
    v1 = M.MAVLink(None, srcSystem=1, srcComponent=1)
    v1.WIRE_PROTOCOL_VERSION = "1.0"
    assert whole_v2_frames(lp) is not None
    assert whole_v2_frames(lp[:-1]) is None  # cut short
    assert whole_v2_frames(lp + b"\x00") is None  # junk after it
    assert whole_v2_frames(b"") is None
    signed = bytearray(lp)
    signed[2] = M.MAVLINK_IFLAG_SIGNED
    assert whole_v2_frames(bytes(signed) + bytes(13)) is None  # signed: checked by the verifier
    assert whole_v2_frames(lp * (MAX_FRAMES + 1)) is None
    assert whole_v2_frames(lp * MAX_FRAMES) is not None


@given(st.binary(max_size=80) | st.lists(MESSAGES, min_size=1, max_size=3).map(
    lambda ms: b"".join(packed(m) for m in ms)))  # fmt: skip
@example(b"\xfd\x00\x00\x00\x00\x01\x01\x00\x00\x00\x00\x00")
@example(b"\xfe\x00\x00\x01\x01\x00\x00\x00")
def test_single_frame_id_agrees_with_the_header_walk(buf: bytes) -> None:
    frames = split_frames(buf)
    expected = frames[0].msgid if frames is not None and len(frames) == 1 else None
    assert single_frame_msgid(buf) == expected


# -- a routing link against a decoding one ------------------------------------------------------
READ = {*HANDLERS, *SANE, "HEARTBEAT"}


def _snapshot(s: VehicleState) -> dict[str, Any]:
    def arr(x: Any) -> Any:
        return None if x is None else [float(v) for v in np.ravel(x)]

    return {
        "heartbeat": s.heartbeat,
        "position": None
        if s.position is None
        else (
            arr(s.position.position),
            arr(s.position.velocity),
            s.position.time_boot_ms,
            s.position.received,
        ),
        "attitude": None if s.attitude is None else (s.attitude.roll, s.attitude.yaw),
        "battery": s.battery,
        "landed": (s.landed_state, s.landed_state_received),
        "global": None if s.global_position is None else s.global_position.latitude_deg,
        "gps": s.gps,
        "home": None if s.home is None else arr(s.home.local),
        "statustext": list(s.statustext),
        "params": repr(dict(s.params)),  # a forged NaN value: equal by its text
        "stats": (
            s.stats.received,
            s.stats.lost,
            s.stats.last_heard,
            s.stats.rejected,
            s.stats.signed,
            s.stats.mavlink1,
        ),
        "reboots": s.reboots,
        # the last message of each type, as its subscribers saw it (a forged NaN: by its text)
        "last": {
            k: (type(m), repr(m.to_dict()), bytes(m.get_msgbuf()), m.get_seq(), m.get_signed())
            for k, m in s.last.items()
            if k in READ  # the decoding link's has every type
        },
    }


def _pair(feed: list[tuple[bytes, tuple[str, int]]]) -> tuple[list[Any], list[Any]]:
    """Feed ``feed`` to a routing and a decoding link; their snapshots, counters, what the
    subscribers got in which order, the per-frame tap's frames and the tlog's bytes."""

    async def main(tmp: Path) -> list[list[Any]]:
        ports = free_udp_ports(2)
        out = []
        for i, port in enumerate(ports):
            clock = ManualClock()  # each link its own, both read the same times
            link = Link(f"udpin:127.0.0.1:{port}", clock=clock, heartbeat_hz=0)
            tlog = TlogWriter(tmp / f"{i}.tlog")
            await link.open()
            try:
                state = link.attach(1, "alpha")
                link.attach(2, "bravo")
                tapped: list[bytes] = []
                link.add_tap(lambda d, raw, t, _t=tapped: _t.append(bytes(raw)))
                link.add_tap(tlog.tap)  # takes a datagram's frames in one call
                # in order, each after the state took it in (the datagram's counts come first)
                delivered: list[tuple[str, int, int, bool]] = []
                for t in ("LOCAL_POSITION_NED", "GLOBAL_POSITION_INT", "HEARTBEAT"):
                    link.subscribe(
                        t,
                        lambda s, m, _d=delivered: _d.append(
                            (
                                m.get_type(),
                                m.get_srcSystem(),
                                m.get_seq(),
                                s.last[m.get_type()] is m,
                            )
                        ),
                    )
                link.receive(packed(M.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)), ALPHA_AT)
                if i == 1:
                    link.subscribe("*", lambda s, m: None)  # every frame decoded, as before
                assert link._read_all is (i == 1)
                for k, (data, addr) in enumerate(feed):
                    clock.advance(0.001 * (k % 7))
                    link.receive(data, addr)
                counters = (link.bad_packets, link.early_drops, dict(link.unknown_systems),
                    link.dropped, link.reads)  # fmt: skip
                tlog.close()
                logged = (tmp / f"{i}.tlog").read_bytes()
                out.append([_snapshot(state), counters, tapped, delivered, logged])
            finally:
                await link.close()
                tlog.close()
        return out

    with tempfile.TemporaryDirectory() as tmp:
        routed, decoded = asyncio.run(main(Path(tmp)))
    return routed, decoded


def test_a_real_px4s_traffic_routed_as_decoded() -> None:
    rng = np.random.default_rng(7)
    frames = golden_frames()
    feed = [(d, ALPHA_AT) for d in datagrams(frames, rng)]
    routed, decoded = _pair(feed)
    assert routed == decoded
    snap = routed[0]
    assert snap["position"] is not None and snap["heartbeat"] is not None
    assert len(routed[2]) == len(frames) + 1  # every frame tapped (and the first HEARTBEAT)
    assert routed[3] and routed[4]


def test_corrupted_px4_traffic_and_hostile_frames_routed_as_decoded() -> None:
    rng = np.random.default_rng(11)
    frames = golden_frames(3000)
    feed: list[tuple[bytes, tuple[str, int]]] = []
    for d in datagrams(frames, rng):
        if rng.random() < 0.3:
            b = bytearray(d)
            b[int(rng.integers(len(b)))] ^= int(rng.integers(1, 256))
            d = bytes(b)
        feed.append((d, ALPHA_AT))
    gen = HostileFrames(np.random.default_rng(5), side="gcs", protected=1, neighbours=(2, 3))
    for f in gen.frames(3000):
        feed.append((f.data, STRANGER_AT if rng.random() < 0.1 else ALPHA_AT))
    routed, decoded = _pair(feed)
    assert routed == decoded
    bad, *_ = routed[1]
    assert bad > 100  # the corruptions were seen as such, by both


def test_a_subscribed_type_is_decoded_while_subscribed() -> None:
    async def main() -> None:
        (port,) = free_udp_ports(1)
        link = Link(f"udpin:127.0.0.1:{port}", clock=ManualClock(), heartbeat_hz=0)
        await link.open()
        try:
            link.attach(1, "alpha")
            link.receive(packed(M.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)), ALPHA_AT)
            hud = packed(M.MAVLink_vfr_hud_message(1.0, 2.0, 90, 50, -1.0, 0.5))
            seen: list[float] = []
            stop = link.subscribe("VFR_HUD", lambda s, m: seen.append(m.groundspeed))
            link.receive(hud, ALPHA_AT)
            stop()
            link.receive(hud, ALPHA_AT)
            assert seen == [2.0]
            assert link.vehicle(1).stats.received == 3  # the unread one still counts
            assert math.isclose(link.vehicle(1).last["VFR_HUD"].airspeed, 1.0)
        finally:
            await link.close()

    asyncio.run(main())


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_random_px4_batches_routed_as_decoded(seed: int) -> None:
    rng = np.random.default_rng(seed)
    frames = golden_frames(400)
    start = int(rng.integers(0, 200))
    feed = [(d, ALPHA_AT) for d in datagrams(frames[start:], rng)]
    routed, decoded = _pair(feed)
    assert routed == decoded


def test_a_datagrams_frames_are_logged_in_order_before_any_answer_and_never_a_key() -> None:
    """One datagram: its frames reach the tlog (one call) and a per-frame tap in wire order,
    SETUP_SIGNING (it carries a key) reaches neither, and what a subscriber sends in answer is
    logged after the whole datagram it answers."""

    async def main(tmp: Path) -> None:
        (port,) = free_udp_ports(1)
        link = Link(f"udpin:127.0.0.1:{port}", clock=ManualClock(), heartbeat_hz=0)
        tlog = TlogWriter(tmp / "t.tlog")
        await link.open()
        try:
            link.attach(1, "alpha")
            link.receive(packed(M.MAVLink_heartbeat_message(2, 12, 0, 0, 4, 3)), ALPHA_AT)
            order: list[tuple[str, bytes]] = []
            link.add_tap(lambda d, raw, t: order.append((d, bytes(raw))))
            link.add_tap(tlog.tap)
            link.subscribe(
                "LOCAL_POSITION_NED",
                lambda s, m: link.send(link.mav.command_long_encode(1, 1, 400, 0, *[0.0] * 7), s),
            )
            key = bytes(range(100, 132))
            frames = [
                packed(M.MAVLink_local_position_ned_message(1, 1.0, 2.0, -3.0, 0, 0, 0), seq=1),
                packed(M.MAVLink_setup_signing_message(255, 190, list(key), 7), seq=2),
                packed(M.MAVLink_highres_imu_message(1, *([0.5] * 13), 0xFFFF, 0), seq=3),
                packed(M.MAVLink_attitude_message(2, 0.1, 0.2, 0.3, 0.0, 0.0, 0.0), seq=4),
            ]
            assert whole_v2_frames(b"".join(frames)) is not None  # the routed path
            link.receive(b"".join(frames), ALPHA_AT)
            expected_in = [frames[0], frames[2], frames[3]]
            assert [raw for d, raw in order if d == "in"] == expected_in
            assert [d for d, _ in order] == ["in", "in", "in", "out"]
            assert link.vehicle(1).stats.received == 5  # the key's frame counts, unlogged
        finally:
            await link.close()
            tlog.close()
        logged = [r.raw for r in read_tlog_raw(tmp / "t.tlog")]
        assert logged[:3] == expected_in and len(logged) == 4
        assert key not in (tmp / "t.tlog").read_bytes()

    with tempfile.TemporaryDirectory() as tmp:
        asyncio.run(main(Path(tmp)))
