"""The simulator on the wire: endpoints, shared sockets, signing and injected link faults."""

from __future__ import annotations

import contextlib
import socket
import time

import pytest
from pymavlink import mavutil

from sitl.config import FaultConfig, VehicleSim
from sitl.fleet import Fleet, VehicleSpec
from sitl.testing import Gcs, free_tcp_port, free_udp_ports, wait_until
from sitl.transport import Endpoint, PeerPolicy, SimLink, endpoint_for
from spacetime.clock import ScaledClock

M = mavutil.mavlink
KEY_HEX = "11" * 32
pytestmark = pytest.mark.slow


@pytest.mark.parametrize(
    ("url", "index", "expected"),
    [
        (
            "udpin:127.0.0.1:14540",
            0,
            Endpoint("udp_send", ("127.0.0.1", 14580), ("127.0.0.1", 14540)),
        ),
        (
            "udpin:0.0.0.0:14542",
            2,
            Endpoint("udp_send", ("127.0.0.1", 14582), ("127.0.0.1", 14542)),
        ),
        (
            "udp:localhost:14550",
            1,
            Endpoint("udp_send", ("127.0.0.1", 14581), ("127.0.0.1", 14550)),
        ),
        ("udpout:127.0.0.1:14600", 3, Endpoint("udp_listen", ("127.0.0.1", 14600))),
        ("tcp:127.0.0.1:5770", 1, Endpoint("tcp_serve", ("127.0.0.1", 5770))),
    ],
)
def test_endpoint_mirrors_real_sitl(url: str, index: int, expected: Endpoint) -> None:
    assert endpoint_for(url, index) == expected


@pytest.mark.parametrize(
    ("url", "words"),
    [
        ("udpin:10.0.0.5:14540", "loopback"),
        ("/dev/ttyACM0:57600", "serial"),
        ("tcpin:127.0.0.1:5760", "tcpin"),
    ],
)
def test_endpoint_refuses_what_it_cannot_simulate(url: str, words: str) -> None:
    with pytest.raises(ValueError, match=words):
        endpoint_for(url, 0)


def test_local_port_override() -> None:
    assert endpoint_for("udpin:127.0.0.1:14540", 5, local_port=40000).local == ("127.0.0.1", 40000)


def _spec(link: str, sysid: int = 1, **sim: object) -> VehicleSpec:
    return VehicleSpec(f"v{sysid}", "px4", sysid, link, sim=VehicleSim.model_validate(sim))


def test_udpout_link_vehicle_listens_and_answers_the_sender() -> None:
    (port,) = free_udp_ports(1)
    a, b = _spec(f"udpout:127.0.0.1:{port}", 1), _spec(f"udpout:127.0.0.1:{port}", 2)
    b = VehicleSpec("v2", "ardupilot", 2, b.link, (2.0, 0.0))
    with Fleet([a, b], clock=ScaledClock(5)), Gcs(f"udpout:127.0.0.1:{port}") as gcs:
        gcs.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        assert gcs.heartbeat_from(1) is not None
        assert gcs.heartbeat_from(2) is not None
        # Same socket, two vehicles: each command reaches only its target_system.
        assert gcs.command(2, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 2) == M.MAV_RESULT_FAILED
        acks = []
        while (m := gcs.recv("COMMAND_ACK", 0.3)) is not None:
            acks.append(m)
        assert not any(m.get_srcSystem() == 1 for m in acks)


def test_signing_rejects_unsigned_and_badly_signed_commands() -> None:
    gcs_port, src = free_udp_ports(2)
    spec = _spec(f"udpin:127.0.0.1:{gcs_port}", 1, signing_key=f"hex:{KEY_HEX}", local_port=src)
    with Fleet([spec], clock=ScaledClock(5)) as fleet:
        with Gcs(f"udpin:127.0.0.1:{gcs_port}") as gcs:
            hb = gcs.heartbeat_from(1)
            assert hb is not None
            assert hb.get_signed() or hb._msgbuf[2] & 1, "the vehicle signs what it sends"
            assert gcs.command(1, M.MAV_CMD_COMPONENT_ARM_DISARM, 1, timeout=1.0) is None
            assert fleet["v1"].signing_rejected >= 1
            assert not fleet["v1"].state().armed
        with Gcs(f"udpin:127.0.0.1:{gcs_port}") as bad:
            bad.conn.setup_signing(
                bytes.fromhex("22" * 32), sign_outgoing=True, allow_unsigned_callback=_any
            )
            assert bad.heartbeat_from(1) is not None  # udpin learns where to send
            before = fleet["v1"].signing_rejected
            bad.mav.command_long_send(1, 1, M.MAV_CMD_COMPONENT_ARM_DISARM, 0, 1, 0, 0, 0, 0, 0, 0)
            assert wait_until(lambda: fleet["v1"].signing_rejected > before, 2.0)
            assert not fleet["v1"].state().armed
        with Gcs(f"udpin:127.0.0.1:{gcs_port}") as good:
            good.conn.setup_signing(bytes.fromhex(KEY_HEX), sign_outgoing=True)
            assert good.heartbeat_from(1) is not None
            assert good.command(1, M.MAV_CMD_COMPONENT_ARM_DISARM, 1) == M.MAV_RESULT_ACCEPTED
        kinds = [e for e in fleet.events if e.kind == "signing"]
        assert kinds and "Rejected" in kinds[0].text


def _any(*_: object) -> bool:
    return True


def test_a_signing_ardupilot_takes_unsigned_commands_on_serial0_as_the_firmware_does() -> None:
    # GCS_Signing.cpp: accept_unsigned_callback "always accept[s] channel 0" (USB on a board,
    # TCP 5760 in SITL): signing protects ArduPilot only on its other MAVLink ports
    port = free_tcp_port()
    spec = VehicleSpec(
        "v1", "ardupilot", 1, f"tcp:127.0.0.1:{port}", sim=VehicleSim(signing_key=f"hex:{KEY_HEX}")
    )
    with Fleet([spec], clock=ScaledClock(5)) as fleet, Gcs(f"tcp:127.0.0.1:{port}") as gcs:
        assert gcs.heartbeat_from(1) is not None
        result = gcs.command(1, M.MAV_CMD_DO_SET_MODE, 1, 4)  # GUIDED, unsigned
        assert result == M.MAV_RESULT_ACCEPTED
        assert fleet["v1"].signing_rejected == 0


def _count(gcs: Gcs, msg_type: str, seconds: float) -> int:
    n = 0
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        m = gcs.conn.recv_match(type=msg_type, blocking=True, timeout=0.05)
        n += m is not None
    return n


def test_packet_loss_drops_the_configured_share() -> None:
    gcs_port, src = free_udp_ports(2)
    spec = _spec(f"udpin:127.0.0.1:{gcs_port}", 1, local_port=src)
    with Fleet([spec], clock=ScaledClock(10)) as fleet, Gcs(f"udpin:127.0.0.1:{gcs_port}") as gcs:
        assert gcs.heartbeat_from(1) is not None
        clean = _count(gcs, "ATTITUDE", 0.6)
        fleet["v1"].set_loss(50)
        _count(gcs, "ATTITUDE", 0.05)
        stats = fleet["v1"].link_stats.sent
        passed0, dropped0 = stats.passed, stats.dropped
        lossy = _count(gcs, "ATTITUDE", 0.6)
        assert clean > 100
        assert 0.3 < lossy / clean < 0.7, (clean, lossy)
        passed, dropped = stats.passed - passed0, stats.dropped - dropped0
        assert 0.4 < dropped / (dropped + passed) < 0.6, (passed, dropped)


def test_latency_delays_replies_and_cut_link_silences() -> None:
    gcs_port, src = free_udp_ports(2)
    faults = FaultConfig(latency_ms=500)
    spec = VehicleSpec(
        "v1", "px4", 1, f"udpin:127.0.0.1:{gcs_port}", sim=VehicleSim(local_port=src)
    )
    with Fleet([spec], clock=ScaledClock(5)) as fleet, Gcs(f"udpin:127.0.0.1:{gcs_port}") as gcs:
        assert gcs.heartbeat_from(1) is not None

        def rtt() -> float:
            t0 = time.monotonic()
            assert gcs.command(1, M.MAV_CMD_SET_MESSAGE_INTERVAL, 33, 100_000) == 0
            return time.monotonic() - t0

        base = min(rtt() for _ in range(3))
        fleet["v1"].set_latency(faults.latency_ms)
        # 0.5 s each way at x5 = 0.1 s wall each way.
        slow = min(rtt() for _ in range(3))
        assert slow >= base + 0.18, (base, slow)
        fleet["v1"].set_latency(0)
        fleet["v1"].cut_link()
        time.sleep(0.2)
        while gcs.conn.recv_match(blocking=False) is not None:
            pass
        assert gcs.recv("HEARTBEAT", 0.6) is None
        fleet["v1"].restore_link()
        assert gcs.heartbeat_from(1, 2.0) is not None


def test_duplicates_send_each_packet_twice() -> None:
    gcs_port, src = free_udp_ports(2)
    spec = _spec(f"udpin:127.0.0.1:{gcs_port}", 1, local_port=src, faults={"duplicate_pct": 100})
    with Fleet([spec], clock=ScaledClock(5)), Gcs(f"udpin:127.0.0.1:{gcs_port}") as gcs:
        assert gcs.heartbeat_from(1) is not None
        gcs.mav.command_long_send(1, 1, M.MAV_CMD_DO_GRIPPER, 0, 0, 0, 0, 0, 0, 0, 0)
        acks = []
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            m = gcs.recv("COMMAND_ACK", 0.1)
            if m is not None and m.command == M.MAV_CMD_DO_GRIPPER:
                acks.append(m)
        # Each direction duplicates: 2 commands in, each ACKed, each ACK sent twice.
        assert len(acks) == 4


# -- who a vehicle's UDP socket talks to (the firmware's rule, sitl.transport.PeerPolicy) --------
def _sock() -> tuple[socket.socket, tuple[str, int]]:
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    s.settimeout(0.2)
    return s, s.getsockname()[:2]


def _heard(s: socket.socket) -> bool:
    try:
        return bool(s.recv(65536))
    except OSError:
        return False


def _read(link: SimLink, now: float) -> list[tuple[tuple[str, int], bytes]]:
    assert link.udp is not None
    out: list[tuple[tuple[str, int], bytes]] = []
    wait_until(lambda: bool(out.extend(link.read(link.udp, now)) or out), 1.0)  # type: ignore[arg-type]
    return out


@pytest.mark.parametrize("stranger_first", [False, True])
def test_px4_pins_its_first_sender_for_good_and_reads_anyone(stranger_first: bool) -> None:
    gcs, gcs_addr = _sock()
    stranger, stranger_addr = _sock()
    (local,) = free_udp_ports(1)
    link = SimLink(Endpoint("udp_send", ("127.0.0.1", local), gcs_addr), PeerPolicy.PIN_FIRST)
    try:
        link.send(b"before anyone spoke")
        assert _heard(gcs)  # PX4 streams to its configured partner port from the start
        first, second = (stranger, gcs) if stranger_first else (gcs, stranger)
        first.sendto(b"first", link.local_address)
        assert _read(link, 0.0)
        second.sendto(b"second", link.local_address)
        got = _read(link, 1.0)
        assert got and got[0][1] == b"second"  # parsed, whoever sent it
        link.send(b"telemetry")
        assert _heard(first) and not _heard(second)
    finally:
        link.close()
        gcs.close()
        stranger.close()
    assert link.partner == (stranger_addr if stranger_first else gcs_addr)


def test_ardupilot_udpclient_is_a_connected_socket_that_never_reads_strangers() -> None:
    gcs, gcs_addr = _sock()
    stranger, _ = _sock()
    (local,) = free_udp_ports(1)
    link = SimLink(Endpoint("udp_send", ("127.0.0.1", local), gcs_addr), PeerPolicy.CONNECTED)
    try:
        stranger.sendto(b"junk", link.local_address)
        gcs.sendto(b"gcs", link.local_address)
        got = _read(link, 0.0)
        assert [d for _, d in got] == [b"gcs"]
        link.send(b"telemetry")
        assert _heard(gcs) and not _heard(stranger)
        assert link.partner == gcs_addr
    finally:
        link.close()
        gcs.close()
        stranger.close()


def test_ardupilot_udp_server_moves_to_a_new_sender_after_three_silent_seconds() -> None:
    a, a_addr = _sock()
    b, b_addr = _sock()
    (local,) = free_udp_ports(1)
    link = SimLink(Endpoint("udp_listen", ("127.0.0.1", local)), PeerPolicy.FOLLOW_AFTER_SILENCE)
    try:
        link.send(b"nobody yet")  # a server has no partner before the first datagram
        a.sendto(b"a", link.local_address)
        assert _read(link, 0.0)
        b.sendto(b"b", link.local_address)
        assert _read(link, 2.9)  # read (ArduPilot parses it) but a is still the partner
        assert link.partner == a_addr
        b.sendto(b"b", link.local_address)
        assert _read(link, 3.1)
        assert link.partner == b_addr
        link.send(b"telemetry")
        assert _heard(b) and not _heard(a)
    finally:
        link.close()
        a.close()
        b.close()


def test_a_moved_socket_keeps_its_partner_and_sends_from_the_new_port() -> None:
    gcs, gcs_addr = _sock()
    (local,) = free_udp_ports(1)
    link = SimLink(Endpoint("udp_send", ("127.0.0.1", local), gcs_addr), PeerPolicy.PIN_FIRST)
    try:
        link.rebind(0)
        assert link.local_address[1] != local
        link.send(b"from the new port")
        data, src = gcs.recvfrom(65536)
        assert data == b"from the new port" and src[1] == link.local_address[1]
    finally:
        link.close()
        gcs.close()


def test_simulated_px4_sends_nothing_to_a_stranger_while_its_gcs_keeps_receiving() -> None:
    # golden/README.md: a process on another port that sent PX4 junk and then a GCS HEARTBEAT
    # received nothing in 3 s, while the partner kept receiving
    gcs_port, local = free_udp_ports(2)
    spec = _spec(f"udpin:127.0.0.1:{gcs_port}", 1, local_port=local)
    with Fleet([spec], clock=ScaledClock(1)), Gcs(f"udpin:127.0.0.1:{gcs_port}") as gcs:
        assert gcs.heartbeat_from(1) is not None
        gcs.mav.heartbeat_send(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        stranger, _ = _sock()
        try:
            stranger.sendto(b"\x00junk!", ("127.0.0.1", local))
            enc = M.MAVLink(None, srcSystem=254, srcComponent=190)
            hb = enc.heartbeat_encode(M.MAV_TYPE_GCS, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
            stranger.sendto(bytes(hb.pack(enc)), ("127.0.0.1", local))
            stranger.settimeout(1.0)
            deadline = time.monotonic() + 3.0
            got = 0
            while time.monotonic() < deadline:
                with contextlib.suppress(OSError):
                    got += len(stranger.recv(65536))
            assert got == 0
            assert gcs.recv("HEARTBEAT", 2.0) is not None  # the partner still hears it
        finally:
            stranger.close()
