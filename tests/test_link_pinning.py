"""Pinned peers on udpin links: the rules (``gcs.link.peers``), signature checks, and a real link.

The rules are pure and tested with a clock passed in; the link tests use raw UDP sockets on
127.0.0.1 free ports standing in for vehicles and strangers, with bounded waits.
"""

from __future__ import annotations

import asyncio
import socket
import time
from typing import Any

import pytest
from hypothesis import example, given
from hypothesis import strategies as st
from pymavlink import mavutil

from gcs.config.link_guard import LinkGuardConfig
from gcs.config.mission import MissionConfig
from gcs.config.signing import SigningConfig, SigningKey
from gcs.link import Link
from gcs.link.peers import (
    MAX_SOURCES,
    OTHERS,
    PENDING_S,
    Offer,
    PeerTable,
    heartbeat_sysids,
)
from gcs.link.signing import SignatureVerifier, Verdict, signing_timestamp
from sitl.testing import free_udp_ports
from spacetime.clock import ScaledClock
from spacetime.loader import ConfigError, load_yaml_model

_M = mavutil.mavlink
A = ("127.0.0.1", 40001)
B = ("127.0.0.1", 40002)
SECRET = bytes(range(32))


def _enc(sysid: int, key: bytes | None = None, stamp: int | None = None) -> Any:
    enc = _M.MAVLink(None, srcSystem=sysid, srcComponent=1)
    if key is not None:
        enc.signing.secret_key = key
        enc.signing.sign_outgoing = True
        enc.signing.link_id = 0
        enc.signing.timestamp = stamp if stamp is not None else signing_timestamp(time.time())
    return enc


def _heartbeat(enc: Any) -> bytes:
    msg = enc.heartbeat_encode(_M.MAV_TYPE_QUADROTOR, _M.MAV_AUTOPILOT_PX4, 0, 0, 4)
    return bytes(msg.pack(enc))


def _frame(enc: Any, heartbeat: bool) -> bytes:
    if heartbeat:
        return _heartbeat(enc)
    return bytes(enc.system_time_encode(1, 2).pack(enc))


# -- the frame walk ----------------------------------------------------------------------------
frames = st.lists(
    st.tuples(st.integers(1, 254), st.booleans(), st.booleans()), min_size=1, max_size=8
)


@given(frames)
@example([(7, True, True), (7, False, False)])
def test_the_walk_finds_exactly_the_heartbeats_of_packed_frames(
    spec: list[tuple[int, bool, bool]],
) -> None:
    data = b"".join(_frame(_enc(s, SECRET if signed else None), hb) for s, hb, signed in spec)
    assert heartbeat_sysids(data) == [s for s, hb, _ in spec if hb]


@given(st.binary(max_size=300))
def test_the_walk_never_fails_on_any_bytes(data: bytes) -> None:
    found = heartbeat_sysids(data)
    assert all(0 <= s <= 255 for s in found)
    if data[:1] not in (b"\xfd", b"\xfe"):
        assert found == []  # junk is refused at its first byte


# -- the table ----------------------------------------------------------------------------------
def test_first_heartbeat_pins_and_a_heartbeat_from_elsewhere_is_a_spoof_while_the_vehicle_talks() -> (
    None
):
    t = PeerTable()
    assert t.offer(1, A, 0.0, signing=False, signed=False) is Offer.PINNED
    assert t.offer(1, A, 0.1, signing=False, signed=False) is Offer.SAME
    t.heard(A, 0.2)
    assert t.offer(1, B, 0.3, signing=False, signed=False) is Offer.SPOOF
    assert t.address[1] == A and t.destinations == (A,)


def test_an_unsigned_repin_needs_the_pinned_address_silent() -> None:
    guard = LinkGuardConfig(repin_silence_s=0.5)
    t = PeerTable(guard)
    t.offer(1, A, 0.0, signing=False, signed=False)
    t.heard(A, 1.0)
    assert t.offer(1, B, 1.4, signing=False, signed=False) is Offer.SPOOF
    assert t.offer(1, B, 1.5, signing=False, signed=False) is Offer.REPINNED
    assert t.address[1] == B and t.sysids_at(A) is None and t.repins == 1


def test_a_pending_heartbeat_repins_once_the_old_address_falls_silent() -> None:
    t = PeerTable(LinkGuardConfig(repin_silence_s=0.5))
    t.offer(1, A, 0.0, signing=False, signed=False)
    t.heard(A, 1.0)
    assert t.offer(1, B, 1.1, signing=False, signed=False) is Offer.SPOOF
    assert t.is_pending(B)
    assert t.promote(B, 1.3) == []  # A was heard 0.3 s ago
    assert t.promote(B, 1.5) == [(1, A)]
    assert t.address[1] == B and not t.is_pending(B)


def test_a_pending_heartbeat_expires() -> None:
    t = PeerTable(LinkGuardConfig(repin_silence_s=0.5))
    t.offer(1, A, 0.0, signing=False, signed=False)
    t.heard(A, 1.0)
    t.offer(1, B, 1.1, signing=False, signed=False)
    assert t.promote(B, 1.1 + PENDING_S + 0.01) == []
    assert t.address[1] == A and not t.is_pending(B)


def test_signing_pins_and_repins_on_signed_heartbeats_only() -> None:
    t = PeerTable()
    assert t.offer(1, A, 0.0, signing=True, signed=False) is Offer.UNSIGNED
    assert 1 not in t.address
    assert t.offer(1, A, 0.0, signing=True, signed=True) is Offer.PINNED
    t.heard(A, 1.0)
    assert t.offer(1, B, 1.0, signing=True, signed=False) is Offer.UNSIGNED
    assert t.offer(1, B, 1.0, signing=True, signed=True) is Offer.REPINNED  # no silence needed


def test_a_mission_can_forbid_repinning() -> None:
    t = PeerTable(LinkGuardConfig(repin=False))
    t.offer(1, A, 0.0, signing=True, signed=True)
    assert t.offer(1, B, 100.0, signing=True, signed=True) is Offer.FORBIDDEN
    assert t.address[1] == A


def test_many_vehicles_behind_one_address_each_keep_their_own_pin() -> None:
    t = PeerTable()
    t.offer(1, A, 0.0, signing=False, signed=False)
    t.offer(2, A, 0.0, signing=False, signed=False)
    t.offer(3, B, 0.0, signing=False, signed=False)
    assert t.sysids_at(A) == {1, 2} and t.sysids_at(B) == {3}
    assert sorted(t.destinations) == [A, B]


@given(
    gaps=st.lists(st.floats(0.001, 0.49), min_size=1, max_size=40),
    spoof_at=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=40),
)
def test_while_the_vehicle_talks_more_often_than_the_silence_no_spoof_ever_repins(
    gaps: list[float], spoof_at: list[float]
) -> None:
    t = PeerTable(LinkGuardConfig(repin_silence_s=0.5))
    t.offer(1, A, 0.0, signing=False, signed=False)
    now = 0.0
    for gap, frac in zip(gaps, spoof_at, strict=False):
        t.offer(1, B, now + frac * gap, signing=False, signed=False)
        t.promote(B, now + frac * gap)
        now += gap
        t.heard(A, now)
    assert t.address[1] == A


def test_drops_are_counted_by_source_and_reported_once_they_last() -> None:
    t = PeerTable()
    reports = [t.drop(B, 6, 0.1 * i) for i in range(30)]
    assert reports.count(True) == 1 and t.sources[B].datagrams == 30
    assert t.spoof(B, 1, 3.0) and not t.spoof(B, 1, 3.1)
    assert t.sources[B].spoofs == 2 and t.sources[B].claimed == {1}
    # an address that turns out to be a vehicle's: what it sent before its HEARTBEAT was its own
    t.drop(A, 10, 0.0)
    t.offer(5, A, 0.5, signing=False, signed=False)
    assert A not in t.sources and t.early == 1


def test_a_flood_from_ever_new_addresses_is_counted_in_bounded_memory() -> None:
    t = PeerTable()
    for i in range(MAX_SOURCES + 500):
        t.drop(("127.0.0.1", 1 + i), 6, 0.0)
    assert len(t.sources) == MAX_SOURCES + 1
    assert t.sources[OTHERS].datagrams == 500 and t.dropped == MAX_SOURCES + 500


def test_the_probe_budget_refills_at_its_rate() -> None:
    t = PeerTable(LinkGuardConfig(probe_hz=10.0))
    granted = sum(t.may_probe(0.0) for _ in range(100))
    assert granted == 10
    assert sum(t.may_probe(1.0) for _ in range(100)) == 10


# -- signatures ----------------------------------------------------------------------------------
def test_verifier_accepts_good_refuses_bad_unsigned_and_replayed() -> None:
    v = SignatureVerifier(SigningKey(SECRET))
    enc = _enc(1, SECRET)
    first = _heartbeat(enc)
    now = time.time()
    assert v.check(first, now) is Verdict.OK
    assert v.check(first, now) is Verdict.REPLAY
    assert v.check(_heartbeat(_enc(1)), now) is Verdict.UNSIGNED
    assert v.check(_heartbeat(_enc(1, bytes(32))), now) is Verdict.BAD_SIGNATURE
    old = _enc(2, SECRET, stamp=signing_timestamp(now - 120.0))
    assert v.check(_heartbeat(old), now) is Verdict.REPLAY  # a new stream two minutes old


def test_a_forged_far_future_timestamp_cannot_lock_a_vehicle_out() -> None:
    v = SignatureVerifier(SigningKey(SECRET))
    now = time.time()
    forged = _enc(1, bytes(32), stamp=signing_timestamp(now + 10_000.0))
    assert v.check(_heartbeat(forged), now) is Verdict.BAD_SIGNATURE
    assert v.check(_heartbeat(_enc(1, SECRET)), now) is Verdict.OK


def test_accept_unsigned_names_messages_and_refuses_unknown_names() -> None:
    cfg = SigningConfig(key=SECRET.hex(), accept_unsigned=["statustext"])
    assert cfg.unsigned_ok() == frozenset({"STATUSTEXT", "RADIO_STATUS"})
    assert SigningConfig(key=SECRET.hex()).unsigned_ok() == frozenset({"RADIO_STATUS"})
    assert SigningConfig(key=SECRET.hex(), accept_unsigned=True).unsigned_ok() is None
    with pytest.raises(ValueError, match="NOT_A_MESSAGE"):
        SigningConfig(key=SECRET.hex(), accept_unsigned=["NOT_A_MESSAGE"])


def test_link_guard_section_loads_and_errors_name_the_key(tmp_path: Any) -> None:
    import yaml

    from tests.flight_helpers import ROOT

    data = yaml.safe_load((ROOT / "indoor-px4.yaml").read_text())
    data["qtable"] = None
    data["link_guard"] = {"repin": False, "repin_silence_s": 1.5}
    path = tmp_path / "m.yaml"
    path.write_text(yaml.safe_dump(data))
    m = load_yaml_model(MissionConfig, path)
    assert m.link_guard.repin is False and m.link_guard.repin_silence_s == 1.5
    data["link_guard"] = {"repin_silence_s": -1}
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ConfigError, match=r"link_guard\.repin_silence_s"):
        load_yaml_model(MissionConfig, path)


# -- a real link ----------------------------------------------------------------------------------
class _Udp:
    """A UDP socket on 127.0.0.1 speaking for ``sysid`` (or anyone) to ``port``."""

    def __init__(self, port: int, sysid: int, key: bytes | None = None) -> None:
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        while self.sock.getsockname()[1] == port:
            # The OS may hand out the very port just found free for the link, which opens
            # later: take another one.
            spare = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            spare.bind(("127.0.0.1", 0))
            self.sock.close()
            self.sock = spare
        self.sock.settimeout(0.05)
        self.addr = self.sock.getsockname()[:2]
        self.to = ("127.0.0.1", port)
        self.enc = _enc(sysid, key)

    def heartbeat(self) -> None:
        self.sock.sendto(_heartbeat(self.enc), self.to)

    def send(self, msg: Any) -> None:
        self.sock.sendto(bytes(msg.pack(self.enc)), self.to)

    def received(self) -> list[Any]:
        out, parser = [], _M.MAVLink(None)
        while True:
            try:
                data = self.sock.recv(65536)
            except OSError:
                return out
            out += [m for m in parser.parse_buffer(data) or [] if m.get_type() != "BAD_DATA"]


async def _until(pred: Any, timeout: float = 3.0) -> bool:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        await asyncio.sleep(0.01)
    return bool(pred())


def test_two_vehicles_behind_one_port_and_a_spoofer_of_one_of_them() -> None:
    async def main() -> None:
        (port,) = free_udp_ports(1)
        link = Link(f"udpin:127.0.0.1:{port}", clock=ScaledClock(1.0), heartbeat_hz=0)
        one, two = link.attach(1, "alpha"), link.attach(2, "bravo")
        events: list[str] = []
        link.add_event_listener(events.append)
        router = _Udp(port, 1)  # both vehicles speak from one address (a radio, a router)
        enc2 = _enc(2)
        stranger = _Udp(port, 2)
        async with link:
            router.heartbeat()
            router.sock.sendto(_heartbeat(enc2), router.to)
            assert await _until(lambda: one.heartbeat is not None and two.heartbeat is not None)
            assert link.peers is not None and link.peers.sysids_at(router.addr) == {1, 2}
            # the stranger claims bravo: its heartbeat and its position never reach bravo
            for _ in range(5):
                stranger.heartbeat()
                stranger.send(stranger.enc.local_position_ned_encode(0, 9, 9, 9, 0, 0, 0))
                await asyncio.sleep(0.02)
            assert await _until(lambda: link.peers is not None and link.peers.dropped >= 10)
            assert two.position is None
            # what we send to bravo goes to the router's address only
            link.send(link.mav.system_time_encode(0, 0), two)
            link.send_heartbeat()
            assert await _until(lambda: bool(router.received()))
            assert stranger.received() == []
        rows = link.drop_report()
        src = f"{stranger.addr[0]}:{stranger.addr[1]}"
        (row,) = [r for r in rows if r["source"] == src]
        assert row["spoofs"] == 5 and row["claimed"] == ["bravo"] and row["datagrams"] == 10
        assert any(f"{src} claims bravo's system id 2" in e for e in events)

    asyncio.run(main())


def test_signing_link_takes_radio_status_and_named_messages_unsigned_and_nothing_else() -> None:
    async def main() -> None:
        (port,) = free_udp_ports(1)
        link = Link(f"udpin:127.0.0.1:{port}", clock=ScaledClock(1.0), heartbeat_hz=0)
        state = link.attach(1, "alpha")
        veh = _Udp(port, 1, key=SECRET)
        unsigned = _Udp(port, 1)
        unsigned.sock.close()
        unsigned.sock = veh.sock  # the same address, sending without the key
        radio_seen: list[Any] = []
        link.subscribe("RADIO_STATUS", lambda s, m: radio_seen.append(m))
        async with link:
            link.enable_signing(SigningKey(SECRET), 0, accept_unsigned=["STATUSTEXT"])
            unsigned.heartbeat()  # an unsigned first HEARTBEAT does not pin on a signing link
            await asyncio.sleep(0.1)
            assert link.peers is not None and link.peers.address == {}
            veh.heartbeat()
            assert await _until(lambda: state.heartbeat is not None)
            unsigned.send(unsigned.enc.radio_status_encode(200, 190, 100, 5, 5, 0, 0))
            unsigned.send(unsigned.enc.statustext_encode(4, b"hello unsigned"))
            unsigned.send(unsigned.enc.local_position_ned_encode(0, 9, 9, 9, 0, 0, 0))
            wrong = _enc(1, bytes(32))  # signed, with another key
            ack = wrong.command_ack_encode(400, 0, 0, 0, 255, 190)
            veh.sock.sendto(bytes(ack.pack(wrong)), veh.to)
            assert await _until(lambda: bool(radio_seen) and bool(state.statustext))
            assert await _until(lambda: link.unsigned_rejected >= 2 and link.bad_signatures >= 1)
            assert state.position is None  # the forged telemetry never touched the state

    asyncio.run(main())


def test_a_signed_heartbeat_from_a_new_address_repins_unless_the_mission_forbids_it() -> None:
    for repin in (True, False):

        async def main(repin: bool = repin) -> None:
            (port,) = free_udp_ports(1)
            guard = LinkGuardConfig(repin=repin)
            link = Link(
                f"udpin:127.0.0.1:{port}", clock=ScaledClock(1.0), heartbeat_hz=0, guard=guard
            )
            state = link.attach(1, "alpha")
            events: list[str] = []
            link.add_event_listener(events.append)
            old, new = _Udp(port, 1, key=SECRET), _Udp(port, 1, key=SECRET)
            new.enc = old.enc  # one vehicle, one signing stream, two addresses
            async with link:
                link.enable_signing(SigningKey(SECRET), 0)
                old.heartbeat()
                assert await _until(lambda: state.heartbeat is not None)
                new.heartbeat()
                await _until(lambda: any("re-pinned" in e or "claims" in e for e in events))
                assert link.peers is not None
                assert link.peers.address[1] == (new.addr if repin else old.addr)
                link.send(link.mav.system_time_encode(0, 0), state)
                await asyncio.sleep(0.1)
                got_new, got_old = new.received(), old.received()
                assert bool(got_new) == repin and bool(got_old) != repin
            if repin:
                assert any("re-pinned" in e and "signed HEARTBEAT" in e for e in events)
            else:
                assert any("re-pinning is off" in e for e in events)

        asyncio.run(main())
