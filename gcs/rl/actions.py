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

Action sets. ``paper`` (the default, above) is the set of Figure 3a and of Table A1's columns
and never changes. ``task`` is this project's set for the layout task of issue 21, where the gains
must do the avoiding: S1 and S5 as the paper prints them, S2-S4 ``{1.5, 2, 3, 4, 6}``. The
evidence for it: a table trained with the paper set picked the mildest ratio offered in S2, S3 and
S4 (``k_coh = 8 / 6 k_rep``, ``k_rep = 4 k_coh``), and most of its collisions were between agents
of a swarm contracted too hard (docs/rl-boids.md, "A task where the trade-off is real").
``task-paper-s4`` is the task set with the paper's S4 row ``4 * {1..5}`` back (see
``TASK_PAPER_S4_RATIOS``).

Column order. Figure 3b labels the same columns differently from 3a: A1..A5 ``k_coh = r_5..r_1
k_rep`` (strongest contraction first), A6 ``k_rep = k_coh``, A7..A11 ``k_rep = r_1..r_5 k_coh``,
so the columns run from most contracted to most expanded. Its S5 row prints ``k_rep = k_coh`` at
both A6 and A11 and omits ``k_rep = 2 k_coh`` (and does not reverse S5's A1..A5); read as a
typesetting slip, S1's pattern is applied to every state. ``ORDER_3A`` is the default and what
every shipped table uses; ``ORDER_3B`` is the order under which Table A1 reads coherently
(docs/rl-boids.md, "Appendix A reproduced").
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

# The task set (see the module docstring): milder steps in S2-S4, starting below S5's mildest.
TASK_RATIOS: tuple[tuple[float, ...], ...] = (
    STATE_RATIOS[0],
    (1.5, 2.0, 3.0, 4.0, 6.0),
    (1.5, 2.0, 3.0, 4.0, 6.0),
    (1.5, 2.0, 3.0, 4.0, 6.0),
    STATE_RATIOS[4],
)
# The task set with the paper's S4 row: a table trained with the task set flew its strongest S4
# expansion (k_rep = 6 k_coh) near walls and still earned a third of what the fixed 50:1 earned
# there (docs/rl-boids.md), so near a wall the paper's stronger steps are offered again.
TASK_PAPER_S4_RATIOS: tuple[tuple[float, ...], ...] = (
    *TASK_RATIOS[:3],
    STATE_RATIOS[3],
    TASK_RATIOS[4],
)

ActionSet = Literal["paper", "task", "task-paper-s4"]
PAPER_ACTIONS: ActionSet = "paper"
TASK_ACTIONS: ActionSet = "task"
TASK_PAPER_S4_ACTIONS: ActionSet = "task-paper-s4"
ACTION_SETS: tuple[ActionSet, ...] = (PAPER_ACTIONS, TASK_ACTIONS, TASK_PAPER_S4_ACTIONS)
_RATIOS = {
    PAPER_ACTIONS: STATE_RATIOS,
    TASK_ACTIONS: TASK_RATIOS,
    TASK_PAPER_S4_ACTIONS: TASK_PAPER_S4_RATIOS,
}

Dominant = Literal["coh", "rep", "equal"]
ColumnOrder = Literal["3a", "3b"]
ORDER_3A: ColumnOrder = "3a"
ORDER_3B: ColumnOrder = "3b"
COLUMN_ORDERS: tuple[ColumnOrder, ...] = (ORDER_3A, ORDER_3B)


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


def _ratios(action_set: ActionSet) -> tuple[tuple[float, ...], ...]:
    if action_set not in _RATIOS:
        raise ValueError(
            f"action_set: expected one of {', '.join(ACTION_SETS)}, got {action_set!r}"
        )
    return _RATIOS[action_set]


def actions_for_state(
    state: int, order: ColumnOrder = ORDER_3A, action_set: ActionSet = PAPER_ACTIONS
) -> tuple[Action, ...]:
    """The eleven actions of ``state`` (index 0..4) in Figure 3a's or 3b's column order."""
    ratios = _ratios(action_set)[_check_state(state)]
    if order == ORDER_3A:
        kinds: list[tuple[Dominant, float]] = [("coh", r) for r in ratios]
        kinds += [("rep", r) for r in ratios]
        kinds.append(("equal", 1.0))
    elif order == ORDER_3B:
        kinds = [("coh", r) for r in reversed(ratios)]
        kinds.append(("equal", 1.0))
        kinds += [("rep", r) for r in ratios]
    else:
        raise ValueError(f"order: expected one of {', '.join(COLUMN_ORDERS)}, got {order!r}")
    return tuple(Action(f"A{i + 1}", d, r) for i, (d, r) in enumerate(kinds))


def action_table(
    order: ColumnOrder = ORDER_3A, action_set: ActionSet = PAPER_ACTIONS
) -> tuple[tuple[Action, ...], ...]:
    """``[state][action]`` for every state in ``order``."""
    return tuple(actions_for_state(s, order, action_set) for s in range(N_STATES))


ACTION_TABLE: tuple[tuple[Action, ...], ...] = action_table(ORDER_3A)
ACTION_TABLE_3B: tuple[tuple[Action, ...], ...] = action_table(ORDER_3B)
_TABLES = {(o, a): action_table(o, a) for o in COLUMN_ORDERS for a in ACTION_SETS}


def action(
    state: int, index: int, order: ColumnOrder = ORDER_3A, action_set: ActionSet = PAPER_ACTIONS
) -> Action:
    _ratios(action_set)
    table = _TABLES[(ORDER_3B if order == ORDER_3B else ORDER_3A, action_set)]
    return table[_check_state(state)][_check_action(index)]


def gains(
    state: int,
    index: int,
    base_gain: float,
    order: ColumnOrder = ORDER_3A,
    action_set: ActionSet = PAPER_ACTIONS,
) -> tuple[float, float]:
    """``(k_coh, k_rep)`` of action ``index`` (0..10) in ``state`` (0..4) at ``base_gain``."""
    return action(state, index, order, action_set).gains(base_gain)


def describe(state: int, index: int) -> str:
    """``S1/A9 (k_rep = 40 k_coh)`` for timelines and summaries."""
    a = action(state, index)
    return f"{STATE_LABELS[state]}/{a.label} ({a.rule()})"
