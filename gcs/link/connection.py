"""One MAVLink 2 connection (socket or serial port) and the vehicles reached through it.

A ``Link`` opens a pymavlink URL (``udpin:127.0.0.1:14540``, ``udpout:HOST:PORT``,
``tcp:HOST:PORT``, ``/dev/ttyACM0:57600``), reads it without blocking the asyncio loop (the
loop's reader callback on the socket's file descriptor; a bounded-rate poll where a device has
none), routes every packet by source system id to that vehicle's ``VehicleState``, then to the
subscribers registered for its message type. It sends our GCS heartbeat (system 255, component
MAV_COMP_ID_MISSIONPLANNER) at 1 Hz, counts link quality per vehicle, and offers a raw tap of
every packet both ways for flight logs (SETUP_SIGNING never reaches a tap: it carries the key).
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import math
import socket
import threading
import time
from collections.abc import Callable
from typing import TYPE_CHECKING, Any

from pymavlink import mavutil

from gcs.clock import Clock
from gcs.link.errors import LinkOpenError, VehicleNotFound
from gcs.link.vehicle_state import VehicleState

if TYPE_CHECKING:
    from gcs.link.signing import SigningKey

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
UDP_RCVBUF = 1 << 21
"""Receive buffer asked for on UDP sockets (the kernel may cap it at net.core.rmem_max)."""

Tap = Callable[[str, bytes, float], None]
"""``tap(direction, raw_bytes, t_wall)``; direction is ``'in'`` or ``'out'``."""
Subscriber = Callable[[VehicleState, Any], None]

_NEVER_TAPPED = frozenset({"SETUP_SIGNING"})
_MAVLINK2_MAGIC = 0xFD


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
        self._taps: list[Tap] = []
        self._tasks: list[asyncio.Task[None]] = []
        self._reader_fd: int | None = None
        self.unknown_systems: dict[int, int] = {}
        """Packets heard from system ids no attached vehicle has (a wrong sysid in the mission)."""
        self.bad_packets = 0
        self.bad_signatures = 0
        self.error: BaseException | None = None
        self.signing_enabled = False
        self._stream = self.url.startswith(("tcp:", "tcpin:"))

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
        fd = getattr(self._conn, "fd", None)
        if isinstance(fd, int) and fd >= 0:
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

        def unsubscribe() -> None:
            lst = self._subs.get(msg_type, [])
            if entry in lst:
                lst.remove(entry)

        return unsubscribe

    def add_tap(self, tap: Tap) -> Callable[[], None]:
        """``tap(direction, raw, t_wall)`` for every packet in and out (never SETUP_SIGNING).

        Incoming packets are tapped on the loop thread; outgoing ones on the sending thread, in
        send order. A tap must be quick and must not raise (errors are logged and swallowed).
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

    # -- sending --------------------------------------------------------------------------------
    def send(self, msg: Any, vehicle: VehicleState | int | None = None) -> None:
        """Encode (sign, if enabled) and send ``msg``; safe from any thread or task.

        ``vehicle`` (state or sysid) is the addressee for the per-vehicle counters (setpoint
        stream rate); ``None`` for broadcasts such as our heartbeat.
        """
        conn = self._conn
        if conn is None:
            raise LinkOpenError(self.url, "link is not open")
        if getattr(conn, "udp_server", False) and not conn.clients:
            return  # udpin before any peer spoke: nowhere to send, so nothing was sent
        state = self._vehicles.get(vehicle) if isinstance(vehicle, int) else vehicle
        mtype = msg.get_type()
        with self._lock:
            conn.mav.send(msg)
            raw = bytes(msg.get_msgbuf())
            if mtype not in _NEVER_TAPPED and self._taps:
                self._tap("out", raw)
        if state is not None:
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
    def enable_signing(self, key: SigningKey, link_id: int, accept_unsigned: bool = False) -> None:
        """Sign every packet we send with ``key``; reject unsigned or badly signed incoming
        packets unless ``accept_unsigned`` (then only badly signed ones are dropped)."""
        from gcs.link.signing import signing_timestamp

        if not 0 <= link_id <= 255:
            raise ValueError(f"link {self.url}: signing link_id must be 0..255, got {link_id}")
        with self._lock:
            s = self.mav.signing
            s.secret_key = key.secret()
            s.link_id = link_id
            s.sign_outgoing = True
            # signing timestamps are real UTC on both ends (replay protection), not the scaled clock
            s.timestamp = max(s.timestamp, signing_timestamp(time.time()))
            s.allow_unsigned_callback = (
                (lambda _mav_obj, _msg_id: True) if accept_unsigned else None
            )
        self.signing_enabled = True

    def send_setup_signing(self, vehicle: VehicleState, key: SigningKey) -> None:
        """Give ``vehicle`` our key (SETUP_SIGNING); this packet never reaches a tap or a log."""
        from gcs.link.signing import signing_timestamp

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
                with self._lock:
                    msgs = conn.mav.parse_buffer(data)
                for m in msgs or ():
                    self._dispatch(m)
        except Exception as e:  # a dead socket or device: stop reading, keep the error
            log.error("link %s: read failed: %s", self.url, e)
            self.error = e
            if self._reader_fd is not None and self._loop is not None:
                self._loop.remove_reader(self._reader_fd)
                self._reader_fd = None
            for t in self._tasks:
                if t.get_name().startswith("poll "):
                    t.cancel()

    def _dispatch(self, msg: Any) -> None:
        mtype = msg.get_type()
        if mtype == "BAD_DATA":
            self.bad_packets += 1
            if "signature" in str(getattr(msg, "reason", "")).lower():
                self.bad_signatures += 1
            return
        if mtype not in _NEVER_TAPPED and self._taps:
            self._tap("in", bytes(msg.get_msgbuf()))
        sysid = msg.get_srcSystem()
        state = self._vehicles.get(sysid)
        if state is None:
            if sysid != self.source_system:  # another GCS, or our own echo: not a vehicle
                self.unknown_systems[sysid] = self.unknown_systems.get(sysid, 0) + 1
            return
        now = self.clock.now()
        stats = state.stats
        stats.on_packet(msg.get_srcComponent(), msg.get_seq(), now)
        if msg.get_signed():
            stats.signed += 1
        elif msg.get_msgbuf()[0] != _MAVLINK2_MAGIC:
            stats.mavlink1 += 1
        state.handle(msg, now)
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
