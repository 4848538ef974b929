"""The ``gcs`` command: one entry point whose subcommands live in ``gcs.commands``.

Each module in ``gcs.commands`` exposes ``register(subparsers)`` which adds its parser and sets
``func`` to a plain function taking the parsed namespace and returning an exit status. The CLI
stays a thin shell: the functions it calls are the ones the tests call.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

import gcs
import gcs.commands


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="gcs",
        description="Ground control for RL-Boids quadcopter swarms (PX4 and ArduPilot over MAVLink 2).",
    )
    parser.add_argument("--version", action="version", version=f"rl-boids-gcs {gcs.__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    for info in sorted(pkgutil.iter_modules(gcs.commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"gcs.commands.{info.name}")
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    try:
        status: int = args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    return status


if __name__ == "__main__":
    sys.exit(main())
