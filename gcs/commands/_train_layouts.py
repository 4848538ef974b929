"""``gcs train TEMPLATE --layouts N``: Q-learning over generated layouts, to a table file."""

from __future__ import annotations

import argparse
import time
from collections.abc import Callable

from rich.console import Console
from rich.table import Table

from gcs.rl.qtable import QTable, save_qtable
from gcs.rl.scenario import ScenarioConfig, load_scenario
from gcs.rl.swarm_state import SwarmStateParams, row_labels
from gcs.rl.task_training import (
    TaskTrainingParams,
    TaskTrainingResult,
    table_file,
    train_on_layouts,
)


def swarm_state_for(template: ScenarioConfig) -> SwarmStateParams:
    """The swarm-class thresholds for ``template``'s swarm (``SwarmStateParams.for_swarm``)."""
    cp = template.controller_params()
    return SwarmStateParams.for_swarm(
        cp.boids.d0,
        template.agents.radius,
        cp.leader.max_lag,
        template.reward_params().expansion_ratio,
    )


def train_layouts_to_file(
    args: argparse.Namespace, console: Console, summary: Callable[[QTable, float], Table]
) -> TaskTrainingResult:
    """What ``gcs train TEMPLATE --layouts N --out T`` runs: train, write, summarise."""
    template = load_scenario(args.scenario[0])
    params = TaskTrainingParams(
        episodes=args.episodes, alpha=args.alpha, gamma=args.gamma, batch=args.batch,
        workers=args.workers, field=args.field, layout_scale=args.layout_scale,
        swarm_state=swarm_state_for(template) if args.swarm_state else None,
        action_set=args.actions,
    )  # fmt: skip
    layouts = list(range(args.layouts))
    t0 = time.perf_counter()
    result = train_on_layouts(template, layouts, params, args.seed)
    elapsed = time.perf_counter() - t0
    name = args.name or f"trained-layouts-{template.name}"
    f = table_file(template, result, params, args.seed, layouts, name)
    header = (
        f"Trained by: gcs train {args.scenario[0]} --layouts {args.layouts} --episodes "
        f"{args.episodes} --field {args.field} --alpha {args.alpha:g} --gamma {args.gamma:g} "
        f"--batch {args.batch} --seed {args.seed} --out {args.out}"
        + (f" --layout-scale {args.layout_scale:g}" if args.layout_scale != 1 else "")
        + (" --swarm-state" if args.swarm_state else "")
        + (f" --actions {args.actions}" if args.actions != "paper" else "")
        + "\n"
        f"Visits per row ({', '.join(row_labels(args.swarm_state))}): "
        f"{result.visits.sum(axis=1).tolist()}; fewest tries of one "
        f"action in a met row: {int(result.visits[result.visits.sum(axis=1) > 0].min())}"
    )
    path = save_qtable(f, args.out, header=header)
    console.print(summary(QTable.from_file(f), template.base_gain))
    if f.fallback:
        console.print(
            "[yellow]never met in training, flying a fallback:[/] "
            + ", ".join(f"{s} -> {a}" for s, a in f.fallback.items())
        )
    r = result.returns
    k = max(1, len(r) // 10)
    console.print(
        f"{params.episodes} episodes over {len(layouts)} layouts in {elapsed:.1f} s "
        f"({params.workers} workers, kernel {params.kernel}); mean return first {k}: "
        f"{sum(r[:k]) / k:.1f}, last {k}: {sum(r[-k:]) / k:.1f}"
    )
    console.print(f"wrote {path}")
    return result
