"""End to end on 127.0.0.1: simulated QTM server -> real qtm-rt client -> MocapPoseSource."""

from __future__ import annotations

import asyncio
import math
import socket
import time
from collections.abc import Awaitable, Callable

import numpy as np
import pytest

from gcs.config.mocap import MocapConfig
from gcs.mocap.backends import MocapConnectError
from gcs.mocap.backends.base import run_blocking
from gcs.mocap.backends.qualisys import QualisysBackend, body_names_from_xml
from gcs.mocap.source import MocapPoseSource
from sitl.mocap_server import QtmServer
from spacetime.clock import RealClock

HOST = "127.0.0.1"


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


def config(port: int, **kw: object) -> MocapConfig:
    base: dict[str, object] = {"system": "qualisys", "host": HOST, "port": port, "bodies": BODIES}
    base.update(kw)
    return MocapConfig.model_validate(base)


def run(coro: Awaitable[None]) -> None:
    asyncio.run(asyncio.wait_for(coro, 20))


async def wait_until(cond: Callable[[], bool], timeout: float = 3.0) -> None:
    deadline = time.monotonic() + timeout
    while not cond():
        if time.monotonic() > deadline:
            raise AssertionError("condition not met in time")
        await asyncio.sleep(0.01)


def closed_port() -> int:
    with socket.socket() as s:
        s.bind((HOST, 0))
        return int(s.getsockname()[1])


@pytest.mark.parametrize(("up", "forward"), [("z", "x"), ("y", "x"), ("y", "-z"), ("z", "-y")])
def test_poses_arrive_mapped_and_converted(up: str, forward: str) -> None:
    async def body() -> None:
        clock = RealClock()
        server = QtmServer(feed, ["decoy", "cf1", "cf2", "cf3"], up_axis=up, forward_axis=forward)
        async with server:
            cfg = config(server.port, up_axis=up, forward_axis=forward)
            async with MocapPoseSource(cfg, clock) as src:
                await wait_until(lambda: all(src.latest(v) for v in BODIES))
                assert src.stale_vehicles(clock.now(), 0.2) == []
                for vehicle, body_name in BODIES.items():
                    s = src.latest(vehicle)
                    assert s is not None and s.quaternion_wxyz is not None
                    pos, quat = TRUTH[body_name]
                    np.testing.assert_allclose(s.position_ned, pos, atol=1e-3)  # noise, float32
                    assert abs(abs(float(s.quaternion_wxyz @ quat)) - 1.0) < 1e-5
                    assert 0 <= s.latency < 0.1

    run(body())


def test_dropped_body_goes_stale_then_recovers() -> None:
    async def body() -> None:
        clock = RealClock()
        server = QtmServer(feed, list(BODIES.values()))
        async with server, MocapPoseSource(config(server.port), clock) as src:
            await wait_until(lambda: not src.stale_vehicles(clock.now(), 0.1))
            server.set_dropout("cf2")
            await wait_until(lambda: src.stale_vehicles(clock.now(), 0.1) == ["bravo"])
            await asyncio.sleep(0.1)
            assert src.stale_vehicles(clock.now(), 0.1) == ["bravo"]
            server.set_dropout("cf2", False)
            await wait_until(lambda: not src.stale_vehicles(clock.now(), 0.1))

    run(body())


def test_frozen_body_goes_stale_although_frames_keep_coming() -> None:
    async def body() -> None:
        clock = RealClock()
        server = QtmServer(feed, list(BODIES.values()))
        async with server:
            cfg = config(server.port, frozen_after_s=0.15)
            async with MocapPoseSource(cfg, clock) as src:
                await wait_until(lambda: not src.stale_vehicles(clock.now(), 0.1))
                server.set_frozen("cf3")
                await wait_until(lambda: src.stale_vehicles(clock.now(), 0.1) == ["charlie"])
                latest = src.latest("charlie")
                assert latest is not None and clock.now() - latest.t_received < 0.1

    run(body())


def test_server_honours_stream_frequency() -> None:
    async def body() -> None:
        clock = RealClock()
        server = QtmServer(feed, list(BODIES.values()), rate_hz=100)
        async with server, MocapPoseSource(config(server.port, stream_hz=25), clock) as src:
            await asyncio.sleep(0.6)
            rate = src.stats("alpha").rate_hz
            assert 15 < rate < 35

    run(body())


def test_unknown_body_is_a_clear_error() -> None:
    async def body() -> None:
        server = QtmServer(feed, ["cf1", "cf2"])
        async with server:
            src = MocapPoseSource(config(server.port), RealClock())
            with pytest.raises(MocapConnectError, match=r"'cf3' \(vehicle charlie\).*cf1, cf2"):
                await src.start()

    run(body())


def test_closed_port_fails_fast_naming_host_and_port() -> None:
    port = closed_port()

    async def body() -> None:
        t0 = time.monotonic()
        with pytest.raises(MocapConnectError, match=rf"127\.0\.0\.1:{port}"):
            await QualisysBackend(HOST, port).connect(timeout=1.0)
        assert time.monotonic() - t0 < 1.5

    run(body())


def test_silent_server_times_out_naming_host_and_port() -> None:
    async def body() -> None:
        async def silent(_r: asyncio.StreamReader, w: asyncio.StreamWriter) -> None:
            await asyncio.sleep(5)

        srv = await asyncio.start_server(silent, HOST, 0)
        port = srv.sockets[0].getsockname()[1]
        t0 = time.monotonic()
        with pytest.raises(MocapConnectError, match=rf"127\.0\.0\.1:{port}.*0\.3 s"):
            await QualisysBackend(HOST, port).connect(timeout=0.3)
        assert time.monotonic() - t0 < 1.0
        srv.close()

    run(body())


def test_blocking_library_call_is_abandoned_after_timeout() -> None:
    async def body() -> None:
        t0 = time.monotonic()
        with pytest.raises(MocapConnectError, match=r"vicon 127\.0\.0\.1:801"):
            await run_blocking(lambda: time.sleep(3), 0.2, "vicon 127.0.0.1:801")
        assert time.monotonic() - t0 < 1.0
        assert await run_blocking(lambda: 42, 1.0, "x") == 42
        with pytest.raises(ZeroDivisionError):
            await run_blocking(lambda: 1 / 0, 1.0, "x")

    run(body())


def test_body_names_from_parameters_xml_keep_packet_order() -> None:
    xml = (
        "<QTM_Parameters_Ver_1.25><The_6D><Bodies>2</Bodies>"
        "<Body><Name>b</Name></Body><Body><Name>a</Name></Body></The_6D></QTM_Parameters_Ver_1.25>"
    )
    assert body_names_from_xml(xml) == ["b", "a"]


def test_source_reconnects_after_the_server_restarts() -> None:
    async def body() -> None:
        clock = RealClock()
        first = QtmServer(feed, list(BODIES.values()))
        await first.start()
        port = first.port
        src = MocapPoseSource(config(port, connect_timeout_s=0.5), clock)
        async with src:
            await wait_until(lambda: not src.stale_vehicles(clock.now(), 0.1))
            await first.stop()
            await wait_until(lambda: src.stale_vehicles(clock.now(), 0.1) == list(BODIES))
            second = QtmServer(feed, list(BODIES.values()), port=port)
            await second.start()
            try:
                await wait_until(lambda: not src.stale_vehicles(clock.now(), 0.1), timeout=5.0)
                assert src.reconnects >= 1
            finally:
                await second.stop()

    run(body())


def test_corrupt_bodies_are_skipped_and_counted() -> None:
    from gcs.mocap.backends import BodyFrame, MocapFrame

    src = MocapPoseSource(config(1), RealClock())
    nan_rot = np.full((3, 3), np.nan)
    src.handle_frame(
        MocapFrame(
            1,
            None,
            (
                BodyFrame("cf1", np.array([np.nan, 0.0, 0.0]), np.eye(3)),
                BodyFrame("cf2", np.zeros(3), nan_rot),
                BodyFrame("cf3", np.array([1.0, 2.0, 3.0]), np.eye(3)),
            ),
        )
    )
    assert src.bad_bodies == 2
    assert src.latest("alpha") is None and src.latest("bravo") is None
    s = src.latest("charlie")
    assert s is not None
    np.testing.assert_allclose(s.position_ned, [1.0, -2.0, -3.0])
