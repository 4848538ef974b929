"""Sensitivity of the Table A1 reproduction to alpha, gamma, sessions, column order and failure ends.

Not a speed benchmark: an experiment that prints its figures (docs/rl-boids.md, "Appendix A
reproduced", quotes them). Each configuration changes one thing from the Table A1 reading
(``paper-32-table-a1``, alpha 1, gamma 0, failures end the session, Figure 3b's column order),
is trained on ``--seeds`` seeds, and each learned table is compared with Table A1 cell by cell
(``gcs.rl.appendix_a.compare``): greedy actions matched (of 5), failure cells agreeing (of 55),
mean Spearman rank correlation of the rows. It also prints a random-action probe of the failure
rate per cell (what the reward landscape is, whatever the learner makes of it).

Run: ``nice -n 5 .venv/bin/python bench/table_a1_sensitivity.py [--seeds 2] [--probe 20]``
(about 15 minutes on the shared 2-core machine with the defaults).
"""

from __future__ import annotations

import argparse
import time
from dataclasses import replace
from pathlib import Path

import numpy as np

from gcs.rl.actions import ORDER_3A, ORDER_3B, ColumnOrder
from gcs.rl.appendix_a import TABLE_A1, compare, probe
from gcs.rl.env import SwarmEnv
from gcs.rl.qlearning import QLearningParams
from gcs.rl.scenario import load_scenario
from gcs.rl.training import train_scenario

ROOT = Path(__file__).resolve().parents[1] / "mission_configs" / "scenarios"


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=2)
    ap.add_argument("--probe", type=int, default=20, help="random-action sessions (0 = skip)")
    args = ap.parse_args()
    reading = load_scenario(ROOT / "paper-32-table-a1.yaml")
    shipped = load_scenario(ROOT / "paper-32.yaml")
    no_lag = reading.model_copy(update={"rewards": {**reading.rewards, "lag_failure": 0.0}})
    base = QLearningParams(alpha=1.0, gamma=0.0, sessions=100, failure_ends=True)
    configs: list[tuple[str, object, QLearningParams, ColumnOrder]] = [
        ("Table A1 reading (alpha 1, gamma 0, -1 ends, 3b)", reading, base, ORDER_3B),
        ("alpha 0.1", reading, replace(base, alpha=0.1), ORDER_3B),
        ("alpha 0.5", reading, replace(base, alpha=0.5), ORDER_3B),
        ("gamma 0.5", reading, replace(base, gamma=0.5), ORDER_3B),
        ("gamma 0.9", reading, replace(base, gamma=0.9), ORDER_3B),
        ("300 sessions", reading, replace(base, sessions=300), ORDER_3B),
        ("column order 3a", reading, base, ORDER_3A),
        ("-1 does not end the session", reading, replace(base, failure_ends=False), ORDER_3B),
        ("no lag_failure", no_lag, base, ORDER_3B),
        ("shipped paper-32 rewards", shipped, base, ORDER_3B),
        (
            "shipped training (paper-32, alpha 0.1, gamma 0.5, 3a)",
            shipped,
            QLearningParams(),
            ORDER_3A,
        ),
    ]
    print(
        "| configuration | greedy (of 5) | -1 cells agree (of 55) | row rank corr | greedy S1..S5 |"
    )
    print("|---|---|---|---|---|")
    t0 = time.perf_counter()
    for label, sc, params, order in configs:
        comps = [
            compare(train_scenario(sc, params, seed, order=order).result.q)  # type: ignore[arg-type]
            for seed in range(args.seeds)
        ]
        g = ", ".join(str(c.greedy_matches) for c in comps)
        f = ", ".join(str(c.failure_agree) for c in comps)
        r = ", ".join(f"{c.mean_rank_correlation:+.2f}" for c in comps)
        acts = "; ".join(" ".join(f"A{row.greedy_ours + 1}" for row in c.rows) for c in comps)
        print(f"| {label} | {g} | {f} | {r} | {acts} |", flush=True)
    print(f"\n(seeds 0..{args.seeds - 1} per configuration; {time.perf_counter() - t0:.0f} s)")
    if args.probe:
        for name, sc in (("paper-32-table-a1", reading), ("paper-32", shipped)):
            p = probe(SwarmEnv(sc, order=ORDER_3B), args.probe, np.random.default_rng(0))
            print(f"\nRandom-action probe on {name}, {args.probe} sessions, 3b order:")
            print("failure rate per cell (tries in brackets); Table A1's -1 cells marked !")
            for s in range(5):
                cells = [
                    f"{p.failure_rate[s, a]:.2f}({p.tries[s, a]})"
                    + ("!" if TABLE_A1[s, a] < 0 else "")
                    for a in range(11)
                ]
                print(f"S{s + 1}: " + " ".join(cells))
            agree = int(((p.failure_rate > 0.5) == (TABLE_A1 < 0)).sum())
            print(f"cells where 'fails more often than not' agrees with Table A1: {agree}/55")
            # Five bandits, every cell visited: what gamma 0 and a small alpha converge to.
            c = compare(p.mean_reward)
            greedy = " ".join(f"A{r.greedy_ours + 1}" for r in c.rows)
            print(f"mean reward per cell as a table: {c.summary()}; greedy {greedy}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
