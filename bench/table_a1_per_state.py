"""The five-scenario reading of Appendix A: one training scenario per state, against Table A1.

Not a speed benchmark: an experiment that prints its figures (docs/rl-boids.md, "Appendix A
reproduced", quotes them). Row k is trained on ``table-a1-s<k>-*.yaml`` (the leader stays in
state k there; ``gcs.rl.per_state``) under a few readings, each on ``--seeds`` seeds, and the
assembled table is compared with Table A1 cell by cell (``gcs.rl.appendix_a.compare``). Then a
random-action probe of each scenario's own row: the failure rate per cell, whatever the learner
makes of it, beside Table A1's -1 cells.

Run: ``nice -n 5 .venv/bin/python bench/table_a1_per_state.py [--seeds 3] [--probe 20]``
(about 10 minutes on the shared 2-core machine with the defaults).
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
from gcs.rl.per_state import assemble_rows, train_per_state
from gcs.rl.qlearning import QLearningParams
from gcs.rl.scenario import ScenarioConfig, load_scenario

ROOT = Path(__file__).resolve().parents[1] / "mission_configs" / "scenarios"
NAMES = ("s1-open", "s2-narrow", "s3-field", "s4-wall", "s5-single")


def _rewards(scs: list[ScenarioConfig], **change: float) -> list[ScenarioConfig]:
    return [sc.model_copy(update={"rewards": {**sc.rewards, **change}}) for sc in scs]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=3)
    ap.add_argument("--probe", type=int, default=20, help="random-action sessions (0 = skip)")
    args = ap.parse_args()
    scs = [load_scenario(ROOT / f"table-a1-{n}.yaml") for n in NAMES]
    base = QLearningParams(alpha=1.0, gamma=0.0, sessions=100, failure_ends=True)
    configs: list[tuple[str, list[ScenarioConfig], QLearningParams, ColumnOrder]] = [
        ("Table A1 reading (alpha 1, gamma 0, -1 ends, 3b)", scs, base, ORDER_3B),
        ("column order 3a", scs, base, ORDER_3A),
        ("-1 does not end the session", scs, replace(base, failure_ends=False), ORDER_3B),
        ("no lag_failure", _rewards(scs, lag_failure=0.0), base, ORDER_3B),
        ("no wall failure (safe_wall_distance 0)", _rewards(scs, safe_wall_distance=0.0), base,
         ORDER_3B),
        ("alpha 0.1, gamma 0.5 (the shipped training's)", scs,
         QLearningParams(alpha=0.1, gamma=0.5, sessions=100), ORDER_3B),
    ]  # fmt: skip
    print(
        "| configuration | greedy (of 5) | -1 cells agree (of 55) | row rank corr | greedy S1..S5 |"
    )
    print("|---|---|---|---|---|")
    t0 = time.perf_counter()
    for label, sc, params, order in configs:
        comps = [
            compare(train_per_state(sc, params, seed, order=order)[0].result.q)
            for seed in range(args.seeds)
        ]
        g = ", ".join(str(c.greedy_matches) for c in comps)
        f = ", ".join(str(c.failure_agree) for c in comps)
        r = ", ".join(f"{c.mean_rank_correlation:+.2f}" for c in comps)
        acts = "; ".join(" ".join(f"A{row.greedy_ours + 1}" for row in c.rows) for c in comps)
        print(f"| {label} | {g} | {f} | {r} | {acts} |", flush=True)
    print(f"\n(seeds 0..{args.seeds - 1} per configuration; {time.perf_counter() - t0:.0f} s)")
    if args.probe:
        probes = [
            probe(SwarmEnv(sc, order=ORDER_3B), args.probe, np.random.default_rng(0)) for sc in scs
        ]
        rate = assemble_rows([p.failure_rate for p in probes])
        tries = assemble_rows([p.tries for p in probes]).astype(int)
        print(f"\nRandom-action probe, {args.probe} sessions per scenario, 3b order, row k on")
        print("scenario k: failure rate per cell (tries in brackets); Table A1's -1 cells marked !")
        for s in range(5):
            cells = [
                f"{rate[s, a]:.2f}({tries[s, a]})" + ("!" if TABLE_A1[s, a] < 0 else "")
                for a in range(11)
            ]
            print(f"S{s + 1}: " + " ".join(cells))
        agree = int(((rate > 0.5) == (TABLE_A1 < 0)).sum())
        print(f"cells where 'fails more often than not' agrees with Table A1: {agree}/55")
        c = compare(assemble_rows([p.mean_reward for p in probes]))
        greedy = " ".join(f"A{r.greedy_ours + 1}" for r in c.rows)
        print(f"mean reward per cell as a table: {c.summary()}; greedy {greedy}")
    print(f"(total {time.perf_counter() - t0:.0f} s)")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
