"""A probe that plays N PX4 vehicles in OFFBOARD and measures, from the vehicle's side, how long a
ground station takes to answer each LOCAL_POSITION_NED with a setpoint.

Used by ``bench/bench_roundtrip.py``; runs in a process of its own (``run_probe``).

What each simulated vehicle sends: the default message mix of a real PX4 v1.16 on its API link,
taken from ``../shared/golden/px4-1.16.0-sih/connect-vehicle-1.tlog`` (every message type that
vehicle streamed, at the rate it streamed it, with the recorded payload), except that
HEARTBEAT says armed in OFFBOARD (as in ``flight-one-vehicle.tlog``), EXTENDED_SYS_STATE says in
the air, LOCAL_POSITION_NED is generated from the probe's own kinematics at ``pose_hz``, and
one-shot answers (PARAM_VALUE, COMMAND_ACK, AUTOPILOT_VERSION, GPS_GLOBAL_ORIGIN) are left out.
A vehicle sends one datagram per 10 ms tick with everything due in it (as PX4 batches its
output), each vehicle on its own UDP port with its own random phase, as independent vehicles
are. Frames are packed here with precomputed headers (the probe must cost little: it shares the
two cores with the ground station it measures).

Round trip: every LOCAL_POSITION_NED is stamped (``time.monotonic``) as its datagram leaves.
Two measures are kept. ``samples_any``: the first SET_POSITION_TARGET_LOCAL_NED to that vehicle
after the pose answers it (and every older one still unanswered). ``samples``:
the first one that carries a velocity different from the previous setpoint's. A repeat of
the previous velocity answers nothing there: MAVSDK re-sends its last setpoint at 20 Hz by
itself, and a re-send is no answer to a pose; but a client whose control law gives the same
velocity twice (the safety filter stopping a closing pair at zero) also looks late by it. The vehicle flies the
velocity it was last given (first-order lag, 0.2 s), so poses change and so do the answers.

COMMAND_LONG gets COMMAND_ACK accepted (rate requests, message requests); nothing else is
answered; SET_MESSAGE_INTERVAL changes that vehicle's rate of
the message, as on PX4.
"""

from __future__ import annotations

import heapq
import os
import random
import select
import socket
import struct
import time
from collections import Counter
from dataclasses import dataclass
from pathlib import Path
from typing import Any

os.environ.setdefault("MAVLINK20", "1")

import numpy as np
from pymavlink import mavutil

M = mavutil.mavlink
GOLDEN = Path(__file__).resolve().parents[1].parent / "shared" / "golden" / "px4-1.16.0-sih"
RECORDING = GOLDEN / "connect-vehicle-1.tlog"
TICK_S = 0.01  # PX4's mavlink module runs about this often; one datagram per vehicle per tick
LEFT_OUT = {
    M.MAVLINK_MSG_ID_PARAM_VALUE,
    M.MAVLINK_MSG_ID_COMMAND_ACK,
    M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
    M.MAVLINK_MSG_ID_GPS_GLOBAL_ORIGIN,
}
REPLACED = {
    M.MAVLINK_MSG_ID_HEARTBEAT,
    M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE,
    M.MAVLINK_MSG_ID_LOCAL_POSITION_NED,
}
PX4_OFFBOARD_ARMED = (145, 6 << 16)  # base_mode, custom_mode of an armed PX4 in OFFBOARD
LAG_S = 0.2
_SETPOINT = M.MAVLINK_MSG_ID_SET_POSITION_TARGET_LOCAL_NED
_LPN = struct.Struct("<I6f")


def _crc(data: bytes, extra: int) -> int:
    crc = mavutil.mavlink.x25crc(data)
    crc.accumulate(bytes((extra,)))
    return crc.crc


@dataclass(frozen=True)
class MixEntry:
    msgid: int
    period_ticks: int
    payload: bytes


def recorded_mix(path: Path = RECORDING) -> list[MixEntry]:
    """Every message type the recorded PX4 streamed, its rate (in 10 ms ticks) and a payload."""
    conn = mavutil.mavlink_connection(str(path), robust_parsing=True)
    counts: Counter[int] = Counter()
    payload: dict[int, bytes] = {}
    t0 = t1 = None
    while (msg := conn.recv_match(blocking=False)) is not None:
        if msg.get_type() == "BAD_DATA" or msg.get_srcSystem() != 1:
            continue
        t = float(msg._timestamp)
        t0 = t if t0 is None else t0
        t1 = t
        mid = msg.get_msgId()
        counts[mid] += 1
        buf = bytes(msg.get_msgbuf())
        payload.setdefault(mid, buf[10 : 10 + buf[1]])
    conn.close()
    assert t0 is not None and t1 is not None
    span = t1 - t0
    out = []
    for mid, n in sorted(counts.items()):
        if mid in LEFT_OUT or mid in REPLACED:
            continue
        hz = n / span
        if hz < 0.2:
            continue
        out.append(MixEntry(mid, max(1, round(1.0 / (hz * TICK_S))), payload[mid]))
    return out


class FrameMaker:
    """MAVLink 2 frames of one system, numbered in send order."""

    def __init__(self, sysid: int) -> None:
        self.sysid = sysid
        self.seq = 0
        self._cache: dict[tuple[int, int], bytes] = {}

    def fixed(self, msgid: int, payload: bytes) -> bytes:
        """``frame`` for a payload that never changes: each (id, sequence number) packed once."""
        key = (msgid, self.seq)
        out = self._cache.get(key)
        if out is None:
            out = self._cache[key] = self.frame(msgid, payload)
        else:
            self.seq = (self.seq + 1) & 0xFF
        return out

    def frame(self, msgid: int, payload: bytes) -> bytes:
        # MAVLink 2 drops trailing zero bytes of the payload (at least one byte stays)
        p = payload.rstrip(b"\0") or b"\0"
        hdr = struct.pack(
            "<BBBBBBBHB", 0xFD, len(p), 0, 0, self.seq, self.sysid, 1, msgid & 0xFFFF, msgid >> 16
        )
        self.seq = (self.seq + 1) & 0xFF
        crc = _crc(hdr[1:] + p, M.mavlink_map[msgid].crc_extra)
        return hdr + p + struct.pack("<H", crc)


class ProbeVehicle:
    """One simulated PX4 vehicle of the probe."""

    def __init__(
        self, index: int, target: tuple[str, int], start: tuple[float, float, float], port: int
    ) -> None:
        self.index = index
        self.sysid = index + 1
        self.sock = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
        self.sock.bind(("127.0.0.1", port))
        self.sock.setblocking(False)
        self.target = target
        self.maker = FrameMaker(self.sysid)
        self.pos = np.array(start, dtype=float)
        self.vel = np.zeros(3)
        self.cmd = np.zeros(3)
        self.last_cmd: tuple[float, float, float] | None = None
        self.pending: list[float] = []  # send times of poses not yet answered
        self.pending_any: list[float] = []  # ... by any setpoint, a repeat too
        self.ticks = 0
        self.boot_ms = random.randrange(10_000, 20_000)
        self.periods: dict[int, int] = {}  # message id -> period in ticks (0: off)


def _setpoint_velocity(payload: bytes) -> tuple[int, tuple[float, float, float]]:
    p = payload.ljust(53, b"\0")
    vx, vy, vz = struct.unpack_from("<3f", p, 16)
    return p[50], (vx, vy, vz)


def run_probe(
    targets: list[tuple[str, int]],
    starts: list[tuple[float, float, float]],
    pose_hz: float,
    ports: list[int],
    ready: Any,
    stop: Any,
    out: Any,
    max_s: float = 600.0,
) -> None:
    """Play ``len(targets)`` vehicles (sending from ``ports``) until ``stop`` is set; put the
    results on ``out``.

    Results: ``samples`` (K, 3) array of (pose send time, round trip s, vehicle index),
    ``superseded`` poses never answered, ``sent`` poses, ``setpoints`` received (by vehicle),
    ``repeats`` (setpoints that repeated the previous velocity), ``late_ticks`` (vehicle ticks
    sent over 5 ms late: the probe itself behind), ``cpu_s``.
    """
    random.seed(1)
    mix = recorded_mix()
    # its own ports come from the caller, with the station's: an ephemeral port of the probe's
    # once took a port the station was about to open
    vehicles = [
        ProbeVehicle(i, t, s, p)
        for i, (t, s, p) in enumerate(zip(targets, starts, ports, strict=True))
    ]
    payloads = {e.msgid: e.payload for e in mix}
    payloads[M.MAVLINK_MSG_ID_HEARTBEAT] = struct.pack("<IBBBBB", PX4_OFFBOARD_ARMED[1], 2,
        M.MAV_AUTOPILOT_PX4, PX4_OFFBOARD_ARMED[0], M.MAV_STATE_ACTIVE, 3)  # fmt: skip
    payloads[M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE] = struct.pack("<BB", 0, 2)  # in the air
    defaults = {e.msgid: e.period_ticks for e in mix}
    defaults[M.MAVLINK_MSG_ID_HEARTBEAT] = 100
    defaults[M.MAVLINK_MSG_ID_EXTENDED_SYS_STATE] = 20
    defaults[M.MAVLINK_MSG_ID_LOCAL_POSITION_NED] = max(1, round(1.0 / (pose_hz * TICK_S)))
    for v in vehicles:
        v.periods = dict(defaults)
    by_fd = {v.sock.fileno(): v for v in vehicles}
    samples: list[tuple[float, float, int]] = []
    samples_any: list[tuple[float, float, int]] = []
    superseded = 0
    repeats = 0
    late = 0
    setpoints = [0] * len(vehicles)
    sent_poses = 0
    poller = select.epoll()
    for fd in by_fd:
        poller.register(fd, select.EPOLLIN)
    t_start = time.monotonic()
    heap = [(t_start + random.random() * TICK_S, i) for i in range(len(vehicles))]
    heapq.heapify(heap)
    ready.set()
    cpu0 = time.process_time()
    while not stop.is_set() and time.monotonic() - t_start < max_s:
        timeout = max(0.0, heap[0][0] - time.monotonic())
        for fd, _ in poller.poll(min(timeout, 0.05)):
            v = by_fd[fd]
            while True:
                try:
                    data = v.sock.recv(4096)
                except BlockingIOError:
                    break
                t_rx = time.monotonic()
                off = 0
                while off + 12 <= len(data) and data[off] == 0xFD:
                    plen = data[off + 1]
                    mid = data[off + 7] | data[off + 8] << 8 | data[off + 9] << 16
                    payload = data[off + 10 : off + 10 + plen]
                    src = (data[off + 5], data[off + 6])
                    off += 12 + plen + (13 if data[off + 2] & 1 else 0)
                    if mid == _SETPOINT:
                        target, vel = _setpoint_velocity(payload)
                        if target != v.sysid:
                            continue
                        setpoints[v.index] += 1
                        for ts in v.pending_any:
                            samples_any.append((ts, t_rx - ts, v.index))
                        v.pending_any.clear()
                        if vel == v.last_cmd:
                            repeats += 1
                            continue
                        v.last_cmd = vel
                        v.cmd = np.array(vel)
                        for ts in v.pending:
                            samples.append((ts, t_rx - ts, v.index))
                        v.pending.clear()
                    elif mid == M.MAVLINK_MSG_ID_COMMAND_LONG:
                        p = payload.ljust(33, b"\0")
                        command = struct.unpack_from("<H", p, 28)[0]
                        if command == M.MAV_CMD_SET_MESSAGE_INTERVAL:
                            # as PX4 does: param1 the id, param2 the interval in us
                            mid_req, interval = struct.unpack_from("<2f", p, 0)
                            if int(mid_req) in v.periods or int(mid_req) in payloads:
                                us = interval
                                v.periods[int(mid_req)] = (
                                    0
                                    if us < 0
                                    else defaults.get(int(mid_req), 100)
                                    if us == 0
                                    else max(1, round(us * 1e-6 / TICK_S))
                                )
                        ack = struct.pack("<HBBiBB", command, M.MAV_RESULT_ACCEPTED, 0, 0, *src)
                        v.sock.sendto(v.maker.frame(M.MAVLINK_MSG_ID_COMMAND_ACK, ack), v.target)
        now = time.monotonic()
        while heap[0][0] <= now:
            t_due, i = heapq.heappop(heap)
            v = vehicles[i]
            if now - t_due > 0.005:
                late += 1
            if now - t_due > 0.1:  # far behind (a stall): start afresh, do not burst
                t_due = now
            heapq.heappush(heap, (t_due + TICK_S, i))
            k = v.ticks
            v.ticks += 1
            # kinematics: first-order lag to the commanded velocity
            a = min(1.0, TICK_S / LAG_S)
            v.vel += a * (v.cmd - v.vel)
            v.pos += v.vel * TICK_S
            v.boot_ms += 10
            parts = []
            pose = False
            for mid, period in v.periods.items():
                if not period or (k + i) % period:
                    continue
                if mid == M.MAVLINK_MSG_ID_LOCAL_POSITION_NED:
                    pose = True
                else:
                    parts.append(v.maker.fixed(mid, payloads[mid]))
            if pose:
                lp = _LPN.pack(v.boot_ms, *v.pos, *v.vel)
                parts.append(v.maker.frame(M.MAVLINK_MSG_ID_LOCAL_POSITION_NED, lp))
            with_ts = time.monotonic()
            try:
                v.sock.sendto(b"".join(parts), v.target)
            except OSError:
                continue  # nobody listening yet (ICMP): a real vehicle's datagram is lost too
            if pose:
                sent_poses += 1
                if v.pending:
                    superseded += len(v.pending)
                    # the older ones stay pending: the next answer answers them too
                v.pending.append(with_ts)
                v.pending_any.append(with_ts)
            now = time.monotonic()
    out.put(
        {
            "samples": np.array(samples, dtype=float).reshape(-1, 3),
            "samples_any": np.array(samples_any, dtype=float).reshape(-1, 3),
            "superseded": superseded,
            "sent": sent_poses,
            "setpoints": setpoints,
            "repeats": repeats,
            "late_ticks": late,
            "cpu_s": time.process_time() - cpu0,
            "wall_s": time.monotonic() - t_start,
        }
    )
    for v in vehicles:
        v.sock.close()
