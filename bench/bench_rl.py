"""Time a full RL-Boids training run and one simulation of the 32-agent scenario.

Targets on the 2-core development machine: 100 training sessions of ``paper-32`` under 30 s, and
a simulation faster than 50x real time (simulated seconds per wall second). The simulation is
timed as ``gcs simulate`` runs it, with coverage bookkeeping, but without drawing the figure.

Issue 21's target: 1000 training episodes over generated layouts (``gcs.rl.layouts``, the
``task-32`` swarm, last-resort field) in under 60 s wall on the 2 cores, with the compiled kernels
(``gcs.rl.kernels``) and episodes in parallel processes (``gcs.rl.task_training``). Printed with
the CPU time of every process, and the numpy reference's speed on the same episodes as a ratio
measured in this run.

Run: ``.venv/bin/python bench/bench_rl.py [--sessions N] [--repeats R] [--episodes E] [--workers W]``
(``--only layouts`` or ``--only paper`` for one half).
"""

from __future__ import annotations

import argparse
import os
import resource
import time
from pathlib import Path

import numpy as np

from gcs.rl.kernels import available as kernels_available
from gcs.rl.policies import TablePolicy, run_episode
from gcs.rl.qlearning import QLearningParams
from gcs.rl.qtable import load_qtable
from gcs.rl.scenario import load_scenario
from gcs.rl.task_training import TaskTrainingParams, _init, fly_episode, train_on_layouts
from gcs.rl.training import train_scenario

ROOT = Path(__file__).resolve().parents[1] / "mission_configs"
TRAIN_TARGET_S = 30.0
SPEEDUP_TARGET = 50.0
LAYOUT_TARGET_S = 60.0
TRAIN_LAYOUTS = list(range(200))  # layout seeds training draws from; evaluation uses 10000+


def _children_cpu() -> float:
    r = resource.getrusage(resource.RUSAGE_CHILDREN)
    return r.ru_utime + r.ru_stime


def bench_layouts(episodes: int, workers: int) -> None:
    template = load_scenario(ROOT / "scenarios" / "task-32.yaml")
    kernel = "numba" if kernels_available() else "numpy"
    params = TaskTrainingParams(episodes=episodes, workers=workers, kernel=kernel)
    # Compile (numba caches to disk; the first run of a checkout pays it once) outside the clock.
    _init(template)
    q, v = np.zeros((5, 11)), np.zeros((5, 11), dtype=int)
    fly_episode(0, params.field, q, v, 1.0, (0, 0), kernel)
    t0, c0, k0 = time.perf_counter(), time.process_time(), _children_cpu()
    res = train_on_layouts(template, TRAIN_LAYOUTS, params, seed=0)
    wall = time.perf_counter() - t0
    cpu = time.process_time() - c0 + _children_cpu() - k0
    decisions = int(res.visits.sum())
    ok = "met" if wall < LAYOUT_TARGET_S else "MISSED"
    print(
        f"layouts   {episodes} episodes over {len(TRAIN_LAYOUTS)} generated layouts, kernel "
        f"{kernel}, {workers} workers, {decisions} decisions"
    )
    print(
        f"          {wall:6.1f} s wall  ({wall / episodes * 1e3:.0f} ms/episode)  target < "
        f"{LAYOUT_TARGET_S:.0f} s for 1000: {ok if episodes == 1000 else 'n/a'}"
    )
    print(
        f"          {cpu:6.1f} s CPU over all processes; load average now "
        f"{os.getloadavg()[0]:.1f} on {os.cpu_count()} cores"
    )
    print(f"          every state-action pair tried: {bool((res.visits > 0).all())}")
    # The numpy reference on the same few episodes, one process each way: a ratio from one run.
    if kernel == "numba":
        n = 6
        times = {}
        for k in ("numpy", "numba"):
            c = time.process_time()
            for i in range(n):
                fly_episode(TRAIN_LAYOUTS[i], params.field, q, v, 1.0, (1, i), k)
            times[k] = time.process_time() - c
        print(
            f"          numpy reference: {times['numpy'] / n * 1e3:.0f} ms CPU/episode, numba "
            f"{times['numba'] / n * 1e3:.0f} ms: {times['numpy'] / times['numba']:.1f}x"
        )


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--sessions", type=int, default=100)
    ap.add_argument("--repeats", type=int, default=3, help="simulation runs (best is reported)")
    ap.add_argument("--episodes", type=int, default=1000, help="episodes over generated layouts")
    ap.add_argument("--workers", type=int, default=2, help="processes flying the episodes")
    ap.add_argument("--only", choices=("paper", "layouts"), default=None)
    args = ap.parse_args()
    if args.only != "paper":
        bench_layouts(args.episodes, args.workers)
    if args.only == "layouts":
        return 0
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
