"""One MAVLink 2 connection (socket or serial port) and the vehicles reached through it.

A ``Link`` opens a pymavlink URL (``udpin:127.0.0.1:14540``, ``udpout:HOST:PORT``,
``tcp:HOST:PORT``, ``/dev/ttyACM0:57600``), reads it without blocking the asyncio loop (the
loop's reader callback on the socket's file descriptor; a bounded-rate poll where a device has
none), routes every packet by source system id to that vehicle's ``VehicleState``, then to the
subscribers registered for its message type. It sends our GCS heartbeat (system 255, component
MAV_COMP_ID_MISSIONPLANNER) at 1 Hz, counts link quality per vehicle, and offers a raw tap of
every packet both ways for flight logs (SETUP_SIGNING never reaches a tap: it carries the key).

A ``udpin`` link reads its socket itself (not through pymavlink's connection, which would send
to every address that ever spoke): each vehicle's address is pinned (``gcs.link.peers``), we
send to pinned addresses only, and datagrams from anywhere else are dropped before they are
parsed, counted by source and reported as link events. On a signing link every packet is
checked against the mission key before it reaches a vehicle's state; unsigned ones pass only
if MAVLink allows it (RADIO_STATUS) or the mission names them (``accept_unsigned``).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import socket
import threading
import time
from collections import deque
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from pymavlink import mavutil

from gcs.config.link_guard import LinkGuardConfig
from gcs.config.signing import unsigned_allowance
from gcs.link.errors import LinkOpenError, VehicleNotFound
from gcs.link.frame_decoding import PLAIN, decode_plain
from gcs.link.frame_encoding import pack_v2
from gcs.link.frame_routing import ID_BY_NAME, crc_ok, whole_v2_frames
from gcs.link.peers import DEFAULT_GUARD, Addr, Offer, PeerTable, RateAlarm
from gcs.link.peers import OTHERS as _OTHERS
from gcs.link.peers import heartbeat_sysids as _heartbeat_sysids
from gcs.link.signing import SignatureVerifier, Verdict, signing_timestamp
from gcs.link.vehicle_state import HANDLERS, SANE, VehicleState
from spacetime.clock import Clock

if TYPE_CHECKING:
    from gcs.config.signing import SigningKey

_mav = mavutil.mavlink
log = logging.getLogger(__name__)

GCS_SYSID = 255
GCS_COMPID = _mav.MAV_COMP_ID_MISSIONPLANNER
HEARTBEAT_HZ = 1.0
POLL_HZ = 200.0
"""Read rate (wall Hz) for devices without a file descriptor the loop can watch."""
MAX_READS_PER_WAKEUP = 256
"""Datagrams drained per readiness callback, so one busy link cannot starve the loop."""
DEFAULT_BAUD = 57600
UDP_RCVBUF = 1 << 23
"""Receive buffer asked for on UDP sockets (the kernel caps it at net.core.rmem_max): the more
a flood from a stranger can queue, the fewer of the vehicles' own datagrams it pushes out."""

UDP_DATAGRAM_MAX = 65535
MAX_EVENTS = 1000
"""Link events kept on the link itself (listeners get every one)."""
Tap = Callable[[str, bytes, float], None]
"""``tap(direction, raw_bytes, t_wall)``; direction is ``'in'`` or ``'out'``."""
Subscriber = Callable[[VehicleState, Any], None]
EventListener = Callable[[str], None]
"""``listener(text)`` for every link event (a pin, a re-pin, a stranger, a spoof, a burst)."""

_NEVER_TAPPED = frozenset({"SETUP_SIGNING"})
_NEVER_TAPPED_IDS = frozenset(ID_BY_NAME[t] for t in _NEVER_TAPPED)
_HEARTBEAT_ID = _mav.MAVLINK_MSG_ID_HEARTBEAT
_WIRE_V2 = float(_mav.WIRE_PROTOCOL_VERSION) == 2.0
"""pymavlink packs MAVLink 2 (``MAVLINK20=1`` before its import); else ``send_packed`` defers."""
_CRC_EXTRA_BY_ID = {mid: cls.crc_extra for mid, cls in _mav.mavlink_map.items()}
_NAME_BY_ID = {mid: cls.msgname for mid, cls in _mav.mavlink_map.items()}
_FRAME_STARTS = (0xFD, 0xFE)
"""The first byte of a MAVLink 2 and a MAVLink 1 frame."""
_MAVLINK2_MAGIC = 0xFD
_ALWAYS_READ = frozenset(
    ID_BY_NAME[t] for t in {*HANDLERS, *SANE, "HEARTBEAT", *_NEVER_TAPPED} if t in ID_BY_NAME
)
"""Message ids every link decodes: what the vehicle state reads or checks, and the frames the
pinning and the taps decide on by type. Other ids are decoded only while someone subscribes."""


def normalize_url(url: str) -> str:
    """The canonical form of a link URL, so two spellings of one socket open it once.

    ``udp:`` is pymavlink's legacy spelling of ``udpin:``; ``serial:`` prefixes are dropped.
    """
    u = url.strip()
    if u.startswith("udp:"):
        u = "udpin:" + u[4:]
    if u.startswith("serial:"):
        u = u[len("serial:") :]
    return u


def _split_serial(url: str) -> tuple[str, int]:
    device, sep, baud = url.rpartition(":")
    if sep and baud.isdigit():
        return device, int(baud)
    return url, DEFAULT_BAUD


def _check_udp_port_free(host: str, port: int) -> None:
    """Fail if another socket holds ``host:port``.

    pymavlink binds udpin sockets with SO_REUSEADDR, with which Linux lets a second program
    (another GCS, a second mission) share the port and silently take the vehicle's packets.
    A probe bound without it fails with EADDRINUSE in that case.
    """
    with socket.socket(socket.AF_INET, socket.SOCK_DGRAM) as probe:
        try:
            probe.bind((host, port))
        except OSError as e:
            raise OSError(e.errno, f"UDP port {port} on {host} is in use ({e.strerror})") from None


def _addr_text(addr: Addr | None) -> str:
    return "?" if addr is None else f"{addr[0]}:{addr[1]}"


class _PinnedWriter:
    """The write end pymavlink's encoder sees on a udpin link: the pinned addresses only."""

    def __init__(self, sock: socket.socket) -> None:
        self.sock = sock
        self.to: tuple[Addr, ...] = ()
        self.errors = 0

    def write(self, buf: bytes) -> None:
        for addr in self.to:
            try:
                self.sock.sendto(buf, addr)
            except OSError:  # nobody there (ICMP unreachable), or a full buffer: UDP drops it
                self.errors += 1


def _unknown_header(msg: Any) -> None:
    """Give a frame of a message id pymavlink's dialect lacks the header it came with.

    pymavlink returns such a frame (PX4 v1.16 sends several: EVENT, CURRENT_EVENT_SEQUENCE,
    CURRENT_MODE...) before it reads the header, so it claims system 0 and sequence 0: the
    vehicle's own packets would count as a stranger's, and the gaps they leave in its sequence
    as packet loss that never happened.
    """
    raw = bytes(msg.get_msgbuf())
    if len(raw) >= 10 and raw[0] == _MAVLINK2_MAGIC:
        msgid = raw[7] | raw[8] << 8 | raw[9] << 16
        seq, sysid, compid = raw[4], raw[5], raw[6]
    elif len(raw) >= 6:
        msgid, seq, sysid, compid = raw[5], raw[2], raw[3], raw[4]
    else:
        return
    msg._header = _mav.MAVLink_header(
        msgid, mlen=raw[1], seq=seq, srcSystem=sysid, srcComponent=compid
    )


def _drop_partial_frame(mav: Any) -> bool:
    """Forget the start of a frame left over from the previous datagram; True if there was one.

    A UDP datagram holds whole frames (autopilots never split one across datagrams). Left in
    the parser, a cut-off frame or a corrupt length byte would take the next datagram's bytes
    as its payload, and pymavlink discards the whole claimed length when the CRC then fails:
    one bad datagram would cost the vehicle's next telemetry burst.
    """
    if mav.buf_len() == 0:
        return False
    mav.buf = bytearray()
    mav.buf_index = 0
    mav.expected_length = _mav.HEADER_LEN_V1 + 2
    return True


class Link:
    """One connection; several vehicles may share it (routed by their system id)."""

    def __init__(
        self,
        url: str,
        *,
        clock: Clock,
        source_system: int = GCS_SYSID,
        source_component: int = GCS_COMPID,
        heartbeat_hz: float = HEARTBEAT_HZ,
        guard: LinkGuardConfig = DEFAULT_GUARD,
    ) -> None:
        self.url = normalize_url(url)
        self.clock = clock
        self.source_system = source_system
        self.source_component = source_component
        self.heartbeat_hz = heartbeat_hz
        self._conn: Any = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self._lock = threading.RLock()
        self._vehicles: dict[int, VehicleState] = {}
        self._subs: dict[str, list[tuple[int | None, Subscriber]]] = {}
        self._read_ids: frozenset[int] = _ALWAYS_READ
        self._read_all = False  # a subscriber to every type ("*") or to a name we cannot route
        self._taps: list[Tap] = []
        self._tasks: list[asyncio.Task[None]] = []
        self._reader_fd: int | None = None
        self.unknown_systems: dict[int, int] = {}
        """Packets heard from system ids no attached vehicle has (a wrong sysid in the mission)."""
        self.reads = 0
        """Datagrams (or stream chunks) handed to ``receive``."""
        self.bad_packets = 0
        self.bad_signatures = 0
        """Signed packets whose signature is not the mission key's (or a replayed timestamp)."""
        self.unsigned_rejected = 0
        """Unsigned packets dropped on a signing link."""
        self.error: BaseException | None = None
        self.signing_enabled = False
        self._stream = self.url.startswith(("tcp:", "tcpin:"))
        self.guard = guard
        self.peers: PeerTable | None = PeerTable(guard) if self.url.startswith("udpin:") else None
        """The pinned vehicle addresses of a udpin link (None for other kinds of link)."""
        self.early_drops = 0
        """Packets of an attached vehicle dropped because its address was not pinned yet."""
        self.events: deque[str] = deque(maxlen=MAX_EVENTS)
        self._listeners: list[EventListener] = []
        self._burst = RateAlarm(guard.drop_burst)
        self._parser: Any = _mav.MAVLink(None)
        self._parser.robust_parsing = True
        self._parsers: dict[Addr, Any] = {}
        self._writer: _PinnedWriter | None = None
        self._udp: socket.socket | None = None
        self._rxbuf = bytearray(UDP_DATAGRAM_MAX)
        self._rxview = memoryview(self._rxbuf)
        self._verifier: SignatureVerifier | None = None
        self._unsigned_ok: frozenset[str] | None = None
        self._told: set[tuple[str, object]] = set()
        self._udpout = self.url.startswith("udpout:")

    def __repr__(self) -> str:
        names = ", ".join(f"{v.name}={s}" for s, v in self._vehicles.items())
        return f"Link({self.url!r}, vehicles=[{names}], open={self.is_open})"

    # -- lifecycle ------------------------------------------------------------------------------
    @property
    def is_open(self) -> bool:
        return self._conn is not None

    @property
    def mav(self) -> Any:
        """The pymavlink ``MAVLink`` encoder of this link (``link.mav.command_long_encode(...)``)."""
        if self._conn is None:
            raise LinkOpenError(self.url, "link is not open")
        return self._conn.mav

    async def open(self) -> None:
        """Open the URL (in a worker thread: TCP connects block) and start reading."""
        if self._conn is not None:
            return
        self._loop = asyncio.get_running_loop()
        try:
            self._conn = await self._loop.run_in_executor(None, self._connect)
        except (OSError, ValueError, ImportError) as e:
            raise LinkOpenError(self.url, str(e)) from e
        sock = getattr(self._conn, "port", None)
        if isinstance(sock, socket.socket) and sock.type == socket.SOCK_DGRAM:
            # bursts from many vehicles behind one port overflow the default ~200 kB buffer
            with contextlib.suppress(OSError):
                sock.setsockopt(socket.SOL_SOCKET, socket.SO_RCVBUF, UDP_RCVBUF)
            if self.peers is not None:
                # we read and address this socket ourselves: pinned peers, never "whoever spoke"
                self._udp = sock
                self._writer = _PinnedWriter(sock)
                self._conn.mav.file = self._writer
        fd = getattr(self._conn, "fd", None)
        if self._udp is not None:
            self._loop.add_reader(self._udp.fileno(), self._drain_udp)
            self._reader_fd = self._udp.fileno()
        elif isinstance(fd, int) and fd >= 0:
            self._loop.add_reader(fd, self._drain)
            self._reader_fd = fd
        else:
            self._tasks.append(asyncio.create_task(self._poll_loop(), name=f"poll {self.url}"))
        if self.heartbeat_hz > 0:
            self._tasks.append(
                asyncio.create_task(self._heartbeat_loop(), name=f"heartbeat {self.url}")
            )

    def _connect(self) -> Any:
        kw: dict[str, Any] = {
            "source_system": self.source_system,
            "source_component": self.source_component,
            "autoreconnect": False,
        }
        u = self.url
        if u.startswith(("udpin:", "udpout:", "tcp:", "tcpin:")):
            proto, _, hostport = u.partition(":")
            host, _, port = hostport.rpartition(":")
            if not host or not port.isdigit():
                raise ValueError(f"expected {proto}:HOST:PORT")
            if proto == "tcp":
                kw["retries"] = 1
            if proto == "udpin":
                _check_udp_port_free(host, int(port))
            return mavutil.mavlink_connection(u, **kw)
        device, baud = _split_serial(u)
        return mavutil.mavlink_connection(device, baud=baud, **kw)

    async def close(self) -> None:
        for t in self._tasks:
            t.cancel()
        for t in self._tasks:
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await t
        self._tasks.clear()
        if self._reader_fd is not None and self._loop is not None:
            self._loop.remove_reader(self._reader_fd)
            self._reader_fd = None
        conn, self._conn = self._conn, None
        if conn is not None:
            with contextlib.suppress(OSError):
                conn.close()

    async def __aenter__(self) -> Link:
        await self.open()
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.close()

    # -- vehicles -------------------------------------------------------------------------------
    def attach(self, sysid: int, name: str) -> VehicleState:
        """Route packets from ``sysid`` to a new ``VehicleState`` named ``name``."""
        if sysid in self._vehicles:
            other = self._vehicles[sysid].name
            raise ValueError(f"vehicle {name!r}: system id {sysid} already used by {other!r}")
        state = VehicleState(name=name, sysid=sysid)
        self._vehicles[sysid] = state
        return state

    @property
    def vehicles(self) -> dict[int, VehicleState]:
        return dict(self._vehicles)

    def vehicle(self, sysid: int) -> VehicleState:
        try:
            return self._vehicles[sysid]
        except KeyError:
            raise VehicleNotFound(f"sysid {sysid}", f"not attached to link {self.url}") from None

    # -- subscriptions and taps -----------------------------------------------------------------
    def subscribe(
        self, msg_type: str, handler: Subscriber, sysid: int | None = None
    ) -> Callable[[], None]:
        """Call ``handler(state, msg)`` for every ``msg_type`` packet (``'*'`` = all types) from an
        attached vehicle (only ``sysid`` if given), after its state is updated. Returns the
        function that ends the subscription."""
        entry = (sysid, handler)
        self._subs.setdefault(msg_type, []).append(entry)
        self._update_read_ids()

        def unsubscribe() -> None:
            lst = self._subs.get(msg_type, [])
            if entry in lst:
                lst.remove(entry)
                self._update_read_ids()

        return unsubscribe

    def _update_read_ids(self) -> None:
        """Which message ids are decoded: the vehicle state's, and every subscribed type's."""
        wanted = [t for t, lst in self._subs.items() if lst]
        self._read_all = any(t not in ID_BY_NAME for t in wanted)  # "*", or no such type
        self._read_ids = _ALWAYS_READ | {ID_BY_NAME[t] for t in wanted if t in ID_BY_NAME}

    def add_tap(self, tap: Tap) -> Callable[[], None]:
        """``tap(direction, raw, t_wall)`` for every packet in and out (never SETUP_SIGNING).

        Incoming packets are tapped on the loop thread; outgoing ones on the sending thread, in
        send order. A tap must be quick and must not raise (errors are logged and swallowed).
        A tap with a ``frames(direction, frames, t_wall)`` method (``TlogWriter.tap``) gets the
        frames of one datagram in one call, in order, each a whole frame.
        """
        self._taps.append(tap)

        def remove() -> None:
            if tap in self._taps:
                self._taps.remove(tap)

        return remove

    def _tap(self, direction: str, raw: bytes) -> None:
        t = self.clock.wall()
        for tap in list(self._taps):
            try:
                tap(direction, raw, t)
            except Exception:
                log.exception("link %s: tap %r failed", self.url, tap)

    def _tap_frames(self, direction: str, frames: list[bytes]) -> None:
        """``_tap`` for each of ``frames`` (one datagram's), one call per tap that takes them."""
        t = self.clock.wall()
        for tap in list(self._taps):
            batch = getattr(tap, "frames", None)
            if batch is not None:
                try:
                    batch(direction, frames, t)
                except Exception:
                    log.exception("link %s: tap %r failed", self.url, tap)
                continue
            for raw in frames:
                try:
                    tap(direction, raw, t)
                except Exception:
                    log.exception("link %s: tap %r failed", self.url, tap)

    def add_event_listener(self, listener: EventListener) -> Callable[[], None]:
        """``listener(text)`` for every link event from now on (called on the loop thread)."""
        self._listeners.append(listener)

        def remove() -> None:
            if listener in self._listeners:
                self._listeners.remove(listener)

        return remove

    def _event(self, text: str, level: int = logging.WARNING) -> None:
        text = f"link {self.url}: {text}"
        self.events.append(text)
        # with a listener (the runner's events log) the log is not where an operator looks
        log.log(logging.INFO if self._listeners else level, "%s", text)
        for listener in list(self._listeners):
            try:
                listener(text)
            except Exception:
                log.exception("link %s: event listener %r failed", self.url, listener)

    def _once(self, key: tuple[str, object], text: str) -> None:
        if key not in self._told and len(self._told) < MAX_EVENTS:
            self._told.add(key)
            self._event(text)

    def _name(self, sysid: int) -> str:
        st = self._vehicles.get(sysid)
        return st.name if st is not None else f"sysid {sysid}"

    @property
    def dropped(self) -> int:
        """Every packet or datagram this link refused: strangers, spoofs, signing."""
        peers = self.peers.dropped if self.peers is not None else 0
        return peers + self.bad_signatures + self.unsigned_rejected

    def drop_report(self) -> list[dict[str, Any]]:
        """One row per source address that had datagrams or packets dropped (udpin links)."""
        if self.peers is None:
            return []
        names = {s: v.name for s, v in self._vehicles.items()}
        return [
            {
                "link": self.url,
                "source": _addr_text(src.address),
                "datagrams": src.datagrams,
                "spoofs": src.spoofs,
                "claimed": [names.get(s, f"sysid {s}") for s in sorted(src.claimed)],
                "text": src.describe(names),
            }
            for src in sorted(self.peers.sources.values(), key=lambda s: -s.datagrams - s.spoofs)
        ]

    def _count_drop(self, now: float | None = None) -> None:
        if self._burst.hit(self.clock.now() if now is None else now):
            self._event(
                f"{self.guard.drop_burst} or more packets dropped within 1 s "
                f"({self.dropped} in all so far)"
            )

    # -- sending --------------------------------------------------------------------------------
    def _destinations(self, msg: Any, state: VehicleState | None) -> tuple[Addr, ...]:
        assert self.peers is not None
        sysid = state.sysid if state is not None else None
        if sysid is None:
            target = getattr(msg, "target_system", 0)
            if isinstance(target, int) and target in self._vehicles:
                sysid = target
        if sysid is not None:
            addr = self.peers.address.get(sysid)
            return () if addr is None else (addr,)
        return self.peers.destinations

    def send(self, msg: Any, vehicle: VehicleState | int | None = None) -> None:
        """Encode (sign, if enabled) and send ``msg``; safe from any thread or task.

        ``vehicle`` (state or sysid) is the addressee for the per-vehicle counters (setpoint
        stream rate); ``None`` for broadcasts such as our heartbeat.
        """
        conn = self._conn
        if conn is None:
            raise LinkOpenError(self.url, "link is not open")
        state = self._vehicles.get(vehicle) if isinstance(vehicle, int) else vehicle
        mtype = msg.get_type()
        with self._lock:
            if self._writer is not None:
                to = self._destinations(msg, state)
                if not to:
                    return  # that vehicle's address is not pinned yet: nothing was sent
                self._writer.to = to
            conn.mav.send(msg)
            raw = bytes(msg.get_msgbuf())
            if mtype not in _NEVER_TAPPED and self._taps:
                self._tap("out", raw)
        if state is not None:
            state.note_sent(mtype, self.clock.now())

    def send_packed(
        self,
        msgid: int,
        payload: bytes,
        state: VehicleState,
        build: Callable[[], Any],
    ) -> None:
        """Send to ``state`` the message of id ``msgid`` whose packed payload is ``payload``.

        The frame is packed here (``frame_encoding.pack_v2``, byte for byte pymavlink's) when
        the link sends unsigned MAVLink 2 and no send callback watches; otherwise ``build()``
        makes the pymavlink message and ``send`` sends it. Either way the encoder's sequence
        and counters, the taps and the vehicle's counters see the same frame.
        """
        conn = self._conn
        if conn is None:
            raise LinkOpenError(self.url, "link is not open")
        mav = conn.mav
        if mav.signing.sign_outgoing or mav.send_callback is not None or not _WIRE_V2:
            self.send(build(), state)
            return
        with self._lock:
            if self._writer is not None:
                assert self.peers is not None
                addr = self.peers.address.get(state.sysid)
                if addr is None:
                    return  # that vehicle's address is not pinned yet: nothing was sent
                self._writer.to = (addr,)
            frame = pack_v2(
                mav.seq, mav.srcSystem, mav.srcComponent, msgid, _CRC_EXTRA_BY_ID[msgid], payload
            )
            mav.file.write(frame)
            mav.seq = (mav.seq + 1) % 256
            mav.total_packets_sent += 1
            mav.total_bytes_sent += len(frame)
            mtype = _NAME_BY_ID[msgid]
            if mtype not in _NEVER_TAPPED and self._taps:
                self._tap("out", frame)
        state.note_sent(mtype, self.clock.now())

    def send_heartbeat(self) -> None:
        self.send(
            self.mav.heartbeat_encode(
                _mav.MAV_TYPE_GCS, _mav.MAV_AUTOPILOT_INVALID, 0, 0, _mav.MAV_STATE_ACTIVE
            )
        )

    async def _heartbeat_loop(self) -> None:
        period = 1.0 / self.heartbeat_hz
        # a manual clock's sleep returns at once: pace by wall time there, or this would spin
        manual = not math.isfinite(self.clock.speed)
        while True:
            try:
                self.send_heartbeat()
            except Exception:
                log.exception("link %s: heartbeat send failed", self.url)
            if manual:
                await asyncio.sleep(period)
            else:
                await self.clock.sleep(period)

    # -- signing --------------------------------------------------------------------------------
    def enable_signing(
        self,
        key: SigningKey,
        link_id: int,
        accept_unsigned: bool | list[str] | frozenset[str] = False,
    ) -> None:
        """Sign every packet we send with ``key``; drop incoming packets that are badly signed
        (or replayed), and unsigned ones except RADIO_STATUS and what ``accept_unsigned`` names
        (``True``: every unsigned packet, for a migration). From now on a vehicle's address is
        pinned and re-pinned on signed HEARTBEATs only."""
        if not 0 <= link_id <= 255:
            raise ValueError(f"link {self.url}: signing link_id must be 0..255, got {link_id}")
        with self._lock:
            s = self.mav.signing
            s.secret_key = key.secret()
            s.link_id = link_id
            s.sign_outgoing = True
            # signing timestamps are real UTC on both ends (replay protection), not the scaled clock
            s.timestamp = max(s.timestamp, signing_timestamp(time.time()))
            # incoming packets are checked by our own verifier, on our own parser
            s.allow_unsigned_callback = None
            self._verifier = SignatureVerifier(key)
            self._unsigned_ok = unsigned_allowance(accept_unsigned)
        self.signing_enabled = True

    def send_setup_signing(self, vehicle: VehicleState, key: SigningKey) -> None:
        """Give ``vehicle`` our key (SETUP_SIGNING); this packet never reaches a tap or a log."""
        msg = self.mav.setup_signing_encode(
            vehicle.sysid,
            vehicle.compid,
            list(key.secret()),
            signing_timestamp(time.time()),
        )
        self.send(msg, vehicle)

    # -- receiving ------------------------------------------------------------------------------
    async def _poll_loop(self) -> None:
        while True:
            self._drain()
            await asyncio.sleep(1.0 / POLL_HZ)

    def _drain(self) -> None:
        conn = self._conn
        if conn is None:
            return
        try:
            for i in range(MAX_READS_PER_WAKEUP):
                data = conn.recv(4096)
                if not data:
                    if i == 0 and self._stream:
                        # readable yet empty: the stream's peer closed it
                        raise ConnectionError("connection closed by the peer")
                    return
                self.receive(data)
        except Exception as e:  # a dead socket or device: stop reading, keep the error
            self._read_failed(e)

    def receive(self, data: bytes, addr: Addr | None = None) -> None:
        """Handle ``data`` as it came off the wire (from ``addr``, on a udpin link).

        The readers call this path for each datagram or stream chunk; tests call this to feed
        bytes in-process: a udpin link's pinning decides first, as for a real datagram.
        """
        if self._conn is None:
            raise LinkOpenError(self.url, "link is not open")
        if self.peers is not None:
            if addr is None:
                raise ValueError(f"link {self.url}: a udpin datagram needs its source address")
            self._datagram(addr, data, self.clock.now())
            return
        self.reads += 1
        if self._udpout and _drop_partial_frame(self._parser):
            self.bad_packets += 1
        # a stream chunk is routed frame by frame only when no frame of the last chunk is open
        if self._parser.buf_len() == 0 and self._route(
            self._parser, bytes(data), None, self.clock.now()
        ):
            return
        for m in self._parser.parse_buffer(data) or ():
            self._dispatch(m, None)

    def _read_failed(self, e: BaseException) -> None:
        log.error("link %s: read failed: %s", self.url, e)
        self.error = e
        if self._reader_fd is not None and self._loop is not None:
            self._loop.remove_reader(self._reader_fd)
            self._reader_fd = None
        for t in self._tasks:
            if t.get_name().startswith("poll "):
                t.cancel()

    def _drain_udp(self) -> None:
        """A udpin link's reader: the source address decides before any byte is parsed."""
        sock, peers = self._udp, self.peers
        if sock is None or peers is None or self._conn is None:
            return
        # into one buffer: recvfrom(65535) allocates (and shrinks) 64 kB per datagram, which
        # was most of what a stranger's junk cost; it is copied only when it is to be parsed
        buf, view = self._rxbuf, self._rxview
        try:
            for _ in range(MAX_READS_PER_WAKEUP):
                try:
                    n, addr = sock.recvfrom_into(buf)
                except (BlockingIOError, InterruptedError):
                    return
                except ConnectionRefusedError:
                    continue  # ICMP for an earlier send to an address that has gone
                # a clock reading per datagram: a full batch of a large fleet's takes milliseconds,
                # and the vehicle state stamps its telemetry with it
                self._datagram(addr, view[:n], self.clock.now())
        except Exception as e:
            self._read_failed(e)

    def _datagram(self, addr: Addr, data: bytes | memoryview, now: float) -> None:
        """One udpin datagram: the source address decides before any byte is parsed."""
        peers = self.peers
        assert peers is not None
        self.reads += 1
        if peers.sysids_at(addr) is None:
            if peers.is_pending(addr):
                for sysid, old in peers.promote(addr, now):
                    self._repinned(sysid, old, addr, "its pinned address fell silent")
            if peers.sysids_at(addr) is None:
                self._from_unpinned(addr, data, now)
                return
        data = bytes(data)
        peers.heard(addr, now)
        parser = self._parsers.get(addr)
        if parser is None:
            parser = self._parsers[addr] = _mav.MAVLink(None)
            parser.robust_parsing = True
        elif _drop_partial_frame(parser):
            self.bad_packets += 1
        if self._route(parser, data, addr, now):
            return
        for m in parser.parse_buffer(data) or ():
            self._dispatch(m, addr)

    def _route(self, parser: Any, data: bytes, addr: Addr | None, now: float) -> bool:
        """Decode only the frames someone reads (``gcs.link.frame_routing``); False, with nothing
        done, when ``data`` is not whole unsigned MAVLink 2 frames or this link must see every
        packet decoded (signing checks every one; a ``"*"`` subscriber reads every one).

        The datagram is handled in two passes: every frame is checked, admitted and counted
        first, the admitted frames go to the taps in one call (one timestamp: they arrived
        together), then the decoded ones update the vehicle state and reach the subscribers in
        order. So whatever a subscriber sends in answer is logged after the datagram it
        answers, as it was sent after it."""
        if self._verifier is not None or self._read_all:
            return False
        frames = whole_v2_frames(data)
        if frames is None:
            return False
        read = self._read_ids
        plain = PLAIN
        vehicles = self._vehicles
        pinned = None if addr is None or self.peers is None else self.peers.address
        admitted = -1  # a system id found pinned at ``addr`` in this datagram
        tapped: list[bytes] = []
        decoded: list[tuple[VehicleState, Any]] = []
        for fr in frames:
            off, size, msgid = fr
            raw = data[off : off + size]
            msg = None
            if msgid in read:
                plan = plain.get(msgid)
                if plan is not None:
                    msg = decode_plain(raw, plan)
                else:
                    with contextlib.suppress(_mav.MAVError):
                        msg = parser.decode(bytearray(raw))
                if msg is None:  # its checksum (or length) is wrong
                    self.bad_packets += 1
                    continue
            elif not crc_ok(data, fr):
                self.bad_packets += 1
                continue
            if msgid == _HEARTBEAT_ID:  # always read: the pinning decides on its content
                admitted = -1  # it may pin or re-pin: ask again after it
                state = self._accept(msg, "HEARTBEAT", addr)
                if state is None:
                    continue
            else:
                # (routed frames are unsigned MAVLink 2 of known ids: nothing else to check or count)
                sysid = raw[5]
                state = vehicles.get(sysid)
                if state is None:
                    self._unattached(sysid, addr)
                    continue
                if pinned is not None and sysid != admitted:
                    # not a HEARTBEAT, so ``_admit`` needs no message
                    assert addr is not None
                    if pinned.get(sysid) != addr and not self._admit(None, "", sysid, addr):
                        continue
                    admitted = sysid
            if msgid not in _NEVER_TAPPED_IDS:
                tapped.append(raw)
            state.stats.on_packet(raw[6], raw[4], now)
            if msg is not None:
                decoded.append((state, msg))
        if tapped and self._taps:
            self._tap_frames("in", tapped)
        for state, msg in decoded:
            self._deliver(state, msg, msg.get_type(), now)
        return True

    def _from_unpinned(self, addr: Addr, data: bytes | memoryview, now: float) -> None:
        """A datagram from an address no vehicle is pinned at: dropped unread, unless it may
        carry a HEARTBEAT of an attached vehicle and the probe budget allows decoding it."""
        peers = self.peers
        assert peers is not None
        if len(data) and data[0] in _FRAME_STARTS:  # junk never reaches the frame walk
            beats = _heartbeat_sysids(data)
            if beats and self._from_unpinned_beats(addr, bytes(data), beats, now):
                return
        src = peers.sources.get(addr) or peers.sources.get(_OTHERS)
        if src is not None and src.reported:
            # a known stranger's flood: the counters and the burst alarm, nothing more
            src.datagrams += 1
            src.bytes += len(data)
            src.last_t = now
            self._count_drop(now)
            return
        if peers.drop(addr, len(data), now):
            self._event(f"dropping datagrams from {_addr_text(addr)}: not a pinned vehicle address")
            # (a vehicle's own datagrams before its first HEARTBEAT are not counted as a burst)
            self._count_drop(now)

    def _from_unpinned_beats(self, addr: Addr, data: bytes, beats: list[int], now: float) -> bool:
        """The datagram seems to hold HEARTBEATs of ``beats``: decode it if one is a flown
        vehicle's and the probe budget allows; True if a packet reached a vehicle."""
        assert self.peers is not None
        if len(self.peers.address) < len(self._vehicles):
            # a vehicle is still unpinned: say which system ids do call here (a wrong sysid)
            for s in beats:
                if s not in self._vehicles and s != self.source_system:
                    self.unknown_systems[s] = self.unknown_systems.get(s, 0) + 1
        if not any(s in self._vehicles for s in beats) or not self.peers.may_probe(now):
            return False
        parser = _mav.MAVLink(None)  # a fresh parser: a stranger's bytes never mix in
        parser.robust_parsing = True
        routed = False
        for m in parser.parse_buffer(data) or ():
            routed = self._dispatch(m, addr) or routed
        return routed

    def _repinned(self, sysid: int, old: Addr, new: Addr, why: str) -> None:
        self._parsers.pop(old, None)
        self._event(
            f"{self._name(sysid)} re-pinned from {_addr_text(old)} to {_addr_text(new)} ({why})"
        )

    def _signature_ok(self, msg: Any, mtype: str, addr: Addr | None) -> bool:
        """On a signing link: whether ``msg`` may reach a vehicle (and mark it signed)."""
        assert self._verifier is not None
        verdict = self._verifier.check(bytes(msg.get_msgbuf()), time.time())
        if verdict is Verdict.OK:
            msg._signed = True
            return True
        if verdict is Verdict.UNSIGNED:
            if self._unsigned_ok is None or mtype in self._unsigned_ok:
                return True
            self.unsigned_rejected += 1
        else:
            self.bad_signatures += 1
        who = self._name(msg.get_srcSystem())
        self._once(
            ("signing", (verdict, addr, msg.get_srcSystem())),
            f"{verdict.value} {mtype} claiming {who} from {_addr_text(addr)} dropped "
            "(signing); further ones are counted",
        )
        self._count_drop()
        return False

    def _admit(self, msg: Any, mtype: str, sysid: int, addr: Addr) -> bool:
        """udpin: whether a packet of attached ``sysid`` from ``addr`` is that vehicle's.

        ``msg`` is read for a HEARTBEAT only (an undecoded frame passes None)."""
        peers = self.peers
        assert peers is not None
        pinned = peers.address.get(sysid)
        if pinned == addr:
            return True
        now = self.clock.now()
        if mtype == "HEARTBEAT":
            # a signing link pins on signed HEARTBEATs, unless the mission accepts them unsigned
            need_signed = self._verifier is not None and (
                self._unsigned_ok is not None and "HEARTBEAT" not in self._unsigned_ok
            )
            offer = peers.offer(sysid, addr, now, signing=need_signed, signed=msg.get_signed())
            if offer is Offer.PINNED:
                self._parsers.pop(addr, None)
                self._event(f"{self._name(sysid)} pinned at {_addr_text(addr)}", logging.INFO)
                return True
            if offer is Offer.REPINNED:
                assert pinned is not None
                why = (
                    "signed HEARTBEAT"
                    if msg.get_signed()
                    else f"HEARTBEAT after {peers.silence(pinned, now):.1f} s of silence"
                )
                self._repinned(sysid, pinned, addr, why)
                return True
            if offer is Offer.UNSIGNED and pinned is None:
                self.early_drops += 1
                return False
        elif pinned is None:
            self.early_drops += 1  # its telemetry before its first HEARTBEAT: not yet its own
            return False
        first = peers.spoof(addr, sysid, now)
        if first:
            forbidden = " (re-pinning is off)" if not self.guard.repin else ""
            self._event(
                f"{_addr_text(addr)} claims {self._name(sysid)}'s system id {sysid} "
                f"({self._name(sysid)} is pinned at {_addr_text(pinned)}): dropped{forbidden}"
            )
        self._count_drop()
        return False

    def _dispatch(self, msg: Any, addr: Addr | None) -> bool:
        """Route one decoded packet; True if it reached an attached vehicle."""
        mtype = msg.get_type()
        state = self._accept(msg, mtype, addr)
        if state is None:
            return False
        if mtype not in _NEVER_TAPPED and self._taps:
            self._tap("in", bytes(msg.get_msgbuf()))
        now = self.clock.now()
        state.stats.on_packet(msg.get_srcComponent(), msg.get_seq(), now)
        if isinstance(msg, _mav.MAVLink_unknown):
            return True  # the vehicle's, counted; nothing in it this GCS can decode
        self._deliver(state, msg, mtype, now)
        return True

    def _accept(self, msg: Any, mtype: str, addr: Addr | None) -> VehicleState | None:
        """The attached vehicle a decoded packet is from, if it may reach it (its signature,
        its address); None, counted where it is counted, if not. Marks it signed or v1."""
        if mtype == "BAD_DATA":
            self.bad_packets += 1
            return None
        if isinstance(msg, _mav.MAVLink_unknown):
            _unknown_header(msg)
        if self._verifier is not None and not self._signature_ok(msg, mtype, addr):
            return None
        sysid = msg.get_srcSystem()
        state = self._vehicles.get(sysid)
        if state is None:
            self._unattached(sysid, addr)
            return None
        if addr is not None and self.peers is not None and not self._admit(msg, mtype, sysid, addr):
            return None
        if msg.get_signed():
            state.stats.signed += 1
        elif msg.get_msgbuf()[0] != _MAVLINK2_MAGIC:
            state.stats.mavlink1 += 1
        return state

    def _unattached(self, sysid: int, addr: Addr | None) -> None:
        """A packet of a system id no vehicle of this link has: counted as such, unless it came
        from an unpinned address (then it counts as that address's datagram)."""
        if addr is not None and self.peers is not None and self.peers.sysids_at(addr) is None:
            return
        if sysid != self.source_system:  # another GCS, or our own echo: not a vehicle
            self.unknown_systems[sysid] = self.unknown_systems.get(sysid, 0) + 1

    def _deliver(self, state: VehicleState, msg: Any, mtype: str, now: float) -> None:
        """An admitted, counted packet: the vehicle's state, then the subscribers."""
        if not state.handle(msg, now):
            return  # no autopilot sends such values: it reaches no subscriber
        sysid = state.sysid
        for key in (mtype, "*"):
            subs = self._subs.get(key)
            if not subs:
                continue
            for want, handler in list(subs):
                if want is None or want == sysid:
                    try:
                        handler(state, msg)
                    except Exception:
                        log.exception("link %s: handler for %s failed", self.url, mtype)
