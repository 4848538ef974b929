"""Offline baselines for ``gcs evaluate``: the best single gain ratio, a genetic algorithm, ant colony
optimisation and particle swarm optimisation tuning one fixed ``(k_coh, k_rep)`` pair.

The paper (Section 1) reports that GA, ant colony and PSO reach results similar to RL but need many
iterations, so they tune offline and cannot re-plan online when the situation changes. Here they
search the gains in log space for the largest mean episode return (the same reward the Q-table is
trained on) over training seeds of the training scenario. The optimisers are small, textbook and
take an injected ``np.random.Generator``; they maximise any ``fitness(x) -> float`` over a box.
The default budgets are close: GA 10 + 5 x 8 = 50 evaluations, ACO 10 + 5 x 8 = 50, PSO 8 x 7 = 56.

Ant colony over a continuous box is ACO_R (Socha and Dorigo 2008, the continuous form of the
paper's reference [26]): an archive of the best solutions is the pheromone; each ant picks an
archive member with a rank-based weight (Gaussian in rank, width ``q * archive``) and samples
each coordinate from a Gaussian around it, its width ``xi`` times the archive's mean distance
from that member.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from gcs.rl.actions import ACTION_TABLE
from gcs.rl.env import SwarmEnv
from gcs.rl.policies import FixedGains, run_episode
from gcs.rl.scenario import ScenarioConfig

Fitness = Callable[[np.ndarray], float]


@dataclass(frozen=True)
class Tuned:
    """The best point found, its fitness, how many evaluations and seconds it took."""

    x: np.ndarray
    fitness: float
    evaluations: int
    seconds: float


def _bounds(bounds: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    b = np.asarray(bounds, dtype=float)
    if b.ndim != 2 or b.shape[1] != 2 or not np.all(b[:, 0] < b[:, 1]):
        raise ValueError(f"bounds: expected (D, 2) rows of [low, high] with low < high, got {b}")
    return b[:, 0], b[:, 1]


def genetic_algorithm(
    fitness: Fitness,
    bounds: np.ndarray,
    rng: np.random.Generator,
    population: int = 10,
    generations: int = 6,
    mutation: float = 0.15,
    elite: int = 2,
) -> Tuned:
    """Real-coded GA: tournament selection, blend crossover (BLX-0.5), Gaussian mutation, elitism."""
    lo, hi = _bounds(bounds)
    if population < 2 or generations < 1 or not 0 <= elite < population:
        raise ValueError("population must be >= 2, generations >= 1, 0 <= elite < population")
    t0 = time.perf_counter()
    span = hi - lo
    pop = lo + rng.random((population, len(lo))) * span
    fit = np.array([fitness(x) for x in pop])
    evals = population
    for _ in range(generations - 1):
        order = np.argsort(-fit)
        children = [pop[i].copy() for i in order[:elite]]
        while len(children) < population:
            parents = []
            for _ in range(2):
                a, b = rng.integers(population, size=2)
                parents.append(pop[a] if fit[a] >= fit[b] else pop[b])
            p1, p2 = parents
            low, high = np.minimum(p1, p2), np.maximum(p1, p2)
            reach = 0.5 * (high - low)
            child = rng.uniform(low - reach, high + reach)
            child = child + rng.normal(0.0, mutation, len(lo)) * span
            children.append(np.clip(child, lo, hi))
        pop = np.array(children)
        fit = np.array([fit[order[i]] if i < elite else fitness(x) for i, x in enumerate(pop)])
        evals += population - elite
    best = int(np.argmax(fit))
    return Tuned(pop[best].copy(), float(fit[best]), evals, time.perf_counter() - t0)


def ant_colony(
    fitness: Fitness,
    bounds: np.ndarray,
    rng: np.random.Generator,
    archive: int = 10,
    ants: int = 8,
    iterations: int = 5,
    q: float = 0.3,
    xi: float = 0.85,
) -> Tuned:
    """ACO_R: archive of ``archive`` solutions, ``ants`` new ones per iteration; maximises."""
    lo, hi = _bounds(bounds)
    if archive < 2 or ants < 1 or iterations < 1 or not q > 0 or not xi > 0:
        raise ValueError("archive must be >= 2, ants and iterations >= 1, q and xi > 0")
    t0 = time.perf_counter()
    pop = lo + rng.random((archive, len(lo))) * (hi - lo)
    fit = np.array([fitness(x) for x in pop])
    evals = archive
    ranks = np.arange(archive)
    w = np.exp(-(ranks**2) / (2.0 * (q * archive) ** 2))
    w = w / w.sum()
    for _ in range(iterations):
        order = np.argsort(-fit)
        pop, fit = pop[order], fit[order]
        new = np.empty((ants, len(lo)))
        for k in range(ants):
            j = int(rng.choice(archive, p=w))
            sigma = xi * np.abs(pop - pop[j]).sum(axis=0) / (archive - 1)
            new[k] = np.clip(rng.normal(pop[j], sigma + 1e-12), lo, hi)
        f_new = np.array([fitness(x) for x in new])
        evals += ants
        pop = np.vstack([pop, new])
        fit = np.concatenate([fit, f_new])
        keep = np.argsort(-fit)[:archive]
        pop, fit = pop[keep], fit[keep]
    best = int(np.argmax(fit))
    return Tuned(pop[best].copy(), float(fit[best]), evals, time.perf_counter() - t0)


def particle_swarm(
    fitness: Fitness,
    bounds: np.ndarray,
    rng: np.random.Generator,
    particles: int = 8,
    iterations: int = 7,
    inertia: float = 0.7,
    c_personal: float = 1.5,
    c_social: float = 1.5,
) -> Tuned:
    """Global-best PSO (Kennedy and Eberhart 1995) with inertia; positions clipped to the box."""
    lo, hi = _bounds(bounds)
    if particles < 1 or iterations < 1:
        raise ValueError("particles and iterations must be >= 1")
    t0 = time.perf_counter()
    span = hi - lo
    x = lo + rng.random((particles, len(lo))) * span
    v = (rng.random((particles, len(lo))) - 0.5) * span * 0.2
    f = np.array([fitness(p) for p in x])
    evals = particles
    best_x, best_f = x.copy(), f.copy()
    g = int(np.argmax(best_f))
    for _ in range(iterations - 1):
        r1, r2 = rng.random(x.shape), rng.random(x.shape)
        v = inertia * v + c_personal * r1 * (best_x - x) + c_social * r2 * (best_x[g] - x)
        x = np.clip(x + v, lo, hi)
        f = np.array([fitness(p) for p in x])
        evals += particles
        better = f > best_f
        best_x[better], best_f[better] = x[better], f[better]
        g = int(np.argmax(best_f))
    return Tuned(best_x[g].copy(), float(best_f[g]), evals, time.perf_counter() - t0)


def episode_return(
    scenario: ScenarioConfig, k_coh: float, k_rep: float, seeds: Sequence[int]
) -> float:
    """Mean total reward of fixed gains over ``seeds`` (the fitness the baselines maximise)."""
    env = SwarmEnv(scenario)
    out = []
    for s in seeds:
        ep = run_episode(
            scenario, FixedGains(k_coh, k_rep), np.random.default_rng(s), coverage=False, env=env
        )
        out.append(ep.metrics.total_reward)
    return float(np.mean(out))


def gain_bounds(base_gain: float) -> np.ndarray:
    """Log10 box for ``(k_coh, k_rep)``: from 1/60 of the base gain up to the base gain.

    The same magnitudes the actions span (their dominant gain is the base gain), so the
    comparison is about choosing per situation, not about a stiffer controller.
    """
    return np.log10(np.array([[base_gain / 60.0, base_gain]] * 2))


def tune_ga(
    scenario: ScenarioConfig, seeds: Sequence[int], rng: np.random.Generator, **kw: int
) -> tuple[FixedGains, Tuned]:
    t = genetic_algorithm(
        lambda x: episode_return(scenario, 10.0 ** x[0], 10.0 ** x[1], seeds),
        gain_bounds(scenario.base_gain),
        rng,
        **kw,
    )
    kc, kr = 10.0**t.x
    return FixedGains(float(kc), float(kr), name="GA-tuned gains"), t


def tune_aco(
    scenario: ScenarioConfig, seeds: Sequence[int], rng: np.random.Generator, **kw: int
) -> tuple[FixedGains, Tuned]:
    t = ant_colony(
        lambda x: episode_return(scenario, 10.0 ** x[0], 10.0 ** x[1], seeds),
        gain_bounds(scenario.base_gain),
        rng,
        **kw,
    )
    kc, kr = 10.0**t.x
    return FixedGains(float(kc), float(kr), name="ACO-tuned gains"), t


def tune_pso(
    scenario: ScenarioConfig, seeds: Sequence[int], rng: np.random.Generator, **kw: int
) -> tuple[FixedGains, Tuned]:
    t = particle_swarm(
        lambda x: episode_return(scenario, 10.0 ** x[0], 10.0 ** x[1], seeds),
        gain_bounds(scenario.base_gain),
        rng,
        **kw,
    )
    kc, kr = 10.0**t.x
    return FixedGains(float(kc), float(kr), name="PSO-tuned gains"), t


def candidate_ratios(base_gain: float) -> list[tuple[str, float, float]]:
    """Every distinct gain ratio of the action table, as ``(rule, k_coh, k_rep)``."""
    seen: dict[str, tuple[float, float]] = {}
    for row in ACTION_TABLE:
        for a in row:
            seen.setdefault(a.rule(), a.gains(base_gain))
    return [(rule, kc, kr) for rule, (kc, kr) in seen.items()]


def best_fixed_ratio(scenario: ScenarioConfig, seeds: Sequence[int]) -> tuple[FixedGains, Tuned]:
    """Exhaustive search over ``candidate_ratios``: the best single ratio for the whole mission."""
    t0 = time.perf_counter()
    scored = [
        (episode_return(scenario, kc, kr, seeds), rule, kc, kr)
        for rule, kc, kr in candidate_ratios(scenario.base_gain)
    ]
    f, rule, kc, kr = max(scored, key=lambda s: s[0])
    tuned = Tuned(np.log10([kc, kr]), f, len(scored), time.perf_counter() - t0)
    return FixedGains(kc, kr, name=f"best fixed ratio ({rule})"), tuned
