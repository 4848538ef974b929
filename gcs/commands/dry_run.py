"""``gcs dry-run MISSION.yaml``: fly a mission against simulated vehicles (same code path as flying)."""

from __future__ import annotations

import argparse
import sys


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser("dry-run", help="fly a mission against simulated vehicles")
    p.add_argument("mission", help="mission YAML")
    p.add_argument("--speed", type=float, default=1.0, help="simulated time per wall second")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    print("gcs dry-run: the mission runner is not built yet (see issue 5)", file=sys.stderr)
    return 2
