"""The ``gcs`` command: one entry point whose subcommands live in ``gcs.commands``.

Each module in ``gcs.commands`` exposes ``register(subparsers)`` which adds its parser and sets
``func`` to a plain function taking the parsed namespace and returning an exit status. The CLI
stays a thin shell: the functions it calls are the ones the tests call.

It is also the one error path: an error the operator can act on (``spacetime.errors.InputError``,
the base of ``gcs.errors.UserError`` and of the loader's ``ConfigError``: a bad file, YAML key,
option value or a port in use; a link that cannot open) is printed as
``gcs COMMAND: what is wrong and where`` with exit status 2; anything else is reported as an
internal error in one line with exit status 1. ``--debug`` shows the traceback instead.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
from collections.abc import Sequence

import gcs
import gcs.commands
from gcs.commands._args import OneLineParser
from spacetime.errors import InputError

EXIT_BAD_INPUT = 2
EXIT_INTERNAL = 1


def build_parser() -> argparse.ArgumentParser:
    parser = OneLineParser(
        prog="gcs",
        description="Ground control for RL-Boids quadcopter swarms (PX4 and ArduPilot over MAVLink 2).",
    )
    parser.add_argument("--version", action="version", version=f"rl-boids-gcs {gcs.__version__}")
    parser.add_argument(
        "--debug", action="store_true", help="show the traceback of an error (for bug reports)"
    )
    subparsers = parser.add_subparsers(
        dest="command", metavar="COMMAND", parser_class=OneLineParser
    )
    for info in sorted(pkgutil.iter_modules(gcs.commands.__path__), key=lambda m: m.name):
        if info.name.startswith("_"):
            continue
        module = importlib.import_module(f"gcs.commands.{info.name}")
        module.register(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, or a refused option (already printed)
        return int(exc.code or 0) if not isinstance(exc.code, str) else EXIT_BAD_INPUT
    if not getattr(args, "func", None):
        parser.print_help()
        return 2
    prog = f"gcs {args.command}"
    try:
        status: int = args.func(args)
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    except Exception as exc:
        if args.debug:
            raise
        return report_error(prog, exc)
    return status


def _user_facing(exc: BaseException) -> bool:
    # LinkError and OSError (a port in use, a missing device, a full disk) are the machine's
    # state, not this program's bug; import here so the CLI's start-up stays light.
    from gcs.link.errors import LinkError

    return isinstance(exc, InputError | LinkError | OSError)


def one_line(text: str, limit: int = 2) -> str:
    """The first ``limit`` lines of ``text`` (a message that runs longer says how much more)."""
    lines = [ln for ln in str(text).splitlines() if ln.strip()] or [""]
    more = len(lines) - limit
    head = "\n".join(lines[:limit])
    return head + (f" (+{more} more lines)" if more > 0 else "")


def report_error(prog: str, exc: BaseException) -> int:
    """Print ``exc`` for an operator and return the exit status it deserves."""
    if _user_facing(exc):
        print(f"{prog}: {exc}", file=sys.stderr)
        return EXIT_BAD_INPUT
    print(
        f"{prog}: internal error: {type(exc).__name__}: {one_line(str(exc), 1)}\n"
        f"{prog}: please report it; run again with 'gcs --debug {prog.split()[-1]} ...' "
        "for the traceback",
        file=sys.stderr,
    )
    return EXIT_INTERNAL


if __name__ == "__main__":
    sys.exit(main())
