"""OptiTrack Motive through the ``natnet`` client (NatNet over UDP, unicast).

The client is blocking and thread-based: ``connect`` polls for the server-info reply and
``run_async`` starts two receiver threads. Both are driven from here through
``run_blocking`` (thread + timeout) and every frame is handed to the event loop with
``call_soon_threadsafe``. Rigid-body names come from the model definitions (``id -> name``);
frames carry ids. Motive must stream in **unicast** mode. NatNet quaternions are scalar last.

Latency: since NatNet 3.0 each frame carries Motive's camera mid-exposure and transmit stamps
in ticks of the Motive PC's high-resolution clock, so the frame says how old it was when it
left. The tick rate is in the server info, which the ``natnet`` client does not decode; it is
found instead from the frames themselves: ticks advanced per second of frame timestamp, over
at least ``TICK_RATE_SPAN_S`` (a crystal's ppm make no difference to a latency of ms).
"""

from __future__ import annotations

import asyncio
import socket
from typing import Any

import numpy as np

from gcs.mocap.backends.base import (
    BodyFrame,
    FrameHandler,
    MocapConnectError,
    MocapFrame,
    rotation_from_wxyz,
    run_blocking,
)
from spacetime.frames import quat_from_xyzw

TICK_RATE_SPAN_S = 0.5  # frame-timestamp span the tick rate is measured over


def local_address_towards(host: str, port: int) -> str:
    """The local interface address used to reach ``host`` (a UDP connect sends nothing)."""
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as s:
        try:
            s.connect((host, port))
        except OSError as exc:
            raise MocapConnectError(f"optitrack {host}:{port}: no route ({exc})") from None
        return str(s.getsockname()[0])


class NatNetBackend:
    """One NatNet client streaming rigid bodies."""

    def __init__(self, host: str, port: int) -> None:
        self.host = host
        self.port = port
        self._client: Any = None
        self._names: dict[int, str] = {}
        self._loop: asyncio.AbstractEventLoop | None = None
        self._tick_ref: tuple[float, int] | None = None  # (frame timestamp s, exposure ticks)
        self.ticks_per_s: float | None = None

    @property
    def address(self) -> str:
        return f"optitrack {self.host}:{self.port}"

    @property
    def connected(self) -> bool:
        return self._client is not None and bool(self._client.connected)

    async def connect(self, timeout: float) -> list[str] | None:
        try:
            from natnet import NatNetClient
        except ImportError as exc:  # pragma: no cover - depends on the installation
            raise MocapConnectError(
                f"{self.address}: the 'natnet' package is not installed ({exc})"
            ) from None
        self._loop = asyncio.get_running_loop()
        client = NatNetClient(
            server_ip_address=self.host,
            local_ip_address=local_address_towards(self.host, self.port),
            command_port=self.port,
            data_port=self.port + 1,
            use_multicast=False,
        )
        client.on_data_description_received_event.handlers.append(self._on_descriptions)
        try:
            await run_blocking(lambda: client.connect(timeout=timeout), timeout + 1.0, self.address)
        except (TimeoutError, MocapConnectError):
            # MocapConnectError is run_blocking's own timeout (it is an OSError too: caught
            # here, so the address is not named twice)
            raise MocapConnectError(
                f"{self.address}: no NatNet server info within {timeout:g} s (is Motive "
                "streaming in unicast mode to this machine?)"
            ) from None
        except OSError as exc:
            raise MocapConnectError(f"{self.address}: {exc}") from None
        self._client = client
        return None  # names arrive with the model definitions

    def _on_descriptions(self, descs: Any) -> None:
        names = {int(rb.id_num): str(rb.name) for rb in descs.rigid_bodies if rb.name}
        if self._loop is not None:
            self._loop.call_soon_threadsafe(self._names.update, names)

    def frame_from_data(self, frame: Any) -> MocapFrame:
        bodies: list[BodyFrame] = []
        for rb in frame.rigid_bodies or ():
            name = self._names.get(int(rb.id_num))
            if name is None or rb.tracking_valid is False:
                continue
            rotation = rotation_from_wxyz(quat_from_xyzw(rb.rot))
            if rotation is None:
                continue  # not a measurement
            bodies.append(BodyFrame(name, np.asarray(rb.pos, dtype=np.float64), rotation))
        suffix = frame.suffix
        ts = suffix.timestamp if suffix is not None else None
        latency = None if suffix is None else self._latency(suffix)
        return MocapFrame(int(frame.prefix.frame_number), ts, tuple(bodies), latency)

    def _latency(self, suffix: Any) -> float | None:
        """Exposure to transmit (s) from the frame's own stamps, once the tick rate is known."""
        # None before NatNet 3.0 (the client leaves them out of older suffixes)
        exposed = getattr(suffix, "stamp_camera_mid_exposure", None)
        sent = getattr(suffix, "stamp_transmit", None)
        if not exposed or not sent or sent < exposed:
            return None  # before NatNet 3.0, or stamps that mean nothing
        ts = float(suffix.timestamp)
        if self._tick_ref is None or ts < self._tick_ref[0]:
            self._tick_ref = (ts, int(exposed))  # first frame, or Motive restarted
        elif self.ticks_per_s is None and ts - self._tick_ref[0] >= TICK_RATE_SPAN_S:
            self.ticks_per_s = (int(exposed) - self._tick_ref[1]) / (ts - self._tick_ref[0])
        if self.ticks_per_s is None or self.ticks_per_s <= 0:
            return None
        return (int(sent) - int(exposed)) / self.ticks_per_s

    async def start(self, on_frame: FrameHandler) -> None:
        client = self._client
        loop = self._loop
        if client is None or loop is None:
            raise MocapConnectError(f"{self.address}: start() before connect()")

        def on_data(frame: Any) -> None:
            loop.call_soon_threadsafe(lambda: on_frame(self.frame_from_data(frame)))

        client.on_data_frame_received_event.handlers.append(on_data)
        client.request_modeldef()
        client.run_async()

    async def close(self) -> None:
        client, self._client = self._client, None
        if client is not None:
            await run_blocking(client.shutdown, 2.0, self.address)
