"""Qualisys QTM through the ``qtm-rt`` client (asyncio, QTM RT protocol over TCP).

The connection: ``qtm_rt.connect`` (version negotiation), ``get_parameters(["6d"])`` for
the rigid-body names (the index of a body in the XML is its index in every 6D packet),
then ``stream_frames(components=["6d"])``. Every call runs under ``asyncio.wait_for`` so a
server that accepts TCP but never answers cannot hang the GCS. QTM reports an untracked
body as NaN; such bodies are left out of the frame. Positions arrive in millimetres.
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import xml.etree.ElementTree as ET
from typing import Any

import numpy as np
import qtm_rt

from gcs.mocap.backends.base import BodyFrame, FrameHandler, MocapConnectError, MocapFrame
from spacetime.frames import qtm_matrix

PROTOCOL_VERSION = "1.25"


def body_names_from_xml(xml_text: str | bytes) -> list[str]:
    """Rigid-body names, in 6D packet order, from a ``GetParameters 6D`` answer."""
    root = ET.fromstring(xml_text)
    return [(el.text or "").strip() for el in root.findall("*/Body/Name")]


class QualisysBackend:
    """One QTM RT connection streaming 6D frames."""

    def __init__(self, host: str, port: int, stream_hz: float | None = None) -> None:
        self.host = host
        self.port = port
        self.stream_hz = stream_hz
        self._conn: Any = None
        self._names: list[str] = []
        self._timeout = 5.0
        self._disconnected = False

    @property
    def address(self) -> str:
        return f"qualisys {self.host}:{self.port}"

    @property
    def connected(self) -> bool:
        return self._conn is not None and not self._disconnected and self._conn.has_transport()

    def _on_disconnect(self, _exc: Exception | None) -> None:
        self._disconnected = True

    async def connect(self, timeout: float) -> list[str]:
        self._timeout = timeout
        self._disconnected = False
        try:
            conn = await asyncio.wait_for(
                qtm_rt.connect(
                    self.host,
                    self.port,
                    version=PROTOCOL_VERSION,
                    timeout=timeout,
                    on_disconnect=self._on_disconnect,
                ),
                timeout,
            )
        except TimeoutError:
            raise MocapConnectError(
                f"{self.address}: no answer within {timeout:g} s (is QTM running, "
                "real-time output enabled, and the port right?)"
            ) from None
        if conn is None:
            raise MocapConnectError(
                f"{self.address}: connection refused or protocol {PROTOCOL_VERSION} rejected "
                "(is QTM running with real-time output enabled?)"
            )
        self._conn = conn
        try:
            xml_text = await asyncio.wait_for(conn.get_parameters(["6d"]), timeout)
        except (TimeoutError, qtm_rt.QRTCommandException) as exc:
            await self.close()
            raise MocapConnectError(f"{self.address}: GetParameters 6D failed: {exc!r}") from None
        self._names = body_names_from_xml(xml_text)
        return list(self._names)

    def frame_from_packet(self, packet: qtm_rt.QRTPacket) -> MocapFrame | None:
        """Decode one 6D packet (None if it carries no 6D component)."""
        got = packet.get_6d()
        if got is None:
            return None
        _info, bodies = got
        out: list[BodyFrame] = []
        for index, (pos, rot) in enumerate(bodies):
            if index >= len(self._names) or math.isnan(pos.x):
                continue
            out.append(
                BodyFrame(
                    self._names[index],
                    np.array([pos.x, pos.y, pos.z], dtype=np.float64) * 1e-3,
                    qtm_matrix(rot.matrix),
                )
            )
        # QTM's packet timestamp is in microseconds since the measurement started.
        return MocapFrame(int(packet.framenumber), packet.timestamp * 1e-6, tuple(out))

    async def start(self, on_frame: FrameHandler) -> None:
        if self._conn is None:
            raise MocapConnectError(f"{self.address}: start() before connect()")

        def on_packet(packet: qtm_rt.QRTPacket) -> None:
            frame = self.frame_from_packet(packet)
            if frame is not None:
                on_frame(frame)

        frames = (
            "allframes" if self.stream_hz is None else f"frequency:{max(1, round(self.stream_hz))}"
        )
        try:
            await asyncio.wait_for(
                self._conn.stream_frames(frames=frames, components=["6d"], on_packet=on_packet),
                self._timeout,
            )
        except (TimeoutError, qtm_rt.QRTCommandException) as exc:
            raise MocapConnectError(
                f"{self.address}: StreamFrames gave no frame within {self._timeout:g} s ({exc!r}); "
                "is a measurement running in QTM?"
            ) from None

    async def close(self) -> None:
        conn, self._conn = self._conn, None
        if conn is None:
            return
        if conn.has_transport():
            with contextlib.suppress(Exception):
                await asyncio.wait_for(conn.stream_frames_stop(), 1.0)
            conn.disconnect()
