"""``gcs evaluate``: RL-Boids (trained and paper tables, DQN) against the best fixed ratio, GA, ACO
and PSO, and Table A1 against our tables cell by cell."""

from __future__ import annotations

import argparse
import os
import shlex
import subprocess
import sys
from pathlib import Path

from rich.console import Console

from gcs.commands._args import nonneg_int, positive_float, positive_int, writable_folder
from gcs.rl.dqn import load_dqn
from gcs.rl.evaluation import Report, evaluate, results_markdown
from gcs.rl.qtable import load_qtable
from gcs.rl.scenario import load_scenario
from spacetime.loader import ConfigError

ROOT = Path(__file__).resolve().parents[2]
CONFIGS = ROOT / "mission_configs"
# What the evaluation's figures depend on; local edits elsewhere do not change them.
_INPUTS = (
    "gcs/rl",
    "gcs/swarm",
    "gcs/config",
    "mission_configs/scenarios",
    "mission_configs/qtables",
)


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser("evaluate", help="compare RL-Boids with offline-tuned baselines")
    p.add_argument(
        "--scenario",
        default=str(CONFIGS / "scenarios" / "paper-32.yaml"),
        help="training scenario (the tables and baselines were made on it)",
    )
    p.add_argument(
        "--held-out",
        nargs="+",
        default=[str(CONFIGS / "scenarios" / "forest-32.yaml")],
        help="scenarios used by nothing but this evaluation",
    )
    p.add_argument("--trained", default=str(CONFIGS / "qtables" / "trained-paper-32.yaml"))
    p.add_argument("--paper", default=str(CONFIGS / "qtables" / "paper-table-a1.yaml"))
    p.add_argument(
        "--layouts-table",
        default=str(CONFIGS / "qtables" / "trained-layouts-32.yaml"),
        help="a table trained over generated layouts, flown as one more method ('' to leave it out)",
    )
    p.add_argument(
        "--reproduction",
        nargs="*",
        default=[
            str(CONFIGS / "qtables" / "reproduce-table-a1.yaml"),
            str(CONFIGS / "qtables" / "reproduce-table-a1-per-state.yaml"),
        ],
        help="tables trained under Table A1 readings (one scenario; five, one per state), "
        "compared with Table A1 cell by cell (none given: left out)",
    )
    p.add_argument(
        "--dqn",
        default=str(CONFIGS / "qtables" / "dqn-paper-32.json"),
        help="Deep Q-learning network from gcs train --method dqn ('' to leave it out)",
    )
    p.add_argument(
        "--seeds", type=positive_int, default=5, help="evaluation seeds (from --first-seed)"
    )
    p.add_argument("--first-seed", type=nonneg_int, default=1000, help="first evaluation seed")
    p.add_argument(
        "--tuning-seeds", type=positive_int, default=2, help="seeds the baselines tune on (0..)"
    )
    p.add_argument("--seed", type=nonneg_int, default=0, help="seed of the GA and PSO generators")
    p.add_argument(
        "--out", default=None, help="write the markdown report here (e.g. docs/results.md)"
    )
    t = p.add_argument_group(
        "the task where the gains matter (issue 21)",
        "with --task: the table trained on generated layouts against the best fixed ratio, GA, "
        "ACO and PSO on held-out generated layouts and files, in both potential-field modes",
    )
    t.add_argument("--task", action="store_true", help="run this evaluation instead")
    t.add_argument("--task-template", default=str(CONFIGS / "scenarios" / "task-32.yaml"))
    t.add_argument("--task-table", default=str(CONFIGS / "qtables" / "trained-layouts-32.yaml"))
    t.add_argument(
        "--task-files",
        nargs="*",
        default=[str(CONFIGS / "scenarios" / n) for n in ("task-32.yaml", "forest-32.yaml")],
        help="shipped scenario files flown besides the generated layouts",
    )
    t.add_argument(
        "--task-layouts", type=positive_int, default=4, help="held-out layouts (10000..)"
    )
    t.add_argument("--task-seeds", type=positive_int, default=20, help="spawn seeds per layout")
    t.add_argument("--tuning-layouts", type=positive_int, default=6, help="training layouts 0..")
    t.add_argument("--task-scale", type=positive_float, default=1.0, help="layout scale")
    t.add_argument("--workers", type=positive_int, default=2, help="processes flying episodes")
    p.set_defaults(func=run)  # fmt: skip


def _commit() -> str:
    try:
        out = subprocess.run(
            ["git", "-C", str(ROOT), "rev-parse", "--short", "HEAD"],
            capture_output=True, text=True, timeout=5, check=True,
        )  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        return "unknown"
    commit = out.stdout.strip()
    try:
        dirty = subprocess.run(
            ["git", "-C", str(ROOT), "status", "--porcelain", "--", *_INPUTS],
            capture_output=True, text=True, timeout=5, check=True,
        ).stdout.strip()  # fmt: skip
    except (OSError, subprocess.SubprocessError):
        dirty = ""
    return f"{commit} plus uncommitted changes" if dirty else commit


def evaluate_command(args: argparse.Namespace, console: Console, argv: list[str]) -> Report:
    if args.out:
        writable_folder(Path(args.out).parent, f"--out {args.out}")
    train = load_scenario(args.scenario)
    held = [load_scenario(p) for p in args.held_out]
    trained, paper = load_qtable(args.trained), load_qtable(args.paper)
    reproduction = [load_qtable(p) for p in args.reproduction or [] if p]
    dqn = load_dqn(args.dqn) if args.dqn else None
    layouts = load_qtable(args.layouts_table) if args.layouts_table else None
    seeds = list(range(args.first_seed, args.first_seed + args.seeds))
    with console.status("evaluating") as status:
        report = evaluate(
            train, held, trained, paper, seeds, list(range(args.tuning_seeds)), seed=args.seed,
            on_step=lambda msg: status.update(f"evaluating: {msg}"),
            dqn=dqn, reproduction=reproduction, layouts=layouts,
        )  # fmt: skip
    command = "gcs evaluate " + " ".join(shlex.quote(a) for a in argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    context = (
        f"Code at commit `{_commit()}`. Load average at the end of the run {load:.1f} on "
        f"{os.cpu_count()} cores: the timing columns grow with it, the others do not.\n"
    )
    md = results_markdown(report, command.strip(), context=context)
    console.print(md, markup=False, highlight=False)
    if args.out:
        Path(args.out).write_text(md, encoding="utf-8")
        console.print(f"wrote {args.out}")
    return report


def task_command(args: argparse.Namespace, console: Console, argv: list[str]) -> None:
    from gcs.rl.task_evaluation import evaluate_task, task_markdown

    if args.out:
        writable_folder(Path(args.out).parent, f"--out {args.out}")
    template = load_scenario(args.task_template)
    for f in args.task_files:
        load_scenario(f)  # a bad file is refused before anything is flown
    table = load_qtable(args.task_table)
    with console.status("evaluating the task") as status:
        report = evaluate_task(
            template, table, list(range(10_000, 10_000 + args.task_layouts)), args.task_files,
            list(range(args.first_seed, args.first_seed + args.task_seeds)),
            list(range(args.tuning_layouts)), workers=args.workers, seed=args.seed,
            on_step=lambda msg: status.update(f"evaluating: {msg}"), scale=args.task_scale,
        )  # fmt: skip
    command = "gcs evaluate " + " ".join(shlex.quote(a) for a in argv)
    load = os.getloadavg()[0] if hasattr(os, "getloadavg") else float("nan")
    context = f"Code at commit `{_commit()}`. Load average at the end {load:.1f} on {os.cpu_count()} cores.\n"
    md = task_markdown(report, command.strip(), context=context)
    console.print(md, markup=False, highlight=False)
    if args.out:
        Path(args.out).write_text(md, encoding="utf-8")
        console.print(f"wrote {args.out}")


def run(args: argparse.Namespace) -> int:
    console = Console()
    try:
        if args.task:
            argv = sys.argv[2:] if len(sys.argv) > 1 and sys.argv[1] == "evaluate" else []
            task_command(args, console, argv)
            return 0
        argv = sys.argv[2:] if len(sys.argv) > 1 and sys.argv[1] == "evaluate" else []
        evaluate_command(args, console, argv)
    except (ConfigError, ValueError) as exc:
        print(f"gcs evaluate: {exc}", file=sys.stderr)
        return 2
    return 0
