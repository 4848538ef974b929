"""Replay tells the truth: a bad log or option is one line naming it (exit 2, no figures), every
time is on one time base, every figure spans the same time range, events are coloured by kind."""

from __future__ import annotations

import json
import os
import struct
import subprocess
import sys
from pathlib import Path
from typing import Any

import matplotlib.pyplot as plt
import numpy as np
import pytest
from hypothesis import example, given, settings
from hypothesis import strategies as st
from matplotlib.colors import to_rgba
from matplotlib.lines import Line2D

from gcs.mission.failsafe import Action
from gcs.record import plots
from gcs.record import replay as rp_mod
from gcs.record.controller_log import ControllerLogWriter
from gcs.record.controller_metrics import ReplayParams
from gcs.record.event_kinds import FAILSAFE, PHASE, RECOVERED, SAFETY, STYLE, event_kind
from gcs.record.timebase import FIRST_RECORD_LABEL, FLIGHT_LABEL, match_offset
from tests.test_record_helpers import (
    FLIGHT_T0,
    encoder,
    heartbeat,
    replay_cli,
    synthetic_flight,
)

MISSION = Path(__file__).parent.parent / "mission_configs" / "missions" / "indoor-px4.yaml"
T_WALL0 = 1_765_000_000.0  # synthetic_flight's wall clock at its first tick
EVENT_T = FLIGHT_T0 + 6.6  # the synthetic flight's geofence event, on the flight clock


# -- bad logs: one or two lines naming the file, exit 2, no figure -------------------------------


def _random_tlog(tmp: Path) -> tuple[Path, Path, str]:
    p = tmp / "x.tlog"
    p.write_bytes(np.random.default_rng(7).bytes(4000))
    return p, p, "no MAVLink message in 4000 bytes"


def _empty_tlog(tmp: Path) -> tuple[Path, Path, str]:
    p = tmp / "empty.tlog"
    p.write_bytes(b"")
    return p, p, "empty file"


def _empty_folder(tmp: Path) -> tuple[Path, Path, str]:
    p = tmp / "flight"
    p.mkdir()
    return p, p, "neither mavlink.tlog nor controller.log"


def _foreign_folder(tmp: Path) -> tuple[Path, Path, str]:
    p = tmp / "holiday"
    p.mkdir()
    (p / "notes.txt").write_text("not a flight\n")
    (p / "photo.jpg").write_bytes(b"\xff\xd8\xff\xe0" + bytes(100))
    return p, p, "neither mavlink.tlog nor controller.log"


def _garbage_folder(tmp: Path) -> tuple[Path, Path, str]:
    p = tmp / "garbage"
    p.mkdir()
    (p / "mavlink.tlog").write_bytes(np.random.default_rng(8).bytes(3000))
    (p / "controller.log").write_bytes(np.random.default_rng(9).bytes(500))
    return p, p / "mavlink.tlog", "no MAVLink message in 3000 bytes"


def _garbage_controller_log_only(tmp: Path) -> tuple[Path, Path, str]:
    p = tmp / "torn"
    p.mkdir()
    (p / "controller.log").write_bytes(b"\x00garbage" * 10)
    return p, p / "controller.log", "not a controller log"


def _nothing_recorded(tmp: Path) -> tuple[Path, Path, str]:
    """A flight that never connected: an empty tlog and a controller log with no tick."""
    p = tmp / "never-connected"
    p.mkdir()
    (p / "mavlink.tlog").write_bytes(b"")
    ControllerLogWriter(p / "controller.log", ["alpha", "bravo"]).close()
    return p, p / "mavlink.tlog", "controller.log has no tick"


def _ground_only(tmp: Path) -> tuple[Path, Path, str]:
    """Only a ground station's heartbeats: no vehicle was ever heard."""
    p = tmp / "dead-links.tlog"
    gcs = encoder(255, 190)
    p.write_bytes(
        b"".join(
            struct.pack(">Q", int((T_WALL0 + k) * 1e6)) + heartbeat(gcs, True) for k in range(5)
        )
    )
    return p, p, "none from a vehicle"


BAD_LOGS = [
    _random_tlog,
    _empty_tlog,
    _empty_folder,
    _foreign_folder,
    _garbage_folder,
    _garbage_controller_log_only,
    _nothing_recorded,
    _ground_only,
]


@pytest.mark.filterwarnings("error")
@pytest.mark.parametrize("make", BAD_LOGS, ids=lambda f: f.__name__.strip("_"))
def test_a_bad_log_is_one_line_naming_it(
    make: Any, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    path, named, why = make(tmp_path)
    out = tmp_path / "figures"
    assert replay_cli(["replay", str(path), "--out", str(out), "--animate"]) == 2
    cap = capsys.readouterr()
    lines = cap.err.strip().splitlines()
    assert 1 <= len(lines) <= 2, cap.err
    assert str(named) in lines[0] and why in cap.err
    assert "Traceback" not in cap.err + cap.out
    assert not out.exists()
    assert not list(tmp_path.rglob("*.png")) and not list(tmp_path.rglob("metrics.json"))


def test_the_console_stays_clean(tmp_path: Path) -> None:
    """As an operator runs it: no warning or traceback on stderr, bad log or good flight."""
    bad, _, _ = _random_tlog(tmp_path)
    folder = tmp_path / "flight"
    folder.mkdir()
    synthetic_flight(folder, MISSION, duration=4.0)
    env = {**os.environ, "MAVLINK20": "1"}

    def replay(path: Path) -> subprocess.CompletedProcess[str]:
        return subprocess.run(
            [sys.executable, "-m", "gcs.cli", "replay", str(path), "--animate", "--frames", "5"],
            capture_output=True,
            text=True,
            env=env,
            timeout=300,
        )

    r = replay(bad)
    assert r.returncode == 2
    assert r.stderr.strip() == f"gcs replay: {bad}: no MAVLink message in 4000 bytes " + (
        "(not a telemetry log?)"
    )
    r = replay(folder)
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert "times: seconds on the flight clock" in r.stdout
    r = replay(folder / "mavlink.tlog")  # no mission: no world, the GIF fixes its own limits
    assert r.returncode == 0, r.stderr
    assert r.stderr == ""
    assert "times: seconds since the first record" in r.stdout


@pytest.fixture
def flight(tmp_path: Path) -> Path:
    folder = tmp_path / "flight"
    folder.mkdir()
    synthetic_flight(folder, MISSION, duration=4.0)
    return folder


@pytest.mark.parametrize(
    "argv",
    [
        ["--frames", "0"],
        ["--frames", "1"],
        ["--frames", "-5"],
        ["--frames", "1000000"],
        ["--d0", "0"],
        ["--d0=-1"],
        ["--d0", "nan"],
        ["--d0", "inf"],
        ["--hard-min", "0"],
        ["--hard-min=-0.5"],
        ["--hard-min", "nan"],
    ],
)
def test_an_impossible_option_is_one_line_naming_it(
    argv: list[str], flight: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    assert replay_cli(["replay", str(flight), "--animate", *argv]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1
    assert err.startswith(f"gcs replay: {argv[0].split('=')[0]}: must be")
    assert not (flight / "replay").exists()


def test_the_smallest_animation_is_written(flight: Path) -> None:
    assert replay_cli(["replay", str(flight), "--animate", "--frames", "2"]) == 0
    assert (flight / "replay" / "top_view.gif").is_file()


# -- one time base --------------------------------------------------------------------------------


def _capture_time_axes(monkeypatch: pytest.MonkeyPatch) -> dict[str, list[Any]]:
    """Each figure's time axes (everything but top views) as it is saved."""
    seen: dict[str, list[Any]] = {}
    real = plots._save

    def save(fig: plt.Figure, path: Path, bottom: float = 0.0) -> Path:
        seen[path.name] = [ax for ax in fig.axes if ax.get_xlabel() not in ("east (m)",)]
        seen[path.name + ":xlim"] = [ax.get_xlim() for ax in seen[path.name]]
        return real(fig, path, bottom)

    monkeypatch.setattr(plots, "_save", save)
    return seen


@pytest.mark.parametrize("record_offset", [True, False], ids=["recorded", "matched"])
def test_an_event_is_at_one_time_in_every_log_and_figure(
    record_offset: bool, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    """The geofence event at flight time EVENT_T is in the controller log (flight clock), the tlog
    and events.log (UNIX time); replay shows it at EVENT_T everywhere, with the offset recorded
    in the controller log or, for an older log, found from the event both logs hold."""
    folder = tmp_path / "flight"
    folder.mkdir()
    synthetic_flight(folder, MISSION, record_offset=record_offset)
    fl = rp_mod.load_flight(folder)
    rp = rp_mod.analyse(fl, ReplayParams())
    m = rp_mod.metrics_dict(rp)
    tb = m["time_base"]
    assert tb["aligned"] and tb["label"] == FLIGHT_LABEL
    assert tb["unix_offset_s"] == pytest.approx(T_WALL0 - FLIGHT_T0, abs=1e-3)
    assert ("clock offset" in tb["description"]) is record_offset
    assert [e["t_s"] for e in m["controller"]["events"]] == [pytest.approx(EVENT_T, abs=1e-3)]
    assert [s["t_s"] for s in m["vehicles"]["alpha"]["statustext"]] == [
        pytest.approx(EVENT_T, abs=1e-3)
    ]
    logged = [e for e in m["events"] if "eofence" in e["event"]]
    assert len(logged) == 2 and all(e["t_s"] == pytest.approx(EVENT_T, abs=2e-3) for e in logged)
    assert [t for t, *_ in rp.data.events] == [pytest.approx(EVENT_T, abs=2e-3)] * 2

    # Telemetry and controller series start together: the first tick and its tlog records.
    d = rp.data
    assert d.speeds["alpha"].t[0] == pytest.approx(d.trajectories["alpha"].t[0], abs=0.01)
    assert d.trajectories["alpha"].t[0] == pytest.approx(FLIGHT_T0)
    lo, hi = d.t_range or (np.nan, np.nan)
    assert tb["range_s"] == [pytest.approx(lo, abs=1e-3), pytest.approx(hi, abs=1e-3)]
    for group in (d.trajectories, d.speeds, d.battery_v, d.distances):
        for s in group.values():
            assert lo <= s.t.min() and s.t.max() <= hi

    seen = _capture_time_axes(monkeypatch)
    files = rp_mod.write_figures(rp, tmp_path / "figs")
    assert {f.name for f in files} >= {"distances.png", "timeline.png", "speed_battery.png"}
    limits = {
        xl
        for name in ("distances.png", "timeline.png", "speed_battery.png")
        for xl in seen[name + ":xlim"]
    }
    assert len(limits) == 1, limits  # every time axis of every figure: one range
    (x0, x1) = limits.pop()
    assert x0 <= lo and hi <= x1 and x0 < EVENT_T < x1
    labels = {
        ax.get_xlabel() for name in ("distances.png", "speed_battery.png") for ax in seen[name]
    }
    assert FLIGHT_LABEL in labels


def test_a_folder_without_controller_log_aligns_by_its_summary(tmp_path: Path) -> None:
    """summary.json keeps the runner's notes on the flight clock; events.log has them in UNIX time."""
    folder = tmp_path / "flight"
    folder.mkdir()
    synthetic_flight(folder, MISSION)
    (folder / "controller.log").unlink()
    (folder / "summary.json").write_text(
        json.dumps({"events": [f"[{EVENT_T:7.2f}] geofence breach: alpha stopped"]})
    )
    m = rp_mod.metrics_dict(rp_mod.analyse(rp_mod.load_flight(folder), ReplayParams()))
    assert m["time_base"]["aligned"] and "summary.json" in m["time_base"]["description"]
    assert m["vehicles"]["alpha"]["statustext"][0]["t_s"] == pytest.approx(EVENT_T, abs=0.01)


def test_logs_with_nothing_in_common_say_they_are_not_aligned(tmp_path: Path) -> None:
    folder = tmp_path / "flight"
    folder.mkdir()
    synthetic_flight(folder, MISSION, record_offset=False)
    (folder / "events.log").unlink()
    rp = rp_mod.analyse(rp_mod.load_flight(folder), ReplayParams())
    m = rp_mod.metrics_dict(rp)
    assert not m["time_base"]["aligned"]
    assert any("NOT ALIGNED" in n for n in m["notes"])
    # The tlog on its own first record, the controller on the flight clock: said, not hidden.
    assert m["vehicles"]["alpha"]["statustext"][0]["t_s"] == pytest.approx(6.6, abs=1e-3)
    assert m["controller"]["events"][0]["t_s"] == pytest.approx(EVENT_T, abs=1e-3)
    assert "NOT ALIGNED" in rp_mod.render_text(rp, m)


def test_a_bare_tlog_counts_from_its_first_record(flight: Path) -> None:
    rp = rp_mod.analyse(rp_mod.load_flight(flight / "mavlink.tlog"), ReplayParams())
    m = rp_mod.metrics_dict(rp)
    assert m["time_base"]["label"] == FIRST_RECORD_LABEL
    assert m["time_base"]["range_s"][0] == pytest.approx(0.0)
    assert rp.data.t_range is not None and rp.data.t_range[0] == pytest.approx(0.0)


@settings(max_examples=60, deadline=None)
@given(
    offset=st.floats(0, 2e9, allow_nan=False),
    times=st.lists(st.floats(0, 1e4, allow_nan=False), min_size=1, max_size=12),
    lag=st.lists(st.floats(0, 1e-3), min_size=12, max_size=12),
    others=st.lists(st.floats(0, 2e9, allow_nan=False), max_size=5),
)
@example(offset=0.0, times=[1.0, 1.0], lag=[0.0] * 12, others=[])
def test_matching_events_recovers_the_offset(
    offset: float, times: list[float], lag: list[float], others: list[float]
) -> None:
    """Each event written up to 1 ms after it happened, unrelated lines around: the offset is
    found to within that lag; repeated texts pair in order."""
    flight = [(t, f"event {i % 3}") for i, t in enumerate(sorted(times))]
    unix = [(t + offset + lag[i], text) for i, (t, text) in enumerate(flight)]
    unix += [(u, "someone else's line") for u in others]
    found = match_offset(flight, sorted(unix))
    assert found is not None and found[1] == len(flight)
    assert offset - 1e-6 <= found[0] <= offset + 1e-3 + 1e-6  # 1e-6: rounding at 2e9 s


# -- event colours ----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("text", "kind"),
    [
        ("formed up (spread 0.66 m): leader migrating", PHASE),
        ("alpha: armed", PHASE),
        ("all at 1.2 m", PHASE),
        ("path flown: the swarm has arrived", PHASE),
        ("alpha: landing (mission end)", PHASE),
        ("all landed", PHASE),
        ("preflight passed: alpha, bravo", PHASE),
        ("STATUSTEXT INFO: Armed", PHASE),
        ("bravo: landing (low battery: 3% < 20%)", FAILSAFE),
        ("alpha: landing (abort)", FAILSAFE),
        ("mission failed: MissionFailed: takeoff; landing every vehicle", FAILSAFE),
        ("not landed within 40.0 s: alpha", FAILSAFE),
        ("alpha: LAND not confirmed (timeout); retrying", FAILSAFE),
        ("bravo: TAKEN OVER: left OFFBOARD for POSCTL, not asked by the GCS (at 14.2 s)", FAILSAFE),
        ("STATUSTEXT CRITICAL: Failsafe: battery low", FAILSAFE),
        ("geofence breach: alpha stopped", SAFETY),
        ("separation below 0.45 m: bravo-charlie closing motion stopped", SAFETY),
        ("alpha: arm temporarily rejected; trying again", SAFETY),
        ("STATUSTEXT WARNING: Geofence margin", SAFETY),
    ],
)
def test_event_kinds(text: str, kind: str) -> None:
    assert event_kind(text) == kind


@pytest.mark.parametrize("action", list(Action))
def test_every_failsafe_decision_is_red_and_a_resume_green(action: Action) -> None:
    text = (
        f"charlie: {action.value.upper()}: link lost: nothing heard for 2.0 s"  # the runner's note
    )
    assert event_kind(text) == (RECOVERED if action is Action.RESUME else FAILSAFE)


def test_the_timeline_colours_formed_up_apart_from_a_failsafe(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    folder = tmp_path / "flight"
    folder.mkdir()
    synthetic_flight(folder, MISSION)
    with open(folder / "events.log", "a", encoding="utf-8") as f:
        for t, text in (
            (101.0, "formed up (spread 0.66 m): leader migrating"),
            (110.0, "alpha: LAND: low battery: 3% < 20%"),
        ):
            f.write(f"{T_WALL0 + t - FLIGHT_T0:.6f} gcs {text}\n")
    rp = rp_mod.analyse(rp_mod.load_flight(folder), ReplayParams())
    seen = _capture_time_axes(monkeypatch)
    plots.plot_timeline(rp.data, tmp_path / "timeline.png")
    events_ax = seen["timeline.png"][0]
    marks = {
        round(float(ln.get_xdata()[0]), 3): ln.get_color()
        for ln in events_ax.get_lines()
        if len(set(np.asarray(ln.get_xdata(), float))) == 1
    }
    assert to_rgba(marks[101.0]) == to_rgba(STYLE[PHASE][0])
    assert to_rgba(marks[110.0]) == to_rgba(STYLE[FAILSAFE][0])
    assert to_rgba(marks[round(EVENT_T, 3)]) == to_rgba(STYLE[SAFETY][0])
    legend = [t.get_text() for t in seen["timeline.png"][0].figure.legends[0].get_texts()]
    assert legend == [STYLE[k][1] for k in (FAILSAFE, SAFETY, PHASE)]
    assert all(
        isinstance(h, Line2D) for h in seen["timeline.png"][0].figure.legends[0].legend_handles
    )


@pytest.mark.filterwarnings("error")
def test_a_vehicle_heard_without_positions_gives_figures_that_say_so(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    """Heartbeats only (a vehicle that never got a position): metrics, and figures that say what
    is missing, with no warning (an empty legend was one)."""
    p = tmp_path / "heartbeats.tlog"
    mav = encoder(1)
    p.write_bytes(
        b"".join(struct.pack(">Q", int((T_WALL0 + k) * 1e6)) + heartbeat(mav) for k in range(5))
    )
    assert replay_cli(["replay", str(p), "--animate"]) == 0
    cap = capsys.readouterr()
    assert cap.err == "" and "sys1 (sysid 1)" in cap.out
    figs = tmp_path / "heartbeats-replay"
    assert {f.name for f in figs.glob("*.png")} == {
        "top_view.png",
        "distances.png",
        "speed_battery.png",
    }


def test_replay_measures_against_what_the_flight_enforced(tmp_path: Path) -> None:
    """A mission that leaves the thresholds out flew with the mission's defaults; replay
    measures against those, not against replay's own defaults for a bare log."""
    from gcs.config.mission import load_mission
    from gcs.config.safety import SafetyParams
    from gcs.record.replay import Flight, resolve_params
    from tests.flight_helpers import mission_variant

    mission = load_mission(mission_variant(tmp_path))
    fl = Flight(source=tmp_path, mission=mission)
    params = resolve_params(fl)
    assert params.hard_min == mission.safety.min_separation == SafetyParams().min_separation
    assert params.d0 == mission.controller_params().boids.d0
    assert resolve_params(fl, d0=2.5, hard_min=0.7) == type(params)(d0=2.5, hard_min=0.7)


def test_a_recorded_non_finite_pose_is_no_position() -> None:
    """NaN or inf in a recorded LOCAL_POSITION_NED (a faulty or hostile sender) is left out of
    the track, so separations stay finite and no warning reaches the console."""
    import warnings

    from gcs.record.tlog_metrics import SourceTrack, pair_distances

    a, b = SourceTrack(sysid=1), SourceTrack(sysid=2)
    for k in range(20):
        t = 0.1 * k
        bad = k in (5, 6)
        a.pose_t.append(t)
        a.pose.append((float("nan") if bad else 0.0, float("inf") if bad else 0.0, -1, 0, 0, 0))
        b.pose_t.append(t)
        b.pose.append((2.0, 0.0, -1.0, 0.0, 0.0, 0.0))
    ta, pa, _ = a.poses()
    assert len(ta) == 18 and np.all(np.isfinite(pa))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        d = pair_distances({1: (ta, pa), 2: b.poses()[:2]})
    best = d.minimum()
    assert best is not None and best[0] == pytest.approx(2.0)
