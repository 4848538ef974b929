"""The simulated Motive (``sitl.natnet_server``) read by two NatNet clients that share nothing.

OptiTrack's own depacketization sample (the ``natnetsdk`` package, NatNetClient.py of the
NatNet SDK) is the reference for the wire format: its decoder must consume every byte of a
frame and of the model definitions, and read back what the server was fed. The ``natnet``
package (the GCS's client, written apart from the SDK) must read the same values from the
same bytes. Then both clients over UDP on 127.0.0.1, and the GCS's pose source end to end.
"""

from __future__ import annotations

import asyncio
import math
import socket
import struct
import time
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from natnet.data_frame import DataFrame
from natnet.packet_buffer import PacketBuffer
from natnet.version import Version
from natnetsdk import DataDescriptions as SdkDescriptions
from natnetsdk.NatNetClient import NatNetClient as SdkClient

from gcs.config.mocap import MocapConfig
from gcs.mocap.backends.natnet import NatNetBackend
from gcs.mocap.source import MocapPoseSource
from sitl.natnet_server import (
    APP_NAME,
    NAT_DISCONNECT,
    NAT_FRAMEOFDATA,
    NAT_KEEPALIVE,
    NAT_MODELDEF,
    NAT_REQUEST,
    NAT_RESPONSE,
    NAT_SERVERINFO,
    NAT_UNRECOGNIZED_REQUEST,
    TICKS_PER_S,
    VERSIONS,
    NatNetServer,
    packet,
)
from spacetime.clock import ManualClock, RealClock
from spacetime.frames import FrameConverter, matrix_to_quat
from tests.flight_helpers import dry_run_on_a_busy_machine, mission_variant
from tests.test_mission_flight import assert_all_down, quiet

HOST = "127.0.0.1"
EOD = 4  # the end-of-data tag, which the SDK's Python sample does not read (its C++ one does)


def yaw_quat(yaw: float) -> np.ndarray:
    return np.array([math.cos(yaw / 2), 0.0, 0.0, math.sin(yaw / 2)])


TRUTH = {
    "cf1": (np.array([1.0, 2.0, -1.5]), yaw_quat(0.6)),
    "cf2": (np.array([-1.2, 0.4, -1.0]), yaw_quat(-2.0)),
    "cf3": (
        np.array([0.3, -2.5, -0.8]),
        np.array([0.9, 0.1, -0.2, 0.3]) / np.linalg.norm([0.9, 0.1, -0.2, 0.3]),
    ),
}
BODIES = {"alpha": "cf1", "bravo": "cf2", "charlie": "cf3"}


def feed() -> dict[str, tuple[np.ndarray, np.ndarray | None, float]]:
    return {name: (p, q, 0.0) for name, (p, q) in TRUTH.items()}


def sdk() -> SdkClient:
    return SdkClient()


def sdk_frame(data: bytes, version: tuple[int, int]) -> tuple[int, Any]:
    """The SDK sample's own decoder over one NAT_FRAMEOFDATA packet: (bytes read, data)."""
    message_id, size = struct.unpack_from("<HH", data)
    assert message_id == NAT_FRAMEOFDATA and size == len(data) - 4
    unpack = sdk()._NatNetClient__unpack_mocap_data
    return unpack(data[4:], size, *version)


def in_mocap_axes(name: str, up: str = "y", forward: str = "x") -> tuple[np.ndarray, np.ndarray]:
    """The rigid body's position and quaternion (x, y, z, w) as Motive would stream them."""
    conv = FrameConverter(up, forward)
    p, q = TRUTH[name]
    w, x, y, z = matrix_to_quat(conv.rotation_from_ned(q))
    return conv.position_from_ned(p), np.array([x, y, z, w])


@pytest.mark.parametrize("version", VERSIONS)
def test_the_sdks_own_decoder_reads_every_byte_of_a_frame(version: tuple[int, int]) -> None:
    clock = ManualClock(5.0)
    server = NatNetServer(
        feed, ["cf1", "cf2", "cf3"], streaming_ids={"cf2": 7}, version=version, noise_m=0.0
    )
    server._clock = clock  # a frame exposed now and sent 12.5 ms later
    server.set_dropout("cf3")
    exposure = server.expose()
    data = server.frame(exposure, exposure.t + 0.0125)
    read, frame = sdk_frame(data, version)
    assert read == len(data) - 4 - EOD
    assert frame.prefix_data.frame_number == exposure.number == 1
    bodies = {rb.id_num: rb for rb in frame.rigid_body_data.rigid_body_list}
    assert set(bodies) == {1, 7, 3}  # Motive's streaming ids: given, else in order from 1
    for name, rid in (("cf1", 1), ("cf2", 7)):
        pos, quat = in_mocap_axes(name)
        assert bodies[rid].tracking_valid
        np.testing.assert_allclose(bodies[rid].pos, pos, atol=1e-6)
        np.testing.assert_allclose(bodies[rid].rot, quat, atol=1e-6)
    assert not bodies[3].tracking_valid
    suffix = frame.suffix_data
    ticks = suffix.stamp_transmit - suffix.stamp_camera_mid_exposure
    assert ticks == pytest.approx(0.0125 * TICKS_PER_S, abs=2)
    assert suffix.stamp_camera_mid_exposure <= suffix.stamp_data_received <= suffix.stamp_transmit


@pytest.mark.parametrize("version", VERSIONS)
def test_the_sdks_own_decoder_reads_the_model_definitions_and_server_info(
    version: tuple[int, int],
) -> None:
    server = NatNetServer(feed, ["cf1", "a longer name"], version=version)
    data = server.model_definitions()
    message_id, size = struct.unpack_from("<HH", data)
    assert message_id == NAT_MODELDEF and size == len(data) - 4
    client = sdk()
    read, descs = client._NatNetClient__unpack_data_descriptions(data[4:], size, *version)
    assert read == size
    assert [(d.sz_name, d.id_num) for d in descs.rigid_body_list] == [
        (b"cf1", 1),
        (b"a longer name", 2),
    ]
    info = server.server_info()
    message_id, size = struct.unpack_from("<HH", info)
    assert message_id == NAT_SERVERINFO and size == len(info) - 4
    assert client._NatNetClient__unpack_server_info(info[4:], size, 0, 0) == 264
    assert client.get_application_name() == APP_NAME
    assert client.get_nat_net_version_server()[:2] == list(version)
    # sSender_Server goes on after sSender: the tick rate, the data port, unicast
    freq, data_port, multicast = struct.unpack_from("<QHB", info, 4 + 264)
    assert (freq, data_port, multicast) == (TICKS_PER_S, server.data_port, 0)


poses = st.tuples(
    st.lists(st.floats(-50, 50), min_size=3, max_size=3),
    st.lists(st.floats(-1, 1), min_size=4, max_size=4).filter(
        lambda q: sum(v * v for v in q) > 0.01
    ),
)


@settings(max_examples=60, deadline=None)
@given(
    version=st.sampled_from(VERSIONS),
    bodies=st.dictionaries(
        st.text("abcdefgh_0123456789", min_size=1, max_size=12), poses, min_size=1, max_size=5
    ),
    dropped=st.sets(st.integers(0, 4)),
)
@example(version=(4, 1), bodies={"a": ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])}, dropped={0})
def test_both_clients_read_the_same_frame(
    version: tuple[int, int],
    bodies: dict[str, tuple[list[float], list[float]]],
    dropped: set[int],
) -> None:
    names = list(bodies)
    truth = {n: (np.array(p), np.array(q) / np.linalg.norm(q), 0.0) for n, (p, q) in bodies.items()}
    server = NatNetServer(lambda: truth, names, version=version, noise_m=0.0)
    for i in dropped:
        if i < len(names):
            server.set_dropout(names[i])
    exposure = server.expose()
    data = server.frame(exposure, exposure.t + 0.004)
    read, theirs = sdk_frame(data, version)
    assert read == len(data) - 4 - EOD
    buf = PacketBuffer(data)
    buf.pointer = 4
    ours = DataFrame.read_from_buffer(buf, Version(*version))
    assert ours.prefix.frame_number == theirs.prefix_data.frame_number
    a = ours.rigid_bodies
    b = theirs.rigid_body_data.rigid_body_list
    assert [r.id_num for r in a] == [r.id_num for r in b] == list(range(1, len(names) + 1))
    for ra, rb, name in zip(a, b, names, strict=True):
        assert ra.tracking_valid == rb.tracking_valid == (names.index(name) not in dropped)
        assert tuple(ra.pos) == tuple(rb.pos)
        assert tuple(ra.rot) == tuple(rb.rot)
    assert ours.suffix.timestamp == theirs.suffix_data.timestamp
    assert ours.suffix.stamp_transmit == theirs.suffix_data.stamp_transmit


def test_bitstream_commands_and_unknown_requests() -> None:
    server = NatNetServer(feed, ["cf1"])

    def ask(text: str) -> bytes | None:
        return server.answer(packet(NAT_REQUEST, text.encode() + b"\0"), 0.0)

    assert ask("Bitstream") == packet(NAT_RESPONSE, b"Bitstream,4.1\0")
    assert ask("Bitstream,3.1") == packet(NAT_RESPONSE, struct.pack("<i", 0))
    assert server.version == (3, 1)
    assert ask("Bitstream,4.0") == packet(NAT_RESPONSE, struct.pack("<i", -1))
    assert ask("Bitstream,x") == packet(NAT_RESPONSE, struct.pack("<i", -1))
    assert server.version == (3, 1)
    assert server.answer(packet(77), 0.0) == packet(NAT_UNRECOGNIZED_REQUEST)
    assert server.answer(b"\x00", 0.0) is None  # shorter than a header: ignored
    with pytest.raises(ValueError, match="version"):
        NatNetServer(feed, ["cf1"], version=(4, 0))
    with pytest.raises(ValueError, match="streaming_ids"):
        NatNetServer(feed, ["cf1", "cf2"], streaming_ids={"cf2": 1})


def test_a_unicast_client_that_stops_keeping_alive_is_dropped() -> None:
    clock = ManualClock()
    server = NatNetServer(feed, ["cf1"], clock=clock, subscriber_timeout_s=10.0)
    a, b = ("127.0.0.1", 50001), ("127.0.0.1", 50002)
    server.datagram_received(packet(NAT_KEEPALIVE), a)
    server.datagram_received(packet(NAT_KEEPALIVE), b)
    clock.advance(6.0)
    server.datagram_received(packet(NAT_KEEPALIVE), b)
    assert server._live_subscribers(clock.now()) == [a, b]
    clock.advance(4.5)
    assert server._live_subscribers(clock.now()) == [b]
    server.datagram_received(packet(NAT_DISCONNECT), b)
    assert server._live_subscribers(clock.now()) == []


# --- over UDP ------------------------------------------------------------------------------


def run(coro: Awaitable[None]) -> None:
    asyncio.run(asyncio.wait_for(coro, 30))


async def wait_until(cond: Callable[[], bool], timeout: float = 5.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError("condition not met in time")
        await asyncio.sleep(0.02)


class SdkReader:
    """OptiTrack's sample client in unicast mode, keeping what it decodes."""

    def __init__(self, port: int, data_port: int, monkeypatch: pytest.MonkeyPatch) -> None:
        self.client = c = SdkClient()
        c.set_client_address(HOST)
        c.set_server_address(HOST)
        c.set_use_multicast(False)
        c.command_port, c.data_port = port, data_port
        c.multicast_address = "255.255.255.255"  # no group to join on loopback
        c.print_level = 0
        self.bodies: dict[int, tuple[Any, Any]] = {}
        self.frames: list[dict[str, Any]] = []
        self.descriptions: list[Any] = []
        c.rigid_body_listener = lambda i, p, r: self.bodies.__setitem__(i, (p, r))
        c.new_frame_listener = self.frames.append
        keep = self.descriptions
        original = SdkDescriptions.DataDescriptions.add_data

        def add_data(descs: Any, item: Any) -> None:
            keep.append(item)
            original(descs, item)

        monkeypatch.setattr(SdkDescriptions.DataDescriptions, "add_data", add_data)

    def start(self) -> None:
        assert self.client.run()

    def request_descriptions(self) -> None:
        c = self.client
        c.send_request(c.command_socket, c.NAT_REQUEST_MODELDEF, "", (HOST, c.command_port))

    def stop(self) -> None:
        c = self.client
        # its unicast data socket blocks without a timeout and closing it does not wake it:
        # flag the threads, then wake that one with a datagram (a keep-alive, which it ignores)
        c.stop_threads = True
        with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
            s.sendto(packet(NAT_KEEPALIVE), (HOST, c.data_socket.getsockname()[1]))
        c.shutdown()


def test_the_sdk_client_reads_the_simulated_stream(monkeypatch: pytest.MonkeyPatch) -> None:
    async def scenario() -> None:
        server = NatNetServer(feed, ["cf1", "cf2"], noise_m=0.0, rate_hz=100)
        await server.start()
        reader = SdkReader(server.port, server.data_port, monkeypatch)
        loop = asyncio.get_running_loop()
        try:
            await loop.run_in_executor(None, reader.start)
            await wait_until(lambda: len(reader.frames) >= 20)
            assert reader.client.connected()
            assert reader.client.get_application_name() == APP_NAME
            reader.request_descriptions()
            await wait_until(lambda: len(reader.descriptions) >= 2)
        finally:
            await loop.run_in_executor(None, reader.stop)
            await server.stop()
        names = {d.id_num: d.sz_name for d in reader.descriptions}
        assert names == {1: b"cf1", 2: b"cf2"}
        numbers = [f["frame_number"] for f in reader.frames]
        assert numbers == sorted(numbers) and len(set(numbers)) == len(numbers)
        for rid, name in ((1, "cf1"), (2, "cf2")):
            pos, quat = in_mocap_axes(name)
            np.testing.assert_allclose(reader.bodies[rid][0], pos, atol=1e-6)
            np.testing.assert_allclose(reader.bodies[rid][1], quat, atol=1e-6)

    run(scenario())


def config(port: int, **kw: object) -> MocapConfig:
    base: dict[str, object] = {
        "system": "optitrack",
        "host": HOST,
        "port": port,
        "bodies": BODIES,
        "up_axis": "y",
    }
    base.update(kw)
    return MocapConfig.model_validate(base)


def test_the_gcs_reads_ned_poses_and_each_frames_age_from_the_simulated_motive() -> None:
    latency_ms = 30.0

    async def scenario() -> None:
        clock = RealClock()
        server = NatNetServer(
            feed, ["decoy", "cf1", "cf2", "cf3"], noise_m=0.0, latency_ms=latency_ms, clock=clock
        )
        server.set_dropout("cf3")
        await server.start()
        backend = NatNetBackend(HOST, server.port)
        source = MocapPoseSource(config(server.port), clock, backend)
        ages: list[float] = []
        source.on_pose(lambda _v, s: ages.append(s.t_received - s.t_capture))
        try:
            await source.start()
            # the tick rate is known after half a second of frames; a further half second
            await wait_until(lambda: backend.ticks_per_s is not None, timeout=10.0)
            ages.clear()
            await wait_until(lambda: len(ages) > 100, timeout=10.0)
        finally:
            await source.stop()
            await server.stop()
        for vehicle, body in (("alpha", "cf1"), ("bravo", "cf2")):
            sample = source.buffer.latest(vehicle)
            assert sample is not None
            np.testing.assert_allclose(sample.position_ned, TRUTH[body][0], atol=1e-5)
            q = sample.quaternion_wxyz
            assert q is not None
            assert abs(float(np.dot(q, TRUTH[body][1]))) == pytest.approx(1.0, abs=1e-6)
        assert source.buffer.latest("charlie") is None  # never tracked, never published
        # each frame says it was 30 ms old when Motive sent it; the fastest network delivery
        # is taken as instantaneous, so no pose can look younger than that
        assert backend.ticks_per_s == pytest.approx(TICKS_PER_S, rel=1e-3)
        assert min(ages) >= latency_ms / 1e3 - 1e-3
        assert float(np.percentile(ages, 10)) < latency_ms / 1e3 + 0.015

    run(scenario())


# --- the OptiTrack mission, dry-run end to end -----------------------------------------------


@pytest.mark.slow
def test_the_optitrack_mission_dry_runs_while_the_sdk_client_reads_the_same_stream(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """Simulator -> simulated Motive -> ``natnet`` -> GCS -> ODOMETRY -> simulated PX4s, with
    OptiTrack's sample client subscribed to the same server as a second unicast client."""
    import gcs.mission.dry_run as dry

    seen: dict[str, Any] = {}
    serve = dry.serve_mission_mocap

    async def serve_and_watch(*args: Any, **kwargs: Any) -> Any:
        server, cfg = await serve(*args, **kwargs)
        assert isinstance(server, NatNetServer) and cfg.system == "optitrack"
        reader = SdkReader(server.port, server.data_port, monkeypatch)
        await asyncio.get_running_loop().run_in_executor(None, reader.start)
        seen["reader"] = reader
        original_stop = server.stop

        async def stop() -> None:
            # the last frames, taken while the vehicles stand landed, before the server goes
            seen["final"] = seen["fleet"].true_poses()
            await asyncio.get_running_loop().run_in_executor(None, reader.stop)
            await original_stop()

        server.stop = stop  # type: ignore[method-assign]
        return server, cfg

    monkeypatch.setattr(dry, "serve_mission_mocap", serve_and_watch)
    mission = mission_variant(tmp_path, "indoor-optitrack.yaml")
    result = dry_run_on_a_busy_machine(
        mission, 4.0, quiet(tmp_path), fleet_hook=lambda f: seen.setdefault("fleet", f)
    )
    assert result.report.outcome == "completed", (result.report.error, result.report.failsafes)
    assert result.ok and result.collisions == []
    assert_all_down(result)
    reader, final = seen["reader"], seen["final"]
    assert len(reader.frames) > 100
    # what OptiTrack's own client decoded is where the simulator has the landed vehicles
    conv = FrameConverter("y", "x")
    for k, vehicle in enumerate(("alpha", "bravo", "charlie")):
        pos_ned = final[vehicle][0]
        got = np.asarray(reader.bodies[k + 1][0])
        np.testing.assert_allclose(conv.position_to_ned(got), pos_ned, atol=0.05)
