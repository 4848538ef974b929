"""``gcs simulate SCENARIO.yaml [--qtable T] [--out DIR] [--animate]``: fly a scenario in simulation."""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

from rich.console import Console
from rich.table import Table

from gcs.commands._args import nonneg_int, writable_folder
from gcs.rl.policies import TablePolicy
from gcs.rl.qtable import load_qtable
from gcs.rl.scenario import load_scenario
from gcs.rl.simulation import DEFAULT_TABLE, SimulationResult, simulate, span_label, spans
from spacetime.loader import ConfigError


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    p = subparsers.add_parser("simulate", help="fly a scenario in simulation with a Q-table")
    p.add_argument("scenario", help="scenario YAML (mission_configs/scenarios/)")
    p.add_argument("--qtable", default=None, help="Q-table YAML (default: the paper's Table A1)")
    p.add_argument("--out", default="out/simulate", help="folder for the PNG (and GIF)")
    p.add_argument("--animate", action="store_true", help="also write a GIF animation")
    p.add_argument("--seed", type=nonneg_int, default=0, help="seed of the spawn jitter")
    p.set_defaults(func=run)


def print_result(result: SimulationResult, console: Console) -> None:
    m = result.metrics
    t = Table(title="metrics")
    t.add_column("metric")
    t.add_column("value", justify="right")
    done = f"{m.time_to_complete:.1f} s" if m.time_to_complete is not None else "not completed"
    for k, v in (
        ("coverage efficiency", f"{m.coverage:.1%}"),
        ("collisions with obstacles", str(m.collisions_obstacle)),
        ("collisions with walls", str(m.collisions_wall)),
        ("collisions between agents", str(m.collisions_agent)),
        ("minimum inter-agent distance", f"{m.min_distance:.2f} m"),
        ("time to complete", done),
        ("total reward", f"{m.total_reward:.1f}"),
        ("decisions", str(m.decisions)),
        ("compute per decision", f"{result.episode.mean_decision_seconds * 1e6:.0f} us"),
    ):
        t.add_row(k, v)
    console.print(t)
    tl = Table(title="state/action timeline")
    for col in ("t (s)", "state", "action", "k_coh", "k_rep", "reward -1"):
        tl.add_column(col)
    for s in spans(result.env.timeline, m.sim_time):
        tl.add_row(
            f"{s.t0:5.1f}-{s.t1:5.1f}",
            span_label(s)[:18],
            span_label(s)[19:].strip(),
            f"{s.k_coh:.3f}",
            f"{s.k_rep:.3f}",
            f"{s.failures}/{s.decisions}",
        )
    console.print(tl)
    for f in (result.png, result.gif):
        if f is not None:
            console.print(f"wrote {f}")


def simulate_command(
    scenario_path: str | Path,
    qtable: str | Path | None,
    out: str | Path | None,
    animate: bool,
    seed: int,
    console: Console,
) -> SimulationResult:
    scenario = load_scenario(scenario_path)
    if out is not None:
        writable_folder(out, f"--out {out}")
    table = load_qtable(qtable if qtable is not None else DEFAULT_TABLE)
    if table.state_params != scenario.state_params():
        console.print(
            f"note: {table.name} was made with other classifier thresholds than "
            f"{scenario.name}; states are classified with the scenario's"
        )
    policy = TablePolicy(table, scenario.base_gain, name=table.name)
    result = simulate(scenario, policy, seed, out, gif=animate)
    print_result(result, console)
    return result


def run(args: argparse.Namespace) -> int:
    console = Console()
    try:
        simulate_command(args.scenario, args.qtable, args.out, args.animate, args.seed, console)
    except (ConfigError, ValueError) as exc:
        print(f"gcs simulate: {exc}", file=sys.stderr)
        return 2
    return 0
