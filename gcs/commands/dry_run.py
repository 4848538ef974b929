"""``gcs dry-run MISSION.yaml``: fly a mission against simulated vehicles (same code path as flying)."""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

from gcs.commands._args import positive_float
from gcs.config.mission import load_mission
from gcs.errors import UsageError
from gcs.mission.dry_run import dry_run
from gcs.mission.runner import RunOptions
from gcs.mission.summary import print_summary
from gcs.web.cli import add_web_argument, open_live_web


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "dry-run", help="fly a mission against simulated vehicles (the code path of gcs fly)"
    )
    p.add_argument("mission", type=Path, help="mission YAML")
    p.add_argument(
        "--speed", type=positive_float, default=1.0, help="simulated seconds per wall second"
    )
    p.add_argument("--flights", type=Path, default=Path("flights"), help="flight log folder")
    p.add_argument("--quiet", action="store_true", help="no live status view")
    add_web_argument(p, "the dry run")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not 0 < args.speed < math.inf:
        raise UsageError(f"--speed must be a positive number, got {args.speed:g}")
    from gcs.mission.status_view import live_status

    opts = RunOptions(
        flight_root=args.flights,
        status=None if args.quiet or not sys.stdout.isatty() else live_status,
    )
    mission = load_mission(args.mission)
    web = open_live_web(args.web, mission, opts)  # a bad --web stops here, before anything flies
    result = None
    try:
        result = dry_run(args.mission, speed=args.speed, options=opts, mission=mission)
    finally:
        if web is not None:
            web.finish(result.report if result is not None else None)
    print_summary(result.report)
    for ev in result.collisions:
        print(f"simulator: COLLISION {ev.vehicle}: {ev.text}", file=sys.stderr)
    return 0 if result.ok else 1
