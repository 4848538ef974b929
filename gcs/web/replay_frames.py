"""A recorded flight as the page's frames: what ``gcs replay --web`` sends once to each page.

Frames come from the controller log (what the decisions were made from), sampled at
``rate_hz`` on the flight clock, in the same form as the live view's state frames. The tlog adds
each vehicle's mode, arming, battery, last-heard age and link loss; ``events.log`` adds the
events. The tlog and ``events.log`` are stamped with the flight clock's wall time; one offset
maps them onto the flight clock, found by matching the GCS's own lines in ``events.log`` with
the clock-stamped events of ``summary.json`` (else the controller log's creation time).
"""

from __future__ import annotations

import bisect
import re
from collections import defaultdict
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from pymavlink import mavutil

from gcs.link.autopilot import AutopilotStrategy, strategy_for
from gcs.record.controller_metrics import ReplayParams
from gcs.record.errors import RecordingError
from gcs.record.replay import Flight, vehicle_names
from gcs.record.tlog import TlogScan, read_tlog_raw
from gcs.web.snapshot import _ne_alt, _r, pair_fields, scene, swarm_fields

_M = mavutil.mavlink
DEFAULT_RATE_HZ = 10.0
MAX_FRAMES = 20_000
_STAMP = re.compile(r"^\[\s*(-?[0-9.]+)\]\s(.*)$")
_FAILSAFE = re.compile(r"^(\S+): (HOLD|LAND|DROP|RESUME): ")
_STATUS_OF = {"HOLD": "holding", "LAND": "landing", "DROP": "dropped", "RESUME": "flying"}
_NOT_VEHICLE = (
    _M.MAV_TYPE_GCS,
    _M.MAV_TYPE_ONBOARD_CONTROLLER,
    _M.MAV_TYPE_GIMBAL,
    _M.MAV_TYPE_CAMERA,
)


@dataclass
class _Telemetry:
    """One vehicle's telemetry over time: (clock t, value) lists, in time order."""

    heard: list[float] = field(default_factory=list)
    mode: list[tuple[float, str, bool]] = field(default_factory=list)
    battery: list[tuple[float, float | None]] = field(default_factory=list)
    loss: list[tuple[float, float]] = field(default_factory=list)

    @staticmethod
    def at(series: list[Any], t: float) -> Any:
        i = bisect.bisect_right([s[0] for s in series], t) if series else 0
        return series[i - 1] if i else None


def _events_log(folder: Path) -> list[tuple[float, str, str]]:
    path = folder / "events.log"
    out = []
    if path.is_file():
        for line in path.read_text(encoding="utf-8", errors="replace").splitlines():
            parts = line.split(" ", 2)
            if len(parts) == 3:
                try:
                    out.append((float(parts[0]), parts[1], parts[2]))
                except ValueError:
                    continue
    return out


def clock_offset(fl: Flight, log: list[tuple[float, str, str]]) -> float | None:
    """Wall time minus flight-clock time, from GCS events stamped both ways."""
    stamped = [_STAMP.match(e) for e in (fl.summary or {}).get("events", []) if isinstance(e, str)]
    clock_of = {m.group(2): float(m.group(1)) for m in stamped if m is not None}
    diffs = [t - clock_of[text] for t, who, text in log if who == "gcs" and text in clock_of]
    if diffs:
        return float(np.median(diffs))
    if fl.controller is not None and fl.controller.created_wall:
        return fl.controller.created_wall
    return None


def _telemetry(fl: Flight, offset: float, sysids: dict[int, str]) -> dict[str, _Telemetry]:
    out: dict[str, _Telemetry] = defaultdict(_Telemetry)
    if fl.tlog is None:
        return out
    seqs: dict[tuple[int, int], int] = {}
    counts: dict[str, list[int]] = defaultdict(lambda: [0, 0])  # received, lost
    strategies: dict[int, AutopilotStrategy] = {}
    try:
        records = list(read_tlog_raw(fl.tlog, TlogScan()))
    except RecordingError:
        return out
    for rec in records:
        msg = rec.msg
        if msg is None:
            continue
        sysid = msg.get_srcSystem()
        name = sysids.get(sysid)
        if name is None:
            continue
        t = rec.t - offset
        tel = out[name]
        tel.heard.append(t)
        key, seq = (sysid, msg.get_srcComponent()), msg.get_seq()
        c = counts[name]
        if key in seqs:
            gap = (seq - seqs[key] - 1) % 256
            c[1] += gap if gap < 128 else 0
        seqs[key] = seq
        c[0] += 1
        kind = msg.get_type()
        if kind == "HEARTBEAT":
            if msg.autopilot == _M.MAV_AUTOPILOT_INVALID or msg.type in _NOT_VEHICLE:
                continue
            if sysid not in strategies:
                strategies[sysid] = strategy_for(msg.autopilot)
            st = strategies[sysid]
            mode = st.decode_mode(msg.base_mode, msg.custom_mode)
            armed = bool(msg.base_mode & _M.MAV_MODE_FLAG_SAFETY_ARMED)
            if not tel.mode or tel.mode[-1][1:] != (mode, armed):
                tel.mode.append((t, mode, armed))
            tel.loss.append((t, 100.0 * c[1] / (c[0] + c[1])))
        elif kind in ("SYS_STATUS", "BATTERY_STATUS"):
            pct = float(msg.battery_remaining) if msg.battery_remaining >= 0 else None
            tel.battery.append((t, pct))
    return out


def replay_scene(fl: Flight, params: ReplayParams) -> dict[str, Any]:
    names = (
        list(fl.controller.vehicle_names) if fl.controller else sorted(vehicle_names(fl).values())
    )
    # The page measures against the hard minimum the flight's safety filter enforced, as the
    # live page did; replay's own default applies only when the mission cannot be read.
    hard_min = fl.mission.safety.min_separation if fl.mission is not None else params.hard_min
    return scene(fl.title, names, fl.world, "replay", hard_min, land_all=False)


def replay_payload(
    fl: Flight, params: ReplayParams, rate_hz: float = DEFAULT_RATE_HZ
) -> dict[str, Any]:
    """``{"frames": [...], "events": [...], "notes": [...]}`` of a flight with a controller log."""
    ctl = fl.controller
    if ctl is None or not ctl.ticks:
        raise RecordingError(
            f"{fl.source}: no controller log ticks, so nothing to show on the page "
            "(gcs replay without --web still reads the tlog)"
        )
    notes: list[str] = []
    names = list(ctl.vehicle_names)
    sysids = {s: n for s, n in vehicle_names(fl).items() if n in names}
    log = _events_log(fl.folder) if fl.folder is not None else []
    offset = clock_offset(fl, log)
    if offset is None:
        notes.append("telemetry and events could not be put on the flight clock")
        tel: dict[str, _Telemetry] = {}
        log = []
    else:
        tel = _telemetry(fl, offset, sysids)
    events, failsafe = _events(fl, log, offset or 0.0, tel)
    ticks = ctl.ticks
    t_first, t_last = ticks[0].t, ticks[-1].t
    period = max(1.0 / rate_hz, (t_last - t_first) / MAX_FRAMES)
    tick_t = np.array([r.t for r in ticks])
    frames = []
    next_t = -np.inf
    for k, rec in enumerate(ticks):
        if rec.t < next_t and k != len(ticks) - 1:
            continue
        next_t = rec.t + period
        frames.append(_frame(rec, names, tel, failsafe, tick_t))
    return {"frames": frames, "events": events, "notes": notes + list(fl.notes)}


def _frame(
    rec: Any,
    names: list[str],
    tel: dict[str, _Telemetry],
    failsafe: dict[str, list[tuple[float, str]]],
    tick_t: np.ndarray,
) -> dict[str, Any]:
    t = rec.t
    vehicles = []
    for i, name in enumerate(names):
        p = rec.positions[i]
        known = bool(np.all(np.isfinite(p)))
        tv = tel.get(name, _Telemetry())
        mode = _Telemetry.at(tv.mode, t)
        bat = _Telemetry.at(tv.battery, t)
        loss = _Telemetry.at(tv.loss, t)
        k = bisect.bisect_right(tv.heard, t)
        fs = _Telemetry.at(failsafe.get(name, []), t)
        sp = rec.sent[i]
        vehicles.append(
            {
                "name": name,
                "pos": _ne_alt(p) if known else None,
                "setpoint": [_r(sp[0]), _r(sp[1]), _r(-sp[2])] if rec.active[i] else None,
                "mode": mode[1] if mode else "–",
                "armed": mode[2] if mode else None,
                "battery_pct": _r(bat[1], 1) if bat and bat[1] is not None else None,
                "heard_age_s": _r(t - tv.heard[k - 1], 2) if k else None,
                "loss_pct": _r(loss[1], 2) if loss else None,
                "failsafe": fs[1] if fs else "flying",
            }
        )
    n_recent = int(np.searchsorted(tick_t, t, "right") - np.searchsorted(tick_t, t - 2.0, "left"))
    return {
        "type": "state",
        "t": _r(t, 2),
        "phase": "formation" if bool(np.any(rec.active)) else "-",
        "abort": None,
        "vehicles": vehicles,
        **swarm_fields(rec.state, rec.action, rec.k_coh, rec.k_rep, rec.leader),
        **pair_fields(names, rec.positions),
        "loop": {"rate_hz": _r((n_recent - 1) / 2.0, 1), "target_hz": _target_hz(tick_t)},
    }


def _target_hz(tick_t: np.ndarray) -> float | None:
    if len(tick_t) < 2:
        return None
    return _r(1.0 / float(np.median(np.diff(tick_t))), 1)


def _events(
    fl: Flight, log: list[tuple[float, str, str]], offset: float, tel: dict[str, _Telemetry]
) -> tuple[list[dict[str, Any]], dict[str, list[tuple[float, str]]]]:
    failsafes = set((fl.summary or {}).get("failsafes", []))
    events: list[dict[str, Any]] = []
    status: dict[str, list[tuple[float, str]]] = defaultdict(list)
    for t_wall, who, text in log:
        t = t_wall - offset
        if text.startswith("STATUSTEXT "):
            events.append(
                {
                    "t": _r(t, 2),
                    "who": who,
                    "kind": "statustext",
                    "text": text.removeprefix("STATUSTEXT "),
                }
            )
            continue
        m = _FAILSAFE.match(text)
        if m:
            status[m.group(1)].append((t, _STATUS_OF[m.group(2)]))
        kind = "failsafe" if text in failsafes or m else "note"
        events.append({"t": _r(t, 2), "who": who, "kind": kind, "text": text})
    for name, tv in tel.items():
        for (_, m0, a0), (t, m1, a1) in zip(tv.mode, tv.mode[1:], strict=False):
            if m0 != m1:
                events.append(
                    {"t": _r(t, 2), "who": name, "kind": "mode", "text": f"mode {m0} -> {m1}"}
                )
            if a0 != a1:
                events.append(
                    {
                        "t": _r(t, 2),
                        "who": name,
                        "kind": "mode",
                        "text": "armed" if a1 else "disarmed",
                    }
                )
    events.sort(key=lambda e: e["t"] if e["t"] is not None else -np.inf)
    for i, e in enumerate(events):
        e["id"] = i + 1
    return events, status
