"""A minimal OptiTrack Motive NatNet server publishing the simulator's vehicle poses.

It speaks NatNet over UDP as Motive does in **unicast** mode, in the bitstream versions 3.0,
3.1 (Motive 2.x) and 4.1 (Motive 3.x), so a dry run exercises the same client library and
code path as a real Motive. The layout follows the NatNet SDK's direct-depacketization
samples (``PacketClient.cpp``, ``NatNetClient.py``), all little-endian, every packet
``uint16 message id, uint16 payload bytes, payload``:

- ``NAT_CONNECT`` (0) -> ``NAT_SERVERINFO`` (1): ``sSender_Server``: application name
  (256 bytes, NUL padded), application version and NatNet version (4 bytes each), then the
  host's high-resolution clock frequency (uint64, ticks/s), the data port (uint16), whether
  it multicasts (uint8) and the multicast group (4 bytes).
- ``NAT_REQUEST_MODELDEF`` (4) -> ``NAT_MODELDEF`` (5): a count, then per rigid body the
  description type 1 (4.1+: followed by its size in bytes), its name, streaming id, parent id
  (-1), offset (3 floats), marker count 0 (3.0+).
- ``NAT_REQUEST_FRAMEOFDATA`` (6), and a stream to every unicast subscriber:
  ``NAT_FRAMEOFDATA`` (7): frame number; marker sets, other markers, rigid bodies, skeletons,
  assets (4.1+), labeled markers, force plates, devices, each a count (4.1+: followed by the
  section's size in bytes); a rigid body is id, position (3 floats, metres), quaternion
  (qx qy qz qw), mean marker error (float) and params (int16, bit 0 = tracking valid); the
  suffix is timecode and sub-timecode (uint32 each), the frame's timestamp (double, s since
  the server started), the camera mid-exposure, data-received and transmit stamps (uint64
  ticks of the high-resolution clock), 4.1+: a precision timestamp (uint32 s, uint32
  fraction, 0 when no PTP), params (int16) and the end-of-data tag (int32 0).
- ``NAT_REQUEST`` (2) ``"Bitstream"`` -> ``NAT_RESPONSE`` (3) ``"Bitstream,4.1"``;
  ``"Bitstream,M.m"`` switches the version for everyone (as Motive does) and answers int32 0,
  or -1 for a version not served; other commands: int32 0; anything else
  ``NAT_UNRECOGNIZED_REQUEST`` (100). ``NAT_KEEPALIVE`` (10) keeps a subscription.

Unicast as Motive does it: every client that sent a request within ``subscriber_timeout_s``
(clock s) gets each frame, at the address it sent from (its command socket). Frames leave from
the data socket (the command port + 1 when a port is given). Multicast is not served.

Poses come from the same feed as ``sitl.mocap_server.QtmServer`` and go out in the configured
mocap axes (OptiTrack streams Y up by default), with a little measurement noise.
``latency_ms`` models Motive's own processing: a frame is exposed (pose sampled, mid-exposure
stamp) and sent that much later (transmit stamp), so the stamps tell the client how old the
frame was when it left. ``set_dropout`` marks a body untracked (params bit 0 clear, zero pose);
``set_frozen`` repeats its last bytes. It binds where it is told (127.0.0.1 in tests).
"""

from __future__ import annotations

import asyncio
import contextlib
import struct
from collections import deque
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from sitl.body_faults import BodyFaults
from sitl.mocap_server import PoseFeed, PoseTriple
from spacetime.clock import Clock, RealClock
from spacetime.frames import FrameConverter, matrix_to_quat

NAT_CONNECT = 0
NAT_SERVERINFO = 1
NAT_REQUEST = 2
NAT_RESPONSE = 3
NAT_REQUEST_MODELDEF = 4
NAT_MODELDEF = 5
NAT_REQUEST_FRAMEOFDATA = 6
NAT_FRAMEOFDATA = 7
NAT_MESSAGESTRING = 8
NAT_DISCONNECT = 9
NAT_KEEPALIVE = 10
NAT_UNRECOGNIZED_REQUEST = 100

DESC_RIGID_BODY = 1
VERSIONS: tuple[tuple[int, int], ...] = ((3, 0), (3, 1), (4, 1))
"""Bitstream versions served. 4.0 is not: the SDK's own samples disagree on its suffix."""
DEFAULT_VERSION = (4, 1)
APP_NAME = "Motive (simulated)"
APP_VERSION = (3, 1, 0, 0)
TICKS_PER_S = 10_000_000  # the usual QueryPerformanceCounter rate on a Motive PC
MAX_NAME = 256
MAX_DATAGRAM = 65507

_HEADER = struct.Struct("<HH")
_RB = struct.Struct("<i3f4ffh")  # id, position, quaternion xyzw, mean error, params


def packet(message_id: int, payload: bytes = b"") -> bytes:
    """One NatNet packet: the id, the payload size, the payload."""
    return _HEADER.pack(message_id, len(payload)) + payload


def _cstr(s: str) -> bytes:
    return s.encode() + b"\0"


@dataclass
class _Body:
    name: str
    streaming_id: int
    dropout: bool = False
    frozen: bool = False
    last: bytes = b""


@dataclass
class _Exposure:
    """A frame exposed (its poses sampled) and waiting for Motive's processing latency."""

    number: int
    t: float
    poses: Mapping[str, PoseTriple]


@dataclass
class _Subscriber:
    last_heard: float
    frames: int = 0


@dataclass
class _Counters:
    requests: dict[int, int] = field(default_factory=dict)
    frames_sent: int = 0


class NatNetServer(asyncio.DatagramProtocol, BodyFaults[_Body]):
    """Serves NatNet rigid-body frames of ``feed()`` to unicast clients."""

    def __init__(
        self,
        feed: PoseFeed,
        bodies: Sequence[str],
        *,
        streaming_ids: Mapping[str, int] | None = None,
        up_axis: str = "y",
        forward_axis: str = "x",
        rate_hz: float = 120.0,
        host: str = "127.0.0.1",
        port: int = 0,
        data_port: int | None = None,
        version: tuple[int, int] = DEFAULT_VERSION,
        latency_ms: float = 0.0,
        clock: Clock | None = None,
        noise_m: float = 5e-5,
        subscriber_timeout_s: float = 10.0,
        rng: np.random.Generator | None = None,
        on_frame_sent: Callable[[int, float], None] | None = None,
    ) -> None:
        if not bodies:
            raise ValueError("bodies: at least one rigid-body name is required")
        if not 0 < rate_hz <= 1000:
            raise ValueError(f"rate_hz: must be in (0, 1000], got {rate_hz!r}")
        if version not in VERSIONS:
            raise ValueError(f"version: {version} is not one of {VERSIONS}")
        if not 0 <= latency_ms <= 1000:
            raise ValueError(f"latency_ms: must be in [0, 1000], got {latency_ms!r}")
        ids = dict(streaming_ids or {})
        self._bodies = [_Body(b, int(ids.get(b, k + 1))) for k, b in enumerate(bodies)]
        if len({b.streaming_id for b in self._bodies}) != len(self._bodies):
            raise ValueError(f"streaming_ids: not unique: {ids}")
        for b in self._bodies:
            if len(b.name.encode()) >= MAX_NAME:
                raise ValueError(f"bodies: name {b.name[:20]!r}... is too long for NatNet")
        self._feed = feed
        self._conv = FrameConverter(up_axis, forward_axis)
        self.rate_hz = float(rate_hz)
        self.host = host
        self._port = port
        self._data_port = data_port if data_port is not None else (port + 1 if port else 0)
        self.version = version
        self.latency_s = latency_ms / 1e3
        self._clock: Clock = clock if clock is not None else RealClock()
        self._noise_m = noise_m
        self._sub_timeout = subscriber_timeout_s
        self._rng = rng if rng is not None else np.random.default_rng(0)
        self._on_frame_sent = on_frame_sent
        self._t0 = self._clock.now()
        self.frame_number = 0
        self.subscribers: dict[tuple[str, int], _Subscriber] = {}
        self.counters = _Counters()
        self._pending: deque[_Exposure] = deque()
        self._cmd: asyncio.DatagramTransport | None = None
        self._data: asyncio.DatagramTransport | None = None
        self._producer: asyncio.Task[None] | None = None

    # --- control ------------------------------------------------------------------------

    @property
    def port(self) -> int:
        """The bound command port (useful with ``port=0``)."""
        if self._cmd is None:
            return self._port
        return int(self._cmd.get_extra_info("sockname")[1])

    @property
    def data_port(self) -> int:
        if self._data is None:
            return self._data_port
        return int(self._data.get_extra_info("sockname")[1])

    async def start(self) -> None:
        loop = asyncio.get_running_loop()
        self._cmd, _ = await loop.create_datagram_endpoint(
            lambda: self, local_addr=(self.host, self._port)
        )
        self._data, _ = await loop.create_datagram_endpoint(
            asyncio.DatagramProtocol, local_addr=(self.host, self._data_port)
        )
        self._producer = asyncio.create_task(self._produce(), name="natnet-server-frames")

    async def stop(self) -> None:
        producer, self._producer = self._producer, None
        if producer is not None:
            producer.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await producer
        for t in (self._cmd, self._data):
            if t is not None:
                t.close()
        self._cmd = self._data = None
        self.subscribers.clear()

    async def __aenter__(self) -> NatNetServer:
        await self.start()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.stop()

    # --- encoding -----------------------------------------------------------------------

    def _at_least(self, major: int, minor: int = 0) -> bool:
        return self.version >= (major, minor)

    def _ticks(self, t: float) -> int:
        # a Motive PC's performance counter has counted since it booted, not since Motive did
        return round((t - self._t0 + 3600.0) * TICKS_PER_S)

    def server_info(self) -> bytes:
        name = APP_NAME.encode()[: MAX_NAME - 1].ljust(MAX_NAME, b"\0")
        body = (
            name
            + bytes(APP_VERSION)
            + bytes((*self.version, 0, 0))
            + struct.pack("<QHB4B", TICKS_PER_S, self.data_port, 0, 0, 0, 0, 0)
        )
        return packet(NAT_SERVERINFO, body)

    def _section(self, count: int, items: bytes) -> bytes:
        """A frame or description section: its count, 4.1+ its size in bytes, its items."""
        size = struct.pack("<i", len(items)) if self._at_least(4, 1) else b""
        return struct.pack("<i", count) + size + items

    def model_definitions(self) -> bytes:
        descs = []
        for b in self._bodies:
            d = _cstr(b.name) + struct.pack("<ii3f", b.streaming_id, -1, 0.0, 0.0, 0.0)
            if self._at_least(3):
                d += struct.pack("<i", 0)  # markers: none described
            size = struct.pack("<i", len(d)) if self._at_least(4, 1) else b""
            descs.append(struct.pack("<i", DESC_RIGID_BODY) + size + d)
        return packet(NAT_MODELDEF, struct.pack("<i", len(descs)) + b"".join(descs))

    def _body_bytes(self, body: _Body, poses: Mapping[str, PoseTriple]) -> bytes:
        if body.frozen and body.last:
            return body.last
        pose = None if body.dropout else poses.get(body.name)
        if pose is None:
            return _RB.pack(body.streaming_id, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0)
        pos_ned, quat, _t = pose
        pos = self._conv.position_from_ned(pos_ned)
        if self._noise_m > 0:
            pos = pos + self._rng.normal(0.0, self._noise_m, 3)
        q = quat if quat is not None else np.array([1.0, 0.0, 0.0, 0.0])
        w, x, y, z = matrix_to_quat(self._conv.rotation_from_ned(q))
        body.last = _RB.pack(body.streaming_id, *pos, x, y, z, w, 0.0002, 0x01)
        return body.last

    def frame(self, exposure: _Exposure, t_transmit: float) -> bytes:
        """The ``NAT_FRAMEOFDATA`` packet of ``exposure``, leaving at ``t_transmit``."""
        none = self._section(0, b"")
        rbs = b"".join(self._body_bytes(b, exposure.poses) for b in self._bodies)
        parts = [struct.pack("<i", exposure.number), none, none]
        parts.append(self._section(len(self._bodies), rbs))
        parts.append(none)  # skeletons
        if self._at_least(4, 1):
            parts.append(none)  # assets
        parts += [none, none, none]  # labeled markers, force plates, devices
        exposed = self._ticks(exposure.t)
        # the cameras' frame reaches the host about a millisecond after mid-exposure
        received = min(self._ticks(exposure.t + 1e-3), self._ticks(t_transmit))
        suffix = struct.pack(
            "<IIdQQQ",
            0,
            0,
            exposure.t - self._t0,
            exposed,
            received,
            self._ticks(t_transmit),
        )
        if self._at_least(4, 1):
            suffix += struct.pack("<II", 0, 0)  # no PTP precision timestamp
        suffix += struct.pack("<hi", 0, 0)  # params, end of data
        parts.append(suffix)
        return packet(NAT_FRAMEOFDATA, b"".join(parts))

    def expose(self) -> _Exposure:
        """Sample the poses for the next frame (advances the frame number)."""
        self.frame_number += 1
        poses = dict(self._feed())  # may wait for the simulator's lock: the time comes after
        return _Exposure(self.frame_number, self._clock.now(), poses)

    # --- streaming ----------------------------------------------------------------------

    def _live_subscribers(self, now: float) -> list[tuple[str, int]]:
        gone = [a for a, s in self.subscribers.items() if now - s.last_heard > self._sub_timeout]
        for a in gone:
            del self.subscribers[a]
        return list(self.subscribers)

    def _send_due(self, now: float) -> None:
        while self._pending and self._pending[0].t + self.latency_s <= now:
            exposure = self._pending.popleft()
            data = self.frame(exposure, now)
            if self._data is None:
                return
            for addr in self._live_subscribers(now):
                self._data.sendto(data, addr)
                self.subscribers[addr].frames += 1
            self.counters.frames_sent += 1
            if self._on_frame_sent is not None:
                self._on_frame_sent(exposure.number, now)

    async def _produce(self) -> None:
        period = 1.0 / self.rate_hz
        next_exposure = self._clock.now()
        while True:
            now = self._clock.now()
            if now >= next_exposure:
                if self.subscribers:
                    self._pending.append(self.expose())
                next_exposure = max(next_exposure + period, now)
            self._send_due(self._clock.now())  # exposing may have waited for the simulator
            wake = next_exposure
            if self._pending:
                wake = min(wake, self._pending[0].t + self.latency_s)
            await self._clock.sleep(max(0.0, wake - self._clock.now()))

    # --- protocol -----------------------------------------------------------------------

    def _request(self, text: str) -> bytes:
        words = [w.strip() for w in text.split(",")]
        if words[0].lower() == "bitstream":
            if len(words) == 1:
                major, minor = self.version
                return packet(NAT_RESPONSE, _cstr(f"Bitstream,{major}.{minor}"))
            try:
                major_s, _, minor_s = words[1].partition(".")
                wanted = (int(major_s), int(minor_s or 0))
            except ValueError:
                return packet(NAT_RESPONSE, struct.pack("<i", -1))
            if wanted not in VERSIONS:
                return packet(NAT_RESPONSE, struct.pack("<i", -1))
            self.version = wanted
        return packet(NAT_RESPONSE, struct.pack("<i", 0))

    def answer(self, data: bytes, now: float) -> bytes | None:
        """The reply to one request datagram (None: no reply)."""
        if len(data) < _HEADER.size:
            return None
        message_id, size = _HEADER.unpack_from(data)
        payload = data[_HEADER.size : _HEADER.size + size]
        self.counters.requests[message_id] = self.counters.requests.get(message_id, 0) + 1
        if message_id == NAT_CONNECT:
            return self.server_info()
        if message_id == NAT_KEEPALIVE:
            return None
        if message_id == NAT_REQUEST_MODELDEF:
            return self.model_definitions()
        if message_id == NAT_REQUEST_FRAMEOFDATA:
            return self.frame(self.expose(), now)
        if message_id == NAT_REQUEST:
            return self._request(payload.split(b"\0", 1)[0].decode(errors="replace"))
        if message_id == NAT_DISCONNECT:
            return None
        return packet(NAT_UNRECOGNIZED_REQUEST)

    def datagram_received(self, data: bytes, addr: tuple[str | object, int]) -> None:
        now = self._clock.now()
        key = (str(addr[0]), int(addr[1]))
        message_id = _HEADER.unpack_from(data)[0] if len(data) >= _HEADER.size else None
        if message_id == NAT_DISCONNECT:
            self.subscribers.pop(key, None)
        elif message_id is not None:
            sub = self.subscribers.setdefault(key, _Subscriber(now))
            sub.last_heard = now
        reply = self.answer(data, now)
        if reply is not None and self._cmd is not None and len(reply) <= MAX_DATAGRAM:
            self._cmd.sendto(reply, key)
