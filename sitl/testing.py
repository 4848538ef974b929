"""Helpers for tests that talk to a simulated fleet: free loopback ports and a tiny pymavlink GCS."""

from __future__ import annotations

import contextlib
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

from pymavlink import mavutil

_M = mavutil.mavlink


def free_udp_ports(count: int) -> list[int]:
    """``count`` distinct UDP ports on 127.0.0.1 that were free a moment ago."""
    socks = []
    try:
        for _ in range(count):
            s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
            s.bind(("127.0.0.1", 0))
            socks.append(s)
        return [int(s.getsockname()[1]) for s in socks]
    finally:
        for s in socks:
            s.close()


def free_tcp_port() -> int:
    with contextlib.closing(socket.socket(socket.AF_INET, socket.SOCK_STREAM)) as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def wait_until(pred: Callable[[], bool], timeout: float, period: float = 0.01) -> bool:
    """Poll ``pred`` until it holds or ``timeout`` wall seconds pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if pred():
            return True
        time.sleep(period)
    return pred()


class Gcs:
    """A minimal pymavlink ground station (system 255) on one connection URL."""

    def __init__(self, url: str, **kwargs: Any) -> None:
        self.conn = mavutil.mavlink_connection(
            url, source_system=255, source_component=190, **kwargs
        )
        self.mav = self.conn.mav

    def close(self) -> None:
        self.conn.close()

    def __enter__(self) -> Gcs:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def recv(
        self,
        types: str | list[str],
        timeout: float = 3.0,
        cond: Callable[[Any], bool] | None = None,
    ) -> Any:
        """Next message of ``types`` (from any vehicle) satisfying ``cond``, or None on timeout."""
        deadline = time.monotonic() + timeout
        while True:
            left = deadline - time.monotonic()
            if left <= 0:
                return None
            msg = self.conn.recv_match(type=types, blocking=True, timeout=min(left, 0.2))
            if msg is not None and (cond is None or cond(msg)):
                return msg

    def heartbeat_from(self, sysid: int, timeout: float = 5.0) -> Any:
        return self.recv("HEARTBEAT", timeout, lambda m: m.get_srcSystem() == sysid)

    def command(self, sysid: int, command: int, *params: float, timeout: float = 3.0) -> int | None:
        """Send COMMAND_LONG and return the ACK's result (None on timeout)."""
        p = list(params) + [0.0] * (7 - len(params))
        self.mav.command_long_send(sysid, 1, command, 0, *p)
        ack = self.recv(
            "COMMAND_ACK",
            timeout,
            lambda m: m.get_srcSystem() == sysid and m.command == command,
        )
        return None if ack is None else int(ack.result)

    def velocity(self, sysid: int, vn: float, ve: float, vd: float) -> None:
        self.mav.set_position_target_local_ned_send(
            0, sysid, 1, _M.MAV_FRAME_LOCAL_NED, 0x0DC7, 0, 0, 0, vn, ve, vd, 0, 0, 0, 0, 0
        )

    def position(self, sysid: int, n: float, e: float, d: float) -> None:
        self.mav.set_position_target_local_ned_send(
            0, sysid, 1, _M.MAV_FRAME_LOCAL_NED, 0x0DF8, n, e, d, 0, 0, 0, 0, 0, 0, 0, 0
        )


class VelocityStream:
    """Streams a velocity setpoint from a background thread until stopped (a GCS's 20 Hz loop)."""

    def __init__(self, gcs: Gcs, sysid: int, vel: tuple[float, float, float], hz: float = 20.0):
        self._gcs = gcs
        self.sysid = sysid
        self.vel = vel
        self._period = 1.0 / hz
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def _run(self) -> None:
        while not self._stop.wait(self._period):
            self._gcs.velocity(self.sysid, *self.vel)

    def start(self) -> VelocityStream:
        self._gcs.velocity(self.sysid, *self.vel)
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(2.0)

    def __enter__(self) -> VelocityStream:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()


_GCS_ENCODER = _M.MAVLink(None, srcSystem=255, srcComponent=190)


def as_received(msg: Any, encoder: Any = None) -> Any:
    """``msg`` packed by a GCS (system 255) and decoded again, as a vehicle would receive it."""
    enc = encoder if encoder is not None else _GCS_ENCODER
    parser = _M.MAVLink(None)
    return parser.parse_char(bytes(msg.pack(enc)))


def run_for(fleet: Any, seconds: float, dt: float = 0.01) -> None:
    """Advance a lock-step fleet by ``seconds`` of sim time in ``dt`` steps."""
    for _ in range(round(seconds / dt)):
        fleet.step(dt)


JUNK = b"\x00junk!"
"""Six bytes that are not MAVLink (the issue's first try)."""


class Stranger:
    """Someone on another UDP port of 127.0.0.1 sending to ``target`` every ``period_s`` wall
    seconds: junk, a valid MAVLink packet of a system nobody flies (``valid``), and a HEARTBEAT
    claiming ``spoof_sysid`` (``spoof``); it keeps whatever comes back in ``received``."""

    def __init__(
        self,
        target: tuple[str, int],
        spoof_sysid: int,
        period_s: float = 0.02,
        kinds: tuple[str, ...] = ("junk", "valid", "spoof"),
    ) -> None:
        self.target = target
        self.period_s = period_s
        self.kinds = kinds
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", 0))
        self.sock.setblocking(False)
        self.address = self.sock.getsockname()[:2]
        self._spoof = _M.MAVLink(None, srcSystem=spoof_sysid, srcComponent=1)
        self._other = _M.MAVLink(None, srcSystem=200, srcComponent=1)
        self.sent = dict.fromkeys(kinds, 0)
        self.received: list[bytes] = []
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, name="stranger", daemon=True)

    def packet(self, kind: str) -> bytes:
        if kind == "junk":
            return JUNK
        if kind == "valid":
            return bytes(self._other.system_time_encode(0, 0).pack(self._other))
        hb = self._spoof.heartbeat_encode(
            _M.MAV_TYPE_QUADROTOR, _M.MAV_AUTOPILOT_PX4, 0, 0, _M.MAV_STATE_ACTIVE
        )
        return bytes(hb.pack(self._spoof))

    def _run(self) -> None:
        while not self._stop.wait(self.period_s):
            for kind in self.kinds:
                with contextlib.suppress(OSError):
                    self.sock.sendto(self.packet(kind), self.target)
                    self.sent[kind] += 1
            while True:
                try:
                    self.received.append(self.sock.recv(65536))
                except OSError:
                    break

    def start(self) -> Stranger:
        self._thread.start()
        return self

    def stop(self) -> None:
        self._stop.set()
        if self._thread.is_alive():
            self._thread.join(2.0)
        self.sock.close()

    def __enter__(self) -> Stranger:
        return self.start()

    def __exit__(self, *exc: object) -> None:
        self.stop()
