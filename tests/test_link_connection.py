"""Link and LinkManager over real UDP on 127.0.0.1: routing by system id, stats, taps, heartbeat."""

from __future__ import annotations

import asyncio
from typing import Any

import pytest
from pymavlink import mavutil

from gcs.link import GCS_COMPID, GCS_SYSID, Link, LinkManager, VehicleNotFound
from gcs.link.connection import normalize_url
from gcs.link.errors import LinkOpenError
from spacetime.clock import ScaledClock
from tests.test_link_peer import PeerVehicle, free_udp_port, peer_port, running_peer

_mav = mavutil.mavlink
SPEED = 10.0


def test_heartbeats_route_by_sysid_two_vehicles_behind_one_port() -> None:
    async def main() -> None:
        clock = ScaledClock(SPEED)
        port = free_udp_port()
        mgr = LinkManager(clock)
        a = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{port}", 1, "px4")
        b = mgr.add_vehicle("bravo", f"udp:127.0.0.1:{port}", 2, "ardupilot")
        assert len(mgr.links) == 1 and a.link is b.link  # one socket for the shared URL
        peers = [PeerVehicle(1), PeerVehicle(2, autopilot=_mav.MAV_AUTOPILOT_ARDUPILOTMEGA)]
        peers[1].custom_mode = 4
        async with mgr, running_peer(peers, connect_to=port) as peer:
            await mgr.wait_connected(timeout=20)
            assert a.state.heartbeat is not None and b.state.heartbeat is not None
            assert a.state.heartbeat.autopilot == _mav.MAV_AUTOPILOT_PX4
            assert b.state.heartbeat.autopilot == _mav.MAV_AUTOPILOT_ARDUPILOTMEGA
            assert a.strategy.name == "px4" and b.strategy.name == "ardupilot"
            assert b.state.mode == "GUIDED"
            # our own heartbeat reached the peer with the GCS identity
            ok = await a.wait_until(lambda s: bool(peers[0].received_of("HEARTBEAT")), 20)
            assert ok
            hb = peers[0].received_of("HEARTBEAT")[0]
            assert (hb.get_srcSystem(), hb.get_srcComponent()) == (GCS_SYSID, GCS_COMPID)
            assert hb.type == _mav.MAV_TYPE_GCS
            # telemetry goes to the right vehicle
            p1 = peers[0]
            peer.send(p1, p1.mav.local_position_ned_encode(10, 1.0, 2.0, -3.0, 0.1, 0.2, 0.3))
            await a.wait_until(lambda s: s.position is not None, 10)
            assert a.state.position is not None
            assert list(a.state.position.position) == [1.0, 2.0, -3.0]
            assert b.state.position is None
            assert a.state.stats.received > 0 and b.state.stats.received > 0
            assert a.state.stats.last_heard is not None

    asyncio.run(main())


def test_one_link_each_and_unknown_sysid_is_reported() -> None:
    async def main() -> None:
        clock = ScaledClock(SPEED)
        pa, pb = free_udp_port(), free_udp_port()
        mgr = LinkManager(clock)
        a = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{pa}", 1)
        mgr.add_vehicle("bravo", f"udpin:127.0.0.1:{pb}", 2)
        assert len(mgr.links) == 2
        async with (
            mgr,
            running_peer([PeerVehicle(1)], connect_to=pa),
            running_peer([PeerVehicle(7)], connect_to=pb),  # the wrong system id
        ):
            await a.wait_heartbeat(10)
            with pytest.raises(VehicleNotFound) as err:
                await mgr.wait_connected(timeout=2.0)
            msg = str(err.value)
            assert "bravo" in msg and "[7]" in msg and "alpha" not in msg.split(":")[0]

    asyncio.run(main())


def test_sequence_gaps_count_as_loss() -> None:
    async def main() -> None:
        clock = ScaledClock(SPEED)
        port = free_udp_port()
        link = Link(f"udpin:127.0.0.1:{port}", clock=clock)
        state = link.attach(5, "echo")
        pv = PeerVehicle(5)
        async with link, running_peer([pv], connect_to=port, heartbeat_hz=1) as peer:
            # a udpin link takes packets from a vehicle's address once its HEARTBEAT pinned it
            assert await _wait(clock, lambda: state.heartbeat is not None)
            for i in range(40):
                if i % 4 == 3:
                    pv.mav.seq = (pv.mav.seq + 1) % 256  # skip one sequence number: "lost"
                peer.send(pv, pv.mav.system_time_encode(0, i))
            ok = await _wait(clock, lambda: state.stats.received >= 40)
            assert ok
            # 10 skipped sequence numbers among ~40-41 packets
            assert state.stats.lost == 10
            expected = 100.0 * 10 / (state.stats.received + 10)
            assert state.stats.loss_pct == pytest.approx(expected)

    asyncio.run(main())


def test_tap_sees_both_directions_with_exact_bytes() -> None:
    async def main() -> None:
        clock = ScaledClock(SPEED)
        seen: list[tuple[str, bytes, float]] = []
        mgr = LinkManager(clock)
        mgr.add_tap(lambda d, raw, t: seen.append((d, raw, t)))
        port = free_udp_port()
        veh = mgr.add_vehicle("alpha", f"udpin:127.0.0.1:{port}", 1)
        async with mgr, running_peer([PeerVehicle(1)], connect_to=port) as peer:
            await veh.wait_heartbeat(10)
            veh.send_velocity((0.5, 0.0, 0.0))
            await veh.wait_until(lambda s: bool(peer.raw_in) and len(peer.raw_in) >= 2, 10)
        ins = [raw for d, raw, _ in seen if d == "in"]
        outs = [raw for d, raw, _ in seen if d == "out"]
        assert ins and outs
        # every 'out' the tap saw is a packet the peer received byte for byte
        assert set(outs) <= set(peer.raw_in)
        parser = _mav.MAVLink(None)
        types = {parser.parse_char(raw).get_type() for raw in outs}
        assert {"HEARTBEAT", "SET_POSITION_TARGET_LOCAL_NED"} <= types
        assert all(abs(t - clock.wall()) < 120 for _, _, t in seen)

    asyncio.run(main())


def test_udpout_link_speaks_first() -> None:
    async def main() -> None:
        clock = ScaledClock(SPEED)
        pv = PeerVehicle(9)
        async with running_peer([pv]) as peer:
            link = Link(f"udpout:127.0.0.1:{peer_port(peer)}", clock=clock)
            state = link.attach(9, "nine")
            async with link:
                # the peer knows our address only from our heartbeat, then answers
                assert await _wait(clock, lambda: state.heartbeat is not None)

    asyncio.run(main())


def test_bad_urls_fail_with_the_url_named() -> None:
    async def main() -> None:
        clock = ScaledClock(SPEED)
        with pytest.raises(LinkOpenError, match=r"udpin:127\.0\.0\.1:notaport"):
            await Link("udpin:127.0.0.1:notaport", clock=clock).open()
        with pytest.raises(LinkOpenError, match="/dev/does-not-exist"):
            await Link("/dev/does-not-exist:57600", clock=clock).open()

    asyncio.run(main())


def test_url_normalisation_and_duplicate_sysid() -> None:
    assert normalize_url("udp:127.0.0.1:1") == normalize_url("udpin:127.0.0.1:1")
    assert normalize_url("serial:/dev/ttyACM0:57600") == "/dev/ttyACM0:57600"
    link = Link("udpin:127.0.0.1:1", clock=ScaledClock(1))
    link.attach(1, "a")
    with pytest.raises(ValueError, match=r"'b'.*already used by 'a'"):
        link.attach(1, "b")


async def _wait(clock: Any, pred: Any, timeout: float = 20.0) -> bool:
    from gcs.link.waiting import wait_until

    return await wait_until(clock, pred, timeout)


def test_tcp_link_reads_and_notices_the_peer_closing() -> None:
    async def main() -> None:
        clock = ScaledClock(SPEED)
        pv = PeerVehicle(4)
        got_bytes: list[bytes] = []

        async def serve(reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
            for _ in range(3):
                writer.write(
                    pv.mav.heartbeat_encode(
                        _mav.MAV_TYPE_QUADROTOR, _mav.MAV_AUTOPILOT_PX4, 0, 0, 0
                    ).pack(pv.mav)
                )
                pv.mav.seq += 1
            await writer.drain()
            got_bytes.append(await reader.read(280))  # our heartbeat, over the same stream
            writer.close()

        server = await asyncio.start_server(serve, "127.0.0.1", 0)
        port = server.sockets[0].getsockname()[1]
        async with server:
            link = Link(f"tcp:127.0.0.1:{port}", clock=clock)
            state = link.attach(4, "delta")
            async with link:
                assert await _wait(clock, lambda: state.stats.received == 3)
                assert state.heartbeat is not None
                assert await _wait(clock, lambda: link.error is not None)
                assert "closed" in str(link.error)
        assert got_bytes and got_bytes[0][:1] == b"\xfd"

    asyncio.run(main())


def test_heartbeat_under_a_manual_clock_is_paced_not_spinning() -> None:
    from spacetime.clock import ManualClock

    async def main() -> int:
        port = free_udp_port()
        clock = ManualClock()
        link = Link(f"udpout:127.0.0.1:{port}", clock=clock, heartbeat_hz=20.0)
        async with link:
            await asyncio.sleep(0.2)
            return link.mav.total_packets_sent

    sent = asyncio.run(main())
    assert 1 <= sent <= 8  # about 0.2 s x 20 Hz of wall time, not thousands


def test_mavlink1_packets_are_counted() -> None:
    async def main() -> None:
        clock = ScaledClock(SPEED)
        port = free_udp_port()
        link = Link(f"udpin:127.0.0.1:{port}", clock=clock)
        state = link.attach(6, "foxtrot")
        pv = PeerVehicle(6)
        async with link, running_peer([pv], connect_to=port, heartbeat_hz=1) as peer:
            assert peer.transport is not None
            assert await _wait(clock, lambda: state.heartbeat is not None)
            for i in range(5):
                buf = pv.mav.system_time_encode(0, i).pack(pv.mav, force_mavlink1=True)
                pv.mav.seq += 1
                peer.transport.sendto(buf, ("127.0.0.1", port))
            assert await _wait(clock, lambda: state.stats.mavlink1 == 5)
            assert await _wait(clock, lambda: state.stats.received - state.stats.mavlink1 >= 1)
            assert state.stats.signed == 0

    asyncio.run(main())


def test_serial_device_link_over_a_pty() -> None:
    import os
    import tty

    async def main() -> None:
        clock = ScaledClock(SPEED)
        master, slave = os.openpty()
        tty.setraw(master)
        device = os.ttyname(slave)
        link = Link(f"{device}:115200", clock=clock)
        state = link.attach(7, "golf")
        pv = PeerVehicle(7)
        try:
            async with link:
                hb = pv.mav.heartbeat_encode(
                    _mav.MAV_TYPE_QUADROTOR, _mav.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 0, 0
                )
                os.write(master, hb.pack(pv.mav))
                assert await _wait(clock, lambda: state.heartbeat is not None)
                assert state.heartbeat is not None
                assert state.heartbeat.autopilot == _mav.MAV_AUTOPILOT_ARDUPILOTMEGA
                link.send_heartbeat()
                os.set_blocking(master, False)
                data = b""
                for _ in range(500):  # up to ~5 s
                    try:
                        data += os.read(master, 280)
                        break
                    except BlockingIOError:
                        await asyncio.sleep(0.01)
                parsed = _mav.MAVLink(None).parse_buffer(data)
                assert parsed and parsed[0].get_type() == "HEARTBEAT"
                assert parsed[0].get_srcSystem() == GCS_SYSID
        finally:
            os.close(master)
            os.close(slave)

    asyncio.run(main())


def test_udpin_port_already_taken_is_refused() -> None:
    async def main() -> None:
        clock = ScaledClock(SPEED)
        port = free_udp_port()
        first = Link(f"udpin:127.0.0.1:{port}", clock=clock)
        async with first:
            with pytest.raises(LinkOpenError, match=f"UDP port {port} on 127.0.0.1 is in use"):
                await Link(f"udpin:127.0.0.1:{port}", clock=clock).open()
        # and free again once the first link closed
        async with Link(f"udpin:127.0.0.1:{port}", clock=clock) as again:
            assert again.is_open

    asyncio.run(main())
