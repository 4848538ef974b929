"""Time one ``velocity_command`` step for growing swarms and fit the growth exponent.

Agents are spread uniformly at about one per d0^3 (realistic density: every agent has a
full topological neighbourhood) in an arena with five cylinders and two spheres, so every
obstacle kind and the walls are active. For each N the step is timed in short batches;
the best batch (least disturbed by other processes), the median, and the best thread CPU
time (which leaves out time the scheduler gave to other processes) are printed in
microseconds per step, then the log-log slope over the larger swarms.

Run: ``.venv/bin/python bench/bench_swarm_step.py [--budget SECONDS]``.
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np

from gcs.swarm import ControllerParams, ObstacleSet, velocity_command

SIZES = (3, 32, 256, 1024, 4096)
FIT_FROM = 256
BATCH_SECONDS = 2e-3


@dataclass(frozen=True)
class Scene:
    positions: np.ndarray
    previous: np.ndarray
    leader: np.ndarray
    obstacles: ObstacleSet


def scene(n: int, rng: np.random.Generator, params: ControllerParams) -> Scene:
    half = 0.5 * params.boids.d0 * max(n, 8) ** (1.0 / 3.0)  # (2 half)^3 = n d0^3
    lo = np.array([-half, -half, -2.0 * half - 1.0])
    hi = np.array([half, half, -1.0])
    p = rng.uniform(lo, hi, size=(n, 3))
    obstacles = ObstacleSet(
        cylinder_centres=rng.uniform(lo[:2], hi[:2], size=(5, 2)),
        cylinder_radii=np.full(5, 0.3),
        cylinder_tops=np.full(5, lo[2] + 0.5),
        sphere_centres=rng.uniform(lo, hi, size=(2, 3)),
        sphere_radii=np.full(2, 0.4),
        arena_lo=lo - 0.5,
        arena_hi=hi + 0.5,
    )
    leader = p.mean(axis=0) + np.array([2.0, 0.0, 0.0])
    return Scene(p, rng.normal(0.0, 0.2, size=(n, 3)), leader, obstacles)


def time_step(s: Scene, params: ControllerParams, budget: float) -> tuple[float, float, float]:
    """Best and median wall-clock, and best thread-CPU, microseconds per step over batches
    of about ``BATCH_SECONDS``."""

    def step() -> None:
        velocity_command(s.positions, s.previous, s.leader, s.obstacles, 0.5, 1.0, params, 0.02)

    t0 = time.perf_counter()
    step()
    loops = max(1, int(BATCH_SECONDS / max(time.perf_counter() - t0, 1e-7)))
    wall: list[float] = []
    cpu: list[float] = []
    deadline = time.perf_counter() + budget
    while len(wall) < 5 or (time.perf_counter() < deadline and len(wall) < 2000):
        t0, c0 = time.perf_counter(), time.thread_time()
        for _ in range(loops):
            step()
        wall.append((time.perf_counter() - t0) / loops)
        cpu.append((time.thread_time() - c0) / loops)
    return min(wall) * 1e6, float(np.median(wall)) * 1e6, min(cpu) * 1e6


def exponent(sizes: list[int], times: list[float]) -> float:
    return float(np.polyfit(np.log(sizes), np.log(times), 1)[0])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--budget", type=float, default=2.0, help="seconds of timing per size")
    args = ap.parse_args()
    rng = np.random.default_rng(0)
    params = ControllerParams()
    rows = [(n, *time_step(scene(n, rng, params), params, args.budget)) for n in SIZES]
    print(f"{'N':>6} {'best us/step':>13} {'median':>10} {'best CPU':>10} {'us/agent':>9}")
    for n, best, med, cpu in rows:
        print(f"{n:>6} {best:>13.1f} {med:>10.1f} {cpu:>10.1f} {best / n:>9.2f}")
    big = [r for r in rows if r[0] >= FIT_FROM]
    sizes = [r[0] for r in big]
    print(
        f"growth exponent (log-log fit, N >= {FIT_FROM}): "
        f"{exponent(sizes, [r[1] for r in big]):.2f} wall, "
        f"{exponent(sizes, [r[3] for r in big]):.2f} CPU"
    )


if __name__ == "__main__":
    main()
