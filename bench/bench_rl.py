"""Time a full RL-Boids training run and one simulation of the 32-agent scenario.

Targets on the 2-core development machine: 100 training sessions of ``paper-32`` under 30 s, and
a simulation faster than 50x real time (simulated seconds per wall second). The simulation is
timed as ``gcs simulate`` runs it, with coverage bookkeeping, but without drawing the figure.

Run: ``.venv/bin/python bench/bench_rl.py [--sessions N] [--repeats R]``.
"""

from __future__ import annotations

import argparse
import time
from pathlib import Path

import numpy as np

from gcs.rl.policies import TablePolicy, run_episode
from gcs.rl.qlearning import QLearningParams
from gcs.rl.qtable import load_qtable
from gcs.rl.scenario import load_scenario
from gcs.rl.training import train_scenario

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
TRAIN_TARGET_S = 30.0
SPEEDUP_TARGET = 50.0


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3, help="simulation runs (best is reported)")
    args = ap.parse_args()
    sc = load_scenario(ROOT / "scenarios" / "paper-32.yaml")

    t0, c0 = time.perf_counter(), time.process_time()
    trained = train_scenario(sc, QLearningParams(sessions=args.sessions), seed=0)
    train_s = time.perf_counter() - t0
    train_cpu = time.process_time() - c0
    steps = trained.result.decisions * sc.steps_per_decision
    ok = "met" if train_s < TRAIN_TARGET_S or args.sessions != 100 else "MISSED"
    print(
        f"training  paper-32, {args.sessions} sessions, {trained.result.decisions} decisions, "
        f"~{steps} control steps of 32 agents"
    )
    print(
        f"          {train_s:6.1f} s wall  ({train_s / args.sessions * 1e3:.0f} ms/session, "
        f"{train_s / max(steps, 1) * 1e6:.0f} us/control step)  target < {TRAIN_TARGET_S:.0f} s: {ok}"
    )
    print(
        f"          {train_cpu:6.1f} s CPU   (wall minus CPU: waiting for a core on a busy machine)"
    )

    table = load_qtable(ROOT / "qtables" / "trained-paper-32.yaml")
    policy = TablePolicy(table, sc.base_gain)
    best = best_cpu = np.inf
    sim_t = 0.0
    decision_us: list[float] = []
    for r in range(args.repeats):
        t0, c0 = time.perf_counter(), time.process_time()
        ep = run_episode(sc, policy, np.random.default_rng(r), coverage=True)
        best = min(best, time.perf_counter() - t0)
        best_cpu = min(best_cpu, time.process_time() - c0)
        sim_t = ep.metrics.sim_time
        decision_us.append(ep.mean_decision_seconds * 1e6)
    speedup = sim_t / best
    ok = "met" if speedup > SPEEDUP_TARGET else "MISSED"
    print(
        f"simulate  paper-32, {sim_t:.1f} s simulated in {best:.2f} s wall, {best_cpu:.2f} s CPU "
        f"(best of {args.repeats})"
    )
    print(
        f"          {speedup:6.0f}x real time  target > {SPEEDUP_TARGET:.0f}x: {ok}; "
        f"decision (classify + table lookup) {min(decision_us):.0f} us"
    )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
