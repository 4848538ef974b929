"""Actions A1..A11: ratios between the cohesion gain ``k_coh`` and the repulsion gain ``k_rep``.

Figure 3a of the paper, per state ``s`` with five ratios ``r_1..r_5``:

- A1..A5: ``k_coh = r_i * k_rep`` (cohesion dominates: the swarm contracts),
- A6..A10: ``k_rep = r_i * k_coh`` (repulsion dominates: the swarm expands),
- A11: ``k_rep = k_coh``.

S1 uses ``{10, 20, 30, 40, 50}`` and S5 ``{2, 3, 4, 5, 6}`` as printed. Figure 3a shows S2-S4 as
dots; this project fills them with steps between the two: S2 ``8 * {1..5}``, S3 ``6 * {1..5}``,
S4 ``4 * {1..5}``.

A ratio becomes two gains through the *base gain* ``g``: the dominant gain equals ``g`` and the
other is ``g / ratio``. Holding the larger gain at ``g`` keeps the discrete Boids step
``p += dt * u`` equally stiff for every action, so no action is unstable merely by being large.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from gcs.rl.states import N_STATES, STATE_LABELS

N_ACTIONS = 11
ACTION_LABELS = tuple(f"A{i + 1}" for i in range(N_ACTIONS))

STATE_RATIOS: tuple[tuple[float, ...], ...] = (
    (10.0, 20.0, 30.0, 40.0, 50.0),
    (8.0, 16.0, 24.0, 32.0, 40.0),
    (6.0, 12.0, 18.0, 24.0, 30.0),
    (4.0, 8.0, 12.0, 16.0, 20.0),
    (2.0, 3.0, 4.0, 5.0, 6.0),
)

Dominant = Literal["coh", "rep", "equal"]


@dataclass(frozen=True)
class Action:
    """One column of Figure 3a for one state: which gain dominates and by what ratio (>= 1)."""

    label: str
    dominant: Dominant
    ratio: float

    def __post_init__(self) -> None:
        if not (np.isfinite(self.ratio) and self.ratio >= 1.0):
            raise ValueError(f"{self.label}: ratio must be a finite number >= 1, got {self.ratio}")
        if self.dominant == "equal" and self.ratio != 1.0:
            raise ValueError(f"{self.label}: an 'equal' action has ratio 1, got {self.ratio}")

    def relative_gains(self) -> tuple[float, float]:
        """``(k_coh, k_rep)`` for base gain 1."""
        if self.dominant == "coh":
            return 1.0, 1.0 / self.ratio
        if self.dominant == "rep":
            return 1.0 / self.ratio, 1.0
        return 1.0, 1.0

    def gains(self, base_gain: float) -> tuple[float, float]:
        """``(k_coh, k_rep)`` with the dominant gain equal to ``base_gain``."""
        if not (np.isfinite(base_gain) and base_gain > 0):
            raise ValueError(f"base_gain: must be a finite number > 0, got {base_gain!r}")
        c, r = self.relative_gains()
        return c * base_gain, r * base_gain

    def rule(self) -> str:
        """The Figure 3a cell, e.g. ``k_coh = 10 k_rep``."""
        if self.dominant == "coh":
            return f"k_coh = {self.ratio:g} k_rep"
        if self.dominant == "rep":
            return f"k_rep = {self.ratio:g} k_coh"
        return "k_rep = k_coh"


def _check_state(state: int) -> int:
    if not (isinstance(state, int | np.integer) and 0 <= state < N_STATES):
        raise ValueError(f"state: expected an index 0..{N_STATES - 1} (S1..S5), got {state!r}")
    return int(state)


def _check_action(action: int) -> int:
    if not (isinstance(action, int | np.integer) and 0 <= action < N_ACTIONS):
        raise ValueError(f"action: expected an index 0..{N_ACTIONS - 1} (A1..A11), got {action!r}")
    return int(action)


def actions_for_state(state: int) -> tuple[Action, ...]:
    """The eleven actions of ``state`` (index 0..4)."""
    ratios = STATE_RATIOS[_check_state(state)]
    out = [Action(f"A{i + 1}", "coh", r) for i, r in enumerate(ratios)]
    out += [Action(f"A{i + 6}", "rep", r) for i, r in enumerate(ratios)]
    out.append(Action("A11", "equal", 1.0))
    return tuple(out)


ACTION_TABLE: tuple[tuple[Action, ...], ...] = tuple(actions_for_state(s) for s in range(N_STATES))


def action(state: int, index: int) -> Action:
    return ACTION_TABLE[_check_state(state)][_check_action(index)]


def gains(state: int, index: int, base_gain: float) -> tuple[float, float]:
    """``(k_coh, k_rep)`` of action ``index`` (0..10) in ``state`` (0..4) at ``base_gain``."""
    return action(state, index).gains(base_gain)


def describe(state: int, index: int) -> str:
    """``S1/A9 (k_rep = 40 k_coh)`` for timelines and summaries."""
    a = action(state, index)
    return f"{STATE_LABELS[state]}/{a.label} ({a.rule()})"
