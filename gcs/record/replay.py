"""``gcs replay``: read a flight folder or a bare tlog, print its metrics, write its figures.

A flight folder gives the full picture (tlog + controller log + mission world); a bare tlog,
ours or another ground station's with several vehicles, gives what telemetry alone can tell.
Every time printed or drawn is on one time base (``gcs.record.timebase``): seconds on the flight
clock for a flight folder, seconds since the first record for a bare tlog. A log with no
MAVLink message, or a folder with nothing recorded, is a RecordingError naming the file.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gcs.config.mission import MissionConfig
from gcs.geo import Geodetic, VehicleFrame
from gcs.record import folder_layout as layout
from gcs.record import timebase as tb_mod
from gcs.record.controller_log import ControllerLog, load_controller_log
from gcs.record.controller_metrics import (
    ControllerMetrics,
    ReplayParams,
    controller_metrics,
    pair_series,
)
from gcs.record.errors import RecordingError
from gcs.record.event_kinds import PHASE, event_kind, on_timeline
from gcs.record.flight_data import FlightData, Series
from gcs.record.records import TickRecord
from gcs.record.timebase import EventLine, TimeBase
from gcs.record.tlog import TlogScan, read_tlog_raw
from gcs.record.tlog_metrics import (
    PairDistances,
    SourceTrack,
    TlogAnalysis,
    analyse_tlog,
    pair_distances,
)
from spacetime.loader import ConfigError, read_yaml, validate_model
from spacetime.world import World


@dataclass
class Flight:
    """Whatever could be read of one flight; ``notes`` says what could not and why."""

    source: Path
    folder: Path | None = None
    tlog: Path | None = None
    controller: ControllerLog | None = None
    mission: MissionConfig | None = None
    world: World | None = None
    mission_raw: dict[str, Any] | None = None
    events: list[str] = field(default_factory=list)
    event_lines: list[EventLine] = field(default_factory=list)
    summary: dict[str, Any] | None = None
    notes: list[str] = field(default_factory=list)

    @property
    def title(self) -> str:
        if self.mission is not None:
            return self.mission.name
        name = (self.mission_raw or {}).get("name")
        return str(name) if name else self.source.name


def load_flight(path: str | Path) -> Flight:
    """Read a flight folder or a ``.tlog``; raises RecordingError if it is neither."""
    p = Path(path)
    if p.is_file():
        return Flight(source=p, tlog=p)
    if not p.is_dir():
        raise RecordingError(f"{p}: no such flight folder or tlog file")
    fl = Flight(source=p, folder=p)
    tlog = p / layout.TLOG_NAME
    fl.tlog = tlog if tlog.is_file() else None
    if fl.tlog is None:
        fl.notes.append(f"no {layout.TLOG_NAME} in the folder")
    ctl = p / layout.CONTROLLER_LOG_NAME
    if ctl.is_file():
        try:
            fl.controller = load_controller_log(ctl)
            if fl.controller.torn_bytes:
                fl.notes.append(
                    f"{ctl.name}: last {fl.controller.torn_bytes} bytes were cut short (crash?)"
                )
        except RecordingError as exc:
            if fl.tlog is None:  # nothing else to replay: this is the error
                raise RecordingError(f"{exc}; and no {layout.TLOG_NAME} in the folder") from None
            fl.notes.append(str(exc))
    if fl.tlog is None and fl.controller is None:
        raise RecordingError(
            f"{p}: neither {layout.TLOG_NAME} nor {layout.CONTROLLER_LOG_NAME} in this folder"
        )
    _load_mission(fl, p / layout.MISSION_NAME)
    events = p / layout.EVENTS_NAME
    if events.is_file():
        fl.events = events.read_text(encoding="utf-8", errors="replace").splitlines()
        fl.event_lines = tb_mod.parse_events_log(fl.events)
    summary = p / layout.SUMMARY_JSON
    if summary.is_file():
        try:
            fl.summary = json.loads(summary.read_text(encoding="utf-8"))
        except ValueError as exc:
            fl.notes.append(f"{summary.name}: not valid JSON ({exc})")
    return fl


def _load_mission(fl: Flight, path: Path) -> None:
    if not path.is_file():
        fl.notes.append(f"no {path.name}: obstacles and walls unknown")
        return
    try:
        data = read_yaml(path)
    except ConfigError as exc:
        fl.notes.append(str(exc))
        return
    fl.mission_raw = data
    # The Q-table named in the mission lives beside the original mission file; the flight
    # folder holds its copy.
    qt = path.parent / layout.QTABLE_NAME
    dq = path.parent / layout.DQN_NAME
    data = {
        **data,
        "qtable": str(qt.resolve()) if qt.is_file() else None,
        "dqn": str(dq.resolve()) if dq.is_file() else None,
    }
    # The copy's signing secrets are redacted, and replay has no use for signing anyway.
    data.pop("signing", None)
    try:
        fl.mission = validate_model(MissionConfig, data, str(path), base_dir=path.parent)
        fl.world = fl.mission.world
        return
    except ConfigError as exc:
        fl.notes.append(f"{path.name}: mission not fully readable, using its world only ({exc})")
    try:
        fl.world = validate_model(World, data.get("world", {}), f"{path}: world")
    except ConfigError as exc:
        fl.notes.append(str(exc))


def find_key(data: Any, names: tuple[str, ...]) -> float | None:
    """The first numeric value under any key in ``names``, searching the mapping depth-first."""
    if isinstance(data, dict):
        for k, v in data.items():
            if k in names and isinstance(v, int | float) and not isinstance(v, bool):
                return float(v)
        for v in data.values():
            found = find_key(v, names)
            if found is not None:
                return found
    elif isinstance(data, list):
        for v in data:
            found = find_key(v, names)
            if found is not None:
                return found
    return None


def resolve_params(
    fl: Flight, d0: float | None = None, hard_min: float | None = None
) -> ReplayParams:
    """Thresholds: the command line first, then the mission (as the flight applied it, with
    the mission's own defaults), then replay's defaults for a log without a mission."""
    if fl.mission is not None:
        # The values the flight enforced, defaults included (a mission that leaves
        # safety.min_separation out flew with SafetyParams' default, not replay's).
        flown = ReplayParams(
            d0=fl.mission.controller_params().boids.d0,
            hard_min=fl.mission.safety.min_separation,
        )
        return ReplayParams(
            d0=d0 if d0 is not None else flown.d0,
            hard_min=hard_min if hard_min is not None else flown.hard_min,
        )
    base = ReplayParams()
    raw = fl.mission_raw or {}
    return ReplayParams(
        d0=d0 if d0 is not None else (find_key(raw, ("d0",)) or base.d0),
        hard_min=hard_min
        if hard_min is not None
        else (find_key(raw, ("hard_min", "min_separation")) or base.hard_min),
    )


def vehicle_names(fl: Flight) -> dict[int, str]:
    """sysid -> vehicle name from the mission, when there is one."""
    if fl.mission is not None:
        return {v.sysid: name for name, v in fl.mission.vehicles.items()}
    out: dict[int, str] = {}
    vehicles = (fl.mission_raw or {}).get("vehicles")
    if isinstance(vehicles, dict):
        for name, v in vehicles.items():
            if isinstance(v, dict) and isinstance(v.get("sysid"), int):
                out[v["sysid"]] = str(name)
    return out


@dataclass
class Replay:
    """Everything replay computed for one flight."""

    flight: Flight
    params: ReplayParams
    tlog: TlogAnalysis | None
    scan: TlogScan | None
    names: dict[int, str]
    tlog_pairs: PairDistances | None
    controller: ControllerMetrics | None
    data: FlightData
    timebase: TimeBase

    def name(self, sysid: int) -> str:
        return self.names.get(sysid, f"sys{sysid}")


def tick_event_onsets(ticks: tuple[TickRecord, ...] | list[TickRecord]) -> list[tuple[float, str]]:
    """(flight time, text) of each controller event when it starts (ticks repeat held events).

    The same rule as the runner's, which notes each onset in events.log.
    """
    out: list[tuple[float, str]] = []
    active: set[str] = set()
    for r in ticks:
        out += [(r.t, e) for e in r.events if e not in active]
        active = set(r.events)
    return out


def resolve_timebase(fl: Flight, tlog_t0: float | None) -> TimeBase:
    """The time base of this flight's figures and text (see ``gcs.record.timebase``)."""
    ctl = fl.controller
    if ctl is not None and ctl.clock_offset_s is not None:
        nothing_to_align = fl.tlog is None and not fl.event_lines
        how = None if nothing_to_align else "by the clock offset in controller.log"
        return tb_mod.flight_clock(ctl.clock_offset_s, how)
    gcs_lines = [(e.t_unix, e.text) for e in fl.event_lines if e.who == "gcs"]
    if ctl is not None:
        found = tb_mod.match_offset(tick_event_onsets(ctl.ticks), gcs_lines)
        if found is not None:
            return tb_mod.flight_clock(
                found[0], f"by {found[1]} controller event(s) also in events.log"
            )
    found = tb_mod.match_offset(tb_mod.summary_events(fl.summary), gcs_lines)
    if found is not None:
        return tb_mod.flight_clock(
            found[0], f"by {found[1]} event(s) of summary.json also in events.log (to 0.01 s)"
        )
    firsts = [t for t in (tlog_t0, *(e.t_unix for e in fl.event_lines[:1])) if t is not None]
    if ctl is not None and ctl.ticks:
        if not firsts:
            return tb_mod.flight_clock(0.0, None)
        return tb_mod.unaligned(min(firsts))
    return tb_mod.first_record(min(firsts) if firsts else 0.0)


def _nothing_recorded(fl: Flight, scan: TlogScan | None, analysis: TlogAnalysis | None) -> None:
    """Raise RecordingError when there is nothing to replay: no message, or no vehicle."""
    if fl.controller is not None and fl.controller.ticks:
        return
    tlog = fl.tlog
    if tlog is None or scan is None or analysis is None:
        ctl = fl.source / layout.CONTROLLER_LOG_NAME
        raise RecordingError(f"{ctl}: no control tick recorded, and no {layout.TLOG_NAME}")
    size = tlog.stat().st_size
    where = f"; {layout.CONTROLLER_LOG_NAME} has no tick either" if fl.folder is not None else ""
    if size == 0:
        raise RecordingError(f"{tlog}: empty file, no MAVLink message recorded{where}")
    if analysis.records == 0:
        raise RecordingError(
            f"{tlog}: no MAVLink message in {size} bytes (not a telemetry log?){where}"
        )
    if not analysis.vehicles:
        ground = ", ".join(str(s) for s in sorted(analysis.sources)) or "none"
        raise RecordingError(
            f"{tlog}: {analysis.records} MAVLink messages, none from a vehicle "
            f"(only system id {ground}): no vehicle was heard{where}"
        )


def mission_frame_site(fl: Flight, analysis: TlogAnalysis | None) -> Geodetic | None:
    """Where to place GPS vehicles' local poses: the mission's outdoor site, or for a bare
    ``.tlog`` the first vehicle's own origin (so the swarm keeps its true layout)."""
    if fl.mission is not None:
        return fl.mission.site.origin if fl.mission.site.outdoor else None
    if analysis is None:
        return None
    for tr in analysis.vehicles.values():
        if tr.origin is not None:
            return Geodetic(*tr.origin)
    return None


def placed_poses(
    tr: SourceTrack, site: Geodetic | None
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``tr.poses()`` in the mission frame: through the vehicle's own origin when there is a
    site and the vehicle told its origin, else as recorded."""
    t, pos, vel = tr.poses()
    if site is None or tr.origin is None or not len(t):
        return t, pos, vel
    frame = VehicleFrame.between(Geodetic(*tr.origin), site)
    return t, frame.to_mission(pos), frame.velocity_to_mission(vel)


def analyse(fl: Flight, params: ReplayParams) -> Replay:
    """Metrics and figure data of ``fl``; RecordingError when it holds nothing to replay."""
    names = vehicle_names(fl)
    analysis = scan = pairs = None
    if fl.tlog is not None:
        scan = TlogScan()
        analysis = analyse_tlog(read_tlog_raw(fl.tlog, scan))
    _nothing_recorded(fl, scan, analysis)
    if fl.tlog is not None and scan is not None and analysis is not None:
        if analysis.records == 0:
            fl.notes.append(f"{fl.tlog.name}: no MAVLink message in it")
        if scan.truncated_bytes:
            fl.notes.append(f"tlog: last {scan.truncated_bytes} bytes were cut short (crash?)")
        if scan.bad_crc or scan.skipped_bytes:
            fl.notes.append(f"tlog: {scan.bad_crc} bad records, {scan.skipped_bytes} bytes skipped")
        streams = {}
        site = mission_frame_site(fl, analysis)
        for sysid, tr in analysis.vehicles.items():
            t, pos, _ = placed_poses(tr, site)
            streams[sysid] = (t, pos)
        pairs = pair_distances(streams)
    cm = None
    ctl = fl.controller
    if ctl is not None and ctl.ticks:
        alt = fl.mission.flight.altitude if fl.mission is not None else None
        cm = controller_metrics(list(ctl.ticks), ctl.vehicle_names, fl.world, params, alt)
    tb = resolve_timebase(fl, analysis.t0 if analysis is not None and analysis.records else None)
    if not tb.aligned:
        fl.notes.append(tb.description.removeprefix("times: "))
    rp = Replay(fl, params, analysis, scan, names, pairs, cm, FlightData(title=fl.title), tb)
    rp.data = build_flight_data(rp)
    return rp


def build_flight_data(rp: Replay) -> FlightData:
    fl = rp.flight
    tb = rp.timebase
    data = FlightData(
        title=fl.title,
        world=fl.world,
        d0=rp.params.d0,
        hard_min=rp.params.hard_min,
        time_label=tb.label,
    )
    if fl.mission is not None:
        data.altitude = fl.mission.flight.altitude
    a = rp.tlog
    t_tlog0 = tb.unix_offset
    if a is not None:
        site = mission_frame_site(fl, a)
        for sysid, tr in a.vehicles.items():
            name = rp.name(sysid)
            t, pos, vel = placed_poses(tr, site)
            if len(t):
                data.trajectories[name] = Series(t - t_tlog0, pos)
                data.speeds[name] = Series(t - t_tlog0, np.linalg.norm(vel, axis=1))
            if tr.battery_t:
                bt = np.array(tr.battery_t) - t_tlog0
                data.battery_v[name] = Series(bt, np.array(tr.battery_v))
                data.battery_pct[name] = Series(bt, np.array(tr.battery_pct))
    if rp.tlog_pairs is not None:
        pd = rp.tlog_pairs
        for p, (i, j) in enumerate(pd.pairs):
            label = f"{rp.name(pd.ids[i])}-{rp.name(pd.ids[j])}"
            data.distances[label] = Series(pd.t - t_tlog0, pd.distance[:, p])
    ctl = fl.controller
    if ctl is not None and ctl.ticks:
        ticks = list(ctl.ticks)
        cols = ctl.arrays()
        t = cols["t"] - tb.flight_offset
        # The controller's own view of the flight replaces telemetry for trajectories and
        # distances: it is what the decisions were made from.
        data.trajectories = {}
        data.distances = {}
        for i, name in enumerate(ctl.vehicle_names):
            act = cols["active"][:, i]
            data.trajectories[name] = Series(t[act], cols["positions"][act, i])
            if name not in data.speeds:
                data.speeds[name] = Series(
                    t[act], np.linalg.norm(cols["velocities"][act, i], axis=1)
                )
        _, pairs, d = pair_series(ticks)
        for p, (i, j) in enumerate(pairs):
            data.distances[f"{ctl.vehicle_names[i]}-{ctl.vehicle_names[j]}"] = Series(t, d[:, p])
        data.leader = Series(t, cols["leader"])
        data.state = Series(t, cols["state"])
        data.action = Series(t, cols["action"])
        data.gains = Series(t, np.column_stack([cols["k_coh"], cols["k_rep"]]))
    data.events = timeline_events(rp)
    data.t_range = data.span()
    return data


def all_events(rp: Replay) -> list[tuple[float, str, str, str]]:
    """(time, who, text, kind) of every events.log line and every controller event the runner
    did not note there, on the time base, in time order."""
    tb = rp.timebase
    out = [
        (tb.from_unix(e.t_unix), e.who, e.text, event_kind(e.text)) for e in rp.flight.event_lines
    ]
    noted = {text for _, who, text, _ in out if who == "gcs"}
    if rp.flight.controller is not None:
        out += [
            (tb.from_flight(t), "controller", e, event_kind(e))
            for t, e in tick_event_onsets(rp.flight.controller.ticks)
            if e not in noted
        ]
    return sorted(out, key=lambda ev: ev[0])


def timeline_events(rp: Replay) -> list[tuple[float, str, str, str]]:
    """The events worth a mark on the timeline: the ground's notes, the controller's events
    and STATUSTEXT of WARNING or worse."""
    return [ev for ev in all_events(rp) if ev[1] == "controller" or on_timeline(ev[1], ev[2])]


def _ms(x: float) -> float:
    return round(x * 1000.0, 1)


def metrics_dict(rp: Replay) -> dict[str, Any]:
    """The replay's numbers as a JSON-ready mapping (also printed)."""
    out: dict[str, Any] = {"source": str(rp.flight.source), "mission": rp.flight.title}
    out["thresholds"] = {"d0_m": rp.params.d0, "hard_min_m": rp.params.hard_min}
    tb = rp.timebase
    span = rp.data.t_range
    out["time_base"] = {
        "label": tb.label,
        "description": tb.description,
        "aligned": tb.aligned,
        "unix_offset_s": tb.unix_offset,
        "range_s": [round(span[0], 3), round(span[1], 3)] if span is not None else None,
    }
    a = rp.tlog
    if a is not None and rp.scan is not None:
        out["tlog"] = {
            "records": a.records,
            "duration_s": round(a.t1 - a.t0, 3) if a.records else 0.0,
            "truncated_bytes": rp.scan.truncated_bytes,
            "bad_records": rp.scan.bad_crc,
            "ground_sources": sorted(
                s for s, tr in a.sources.items() if not tr.is_vehicle and tr.received
            ),
        }
        vehicles: dict[str, Any] = {}
        for sysid, tr in a.vehicles.items():
            lat = tr.setpoint_latency()
            v: dict[str, Any] = {
                "sysid": sysid,
                "duration_s": round(tr.duration, 3),
                "messages": dict(sorted(tr.counts.items())),
                "received": tr.received,
                "lost": tr.lost,
                "link_loss_pct": round(100 * tr.loss_fraction, 2),
                "setpoints": len(tr.setpoint_t),
                "setpoint_rate_hz": round(tr.setpoint_rate(), 2),
            }
            if lat.size:
                v["setpoint_to_pose_ms"] = {
                    "mean": _ms(float(lat.mean())),
                    "p95": _ms(float(np.percentile(lat, 95))),
                    "max": _ms(float(lat.max())),
                }
            if tr.battery_t:
                volts = np.array(tr.battery_v)
                pct = np.array(tr.battery_pct)
                v["battery"] = {
                    "start_v": _round(volts[0]),
                    "end_v": _round(volts[-1]),
                    "min_v": _round(np.nanmin(volts)) if not np.all(np.isnan(volts)) else None,
                    "end_pct": _round(pct[-1]),
                }
            sources = tr.sources()
            if len(sources) > 1:
                v["duplicate_sysid_sources"] = len(sources)
                rp.flight.notes.append(
                    f"{rp.name(sysid)}: {len(sources)} sources send as sysid {sysid} at the same "
                    "time (their boot clocks differ): two vehicles share this system id, or "
                    "another process talks on this link; poses of the main one are used"
                )
            if tr.texts:
                v["statustext"] = [
                    {"t_s": round(tb.from_unix(t), 3), "severity": sev, "text": text}
                    for t, sev, text in tr.texts
                ]
            vehicles[rp.name(sysid)] = v
        out["vehicles"] = vehicles
        m = rp.tlog_pairs.minimum() if rp.tlog_pairs is not None else None
        if m is not None:
            out["telemetry_min_separation"] = {
                "m": round(m[0], 3),
                "t_s": round(tb.from_unix(m[1]), 3),
                "pair": f"{rp.name(m[2][0])}-{rp.name(m[2][1])}",
            }
    cm = rp.controller
    if cm is not None:
        t_first = tb.flight_offset
        onsets = tick_event_onsets(rp.flight.controller.ticks) if rp.flight.controller else []
        out["controller"] = {
            "ticks": cm.ticks,
            "duration_s": round(cm.duration, 3),
            "rate_hz": round(cm.rate_hz, 2),
            "min_separation_m": round(cm.min_separation, 4)
            if math.isfinite(cm.min_separation)
            else None,
            "min_separation_t_s": round(cm.min_separation_t - t_first, 3)
            if math.isfinite(cm.min_separation_t)
            else None,
            "min_separation_pair": "-".join(cm.min_separation_pair)
            if cm.min_separation_pair
            else None,
            "collisions": cm.collisions,
            "coverage_pct": round(100 * cm.coverage, 1) if cm.coverage is not None else None,
            "limited_setpoints_pct": {k: round(100 * v, 1) for k, v in cm.limited_fraction.items()},
            "decisions": [
                {
                    "t_s": round(s.t_start - t_first, 3),
                    "until_s": round(s.t_end - t_first, 3),
                    "state": f"S{s.state + 1}",
                    "action": f"A{s.action + 1}",
                }
                for s in cm.segments
            ],
            "events": [{"t_s": round(t - t_first, 3), "event": e} for t, e in onsets],
        }
    if rp.flight.events:
        out["events_log"] = rp.flight.events
    events = all_events(rp)
    if events:
        out["events"] = [
            {"t_s": round(t, 3), "who": who, "event": text, "kind": kind}
            for t, who, text, kind in events
        ]
    if rp.flight.notes:
        out["notes"] = rp.flight.notes
    return out


def _round(x: float) -> float | None:
    return None if not math.isfinite(float(x)) else round(float(x), 3)


def render_text(rp: Replay, metrics: dict[str, Any]) -> str:
    """The operator's view: summary first, then per-vehicle link figures, then the controller."""
    lines = [f"flight: {metrics['mission']}  ({metrics['source']})"]
    if rp.flight.summary:
        lines.append("recorded summary:")
        shown = layout.format_summary(_shorten(rp.flight.summary))
        lines += ["  " + ln for ln in shown.rstrip("\n").splitlines()]
    th = metrics["thresholds"]
    lines.append(f"thresholds: d0 {th['d0_m']:g} m, hard minimum {th['hard_min_m']:g} m")
    lines.append(metrics["time_base"]["description"])
    tl = metrics.get("tlog")
    if tl:
        lines.append(f"tlog: {tl['records']} messages over {tl['duration_s']:.1f} s")
        for name, v in metrics.get("vehicles", {}).items():
            lat = v.get("setpoint_to_pose_ms")
            lat_s = (
                f", setpoint->pose {lat['mean']:.0f}/{lat['p95']:.0f}/{lat['max']:.0f} ms mean/p95/max"
                if lat
                else ""
            )
            lines.append(
                f"  {name} (sysid {v['sysid']}): {v['duration_s']:.1f} s, {v['received']} msgs, "
                f"link loss {v['link_loss_pct']:.2f}% ({v['lost']} lost), "
                f"setpoints {v['setpoint_rate_hz']:.1f}/s{lat_s}"
            )
            lines.append("    " + ", ".join(f"{k} {n}" for k, n in v["messages"].items()))
            b = v.get("battery")
            if b:
                lines.append(
                    f"    battery {b['start_v']} V -> {b['end_v']} V, {b['end_pct']}% left"
                )
            for s in v.get("statustext", []):
                lines.append(f"    [{s['t_s']:8.2f} s] {s['severity']}: {s['text']}")
        ms = metrics.get("telemetry_min_separation")
        if ms:
            lines.append(
                f"  min separation (telemetry): {ms['m']:.3f} m, {ms['pair']} at {ms['t_s']:.1f} s"
            )
    c = metrics.get("controller")
    if c:
        lines.append(
            f"controller: {c['ticks']} ticks over {c['duration_s']:.1f} s ({c['rate_hz']:.1f} Hz)"
        )
        if c["min_separation_m"] is not None:
            lines.append(
                f"  min separation: {c['min_separation_m']:.3f} m, {c['min_separation_pair']} "
                f"at {c['min_separation_t_s']:.1f} s"
            )
        lines.append("  collisions: " + ", ".join(f"{k} {v}" for k, v in c["collisions"].items()))
        if c["coverage_pct"] is not None:
            lines.append(f"  coverage: {c['coverage_pct']:.1f}% of the free arena")
        lines.append(
            "  setpoints limited: "
            + ", ".join(f"{k} {v:.1f}%" for k, v in c["limited_setpoints_pct"].items())
        )
        lines.append(f"  decisions ({len(c['decisions'])} segments):")
        for d in c["decisions"][:30]:
            lines.append(f"    {d['t_s']:8.2f} - {d['until_s']:8.2f} s  {d['state']} {d['action']}")
        if len(c["decisions"]) > 30:
            lines.append(f"    ... {len(c['decisions']) - 30} more")
    # STATUSTEXT is listed per vehicle above when the tlog was read.
    events = [
        e
        for e in metrics.get("events", [])
        if not (tl and e["event"].startswith("STATUSTEXT ") and e["who"] != "gcs")
    ]
    if events:
        lines.append(f"events ({len(events)}):")
    for e in events[:60]:
        tag = "" if e["kind"] == PHASE else f" [{e['kind']}]"
        lines.append(f"  [{e['t_s']:8.2f} s] {e['who']}: {e['event']}{tag}")
    if len(events) > 60:
        lines.append(f"  ... {len(events) - 60} more events (all in metrics.json)")
    for note in metrics.get("notes", []):
        lines.append(f"note: {note}")
    return "\n".join(lines)


def _shorten(value: Any, limit: int = 12) -> Any:
    """``value`` with every list cut to ``limit`` items (the full lists stay in summary.json)."""
    if isinstance(value, dict):
        return {k: _shorten(v, limit) for k, v in value.items()}
    if isinstance(value, list):
        more = [f"... {len(value) - limit} more"] if len(value) > limit else []
        return [_shorten(v, limit) for v in value[:limit]] + more
    return value


def default_out_dir(fl: Flight) -> Path:
    if fl.folder is not None:
        return fl.folder / "replay"
    return fl.source.with_name(fl.source.stem + "-replay")


def write_figures(
    rp: Replay, out_dir: Path, animate: bool = False, frames: int = 150
) -> list[Path]:
    """Write the PNG figures (and the GIF with ``animate``); returns the files written."""
    from gcs.record import plots

    d = rp.data
    out = [
        plots.plot_top_view(d, out_dir / "top_view.png"),
        plots.plot_distances(d, out_dir / "distances.png"),
    ]
    tl = plots.plot_timeline(d, out_dir / "timeline.png")
    if tl is not None:
        out.append(tl)
    out.append(plots.plot_speed_battery(d, out_dir / "speed_battery.png"))
    if animate:
        from gcs.record.animate import write_animation

        gif = write_animation(d, out_dir / "top_view.gif", max_frames=frames)
        if gif is not None:
            out.append(gif)
    return out


def headline(path: str | Path, params: ReplayParams | None = None) -> dict[str, Any]:
    """The few numbers a flight summary carries, computed from the folder's logs."""
    fl = load_flight(path)
    rp = analyse(fl, params if params is not None else resolve_params(fl))
    m = metrics_dict(rp)
    out: dict[str, Any] = {}
    if "tlog" in m:
        out["tlog_messages"] = m["tlog"]["records"]
        out["duration_s"] = m["tlog"]["duration_s"]
        out["link"] = {
            name: {
                "loss_pct": v["link_loss_pct"],
                "setpoint_rate_hz": v["setpoint_rate_hz"],
                "battery_end_pct": v.get("battery", {}).get("end_pct"),
            }
            for name, v in m.get("vehicles", {}).items()
        }
    c = m.get("controller")
    if c:
        out["ticks"] = c["ticks"]
        out["min_separation_m"] = c["min_separation_m"]
        out["collisions"] = c["collisions"]
        out["coverage_pct"] = c["coverage_pct"]
        out["controller_events"] = len(c["events"])
        out["decisions"] = len(c["decisions"])
    return out
