"""``gcs fly MISSION.yaml``: fly real vehicles. Shows the plan, asks, preflights, flies, lands."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from gcs.config.mission import MissionConfig, load_mission
from gcs.mission.runner import MissionRunner, RunOptions
from gcs.mission.summary import print_summary
from gcs.record.errors import RecordingError
from gcs.web.cli import add_web_argument, open_live_web
from spacetime import event_loop
from spacetime.clock import RealClock
from spacetime.loader import ConfigError


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser("fly", help="fly a mission with real vehicles")
    p.add_argument("mission", type=Path, help="mission YAML")
    p.add_argument("--yes", action="store_true", help="do not ask for confirmation")
    p.add_argument("--flights", type=Path, default=Path("flights"), help="flight log folder")
    p.add_argument("--quiet", action="store_true", help="no live status view")
    add_web_argument(p, "the flight")
    p.set_defaults(func=run)


def plan_table(mission: MissionConfig) -> Table:
    """What the flight will do, for the operator to confirm."""
    wps = np.array(mission.world.path.waypoints, dtype=float)
    length = float(np.linalg.norm(np.diff(wps, axis=0), axis=1).sum()) if len(wps) > 1 else 0.0
    f = mission.flight
    t = Table(
        title=(
            f"{mission.name}: take off to {f.altitude} m, fly {length:.1f} m of path at "
            f"{mission.world.path.speed} m/s, land; control at {f.rate_hz:g} Hz; "
            f"{_policy_words(mission)}; "
            f"{_site_words(mission)}"
        )
    )
    for col in ("vehicle", "autopilot", "sysid", "link", "start [n, e]"):
        t.add_column(col)
    for name, v in mission.vehicles.items():
        n, e = mission.start_ne(name)
        t.add_row(name, v.autopilot, str(v.sysid), v.link, f"[{n:.2f}, {e:.2f}]")
    return t


def _site_words(mission: MissionConfig) -> str:
    s = mission.site
    if not s.outdoor or s.origin is None:
        return "indoor site (the vehicles' local frame is the mission frame)"
    return f"outdoor site at {s.lat_deg:.7f}, {s.lon_deg:.7f}, {s.alt_amsl_m:g} m AMSL"


def run(args: argparse.Namespace) -> int:
    console = Console()
    try:
        mission = load_mission(args.mission)
    except ConfigError as exc:
        print(f"gcs fly: {exc}", file=sys.stderr)
        return 2
    console.print(plan_table(mission))
    console.print(
        "Preflight (connection, position, battery, geofence, parameter audit) runs before arming."
    )
    if not args.yes:
        if not sys.stdin.isatty():
            print(
                "gcs fly: not a terminal; pass --yes to fly without confirmation", file=sys.stderr
            )
            return 2
        answer = input("Fly these vehicles? Type 'fly' to confirm: ").strip().lower()
        if answer != "fly":
            print("not flying")
            return 1
    from gcs.mission.status_view import live_status

    opts = RunOptions(
        flight_root=args.flights,
        status=None if args.quiet or not sys.stdout.isatty() else live_status,
    )
    web = open_live_web(args.web, mission, opts)  # a taken address stops here, before linking
    report = None
    try:
        report = event_loop.run(MissionRunner(mission, args.mission, RealClock(), opts).run())
    except (ConfigError, RecordingError) as exc:
        print(f"gcs fly: {exc}", file=sys.stderr)
        return 2
    finally:
        if web is not None:
            web.finish(report)
    print_summary(report, console)
    return 0 if report.ok else 1


def _policy_words(mission: MissionConfig) -> str:
    """What chooses the gains: the Q-table, the DQN network, or nothing (fixed gains)."""
    if mission.dqn:
        return f"DQN network {Path(mission.dqn).name}"
    return f"Q-table {Path(mission.qtable).name if mission.qtable else 'none (fixed gains)'}"
