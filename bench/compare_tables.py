"""Compare Q-tables (and fixed gains) on generated layouts: the quick check behind a table choice.

Not the report: ``gcs evaluate --task`` tunes the baselines and gives intervals and paired tests.
This flies each policy on the given layout seeds (validation seeds, neither the training seeds
0..199 nor the held-out 10000..) and prints, per policy and layout, the runs with any collision,
collisions per run (between agents / with obstacles and walls), completed runs and coverage,
then one total line per policy.

    python bench/compare_tables.py --layouts 5000-5005 --seeds 5 --field last-resort \
        T1.yaml T2.yaml fixed:0.04/2.0
"""

from __future__ import annotations

import argparse
import time

import numpy as np

from gcs.rl.policies import FixedGains, Policy, TablePolicy
from gcs.rl.qtable import load_qtable
from gcs.rl.scenario import load_scenario
from gcs.rl.task_evaluation import LayoutRef, Runner, layout_name


def _range(text: str) -> list[int]:
    lo, _, hi = text.partition("-")
    return list(range(int(lo), int(hi or lo) + 1))


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    p.add_argument("policies", nargs="+", help="table YAML files, or fixed:K_COH/K_REP")
    p.add_argument("--template", default="mission_configs/scenarios/task-32.yaml")
    p.add_argument("--layouts", default="5000-5005", help="generated layout seeds, A-B")
    p.add_argument("--files", nargs="*", default=[], help="scenario files flown too")
    p.add_argument("--seeds", type=int, default=5, help="spawn seeds 1000.. per layout")
    p.add_argument("--field", default="last-resort", choices=("full", "last-resort"))
    p.add_argument("--scale", type=float, default=1.0)
    args = p.parse_args()
    template = load_scenario(args.template)
    refs: list[LayoutRef] = [("generated", s) for s in _range(args.layouts)]
    refs += [("file", f) for f in args.files]
    policies: list[tuple[str, Policy]] = []
    for spec in args.policies:
        if spec.startswith("fixed:"):
            kc, kr = (float(x) for x in spec[6:].split("/"))
            policies.append((spec, FixedGains(kc, kr)))
        else:
            table = load_qtable(spec)
            policies.append((spec.rsplit("/", 1)[-1], TablePolicy(table, template.base_gain)))
    seeds = list(range(1000, 1000 + args.seeds))
    runner = Runner(template, 2, "numba", args.scale)
    t0 = time.perf_counter()
    try:
        jobs = [(r, args.field, pol, s, True) for _, pol in policies for r in refs for s in seeds]
        flown = runner.fly(jobs)
    finally:
        runner.close()
    k = 0
    for name, _ in policies:
        collided = completed = runs = 0
        per_run, cover = [], []
        for ref in refs:
            m = [f.metrics for f in flown[k : k + len(seeds)]]
            k += len(seeds)
            col = sum(x.collisions > 0 for x in m)
            agent = float(np.mean([x.collisions_agent for x in m]))
            other = float(np.mean([x.collisions_obstacle + x.collisions_wall for x in m]))
            done = sum(x.completed for x in m)
            cov = float(np.mean([x.coverage for x in m]))
            collided, completed, runs = collided + col, completed + done, runs + len(m)
            per_run.append(agent + other)
            cover.append(cov)
            print(
                f"{name:28s} {layout_name(ref):16s} collided {col}/{len(m)} "
                f"agent/run {agent:6.1f} other/run {other:5.1f} completed {done}/{len(m)} "
                f"coverage {cov:.3f}"
            )
        print(
            f"TOTAL {name:28s} collided {collided}/{runs} completed {completed}/{runs} "
            f"collisions/run {np.mean(per_run):.1f} coverage {np.mean(cover):.3f}"
        )
    print(f"{time.perf_counter() - t0:.0f} s wall, field {args.field}, seeds {seeds}")


if __name__ == "__main__":
    main()
