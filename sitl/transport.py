"""Sockets on 127.0.0.1 that mirror real SITL endpoints, and the mapping from a mission link URL.

A mission link is written from the ground station's side, so the simulator takes the
opposite role: ``udpin:H:P`` (GCS listens on P) -> the vehicle *sends* to P from local port
14580+i (PX4 SITL's convention); ``udpout:H:P`` (GCS sends to P) -> the vehicle listens on P;
``tcp:H:P`` (GCS connects) -> the vehicle serves TCP on P (ArduPilot SITL's 5760+10i).
Vehicles whose links have the same URL share one socket and are told apart by system id.

Who a UDP socket talks to follows the firmware (``PeerPolicy``, a personality's choice; see
``docs/sitl.md``): PX4 (``mavlink_receiver.cpp``) sends to its configured partner until the
first datagram arrives, then to that datagram's sender for good, and parses datagrams from
anyone; ArduPilot SITL's ``udpclient:`` port (``UARTDriver::_udp_start_client``) is a
``connect()``ed socket, so the kernel drops datagrams from any other address; an ArduPilot
UDP server port (``AP_Networking`` ``UDP_SERVER``) answers the first sender and moves to
another one only after 3 s without a datagram from the current one.
"""

from __future__ import annotations

import contextlib
import enum
import re
import socket
from dataclasses import dataclass
from typing import Literal

PX4_SITL_LOCAL_BASE = 14580
LOOPBACK = "127.0.0.1"
_LOOPBACK_NAMES = frozenset({"127.0.0.1", "localhost", "0.0.0.0"})
_URL = re.compile(r"^(udpin|udpout|udp|tcp|tcpin):([^:\s]+):(\d{1,5})$")
_RECV_SIZE = 65536
SERVER_SWITCH_S = 3.0
"""ArduPilot's UDP server moves to a new sender after this much silence of the current one."""


class PeerPolicy(enum.Enum):
    """Whom a vehicle's UDP socket sends to, and whose datagrams it reads."""

    PIN_FIRST = "pin first"  # PX4: the first sender becomes the partner for good; reads all
    CONNECTED = "connected"  # ArduPilot udpclient: the configured address only, both ways
    FOLLOW_AFTER_SILENCE = "follow after silence"  # ArduPilot UDP server: see SERVER_SWITCH_S


Kind = Literal["udp_send", "udp_listen", "tcp_serve"]
Addr = tuple[str, int]


@dataclass(frozen=True)
class Endpoint:
    """Where the simulated vehicle binds and where it first sends."""

    kind: Kind
    local: Addr
    remote: Addr | None = None

    def describe(self) -> str:
        if self.kind == "udp_send":
            assert self.remote is not None
            return f"UDP {self.local[0]}:{self.local[1]} -> {self.remote[0]}:{self.remote[1]}"
        if self.kind == "udp_listen":
            return f"UDP listening on {self.local[0]}:{self.local[1]}"
        return f"TCP server on {self.local[0]}:{self.local[1]}"


def endpoint_for(link_url: str, index: int, local_port: int | None = None) -> Endpoint:
    """The simulator's side of the GCS link ``link_url`` for the vehicle at ``index``."""
    m = _URL.match(link_url)
    if m is None:
        raise ValueError(
            f"link {link_url!r}: the simulator serves udpin:, udpout:, udp: or tcp: URLs "
            "(serial links need real hardware)"
        )
    scheme, host, port_s = m.groups()
    port = int(port_s)
    if host not in _LOOPBACK_NAMES:
        raise ValueError(f"link {link_url!r}: the simulator runs on loopback only (127.0.0.1)")
    if not 0 < port < 65536:
        raise ValueError(f"link {link_url!r}: port {port} out of range")
    if scheme in ("udpin", "udp"):
        src = local_port if local_port is not None else PX4_SITL_LOCAL_BASE + index
        return Endpoint("udp_send", (LOOPBACK, src), (LOOPBACK, port))
    if scheme == "udpout":
        return Endpoint("udp_listen", (LOOPBACK, port))
    if scheme == "tcp":
        return Endpoint("tcp_serve", (LOOPBACK, port))
    raise ValueError(f"link {link_url!r}: tcpin (vehicle dials the GCS) is not simulated")


class SimLink:
    """One socket (or TCP server) shared by the vehicles behind one link URL."""

    def __init__(self, endpoint: Endpoint, policy: PeerPolicy = PeerPolicy.PIN_FIRST) -> None:
        self.endpoint = endpoint
        self.policy = policy
        self.sent_packets = 0
        self.send_errors = 0
        self.partner: Addr | None = endpoint.remote
        """Where the UDP socket sends (None: nobody has spoken to a listening socket yet)."""
        self._pinned = False
        self._partner_heard = -1e18
        self.ignored = 0
        """Datagrams read but not from the partner a connected socket would accept."""
        self._clients: dict[socket.socket, Addr] = {}
        self.server: socket.socket | None = None
        self.udp: socket.socket | None = None
        if endpoint.kind == "tcp_serve":
            srv = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
            srv.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
            srv.bind(endpoint.local)
            srv.listen(4)
            srv.setblocking(False)
            self.server = srv
        else:
            self.udp = self._udp_socket(endpoint.local)

    def _udp_socket(self, local: Addr) -> socket.socket:
        # No SO_REUSEADDR: on UDP it would let two simulators share a port and steal
        # each other's packets; a port in use must fail loudly instead.
        udp = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        try:
            udp.bind(local)
            if self.policy is PeerPolicy.CONNECTED and self.partner is not None:
                udp.connect(self.partner)  # the kernel now drops datagrams from anyone else
        except OSError:
            udp.close()
            raise
        udp.setblocking(False)
        return udp

    def rebind(self, port: int = 0) -> tuple[socket.socket, socket.socket]:
        """Move the UDP socket to another local port (0: any free one), keeping its partner:
        a vehicle whose address changed. Returns ``(old, new)`` socket."""
        if self.udp is None:
            raise ValueError("only a UDP link can move to another port")
        old = self.udp
        self.udp = self._udp_socket((self.endpoint.local[0], port))
        with contextlib.suppress(OSError):
            old.close()
        return old, self.udp

    @property
    def local_address(self) -> Addr:
        sock = self.server or self.udp
        assert sock is not None
        host, port = sock.getsockname()[:2]
        return (str(host), int(port))

    def sockets(self) -> list[socket.socket]:
        out = [s for s in (self.server, self.udp) if s is not None]
        return out + list(self._clients)

    def send(self, data: bytes) -> None:
        if self.udp is not None and self.partner is not None:
            try:
                self.udp.sendto(data, self.partner)
                self.sent_packets += 1
            except OSError:
                # Nobody listening yet (ECONNREFUSED from an earlier ICMP): a real
                # autopilot keeps streaming regardless.
                self.send_errors += 1
        for client in list(self._clients):
            try:
                client.sendall(data)
                self.sent_packets += 1
            except OSError:
                self._drop_client(client)

    def read(self, sock: socket.socket, now: float = 0.0) -> list[tuple[Addr, bytes]]:
        """Drain whatever ``sock`` has; returns (peer, bytes) chunks (``now``: clock seconds)."""
        out: list[tuple[Addr, bytes]] = []
        if sock is self.server:
            try:
                client, addr = sock.accept()
            except OSError:
                return out
            client.setblocking(False)
            client.setsockopt(socket.IPPROTO_TCP, socket.TCP_NODELAY, 1)
            self._clients[client] = (str(addr[0]), int(addr[1]))
            return out
        if sock is self.udp:
            for _ in range(256):
                try:
                    data, addr = sock.recvfrom(_RECV_SIZE)
                except (BlockingIOError, InterruptedError):
                    break
                except ConnectionRefusedError:
                    continue  # ICMP for an earlier send: the partner's port is not open yet
                except OSError:
                    break
                peer = (str(addr[0]), int(addr[1]))
                if self._accept(peer, now):
                    out.append((peer, data))
            return out
        if sock in self._clients:
            peer = self._clients[sock]
            try:
                data = sock.recv(_RECV_SIZE)
            except (BlockingIOError, InterruptedError):
                return out
            except OSError:
                data = b""
            if not data:
                self._drop_client(sock)
            else:
                out.append((peer, data))
        return out

    def _accept(self, peer: Addr, now: float) -> bool:
        """The firmware's rule for a datagram from ``peer``: may update the partner; False
        when the datagram would never have reached the firmware."""
        if self.policy is PeerPolicy.CONNECTED:
            if peer != self.partner:  # a connect()ed socket never delivers these
                self.ignored += 1
                return False
            return True
        if self.policy is PeerPolicy.PIN_FIRST:
            if not self._pinned:
                self.partner, self._pinned = peer, True
            return True
        if self.partner is None or (
            peer != self.partner and now - self._partner_heard > SERVER_SWITCH_S
        ):
            self.partner = peer
        if peer == self.partner:
            self._partner_heard = now
        return True

    def _drop_client(self, client: socket.socket) -> None:
        self._clients.pop(client, None)
        with contextlib.suppress(OSError):
            client.close()

    def close(self) -> None:
        for s in self.sockets():
            with contextlib.suppress(OSError):
                s.close()
        self._clients.clear()
