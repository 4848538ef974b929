"""The simulated QTM server answers the qtm-rt client's commands the way QTM does."""

from __future__ import annotations

import asyncio
import math
import struct

import numpy as np
import pytest
import qtm_rt

from sitl.mocap_server import PACKET_COMMAND, PACKET_NONE, QtmServer, packet, text_packet

POSE = (np.array([1.0, -2.0, -0.5]), np.array([1.0, 0.0, 0.0, 0.0]), 0.0)


def server() -> QtmServer:
    return QtmServer(lambda: {"cf1": POSE}, ["cf1", "cf2"], noise_mm=0.0)


def test_commands_answer_like_qtm() -> None:
    async def body() -> None:
        async with server() as srv:
            conn = await qtm_rt.connect("127.0.0.1", srv.port, timeout=2)
            assert conn is not None
            assert (await conn.qtm_version()).startswith(b"QTM Version is")
            assert await conn.byte_order() == b"Byte order is little endian"
            assert await conn.get_state() == qtm_rt.QRTEvent.EventConnected
            frame = await conn.get_current_frame(components=["6d"])
            info, bodies = frame.get_6d()
            assert info.body_count == 2
            (pos, _rot), (pos2, _rot2) = bodies
            # Z-up, forward x: mocap (x, y, z) = (north, -east, -down), in mm.
            assert (pos.x, pos.y, pos.z) == pytest.approx((1000.0, 2000.0, 500.0))
            assert math.isnan(pos2.x)  # cf2 has no pose: untracked, as QTM sends it
            with pytest.raises(qtm_rt.QRTCommandException):
                await conn.get_current_frame(components=["3d"])
            with pytest.raises(qtm_rt.QRTCommandException):
                await conn.get_parameters(["3d"])
            conn.disconnect()

    asyncio.run(asyncio.wait_for(body(), 10))


def test_stream_stop_stops_frames_and_bye_closes() -> None:
    async def body() -> None:
        async with server() as srv:
            got: list[int] = []
            conn = await qtm_rt.connect("127.0.0.1", srv.port, timeout=2)
            assert conn is not None
            await conn.stream_frames(
                components=["6d"], on_packet=lambda p: got.append(p.framenumber)
            )
            await asyncio.sleep(0.1)
            await conn.stream_frames_stop()
            await asyncio.sleep(0.05)
            n = len(got)
            assert n >= 5 and got == sorted(got)
            await asyncio.sleep(0.1)
            assert len(got) == n

            reader, writer = await asyncio.open_connection("127.0.0.1", srv.port)
            writer.write(packet(PACKET_NONE, b""))  # no-op, no answer
            writer.write(text_packet(PACKET_COMMAND, "Bye"))
            await writer.drain()
            data = await asyncio.wait_for(reader.read(), 2)  # server closes after "Bye bye"
            size = struct.unpack_from("<I", data)[0]
            assert data[size:].rstrip(b"\0").endswith(b"Bye bye")
            writer.close()
            conn.disconnect()

    asyncio.run(asyncio.wait_for(body(), 10))


def test_bad_arguments_are_named() -> None:
    with pytest.raises(ValueError, match="bodies"):
        QtmServer(lambda: {}, [])
    with pytest.raises(ValueError, match="rate_hz"):
        QtmServer(lambda: {}, ["a"], rate_hz=0)
    with pytest.raises(KeyError, match="cf9"):
        server().set_dropout("cf9")


@pytest.mark.parametrize(("up", "forward"), [("z", "x"), ("z", "y"), ("y", "x"), ("y", "-z")])
def test_random_poses_survive_the_wire_in_every_convention(up: str, forward: str) -> None:
    """NED -> server (mocap axes, mm, float32, column-wise matrix) -> qtm-rt -> NED."""
    from gcs.mocap.backends.qualisys import QualisysBackend
    from spacetime.frames import FrameConverter

    rng = np.random.default_rng(6)
    current: dict[str, tuple[np.ndarray, np.ndarray, float]] = {}
    conv = FrameConverter(up, forward)

    async def body() -> None:
        srv = QtmServer(lambda: current, ["cf1"], up_axis=up, forward_axis=forward, noise_mm=0.0)
        async with srv:
            backend = QualisysBackend("127.0.0.1", srv.port)
            await backend.connect(timeout=2.0)
            try:
                for _ in range(25):
                    pos = rng.uniform(-10.0, 10.0, 3)
                    q = rng.normal(size=4)
                    q /= np.linalg.norm(q)
                    current["cf1"] = (pos, q, 0.0)
                    packet = await backend._conn.get_current_frame(components=["6d"])
                    frame = backend.frame_from_packet(packet)
                    assert frame is not None
                    (b,) = frame.bodies
                    np.testing.assert_allclose(conv.position_to_ned(b.position_m), pos, atol=1e-5)
                    assert b.rotation is not None
                    q_back = conv.rotation_to_ned(b.rotation)
                    assert abs(float(q_back @ q)) > 1 - 1e-6
            finally:
                await backend.close()

    asyncio.run(asyncio.wait_for(body(), 20))
