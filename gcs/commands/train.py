"""``gcs train SCENARIO.yaml --out TABLE.yaml``: learn a Q-table on a scenario (Algorithm 1)."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn
from rich.table import Table

from gcs.commands._args import (
    nonneg_int,
    positive_float,
    positive_int,
    unit_interval,
    writable_folder,
)
from gcs.commands._train_layouts import train_layouts_to_file
from gcs.rl.actions import ACTION_SETS, COLUMN_ORDERS, ORDER_3A, ColumnOrder
from gcs.rl.dqn import DQNParams
from gcs.rl.dqn_torch import require_torch
from gcs.rl.per_state import check_per_state, train_per_state
from gcs.rl.qlearning import QLearningParams, epsilon
from gcs.rl.qtable import QTable, save_qtable
from gcs.rl.scenario import load_scenario
from gcs.rl.states import STATE_NAMES
from gcs.rl.task import FIELD_MODES
from gcs.rl.training import Trained, TrainedDQN, train_dqn_scenario, train_scenario
from spacetime.loader import ConfigError


def register(subparsers: argparse._SubParsersAction[argparse.ArgumentParser]) -> None:
    defaults = QLearningParams()
    p = subparsers.add_parser("train", help="train an RL-Boids Q-table on a scenario")
    p.add_argument(
        "scenario",
        nargs="+",
        help="scenario YAML (mission_configs/scenarios/); five of them (S1..S5 in order) train "
        "row k of the table on the k-th, the per-state reading of Appendix A",
    )
    p.add_argument("--out", required=True, help="Q-table YAML to write")
    p.add_argument(
        "--sessions", type=positive_int, default=defaults.sessions, help="training sessions"
    )
    p.add_argument(
        "--alpha", type=unit_interval(True, False), default=defaults.alpha, help="learning rate"
    )
    p.add_argument(
        "--gamma", type=unit_interval(False, True), default=defaults.gamma, help="discount factor"
    )
    p.add_argument("--seed", type=nonneg_int, default=0, help="seed of the session generator")
    p.add_argument(
        "--column-order",
        choices=COLUMN_ORDERS,
        default=ORDER_3A,
        help="Figure 3a's or 3b's column order for A1..A11 (default 3a, what missions fly)",
    )
    p.add_argument(
        "--failure-ends",
        action="store_true",
        help="a -1 reward ends the session (terminal, no bootstrap): the Table A1 reading",
    )
    p.add_argument("--name", default=None, help="table name (default trained-<scenario>)")
    p.add_argument(
        "--method",
        choices=("table", "dqn"),
        default="table",
        help="table: tabular Q-learning (Algorithm 1, a Q-table YAML); dqn: Deep Q-learning over "
        "continuous features (a JSON network file; --alpha is unused)",
    )
    g = p.add_argument_group(
        "generated layouts (issue 21)",
        "with --layouts N the scenario is the template of gcs.rl.layouts and training draws its "
        "episodes from layout seeds 0..N-1, in parallel processes",
    )
    g.add_argument("--layouts", type=positive_int, default=None, help="number of layout seeds")
    g.add_argument("--episodes", type=positive_int, default=1000, help="training episodes")
    g.add_argument("--field", choices=FIELD_MODES, default="last-resort", help="potential field")
    g.add_argument("--workers", type=positive_int, default=2, help="processes flying episodes")
    g.add_argument("--layout-scale", type=positive_float, default=1.0, help="indoor: 0.2")
    g.add_argument("--batch", type=positive_int, default=8, help="episodes per frozen-table round")
    g.add_argument(
        "--swarm-state",
        action="store_true",
        help="rows S1..S5 times the swarm's own configuration (crowded, lagging, contracted; "
        "gcs.rl.swarm_state): a fileversion 2 table with 20 rows",
    )
    g.add_argument(
        "--actions",
        choices=ACTION_SETS,
        default="paper",
        help="action ratios: paper (Figure 3a, Table A1's columns) or task (milder S2-S4)",
    )
    p.set_defaults(func=run)


def summary_table(table: QTable, base_gain: float, visits: object = None) -> Table:
    """Greedy action per state with its rule and gains at ``base_gain``."""
    t = Table(title=f"{table.name}: greedy action per state (base gain {base_gain:g})")
    for col in ("state", "situation", "action", "rule", "k_coh", "k_rep", "Q"):
        t.add_column(col, justify="right" if col in ("k_coh", "k_rep", "Q") else "left")
    for s in range(table.n_rows):
        a = table.greedy_action(s)
        kc, kr = table.gains(s, base_gain)
        t.add_row(
            table.row_label(s),
            STATE_NAMES[s % len(STATE_NAMES)],
            f"A{a + 1}",
            table.rule(s, a),
            f"{kc:.3f}",
            f"{kr:.3f}",
            f"{table.values[s, a]:.1f}",
        )
    return t


def train_to_file(
    scenario_path: str | Path,
    out: str | Path,
    params: QLearningParams,
    seed: int,
    console: Console,
    name: str | None = None,
    order: ColumnOrder = ORDER_3A,
) -> Trained:
    """Train, write the table, print the summary; what ``gcs train`` runs."""
    scenario = load_scenario(scenario_path)
    t0 = time.perf_counter()
    columns = (
        TextColumn("[bold]training[/] {task.fields[scenario]}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("eps {task.fields[eps]:.1f}  return {task.fields[ret]:8.1f}"),
        TimeElapsedColumn(),
    )
    with Progress(*columns, console=console, transient=False) as progress:
        task = progress.add_task(
            "train", total=params.sessions, scenario=scenario.name, eps=1.0, ret=0.0
        )

        def on_session(num: int, total: float) -> None:
            progress.update(task, advance=1, eps=epsilon(num), ret=total)

        trained = train_scenario(scenario, params, seed, on_session, name=name, order=order)
    elapsed = time.perf_counter() - t0
    header = (
        f"Trained by: gcs train {scenario_path} --out {out} --sessions {params.sessions} "
        f"--alpha {params.alpha:g} --gamma {params.gamma:g} --seed {seed}"
        + (f" --column-order {order}" if order != ORDER_3A else "")
        + (" --failure-ends" if params.failure_ends else "")
    )
    path = save_qtable(trained.table, out, header=header)
    table = QTable.from_file(trained.table)
    console.print(summary_table(table, scenario.base_gain))
    r = trained.result.returns
    k = max(1, len(r) // 10)
    console.print(
        f"{params.sessions} sessions, {trained.result.decisions} decisions in {elapsed:.1f} s; "
        f"mean return first {k}: {sum(r[:k]) / k:.1f}, last {k}: {sum(r[-k:]) / k:.1f}"
    )
    console.print(f"wrote {path}")
    return trained


def train_dqn_to_file(
    scenario_path: str | Path,
    out: str | Path,
    params: DQNParams,
    seed: int,
    console: Console,
    name: str | None = None,
    order: ColumnOrder = ORDER_3A,
) -> TrainedDQN:
    """Train a DQN, write its JSON file, print a summary; what ``gcs train --method dqn`` runs."""
    scenario = load_scenario(scenario_path)
    t0 = time.perf_counter()
    with Progress(
        TextColumn("[bold]training DQN[/] {task.fields[scenario]}"),
        BarColumn(),
        MofNCompleteColumn(),
        TextColumn("eps {task.fields[eps]:.1f}  return {task.fields[ret]:8.1f}"),
        TimeElapsedColumn(),
        console=console,
    ) as progress:
        task = progress.add_task(
            "train", total=params.sessions, scenario=scenario.name, eps=1.0, ret=0.0
        )

        def on_session(num: int, total: float) -> None:
            progress.update(task, advance=1, eps=epsilon(num), ret=total)

        trained = train_dqn_scenario(scenario, params, seed, on_session, name=name, order=order)
    path = trained.file.save(out)
    r = trained.result.returns
    k = max(1, len(r) // 10)
    console.print(
        f"{params.sessions} sessions, {trained.result.decisions} decisions in "
        f"{time.perf_counter() - t0:.1f} s; mean return first {k}: {sum(r[:k]) / k:.1f}, "
        f"last {k}: {sum(r[-k:]) / k:.1f}"
    )
    console.print(f"wrote {path}")
    return trained


def train_per_state_to_file(
    scenario_paths: list[str],
    out: str | Path,
    params: QLearningParams,
    seed: int,
    console: Console,
    name: str | None = None,
    order: ColumnOrder = ORDER_3A,
) -> Trained:
    """Five scenarios, one per state; row k of the written table comes from the k-th."""
    scenarios = [load_scenario(p) for p in scenario_paths]
    check_per_state(scenarios)
    t0 = time.perf_counter()
    with Progress(
        TextColumn("[bold]training[/] {task.fields[scenario]}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        console=console,
    ) as progress:
        task = progress.add_task("train", total=5 * params.sessions, scenario=scenarios[0].name)

        def on_session(k: int, num: int, total: float) -> None:
            progress.update(task, advance=1, scenario=scenarios[k].name)

        trained, _ = train_per_state(
            scenarios, params, seed, on_session, name=name or "trained-per-state", order=order
        )
    header = (
        f"Trained by: gcs train {' '.join(scenario_paths)} --out {out} --sessions "
        f"{params.sessions} --alpha {params.alpha:g} --gamma {params.gamma:g} --seed {seed}"
        + (f" --column-order {order}" if order != ORDER_3A else "")
        + (" --failure-ends" if params.failure_ends else "")
        + (f" --name {name}" if name else "")
        + "\nRow k of the table was trained on the k-th scenario (S1..S5), the other rows dropped."
    )
    path = save_qtable(trained.table, out, header=header)
    console.print(summary_table(QTable.from_file(trained.table), scenarios[0].base_gain))
    console.print(
        f"5 x {params.sessions} sessions, {trained.result.decisions} decisions in "
        f"{time.perf_counter() - t0:.1f} s"
    )
    console.print(f"wrote {path}")
    return trained


def run(args: argparse.Namespace) -> int:
    console = Console()
    try:
        if len(args.scenario) not in (1, 5):
            raise ValueError(
                f"scenario: give one scenario, or five (S1..S5), got {len(args.scenario)}"
            )
        if args.layouts is not None:
            if args.method != "table":
                raise ValueError("--layouts trains a table (--method table)")
            if len(args.scenario) != 1:
                raise ValueError("--layouts: give one template scenario")
            writable_folder(Path(args.out).parent, f"--out {args.out}")
            train_layouts_to_file(args, console, summary_table)
            return 0
        if args.swarm_state or args.actions != "paper":
            raise ValueError("--swarm-state and --actions go with --layouts N")
        if args.method == "dqn" and len(args.scenario) != 1:
            raise ValueError("--method dqn: trains on one scenario")
        if args.method == "dqn":
            require_torch()  # before any work: one line saying how to install it
            dparams = DQNParams(
                gamma=args.gamma, sessions=args.sessions, failure_ends=args.failure_ends
            )
            writable_folder(Path(args.out).parent, f"--out {args.out}")
            train_dqn_to_file(
                args.scenario[0],
                args.out,
                dparams,
                args.seed,
                console,
                args.name,
                args.column_order,
            )
            return 0
        params = QLearningParams(
            alpha=args.alpha,
            gamma=args.gamma,
            sessions=args.sessions,
            failure_ends=args.failure_ends,
        )
        writable_folder(Path(args.out).parent, f"--out {args.out}")
        if len(args.scenario) == 5:
            train_per_state_to_file(
                args.scenario, args.out, params, args.seed, console, args.name, args.column_order
            )
            return 0
        train_to_file(
            args.scenario[0],
            args.out,
            params,
            args.seed,
            console,
            name=args.name,
            order=args.column_order,
        )
    except (ConfigError, ValueError, ImportError) as exc:
        print(f"gcs train: {exc}", file=sys.stderr)
        return 2
    return 0
