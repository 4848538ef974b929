"""``gcs dry-run MISSION.yaml``: fly a mission against simulated vehicles (same code path as flying)."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from gcs.config import ConfigError
from gcs.mission.dry_run import dry_run
from gcs.mission.runner import RunOptions
from gcs.mission.summary import print_summary
from gcs.record.errors import RecordingError


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "dry-run", help="fly a mission against simulated vehicles (the code path of gcs fly)"
    )
    p.add_argument("mission", type=Path, help="mission YAML")
    p.add_argument("--speed", type=float, default=1.0, help="simulated seconds per wall second")
    p.add_argument("--flights", type=Path, default=Path("flights"), help="flight log folder")
    p.add_argument("--quiet", action="store_true", help="no live status view")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    if not args.speed > 0:
        print("gcs dry-run: --speed must be > 0", file=sys.stderr)
        return 2
    from gcs.mission.status_view import live_status

    opts = RunOptions(
        flight_root=args.flights,
        status=None if args.quiet or not sys.stdout.isatty() else live_status,
    )
    try:
        result = dry_run(args.mission, speed=args.speed, options=opts)
    except (ConfigError, RecordingError) as exc:
        print(f"gcs dry-run: {exc}", file=sys.stderr)
        return 2
    print_summary(result.report)
    for ev in result.collisions:
        print(f"simulator: COLLISION {ev.vehicle}: {ev.text}", file=sys.stderr)
    return 0 if result.ok else 1
