"""The controller log: one binary record per control tick, after a self-describing header.

Layout (all little-endian), see docs/recording.md:

* line 1: ``RLBOIDS-CONTROLLER-LOG 1``; line 2: a JSON object with ``vehicles`` (names, in
  array order), ``created_wall`` and, when the writer knew it, ``clock_offset_s``: the flight
  clock's UNIX time minus its seconds (``clock.wall() - clock.now()``), which puts the tick
  times and the tlog's and events.log's UNIX stamps on one time base;
* then records: ``b"TICK"``, ``uint32`` payload length, the payload, ``uint32`` CRC-32 of the
  payload. Payload: ``t, state, action, k_coh, k_rep, leader[3]`` (``d q q d d 3d``), ``active``
  (N bytes), ``positions, velocities, commanded, sent`` (4 x N x 3 float64), then the events as
  a UTF-8 JSON list.

Floats are stored as their raw IEEE-754 bytes, so they round-trip bit for bit. The length and
CRC let the reader stop cleanly at a record cut short or torn by ``kill -9``.
"""

from __future__ import annotations

import json
import math
import struct
import threading
import time
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gcs.record.durable import FLUSH_PERIOD_S, DurableAppender, DurableWriter
from gcs.record.errors import RecordingError
from gcs.record.records import TickRecord

MAGIC_LINE = b"RLBOIDS-CONTROLLER-LOG 1\n"
_REC_MAGIC = b"TICK"
_REC_HEAD = struct.Struct("<4sI")
_CRC = struct.Struct("<I")
_FIXED = struct.Struct("<dqqdd3d")
_MAX_HEADER = 1 << 20


def encode_tick(rec: TickRecord) -> bytes:
    """One record (framing included) for ``rec``."""
    events = json.dumps(list(rec.events), ensure_ascii=False).encode("utf-8")
    payload = b"".join(
        (
            _FIXED.pack(rec.t, rec.state, rec.action, rec.k_coh, rec.k_rep, *rec.leader.tolist()),
            rec.active.astype(np.uint8).tobytes(),
            np.ascontiguousarray(rec.positions, dtype="<f8").tobytes(),
            np.ascontiguousarray(rec.velocities, dtype="<f8").tobytes(),
            np.ascontiguousarray(rec.commanded, dtype="<f8").tobytes(),
            np.ascontiguousarray(rec.sent, dtype="<f8").tobytes(),
            events,
        )
    )
    return _REC_HEAD.pack(_REC_MAGIC, len(payload)) + payload + _CRC.pack(zlib.crc32(payload))


def decode_payload(payload: bytes, n: int) -> TickRecord:
    """The TickRecord of one record's payload for ``n`` vehicles."""
    t, state, action, k_coh, k_rep, ln, le, ld = _FIXED.unpack_from(payload, 0)
    off = _FIXED.size
    active = np.frombuffer(payload, dtype=np.uint8, count=n, offset=off).astype(bool)
    off += n
    arrays = []
    for _ in range(4):
        arrays.append(np.frombuffer(payload, dtype="<f8", count=3 * n, offset=off).reshape(n, 3))
        off += 24 * n
    events = json.loads(payload[off:].decode("utf-8"))
    return TickRecord(
        t=t,
        positions=arrays[0],
        velocities=arrays[1],
        active=active,
        leader=np.array([ln, le, ld]),
        state=state,
        action=action,
        k_coh=k_coh,
        k_rep=k_rep,
        commanded=arrays[2],
        sent=arrays[3],
        events=tuple(events),
    )


class ControllerLogWriter(DurableWriter):
    """Thread-safe writer of the controller log for the vehicles ``vehicle_names`` (in order)."""

    def __init__(
        self,
        path: str | Path,
        vehicle_names: Sequence[str],
        flush_period: float = FLUSH_PERIOD_S,
        created_wall: float | None = None,
        clock_offset_s: float | None = None,
    ) -> None:
        names = list(vehicle_names)
        if not names:
            raise ValueError("vehicle_names: at least one vehicle is needed")
        if len(set(names)) != len(names):
            raise ValueError(f"vehicle_names: duplicates in {names}")
        self.vehicle_names: tuple[str, ...] = tuple(names)
        self._out = DurableAppender(path, flush_period)
        self.path = self._out.path
        self._lock = threading.Lock()
        self.ticks = 0
        self.dropped = 0
        header: dict[str, object] = {
            "vehicles": names,
            "created_wall": time.time() if created_wall is None else created_wall,
        }
        if clock_offset_s is not None:
            header["clock_offset_s"] = float(clock_offset_s)
        self._out.append(MAGIC_LINE + json.dumps(header).encode("utf-8") + b"\n")
        self._out.flush()
        if self._out.failing:  # before takeoff: refuse, rather than fly unrecorded
            err = self._out.error
            self._out.close()
            raise RecordingError(f"{self.path}: cannot write ({err})")

    def write_tick(self, rec: TickRecord) -> bool:
        """Append one tick; False (nothing raised) once the disk is failing, see ``error``.

        The tick's vehicle count must match the header (ValueError otherwise).
        """
        if rec.n != len(self.vehicle_names):
            raise ValueError(
                f"TickRecord has {rec.n} vehicles, the log was opened for "
                f"{len(self.vehicle_names)} ({', '.join(self.vehicle_names)})"
            )
        data = encode_tick(rec)
        with self._lock:
            if self._out.failing and not self._out.closed:
                # Logging must never stop the control loop: a failing disk drops ticks (and
                # was reported once, by the appender) instead of raising mid-flight.
                self.dropped += 1
                return False
            self._out.append(data)
            self.ticks += 1
            return True


@dataclass(frozen=True)
class ControllerLog:
    """A controller log read back: header, whole ticks, and how many trailing bytes were torn.

    ``clock_offset_s`` (None in logs written before it was recorded): UNIX time minus flight
    clock time, so ``tick.t + clock_offset_s`` is the tick's time on the tlog's clock.
    """

    vehicle_names: tuple[str, ...]
    created_wall: float
    ticks: tuple[TickRecord, ...]
    torn_bytes: int
    clock_offset_s: float | None = None

    def arrays(self) -> dict[str, np.ndarray]:
        """Columns: ``t`` (T,), ``state``/``action`` (T,), ``positions`` (T,N,3), ... ."""
        n = len(self.vehicle_names)
        ticks = self.ticks
        out: dict[str, np.ndarray] = {
            "t": np.array([r.t for r in ticks], dtype=float),
            "state": np.array([r.state for r in ticks], dtype=np.int64),
            "action": np.array([r.action for r in ticks], dtype=np.int64),
            "k_coh": np.array([r.k_coh for r in ticks], dtype=float),
            "k_rep": np.array([r.k_rep for r in ticks], dtype=float),
            "leader": np.array([r.leader for r in ticks], dtype=float).reshape(-1, 3),
            "active": np.array([r.active for r in ticks], dtype=bool).reshape(-1, n),
        }
        for name in ("positions", "velocities", "commanded", "sent"):
            out[name] = np.array([getattr(r, name) for r in ticks], dtype=float).reshape(-1, n, 3)
        return out


def load_controller_log(path: str | Path) -> ControllerLog:
    """Read ``path``; stops cleanly at the first record cut short or failing its CRC."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise RecordingError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    if not data.startswith(MAGIC_LINE):
        raise RecordingError(f"{path}: not a controller log (first line is not {MAGIC_LINE!r})")
    end = data.find(b"\n", len(MAGIC_LINE), len(MAGIC_LINE) + _MAX_HEADER)
    if end < 0:
        raise RecordingError(f"{path}: controller log header is cut short")
    try:
        header = json.loads(data[len(MAGIC_LINE) : end].decode("utf-8"))
        names = tuple(str(v) for v in header["vehicles"])
        created = float(header.get("created_wall", 0.0))
        offset = header.get("clock_offset_s")
        offset = float(offset) if offset is not None else None
    except (ValueError, KeyError, TypeError) as exc:
        raise RecordingError(f"{path}: controller log header is not valid ({exc})") from None
    n = len(names)
    off = end + 1
    ticks: list[TickRecord] = []
    while off + _REC_HEAD.size <= len(data):
        magic, plen = _REC_HEAD.unpack_from(data, off)
        start = off + _REC_HEAD.size
        stop = start + plen + _CRC.size
        if magic != _REC_MAGIC or stop > len(data):
            break
        payload = data[start : start + plen]
        (crc,) = _CRC.unpack_from(data, start + plen)
        if crc != zlib.crc32(payload):
            break
        try:
            ticks.append(decode_payload(payload, n))
        except (struct.error, ValueError, UnicodeDecodeError):
            break
        off = stop
    return ControllerLog(
        vehicle_names=names,
        created_wall=created,
        ticks=tuple(ticks),
        torn_bytes=len(data) - off,
        clock_offset_s=offset if offset is not None and math.isfinite(offset) else None,
    )


def read_controller_log(path: str | Path) -> list[TickRecord]:
    """The whole ticks of the controller log at ``path``, in order."""
    return list(load_controller_log(path).ticks)
