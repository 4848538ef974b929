"""One simulated run of a scenario with a Q-table policy: metrics, timeline, figure, animation.

``gcs simulate`` is a thin wrapper over ``simulate``; tests call ``simulate`` directly.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gcs.rl.env import Decision, SwarmEnv
from gcs.rl.metrics import RunMetrics
from gcs.rl.plotting import animate, top_view
from gcs.rl.policies import Episode, Policy, run_episode
from gcs.rl.scenario import ScenarioConfig
from gcs.rl.states import STATE_LABELS, STATE_NAMES

DEFAULT_TABLE = (
    Path(__file__).resolve().parents[2] / "mission_configs" / "qtables" / "paper-table-a1.yaml"
)


@dataclass(frozen=True)
class Span:
    """Consecutive decisions with the same state and action."""

    t0: float
    t1: float
    state: int
    action: int
    k_coh: float
    k_rep: float
    failures: int
    decisions: int


def spans(timeline: list[Decision], t_end: float) -> list[Span]:
    out: list[Span] = []
    for k, d in enumerate(timeline):
        t1 = timeline[k + 1].t if k + 1 < len(timeline) else t_end
        fail = int(d.reward < 0)
        if out and out[-1].state == d.state and out[-1].action == d.action:
            last = out[-1]
            out[-1] = Span(
                last.t0, t1, d.state, d.action, d.k_coh, d.k_rep,
                last.failures + fail, last.decisions + 1,
            )  # fmt: skip
        else:
            out.append(Span(d.t, t1, d.state, d.action, d.k_coh, d.k_rep, fail, 1))
    return out


def span_label(s: Span) -> str:
    act = f"A{s.action + 1}" if s.action >= 0 else "fixed"
    return f"{STATE_LABELS[s.state]} {STATE_NAMES[s.state]:<15} {act:<5}"


@dataclass
class SimulationResult:
    episode: Episode
    png: Path | None
    gif: Path | None

    @property
    def metrics(self) -> RunMetrics:
        return self.episode.metrics

    @property
    def env(self) -> SwarmEnv:
        return self.episode.env


def simulate(
    scenario: ScenarioConfig,
    policy: Policy,
    seed: int,
    out_dir: str | Path | None,
    gif: bool = False,
    title: str | None = None,
) -> SimulationResult:
    """Fly ``scenario`` once (spawn jitter from ``seed``); write ``<name>.png`` (and ``.gif``)."""
    env = SwarmEnv(scenario, record=True, coverage=True)
    episode = run_episode(scenario, policy, np.random.default_rng(seed), env=env)
    png = anim = None
    if out_dir is not None:
        out = Path(out_dir)
        m = episode.metrics
        done = f"done in {m.time_to_complete:.1f} s" if m.completed else "time limit reached"
        head = title or f"{scenario.name}: {scenario.agents.count} agents, {policy.name}"
        full = (
            f"{head} | coverage {m.coverage:.1%}, collisions {m.collisions}, "
            f"min distance {m.min_distance:.2f} m, {done}"
        )
        png = top_view(env, out / f"{scenario.name}.png", full)
        if gif:
            anim = animate(env, out / f"{scenario.name}.gif", head)
    return SimulationResult(episode, png, anim)
