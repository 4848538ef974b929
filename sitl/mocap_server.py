"""A minimal Qualisys QTM real-time server publishing the simulator's vehicle poses.

It speaks enough of the QTM RT protocol (little-endian TCP, default port 22223) for the
``qtm-rt`` client, so a dry run exercises the same client library and code path as a real
QTM: greeting, ``Version``, ``QTMVersion``, ``ByteOrder``, ``GetState``,
``GetParameters 6D`` (XML with the body names), ``GetCurrentFrame 6D``,
``StreamFrames AllFrames | Frequency:N | FrequencyDivisor:N 6D``, ``StreamFrames Stop``,
``Bye``; a ``None`` packet is a no-op. Other commands or components get an error packet.

Poses come from a callable returning ``{name: (position_ned (3,), quat_wxyz (4,), t)}``
(e.g. ``Fleet.true_poses``) and go out the way QTM sends them: in the configured mocap axes,
millimetres, rotation matrix column by column, with a little measurement noise (a real
system never repeats a pose bit for bit, and the GCS treats bit-identical repeats as a
frozen body). ``set_dropout(name, True)`` makes a body untracked (NaN, as QTM does);
``set_frozen(name, True)`` repeats its last values exactly. Frames are produced at
``rate_hz`` on the injected clock. It binds where it is told (127.0.0.1 in tests).
"""

from __future__ import annotations

import asyncio
import contextlib
import math
import struct
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from xml.sax.saxutils import escape

import numpy as np
from numpy.typing import NDArray

from sitl.body_faults import BodyFaults
from spacetime.clock import Clock, RealClock
from spacetime.frames import FrameConverter, qtm_rotation9

PoseTriple = tuple[NDArray[np.float64], NDArray[np.float64] | None, float]
PoseFeed = Callable[[], Mapping[str, PoseTriple]]

# QTM RT packet types and the 6D component type (QTM RT protocol, "Packet types").
PACKET_ERROR = 0
PACKET_COMMAND = 1
PACKET_XML = 2
PACKET_DATA = 3
PACKET_NO_MORE_DATA = 4
PACKET_EVENT = 6
PACKET_NONE = 9
COMPONENT_6D = 5
EVENT_CONNECTED = 1

_HEADER = struct.Struct("<II")
_DATA_HEADER = struct.Struct("<qII")
_COMPONENT_HEADER = struct.Struct("<II")
_6D_HEADER = struct.Struct("<ihh")
_6D_BODY = struct.Struct("<12f")
_NAN_BODY = _6D_BODY.pack(*([math.nan] * 12))
MAX_PACKET = 1 << 20  # a command larger than this is a broken client
MAX_BACKLOG = 1 << 20  # bytes queued for one client before its frames are dropped


def packet(kind: int, payload: bytes) -> bytes:
    return _HEADER.pack(_HEADER.size + len(payload), kind) + payload


def text_packet(kind: int, text: str) -> bytes:
    return packet(kind, text.encode() + b"\0")


@dataclass
class _Client:
    writer: asyncio.StreamWriter
    stream_every: int = 0  # stream each Nth produced frame; 0 = not streaming
    counter: int = 0


@dataclass
class _Body:
    name: str
    dropout: bool = False
    frozen: bool = False
    last: bytes = field(default=_NAN_BODY)


class QtmServer(BodyFaults[_Body]):
    """Serves 6D frames of ``feed()`` to any number of qtm-rt clients."""

    def __init__(
        self,
        feed: PoseFeed,
        bodies: Sequence[str],
        *,
        up_axis: str = "z",
        forward_axis: str = "x",
        rate_hz: float = 100.0,
        host: str = "127.0.0.1",
        port: int = 0,
        clock: Clock | None = None,
        noise_mm: float = 0.05,
        rng: np.random.Generator | None = None,
        on_frame_sent: Callable[[int, float], None] | None = None,
    ) -> None:
        if not bodies:
            raise ValueError("bodies: at least one rigid-body name is required")
        if not 0 < rate_hz <= 1000:
            raise ValueError(f"rate_hz: must be in (0, 1000], got {rate_hz!r}")
        if noise_mm < 0:
            raise ValueError(f"noise_mm: must be >= 0, got {noise_mm!r}")
        self._feed = feed
        self._bodies = [_Body(b) for b in bodies]
        self._conv = FrameConverter(up_axis, forward_axis)
        self.rate_hz = float(rate_hz)
        self.host = host
        self._port = port
        self._clock: Clock = clock if clock is not None else RealClock()
        self._noise_mm = noise_mm
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self._on_frame_sent = on_frame_sent
        self._clients: list[_Client] = []
        self._server: asyncio.base_events.Server | None = None
        self._producer: asyncio.Task[None] | None = None
        self._handlers: set[asyncio.Task[None]] = set()
        self.frame_number = 0
        self._t0 = self._clock.now()

    # --- control ------------------------------------------------------------------------

    @property
    def port(self) -> int:
        """The bound port (useful with ``port=0``)."""
        if self._server is None:
            return self._port
        return int(self._server.sockets[0].getsockname()[1])

    async def start(self) -> None:
        self._server = await asyncio.start_server(self._serve, self.host, self._port)
        self._producer = asyncio.create_task(self._produce(), name="qtm-server-frames")

    async def stop(self) -> None:
        producer, self._producer = self._producer, None
        if producer is not None:
            producer.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await producer
        if self._server is not None:
            self._server.close()
            self._server = None
        # Closing each connection ends its handler (EOF); handlers are not cancelled because
        # asyncio's stream callback in Python 3.11 reports a cancelled handler as an error.
        for c in self._clients:
            c.writer.close()
        self._clients.clear()
        if self._handlers:
            await asyncio.wait(set(self._handlers), timeout=2.0)

    async def __aenter__(self) -> QtmServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    # --- frames -------------------------------------------------------------------------

    def _body_bytes(self, body: _Body, poses: Mapping[str, PoseTriple]) -> bytes:
        if body.dropout:
            return _NAN_BODY
        if body.frozen:
            return body.last
        pose = poses.get(body.name)
        if pose is None:
            return _NAN_BODY
        pos_ned, quat, _t = pose
        pos_mm = self._conv.position_from_ned(pos_ned) * 1000.0
        if self._noise_mm > 0:
            pos_mm = pos_mm + self._rng.normal(0.0, self._noise_mm, 3)
        q = quat if quat is not None else np.array([1.0, 0.0, 0.0, 0.0])
        rot9 = qtm_rotation9(self._conv.rotation_from_ned(q))
        body.last = _6D_BODY.pack(*pos_mm, *rot9)
        return body.last

    def build_frame(self) -> bytes:
        """The next 6D data packet (advances the frame number)."""
        poses = self._feed()
        self.frame_number += 1
        parts = [self._body_bytes(b, poses) for b in self._bodies]
        comp_body = _6D_HEADER.pack(len(parts), 0, 0) + b"".join(parts)
        component = _COMPONENT_HEADER.pack(_COMPONENT_HEADER.size + len(comp_body), COMPONENT_6D)
        timestamp_us = round((self._clock.now() - self._t0) * 1e6)
        payload = _DATA_HEADER.pack(timestamp_us, self.frame_number, 1) + component + comp_body
        return packet(PACKET_DATA, payload)

    async def _produce(self) -> None:
        period = 1.0 / self.rate_hz
        next_t = self._clock.now()
        while True:
            if any(c.stream_every for c in self._clients):
                data = self.build_frame()
                sent_at = self._clock.now()
                for c in list(self._clients):
                    if not c.stream_every:
                        continue
                    c.counter += 1
                    # A client that stops reading gets frames dropped, not an unbounded queue.
                    backlog = c.writer.transport.get_write_buffer_size()
                    if c.counter % c.stream_every == 0 and backlog < MAX_BACKLOG:
                        c.writer.write(data)
                if self._on_frame_sent is not None:
                    self._on_frame_sent(self.frame_number, sent_at)
            next_t = max(next_t + period, self._clock.now())
            await self._clock.sleep(next_t - self._clock.now())

    # --- protocol -----------------------------------------------------------------------

    def _parameters_xml(self) -> str:
        bodies = "".join(
            f"<Body><Name>{escape(b.name)}</Name><Enabled>true</Enabled>"
            '<Color R="255" G="0" B="0"/><MaximumResidual>10</MaximumResidual>'
            "<MinimumMarkersInBody>3</MinimumMarkersInBody><Points/></Body>"
            for b in self._bodies
        )
        return (
            "<QTM_Parameters_Ver_1.25>"
            f"<The_6D><Bodies>{len(self._bodies)}</Bodies>{bodies}</The_6D>"
            "</QTM_Parameters_Ver_1.25>"
        )

    def _stream_every(self, how: str) -> int | None:
        how = how.lower()
        if how == "allframes":
            return 1
        kind, _, value = how.partition(":")
        try:
            n = float(value)
        except ValueError:
            return None
        if kind == "frequency" and n > 0:
            return max(1, round(self.rate_hz / n))
        if kind == "frequencydivisor" and n >= 1:
            return round(n)
        return None

    def _command(self, client: _Client, text: str) -> bytes | None:
        words = text.strip().split()
        if not words:
            return text_packet(PACKET_ERROR, "Parse error")
        cmd = words[0].lower()
        args = [w.lower() for w in words[1:]]
        if cmd == "version":
            return text_packet(PACKET_COMMAND, f"Version set to {words[1] if args else '1.25'}")
        if cmd == "qtmversion":
            return text_packet(PACKET_COMMAND, "QTM Version is 2.17 (simulated)")
        if cmd == "byteorder":
            return text_packet(PACKET_COMMAND, "Byte order is little endian")
        if cmd == "getstate":
            return packet(PACKET_EVENT, bytes([EVENT_CONNECTED]))
        if cmd == "getparameters":
            if any(a not in ("6d", "all") for a in args):
                return text_packet(PACKET_ERROR, f"Unsupported parameters: {' '.join(args)}")
            return text_packet(PACKET_XML, self._parameters_xml())
        if cmd == "getcurrentframe":
            if args != ["6d"]:
                return text_packet(PACKET_ERROR, "Only the 6D component is served")
            return self.build_frame()
        if cmd == "streamframes":
            if args == ["stop"]:
                client.stream_every = 0
                return None
            every = self._stream_every(args[0]) if args else None
            if every is None:
                return text_packet(PACKET_ERROR, f"Bad StreamFrames rate: {' '.join(args)}")
            if args[1:] != ["6d"]:
                return text_packet(PACKET_ERROR, "Only the 6D component is served")
            client.stream_every, client.counter = every, 0
            return None  # like QTM: the first data packet is the answer
        if cmd in ("bye", "byebye"):
            return text_packet(PACKET_COMMAND, "Bye bye")
        return text_packet(PACKET_ERROR, f"Parse error: unknown command {words[0]!r}")

    async def _serve(self, reader: asyncio.StreamReader, writer: asyncio.StreamWriter) -> None:
        task = asyncio.current_task()
        if task is not None:
            self._handlers.add(task)
        client = _Client(writer)
        self._clients.append(client)
        try:
            writer.write(text_packet(PACKET_COMMAND, "QTM RT Interface connected"))
            while True:
                header = await reader.readexactly(_HEADER.size)
                size, kind = _HEADER.unpack(header)
                if not _HEADER.size <= size <= MAX_PACKET:
                    break
                body = await reader.readexactly(size - _HEADER.size)
                if kind == PACKET_NONE:
                    continue
                if kind != PACKET_COMMAND:
                    writer.write(text_packet(PACKET_ERROR, "Only command packets are served"))
                    continue
                answer = self._command(client, body.rstrip(b"\0").decode(errors="replace"))
                if answer is not None:
                    writer.write(answer)
                    if answer.endswith(b"Bye bye\0"):
                        await writer.drain()
                        break
                await writer.drain()
        except (asyncio.IncompleteReadError, ConnectionError):
            pass
        finally:
            if client in self._clients:
                self._clients.remove(client)
            writer.close()
            if task is not None:
                self._handlers.discard(task)
