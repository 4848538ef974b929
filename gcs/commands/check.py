"""``gcs check MISSION.yaml [--fix] [--yes] [--json REPORT.json] [--from-tlog FILE]``: audit the autopilots.

Prints one table per vehicle (parameter, value, needed, verdict, why). Exit status: 0 when no
row failed (warnings allowed), 1 when any row failed, 2 when the check itself could not run
(unreadable mission, a link that cannot be opened). With ``--fix`` the failing and warning
parameters are written after confirmation and the audit runs again; the status is that of the
second audit.
"""

from __future__ import annotations

import argparse
import asyncio
import json
from pathlib import Path
from typing import Literal, cast

from rich.console import Console
from rich.markup import escape
from rich.padding import Padding
from rich.table import Table
from rich.text import Text

from gcs.check.context import mission_context
from gcs.check.fix import apply_fix, planned_fixes
from gcs.check.recorded import check_recorded
from gcs.check.report import EXIT_ERROR, CheckReport, exit_status
from gcs.check.run import CheckPolicy, CheckSession, param_progress
from gcs.commands._args import positive_float
from gcs.config.mission import load_mission
from gcs.link import LinkError
from gcs.mission.controller import load_mission_dqn, load_mission_qtable
from gcs.record.errors import RecordingError
from spacetime.clock import RealClock
from spacetime.loader import ConfigError

_STYLE = {"ok": "green", "warn": "yellow", "fail": "bold red"}


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "check",
        help="audit every vehicle's autopilot parameters and identity before flying",
        description="Exit status: 0 no fail, 1 any fail, 2 the check could not run.",
    )
    p.add_argument("mission", help="mission YAML")
    p.add_argument("--fix", action="store_true", help="write the recommended values (asks first)")
    p.add_argument("--yes", action="store_true", help="with --fix: do not ask")
    p.add_argument("--json", metavar="REPORT.json", help="also write the report as JSON")
    p.add_argument(
        "--pose-source", choices=("mocap", "gps"), help="override what the mission implies"
    )
    p.add_argument(
        "--site", choices=("indoor", "outdoor"), help="override what the mission implies"
    )
    p.add_argument(
        "--rc",
        action="store_true",
        help="a safety pilot's RC transmitter is bound (as an rc: section in the mission says)",
    )
    p.add_argument(
        "--timeout",
        type=positive_float,
        default=None,
        help="seconds to wait for each vehicle's HEARTBEAT (default: flight.connect_timeout_s)",
    )
    p.add_argument(
        "--from-tlog",
        metavar="FILE.tlog",
        action="append",
        help="audit the parameters recorded in a telemetry log instead of asking the vehicles "
        "(repeat: later logs override earlier ones; no link is opened)",
    )
    p.set_defaults(func=run)


def _value(v: float | str | None) -> str:
    if v is None:
        return "—"
    return f"{v:g}" if isinstance(v, float) else v


def vehicle_table(report: CheckReport, name: str) -> Table:
    r = report.vehicles[name]
    title = escape(f"{name} ({r.info.link}): {r.outcome}")
    t = Table(title=title, title_justify="left", show_lines=False)
    for col in ("parameter", "value", "needed", "verdict", "why"):
        t.add_column(col, overflow="fold")
    for v in r.verdicts:
        style = _STYLE[v.verdict]
        t.add_row(
            escape(v.parameter),
            escape(_value(v.value)),
            escape(v.needed),
            f"[{style}]{v.verdict}[/{style}]",
            escape(v.why),
        )
    return t


WIDE_COLUMNS = 120


def vehicle_lines(report: CheckReport, name: str) -> list[tuple[int, str]]:
    """The narrow-terminal layout as ``(indent, rich markup)`` lines: passing checks named on
    one line, each warning or failure on its own line with the reason indented below."""
    r = report.vehicles[name]
    ok = [v.parameter for v in r.verdicts if v.verdict == "ok"]
    bad = [v for v in r.verdicts if v.verdict != "ok"]
    head = escape(f"{name} ({r.info.link}): {r.outcome}")
    lines = [(0, f"[bold]{head}[/bold]: {len(ok)} ok, {len(bad)} to look at")]
    if ok:
        lines.append((2, escape("ok: " + ", ".join(ok))))
    for v in bad:
        style = _STYLE[v.verdict]
        what = escape(f"{v.parameter} = {_value(v.value)} (needs {v.needed})")
        lines.append((2, f"[{style}]{v.verdict}[/{style}] {what}"))
        lines.append((7, escape(v.why)))
    return lines


def print_report(report: CheckReport, console: Console, hint_fix: bool = True) -> None:
    console.print(f"mission {report.context.mission}: {report.context.describe()}", markup=False)
    for name in report.vehicles:
        if console.width >= WIDE_COLUMNS:
            console.print(vehicle_table(report, name))
        else:
            for indent, line in vehicle_lines(report, name):
                console.print(Padding(Text.from_markup(line), (0, 0, 0, indent)))
    fails = len(report.failures())
    warns = sum(1 for v in report.verdicts if v.verdict == "warn")
    verdict = "FAIL" if fails else "PASS"
    console.print(f"gcs check: {verdict} ({fails} fail, {warns} warn)")
    fixable = planned_fixes(report)
    if fixable and hint_fix:
        console.print(
            f"{len(fixable)} value(s) can be written with `gcs check MISSION.yaml --fix`",
            markup=False,
        )


async def _main(args: argparse.Namespace, console: Console) -> int:
    mission = load_mission(args.mission)
    # A mission whose Q-table or DQN network cannot be read cannot fly: say so before reaching
    # any vehicle.
    load_mission_qtable(mission, args.mission)
    load_mission_dqn(mission, args.mission)
    ctx = mission_context(
        mission,
        pose_source=cast(Literal["mocap", "gps"] | None, args.pose_source),
        site=cast(Literal["indoor", "outdoor"] | None, args.site),
        rc=True if args.rc else None,  # else what the mission says (its rc: section)
    )
    timeout = args.timeout if args.timeout is not None else mission.flight.connect_timeout_s
    if not timeout > 0:
        raise ConfigError(f"--timeout must be > 0, got {timeout}")
    if args.from_tlog:
        if args.fix:
            raise ConfigError("--fix writes to vehicles: it cannot be used with --from-tlog")
        report = check_recorded(args.from_tlog, ctx)
        print_report(report, console, hint_fix=False)
        return _finish(args, report, console)
    policy = CheckPolicy(heartbeat_timeout=timeout)
    async with CheckSession(mission, RealClock(), context=ctx, policy=policy) as session:
        with param_progress(console, ctx.vehicles) as progress:
            report = await session.check(progress)
        print_report(report, console, hint_fix=not args.fix)
        if args.fix:
            await apply_fix(report, session, yes=args.yes, console=console)
            console.print("gcs check: checking again after --fix")
            with param_progress(console, ctx.vehicles) as progress:
                report = await session.check(progress)
            print_report(report, console, hint_fix=False)
    return _finish(args, report, console)


def _finish(args: argparse.Namespace, report: CheckReport, console: Console) -> int:
    if args.json:
        Path(args.json).write_text(json.dumps(report.to_json(), indent=2), encoding="utf-8")
        console.print(f"report written to {args.json}")
    return exit_status(report)


def run(args: argparse.Namespace) -> int:
    console = Console()
    try:
        return asyncio.run(_main(args, console))
    except (ConfigError, LinkError, OSError, RecordingError) as e:
        console.print(f"gcs check: {e}", style="bold red", markup=False, soft_wrap=True)
        return EXIT_ERROR
