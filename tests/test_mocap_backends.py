"""Backends other than Qualisys: decoding of library objects, factory, bounded connects."""

from __future__ import annotations

import asyncio
import socket
import time
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest

from gcs.config.mocap import MocapConfig
from gcs.mocap.backends import MocapConnectError, make_backend
from gcs.mocap.backends.libmotioncapture import LibMotionCaptureBackend, frame_from_bodies
from gcs.mocap.backends.natnet import NatNetBackend
from gcs.mocap.backends.qualisys import QualisysBackend
from spacetime.frames import quat_to_matrix


def closed_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def test_factory_picks_the_library_for_each_system() -> None:
    def cfg(system: str) -> MocapConfig:
        return MocapConfig.model_validate({"system": system, "bodies": {"a": "b"}})

    assert isinstance(make_backend(cfg("qualisys")), QualisysBackend)
    assert isinstance(make_backend(cfg("optitrack")), NatNetBackend)
    vicon = make_backend(cfg("vicon"))
    assert isinstance(vicon, LibMotionCaptureBackend) and vicon.address == "vicon 127.0.0.1:801"
    with pytest.raises(ValueError, match="mock"):
        make_backend(
            MocapConfig.model_validate(
                {"system": "mock", "bodies": {"a": "b"}, "mock": {"b": {"position": [0, 0, 0]}}}
            )
        )


def test_natnet_frames_use_model_names_scalar_last_quaternions_and_skip_untracked() -> None:
    backend = NatNetBackend("127.0.0.1", 1510)
    backend._names.update({1: "cf1", 2: "cf2"})
    q_xyzw = (0.0, 0.0, 0.3826834, 0.9238795)  # 45 deg about mocap z
    frame = SimpleNamespace(
        prefix=SimpleNamespace(frame_number=42),
        suffix=SimpleNamespace(timestamp=12.5),
        rigid_bodies=[
            SimpleNamespace(id_num=1, pos=(1.0, 2.0, 3.0), rot=q_xyzw, tracking_valid=True),
            SimpleNamespace(id_num=2, pos=(0.0, 0.0, 0.0), rot=q_xyzw, tracking_valid=False),
            SimpleNamespace(id_num=9, pos=(0.0, 0.0, 0.0), rot=q_xyzw, tracking_valid=True),
        ],
    )
    out = backend.frame_from_data(frame)
    assert (out.frame_number, out.timestamp_s) == (42, 12.5)
    assert [b.name for b in out.bodies] == ["cf1"]
    np.testing.assert_allclose(out.bodies[0].position_m, [1.0, 2.0, 3.0])
    assert out.bodies[0].rotation is not None
    np.testing.assert_allclose(
        out.bodies[0].rotation, quat_to_matrix([0.9238795, 0, 0, 0.3826834]), atol=1e-6
    )


def test_natnet_frame_ages_come_from_motives_stamps_once_the_tick_rate_is_known() -> None:
    backend = NatNetBackend("127.0.0.1", 1510)
    rate = 3_000_000.0  # not the usual 10 MHz: it is found, not assumed

    def frame(ts: float, age_s: float) -> SimpleNamespace:
        exposed = round((100.0 + ts) * rate)
        suffix = SimpleNamespace(
            timestamp=ts,
            stamp_camera_mid_exposure=exposed,
            stamp_transmit=exposed + round(age_s * rate),
        )
        return SimpleNamespace(
            prefix=SimpleNamespace(frame_number=1), suffix=suffix, rigid_bodies=[]
        )

    assert backend.frame_from_data(frame(1.0, 0.004)).latency_s is None  # one frame: no rate yet
    assert backend.frame_from_data(frame(1.3, 0.004)).latency_s is None  # 0.3 s: not yet
    assert backend.frame_from_data(frame(1.6, 0.007)).latency_s == pytest.approx(0.007, abs=1e-6)
    assert backend.ticks_per_s == pytest.approx(rate, rel=1e-6)
    # a pre-3.0 suffix has no stamps: no age, and nothing breaks
    old = SimpleNamespace(
        prefix=SimpleNamespace(frame_number=2),
        suffix=SimpleNamespace(timestamp=2.0),
        rigid_bodies=[],
    )
    assert backend.frame_from_data(old).latency_s is None


def test_libmotioncapture_frames_are_scalar_first() -> None:
    frame = frame_from_bodies(3, [("cf1", (1.0, 2.0, 3.0), (0.0, 1.0, 0.0, 0.0))])
    (body,) = frame.bodies
    assert frame.timestamp_s is None  # stamped on arrival
    assert body.rotation is not None
    np.testing.assert_allclose(body.rotation, np.diag([1.0, -1.0, -1.0]), atol=1e-12)


@pytest.mark.parametrize("kind", ["vicon", "vrpn"])
def test_blocking_library_connect_is_bounded_and_names_host_and_port(kind: str) -> None:
    """libmotioncapture blocks holding the GIL: it runs in a child process that is killed."""
    port = closed_port()

    async def body() -> None:
        backend = LibMotionCaptureBackend(kind, "127.0.0.1", port)
        t0 = time.monotonic()
        with pytest.raises(MocapConnectError, match=rf"{kind} 127\.0\.0\.1:{port}"):
            await backend.connect(timeout=1.0)
        assert time.monotonic() - t0 < 2.5
        assert not backend.connected

    asyncio.run(body())


def test_junk_attitudes_are_dropped_not_raised() -> None:
    frame = frame_from_bodies(
        1,
        [
            ("lost", (0.0, 0.0, 0.0), (0.0, 0.0, 0.0, 0.0)),
            ("nan", (0.0, 0.0, 0.0), (float("nan"), 0.0, 0.0, 0.0)),
            ("ok", (0.0, 0.0, 0.0), (1.0, 0.0, 0.0, 0.0)),
        ],
    )
    assert [b.name for b in frame.bodies] == ["ok"]


def test_an_optitrack_server_that_never_answers_is_named_once() -> None:
    """The timeout names the address once, with what to check (it used to repeat it)."""
    from sitl.testing import free_udp_ports

    (port,) = free_udp_ports(1)

    async def body() -> str:
        backend = NatNetBackend("127.0.0.1", port)
        with pytest.raises(MocapConnectError) as err:
            await backend.connect(timeout=0.5)
        return str(err.value)

    text = asyncio.run(body())
    assert text.count(f"127.0.0.1:{port}") == 1, text
    assert "NatNet" in text
    # the operator's guide quotes this message, at the default 5 s, in its OptiTrack walk-through
    guide = (Path(__file__).resolve().parents[1] / "docs" / "operator-guide.md").read_text()
    quoted = text.replace(f"127.0.0.1:{port}", "HOST:1510").replace("0.5 s", "5 s")
    assert quoted in " ".join(guide.split()), quoted
