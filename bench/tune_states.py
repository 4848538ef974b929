"""Tune the state classifier's thresholds: train a table per candidate, score it on validation.

Each candidate ``StateParams`` (``gcs.rl.threshold_search.coordinate_search``: one threshold at a
time, the others at the best so far) is trained exactly as ``gcs train TEMPLATE --layouts N``
trains (same layouts, episodes, options and seed) and flown on the *validation* layout seeds
(5000.., neither the training seeds 0..N-1 nor the held-out 10000..) in each field mode asked.

The score, higher is better, compared in this order:
1. runs completed with no straggler minus runs with any collision (the task's two targets);
2. fewer collisions per run;
3. more coverage.

With ``--score-seeds K`` a candidate is trained from each of the first K ``--train-seeds`` and
scored by the means over the K tables: one training seed's luck moves completions by more than
most threshold changes do (docs/rl-boids.md). One line per candidate; then the best, each of its
``--train-seeds`` tables alone, and ``--out`` writes the best of those (by the same score).

    python bench/tune_states.py --swarm-state --actions task --gamma 0.9 \
        --narrow-width 6 10 --wall-distance 3 5 --train-seeds 0 1 2 --score-seeds 3 \
        --out /tmp/tuned.yaml
"""

from __future__ import annotations

import argparse
import time
from dataclasses import asdict

import numpy as np

from gcs.commands._train_layouts import swarm_state_for
from gcs.rl.actions import ACTION_SETS
from gcs.rl.metrics import RunMetrics
from gcs.rl.policies import TablePolicy
from gcs.rl.qtable import QTable, QTableFile, save_qtable
from gcs.rl.scenario import ScenarioConfig, load_scenario
from gcs.rl.states import StateParams
from gcs.rl.task_evaluation import LayoutRef, Runner
from gcs.rl.task_training import TaskTrainingParams, table_file, train_on_layouts
from gcs.rl.threshold_search import coordinate_search

Score = tuple[float, float, float]


def _range(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def with_states(template: ScenarioConfig, p: StateParams) -> ScenarioConfig:
    return template.model_copy(update={"states": asdict(p)})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--template", default="mission_configs/scenarios/task-32.yaml")
    ap.add_argument("--layouts", type=int, default=200, help="training layout seeds 0..N-1")
    ap.add_argument("--episodes", type=int, default=1000)
    ap.add_argument("--gamma", type=float, default=0.5)
    ap.add_argument("--alpha", type=float, default=0.1)
    ap.add_argument("--swarm-state", action="store_true")
    ap.add_argument("--actions", default="paper", choices=ACTION_SETS)
    ap.add_argument("--train-field", default="last-resort", choices=("full", "last-resort"))
    ap.add_argument("--layout-scale", type=float, default=1.0)
    ap.add_argument("--validation", default="5000-5005", help="validation layout seeds, A-B")
    ap.add_argument("--seeds", type=int, default=5, help="spawn seeds 1000.. per layout")
    ap.add_argument(
        "--fields", nargs="+", default=["last-resort", "full"], choices=("full", "last-resort")
    )
    ap.add_argument("--train-seeds", type=int, nargs="+", default=[0])
    ap.add_argument(
        "--score-seeds",
        type=int,
        default=1,
        help="score a candidate by the mean over its first K training seeds' tables",
    )
    ap.add_argument("--passes", type=int, default=2)
    for name in ("lookahead", "narrow_width", "field_radius", "wall_distance"):
        ap.add_argument("--" + name.replace("_", "-"), type=float, nargs="+", default=[])
    ap.add_argument("--samples", type=int, nargs="+", default=[])
    ap.add_argument("--out", help="write the best candidate's table here")
    args = ap.parse_args()

    template = load_scenario(args.template)
    grid = {
        k: v
        for k in ("narrow_width", "wall_distance", "field_radius", "lookahead", "samples")
        if (v := getattr(args, k))
    }
    params = TaskTrainingParams(
        episodes=args.episodes,
        alpha=args.alpha,
        gamma=args.gamma,
        field=args.train_field,
        layout_scale=args.layout_scale,
        swarm_state=swarm_state_for(template) if args.swarm_state else None,
        action_set=args.actions,
    )
    layouts = list(range(args.layouts))
    refs: list[LayoutRef] = [("generated", s) for s in _range(args.validation)]
    spawn = list(range(1000, 1000 + args.seeds))
    runner = Runner(template, 2, params.kernel, args.layout_scale)
    files: dict[tuple[StateParams, int], QTableFile] = {}
    t0 = time.perf_counter()

    flown: dict[tuple[StateParams, int], list[RunMetrics]] = {}

    def fly_one(p: StateParams, seed: int) -> list[RunMetrics]:
        """Train ``p``'s table from ``seed`` (as gcs train does) and fly it on validation."""
        if (p, seed) not in flown:
            sc = with_states(template, p)
            result = train_on_layouts(sc, layouts, params, seed)
            files[p, seed] = table_file(sc, result, params, seed, layouts, f"tuned-{template.name}")
            pol = TablePolicy(QTable.from_file(files[p, seed]), template.base_gain)
            jobs = [(r, mode, pol, s, True) for mode in args.fields for r in refs for s in spawn]
            flown[p, seed] = [f.metrics for f in runner.fly(jobs)]
        return flown[p, seed]

    def fly(p: StateParams, seeds: list[int]) -> tuple[Score, str]:
        """The score of ``p``'s tables trained from ``seeds``: means over the tables."""
        got = [fly_one(p, seed) for seed in seeds]
        n = len(got[0])
        completed_each = [sum(x.completed for x in m) for m in got]
        completed = float(np.mean(completed_each))
        collided = float(np.mean([sum(x.collisions > 0 for x in m) for m in got]))
        per_run = float(np.mean([[x.collisions for x in m] for m in got]))
        cover = float(np.mean([[x.coverage for x in m] for m in got]))
        each = ", ".join(map(str, completed_each))
        text = (
            f"completed {completed:.1f}/{n} ({each}) collided {collided:.1f}/{n} "
            f"collisions/run {per_run:.1f} coverage {cover:.3f}"
        )
        return (completed - collided, -per_run, cover), text

    lines: dict[StateParams, str] = {}

    def score(p: StateParams) -> Score:
        s, text = fly(p, args.train_seeds[: args.score_seeds])
        lines[p] = text
        return s

    def report(p: StateParams, s: Score) -> None:
        changed = {k: v for k, v in asdict(p).items() if v != getattr(template.state_params(), k)}
        print(
            f"{changed or 'template'!s:58s} {lines[p]}  ({time.perf_counter() - t0:.0f} s)",
            flush=True,
        )

    try:
        res = coordinate_search(
            template.state_params(), grid, score, passes=args.passes, on_score=report
        )
        print(f"BEST {asdict(res.best)} {lines[res.best]}")
        for seed in args.train_seeds:
            _, text = fly(res.best, [seed])
            print(f"BEST, training seed {seed}: {text}", flush=True)
    finally:
        runner.close()
    if args.out:
        seed = max(args.train_seeds, key=lambda k: fly(res.best, [k])[0])
        f = files[res.best, seed]
        best = res.best
        header = (
            f"Tuned by: bench/tune_states.py (coordinate search on validation layouts "
            f"{args.validation}, fields {' '.join(args.fields)}); classifier {asdict(best)}; "
            f"training as gcs train {args.template} --layouts {args.layouts} --episodes "
            f"{args.episodes} --field {args.train_field} --alpha {args.alpha:g} --gamma "
            f"{args.gamma:g} --seed {seed}"
            + (" --swarm-state" if args.swarm_state else "")
            + (f" --actions {args.actions}" if args.actions != "paper" else "")
        )
        print(f"wrote {save_qtable(f, args.out, header=header)}")
    print(f"{time.perf_counter() - t0:.0f} s wall")


if __name__ == "__main__":
    main()
