"""The flight folder: one directory per flight holding every record of it, and preflight checks.

``flights/<UTC timestamp>-<mission>/`` holds ``mavlink.tlog``, ``controller.log``, ``mission.yaml``
(the mission used, signing secrets redacted), ``qtable.yaml`` (the table used, if any) or
``dqn.json`` (the Deep Q-learning network used, if any), ``events.log`` (one line per failsafe or STATUSTEXT, flushed per line) and, at the end,
``summary.json`` and ``summary.txt``. ``check_writable`` fails before takeoff, not after.
"""

from __future__ import annotations

import json
import os
import re
import shutil
import threading
import time
from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import yaml
from pymavlink import mavutil

from gcs.record.controller_log import ControllerLogWriter
from gcs.record.errors import RecordingError
from gcs.record.folder_layout import (
    CONTROLLER_LOG_NAME,
    DQN_NAME,
    EVENTS_NAME,
    MISSION_NAME,
    QTABLE_NAME,
    SUMMARY_JSON,
    SUMMARY_TXT,
    TLOG_NAME,
    format_summary,
)
from gcs.record.mavframe import FrameHeader, severity_name
from gcs.record.redact import redact_signing
from gcs.record.tlog import TlogWriter

_ML = mavutil.mavlink
_STATUSTEXT: int = _ML.MAVLINK_MSG_ID_STATUSTEXT

DEFAULT_ROOT = "flights"
# Measured (docs/recording.md): 3 vehicles at 50 Hz write ~0.12 GB/h (controller log + tlog),
# 32 vehicles ~0.9 GB/h. The floor covers an hour of the indoor mission with margin;
# ``required_bytes`` sizes a specific mission.
DEFAULT_MIN_FREE_BYTES = 200 * 1024 * 1024
_TICK_BYTES_FIXED = 78  # record framing, t, state, action, gains, leader, an empty event list
_TICK_BYTES_PER_VEHICLE = 97  # active flag + 4 x 3 float64
# Simulator telemetry (~100 msgs/s per vehicle) measured 3.0 kB/s per vehicle in the tlog; a
# setpoint record is at most 86 bytes (stamp, header, payload, CRC, signature).
_TLOG_TELEMETRY_BYTES_S = 3000
_TLOG_SETPOINT_BYTES = 86


def _mib(n: float) -> str:
    return f"{n / (1024 * 1024):.1f} MiB"


def required_bytes(n_vehicles: int, rate_hz: float, duration_s: float, margin: float = 2.0) -> int:
    """Disk space a flight of ``duration_s`` will need, with ``margin`` for safety."""
    per_s = rate_hz * (_TICK_BYTES_FIXED + _TICK_BYTES_PER_VEHICLE * n_vehicles)
    per_s += n_vehicles * (_TLOG_TELEMETRY_BYTES_S + _TLOG_SETPOINT_BYTES * rate_hz)
    return int(margin * per_s * duration_s)


def check_writable(root: str | Path, min_free_bytes: int = DEFAULT_MIN_FREE_BYTES) -> int:
    """Create ``root`` if needed, prove a file can be written there, and check free space.

    Returns the free bytes; raises RecordingError naming the path and the free space.
    """
    p = Path(root)
    try:
        p.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise RecordingError(
            f"{p}: cannot create the flight log folder ({exc.strerror or exc})"
        ) from exc
    probe = p / f".write-test-{os.getpid()}-{threading.get_ident()}"
    try:
        with open(probe, "wb") as f:
            f.write(b"x")
            f.flush()
            os.fsync(f.fileno())
    except OSError as exc:
        raise RecordingError(
            f"{p}: flight log folder is not writable ({exc.strerror or exc})"
        ) from exc
    finally:
        probe.unlink(missing_ok=True)
    free = shutil.disk_usage(p).free
    if free < min_free_bytes:
        raise RecordingError(
            f"{p}: only {_mib(free)} free, at least {_mib(min_free_bytes)} needed to record the flight"
        )
    return free


def _safe_name(mission_name: str) -> str:
    name = re.sub(r"[^A-Za-z0-9_.-]+", "-", mission_name).strip("-.")
    return name or "mission"


class EventLog:
    """``events.log``: ``<UNIX time> <source> <text>`` lines, each flushed as it is written."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self._lock = threading.Lock()
        try:
            # Held open for the whole flight, closed by close().
            self._f = open(path, "a", encoding="utf-8", buffering=1)  # noqa: SIM115
        except OSError as exc:
            raise RecordingError(f"{path}: cannot create ({exc.strerror or exc})") from exc

    def write(self, source: str, text: str, t_wall: float | None = None) -> None:
        t = time.time() if t_wall is None else t_wall
        line = f"{t:.6f} {source} {' '.join(text.splitlines())}\n"
        with self._lock:
            if self._f.closed:
                return
            self._f.write(line)
            self._f.flush()

    def close(self) -> None:
        with self._lock:
            if not self._f.closed:
                self._f.close()


class FlightFolder:
    """The files of one flight. Create with ``FlightFolder.create``; ``close()`` at the end."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.sysid_names: dict[int, str] = {}  # from the mission copy, for events.log lines
        self.tlog: TlogWriter | None = None
        self.controller_log: ControllerLogWriter | None = None
        self.events = EventLog(path / EVENTS_NAME)
        self._decoder = _ML.MAVLink(None)
        self._decoder_lock = threading.Lock()
        self._closed = False

    @classmethod
    def create(
        cls,
        root: str | Path = DEFAULT_ROOT,
        mission_name: str = "mission",
        *,
        t_wall: float | None = None,
        min_free_bytes: int = DEFAULT_MIN_FREE_BYTES,
    ) -> FlightFolder:
        """Check ``root`` (writable, enough space) and make ``root/<UTC stamp>-<mission>/``."""
        check_writable(root, min_free_bytes)
        t = time.time() if t_wall is None else t_wall
        stamp = time.strftime("%Y%m%dT%H%M%SZ", time.gmtime(t))
        base = Path(root) / f"{stamp}-{_safe_name(mission_name)}"
        path = base
        for i in range(2, 1000):
            try:
                path.mkdir(parents=False, exist_ok=False)
                break
            except FileExistsError:
                path = base.with_name(f"{base.name}-{i}")
            except OSError as exc:
                raise RecordingError(f"{path}: cannot create ({exc.strerror or exc})") from exc
        else:
            raise RecordingError(f"{base}: too many flight folders with this name")
        return cls(path)

    @classmethod
    def start(
        cls,
        mission_path: str | Path,
        mission_name: str,
        vehicle_names: Sequence[str],
        *,
        root: str | Path = DEFAULT_ROOT,
        qtable_path: str | Path | None = None,
        dqn_path: str | Path | None = None,
        min_free_bytes: int = DEFAULT_MIN_FREE_BYTES,
        t_wall: float | None = None,
        clock_offset_s: float | None = None,
    ) -> FlightFolder:
        """Everything before takeoff in one call: check, create, copy configs, open both logs.

        ``clock_offset_s`` (``clock.wall() - clock.now()`` of the flight's clock) goes into the
        controller log's header, so replay puts every record on the flight clock.
        """
        folder = cls.create(root, mission_name, t_wall=t_wall, min_free_bytes=min_free_bytes)
        try:
            folder.copy_mission(mission_path)
            if qtable_path is not None:
                folder.copy_qtable(qtable_path)
            if dqn_path is not None:
                folder.copy_policy(dqn_path, DQN_NAME, "DQN network")
            folder.open_tlog()
            folder.open_controller_log(vehicle_names, clock_offset_s)
        except BaseException:
            folder.close()
            raise
        return folder

    def finish(self, outcome: Mapping[str, Any] | None = None) -> dict[str, Any]:
        """Close the logs, then write the summary: ``outcome`` plus the replay's headline numbers.

        Metrics that cannot be computed (an empty log, say) are left out and noted; the
        summary is always written.
        """
        self.close()
        summary: dict[str, Any] = {"folder": str(self.path), **(outcome or {})}
        recording: dict[str, Any] = {}
        if self.tlog is not None:
            recording["tlog_records"] = self.tlog.records
            recording["tlog_refused"] = {
                "setup_signing": self.tlog.refused_signing,
                "malformed": self.tlog.refused_malformed,
            }
            recording["tlog_dropped"] = self.tlog.dropped
        if self.controller_log is not None:
            recording["controller_ticks"] = self.controller_log.ticks
            recording["controller_dropped"] = self.controller_log.dropped
        errors = [w.error for w in (self.tlog, self.controller_log) if w is not None and w.error]
        if errors:
            recording["errors"] = [str(e) for e in errors]
        summary["recording"] = recording
        try:
            from gcs.record.replay import headline

            summary.update(headline(self.path))
        except (RecordingError, ValueError) as exc:
            summary["metrics_note"] = f"metrics not computed: {exc}"
        self.write_summary(summary)
        return summary

    @property
    def tlog_path(self) -> Path:
        return self.path / TLOG_NAME

    @property
    def controller_log_path(self) -> Path:
        return self.path / CONTROLLER_LOG_NAME

    def open_tlog(self) -> TlogWriter:
        """The tlog writer (``folder.tlog.tap`` goes to ``link.add_tap``)."""
        if self.tlog is None:
            self.tlog = TlogWriter(self.tlog_path, listeners={_STATUSTEXT: self._statustext})
        return self.tlog

    def _statustext(self, header: FrameHeader, frame: bytes, t_wall: float) -> None:
        """A vehicle's STATUSTEXT goes to ``events.log`` too (the operator reads it there)."""
        try:
            with self._decoder_lock:  # taps run on every link's thread
                msg = self._decoder.decode(bytearray(frame))
        except mavutil.mavlink.MAVError:
            return
        text = msg.text if isinstance(msg.text, str) else bytes(msg.text).decode(errors="replace")
        severity = severity_name(msg.severity)
        who = self.sysid_names.get(header.sysid, f"sys{header.sysid}")
        self.events.write(who, f"STATUSTEXT {severity}: {text.rstrip(chr(0))}", t_wall)

    def open_controller_log(
        self, vehicle_names: Sequence[str], clock_offset_s: float | None = None
    ) -> ControllerLogWriter:
        if self.controller_log is None:
            self.controller_log = ControllerLogWriter(
                self.controller_log_path, vehicle_names, clock_offset_s=clock_offset_s
            )
        return self.controller_log

    def copy_mission(self, mission_path: str | Path) -> Path:
        """Copy the mission file as it was read, with signing secrets redacted."""
        src = Path(mission_path)
        try:
            text = src.read_text(encoding="utf-8")
        except OSError as exc:
            raise RecordingError(
                f"{src}: cannot read the mission file ({exc.strerror or exc})"
            ) from exc
        dst = self.path / MISSION_NAME
        _write_text(dst, redact_signing(text))
        self.sysid_names.update(_sysid_names(text))
        return dst

    def copy_qtable(self, qtable_path: str | Path) -> Path:
        """Copy the Q-table file byte for byte."""
        return self.copy_policy(qtable_path, QTABLE_NAME, "Q-table")

    def copy_policy(self, src: str | Path, name: str, what: str) -> Path:
        """Copy the flight's policy file (Q-table or DQN network) byte for byte as ``name``."""
        dst = self.path / name
        try:
            shutil.copyfile(src, dst)
        except OSError as exc:
            raise RecordingError(f"{src}: cannot copy the {what} ({exc.strerror or exc})") from exc
        return dst

    def write_summary(self, summary: Mapping[str, Any]) -> None:
        """``summary.json`` (machine) and ``summary.txt`` (operator), each written atomically."""
        _write_text(
            self.path / SUMMARY_JSON,
            json.dumps(summary, indent=2, sort_keys=True, default=str) + "\n",
        )
        _write_text(self.path / SUMMARY_TXT, format_summary(summary))

    def close(self) -> None:
        """Close every log; idempotent."""
        if self._closed:
            return
        self._closed = True
        for w in (self.tlog, self.controller_log):
            if w is not None:
                w.close()
        self.events.close()

    def __enter__(self) -> FlightFolder:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _sysid_names(mission_text: str) -> dict[int, str]:
    """sysid -> vehicle name from a mission file's ``vehicles:`` (empty if it has none)."""
    try:
        data = yaml.safe_load(mission_text)
    except yaml.YAMLError:
        return {}
    vehicles = data.get("vehicles") if isinstance(data, dict) else None
    if not isinstance(vehicles, dict):
        return {}
    return {
        v["sysid"]: str(name)
        for name, v in vehicles.items()
        if isinstance(v, dict) and isinstance(v.get("sysid"), int)
    }


def _write_text(dst: Path, text: str) -> None:
    tmp = dst.with_name(dst.name + ".tmp")
    try:
        with open(tmp, "w", encoding="utf-8") as f:
            f.write(text)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, dst)
    except OSError as exc:
        raise RecordingError(f"{dst}: cannot write ({exc.strerror or exc})") from exc
