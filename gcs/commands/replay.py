"""``gcs replay FLIGHT``: metrics and figures of a recorded flight; ``--rerun`` for what-if runs."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import TYPE_CHECKING

from gcs.record.errors import RecordingError
from gcs.web.cli import add_web_argument

if TYPE_CHECKING:
    from gcs.record.controller_metrics import ReplayParams
    from gcs.record.replay import Flight
    from gcs.web.address import WebAddress


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser(
        "replay",
        help="metrics and plots of a recorded flight (a flight folder or any .tlog)",
        description="Print a flight's summary and metrics and write its figures. FLIGHT is a "
        "flight folder (flights/<time>-<mission>/) or a .tlog file from any ground station.",
    )
    p.add_argument("flight", help="flight folder or .tlog file")
    p.add_argument("--out", help="folder for figures and metrics.json (default: FLIGHT/replay/)")
    p.add_argument("--no-plots", action="store_true", help="print metrics only")
    p.add_argument("--animate", action="store_true", help="also write an animated top view (GIF)")
    p.add_argument(
        "--frames",
        type=int,
        default=150,
        help=f"GIF frames with --animate, {MIN_FRAMES}-{MAX_FRAMES} (default 150)",
    )
    p.add_argument(
        "--d0",
        type=float,
        help="cohesion/repulsion balance distance, m (default: mission, else 1.0)",
    )
    p.add_argument(
        "--hard-min", type=float, help="hard minimum separation, m (default: mission, else 0.5)"
    )
    p.add_argument("--json", action="store_true", help="print the metrics as JSON instead of text")
    p.add_argument(
        "--rerun",
        action="store_true",
        help="feed the recorded poses through the controller and list where decisions differ",
    )
    p.add_argument("--qtable", help="with --rerun: use this Q-table instead of the recorded one")
    add_web_argument(p, "the recorded flight, with a time slider, until Ctrl+C")
    p.set_defaults(func=run)


MIN_FRAMES = 2  # a GIF that moves
MAX_FRAMES = 3000  # bounds the time and memory --animate may take (5 min at 10 fps)


def option_error(args: argparse.Namespace) -> str | None:
    """What is wrong with the numeric options (one line naming the option), or None."""
    if not MIN_FRAMES <= args.frames <= MAX_FRAMES:
        return f"--frames: must be {MIN_FRAMES} to {MAX_FRAMES}, got {args.frames}"
    for opt, x in (("--d0", args.d0), ("--hard-min", args.hard_min)):
        if x is not None and not (math.isfinite(x) and x > 0):
            return f"{opt}: must be a finite distance > 0 m, got {x:g}"
    return None


def run(args: argparse.Namespace) -> int:
    from pathlib import Path

    # Imported on use: every `gcs` command registers at start-up, and replay's analysis and
    # figures should not slow the others down.
    from gcs.record import replay as rp_mod

    problem = option_error(args)
    if problem is not None:
        print(f"gcs replay: {problem}", file=sys.stderr)
        return 2
    if args.qtable and not args.rerun:
        print("gcs replay: --qtable only applies with --rerun", file=sys.stderr)
        return 2
    try:
        fl = rp_mod.load_flight(args.flight)
        params = rp_mod.resolve_params(fl, args.d0, args.hard_min)
        rp = rp_mod.analyse(fl, params)
    except (RecordingError, ValueError) as exc:
        print(f"gcs replay: {exc}", file=sys.stderr)
        return 2
    metrics = rp_mod.metrics_dict(rp)
    print(json.dumps(metrics, indent=2) if args.json else rp_mod.render_text(rp, metrics))
    if not args.no_plots:
        out = Path(args.out) if args.out else rp_mod.default_out_dir(fl)
        try:
            files = rp_mod.write_figures(rp, out, animate=args.animate, frames=args.frames)
            (out / "metrics.json").write_text(
                json.dumps(metrics, indent=2) + "\n", encoding="utf-8"
            )
        except OSError as exc:
            print(f"gcs replay: cannot write figures to {out}: {exc}", file=sys.stderr)
            return 2
        print(f"figures: {out}/ (" + ", ".join(f.name for f in files) + ", metrics.json)")
    status = _rerun(fl, args.qtable) if args.rerun else 0
    if args.web:
        return _serve(fl, params, args.web) or status
    return status


def _serve(fl: Flight, params: ReplayParams, address: WebAddress) -> int:
    import threading

    from gcs.web.hook import start_replay_web

    server = start_replay_web(fl, params, address)  # RecordingError, WebError: exit 2
    print("web view: serving until Ctrl+C")
    try:
        threading.Event().wait()
    except KeyboardInterrupt:
        pass
    finally:
        server.stop()
    return 0


def _rerun(fl: Flight, qtable: str | None) -> int:
    from gcs.record.controller_adapter import controller_factory
    from gcs.record.rerun import rerun

    try:
        factory = controller_factory(fl, qtable)
    except RecordingError as exc:
        print(f"gcs replay --rerun: {exc}", file=sys.stderr)
        return 2
    assert fl.controller is not None
    try:
        report = rerun(fl.controller.ticks, factory, fl.controller.vehicle_names)
    except ValueError as exc:  # ConfigError (a bad --qtable file) is a ValueError too
        print(f"gcs replay --rerun: {exc}", file=sys.stderr)
        return 2
    print(report.describe())
    return 0 if report.identical or qtable else 1
