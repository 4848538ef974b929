"""Appendix A, Table A1, against a learned table: cell by cell, greedy actions and the -1 pattern.

The comparison is about the *pattern* the paper printed, not its magnitudes (Table A1's values
are sums of inter-agent distances in an arena the paper never specifies):

- greedy action per state (the parameters the paper flies);
- failure cells: Table A1 prints exactly -1 in 18 of 55 cells. A learned cell counts as a
  failure cell when its value is negative (with ``alpha = 1, gamma = 0`` and failures ending
  the session, a cell holds the reward of its last try, so exactly -1);
- the order of the values within each row (Spearman's rank correlation over the 11 columns).

Column order matters: the values must be compared in the order the table was learned in
(``gcs.rl.actions``, Figure 3a or 3b); a table file records it in ``provenance.column_order``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.stats import spearmanr

from gcs.rl.actions import N_ACTIONS
from gcs.rl.qlearning import Environment
from gcs.rl.states import N_STATES, STATE_LABELS

TABLE_A1 = np.array(
    [
        [81, 97, 113, 124, 133, 265, 173, 256, 867, 647, 345],
        [159, 130, 106, 88, 84, 217, 1014, -1, -1, -1, -1],
        [32, 58, 65, 72, 102, 124, 156, 221, 268, 391, 215],
        [85, 100, 127, 164, 245, 630, -1, -1, -1, -1, -1],
        [-1, -1, -1, -1, -1, -1, -1, -1, 79, 397, -1],
    ],
    dtype=float,
)
TABLE_A1.setflags(write=False)
TABLE_A1_GREEDY = tuple(
    int(a) for a in TABLE_A1.argmax(axis=1)
)  # S1 A9, S2 A7, S3 A10, S4 A6, S5 A10


def failure_cells(values: np.ndarray) -> np.ndarray:
    """``(5, 11)`` bool: the cells whose value is negative (failures dominated their tries)."""
    v = np.asarray(values, dtype=float)
    if v.shape != (N_STATES, N_ACTIONS):
        raise ValueError(f"values: expected shape {(N_STATES, N_ACTIONS)}, got {v.shape}")
    return np.asarray(v < 0)


@dataclass(frozen=True)
class RowComparison:
    state: str
    greedy_paper: int
    greedy_ours: int
    failure_agree: int  # of 11 cells, how many agree on failure / no failure
    rank_correlation: float  # Spearman over the row (nan for a constant row)

    @property
    def greedy_match(self) -> bool:
        return self.greedy_paper == self.greedy_ours


@dataclass(frozen=True)
class Comparison:
    rows: tuple[RowComparison, ...]
    ours: np.ndarray

    @property
    def greedy_matches(self) -> int:
        return sum(r.greedy_match for r in self.rows)

    @property
    def failure_agree(self) -> int:
        return sum(r.failure_agree for r in self.rows)

    @property
    def mean_rank_correlation(self) -> float:
        rho = [r.rank_correlation for r in self.rows if np.isfinite(r.rank_correlation)]
        return float(np.mean(rho)) if rho else float("nan")

    def summary(self) -> str:
        return (
            f"greedy {self.greedy_matches}/5, failure cells {self.failure_agree}/55, "
            f"mean row rank correlation {self.mean_rank_correlation:+.2f}"
        )


def greedy(values: np.ndarray) -> tuple[int, ...]:
    """Argmax per row; a constant row (never learned) yields A11 as ``QTable.greedy_action``."""
    v = np.asarray(values, dtype=float)
    return tuple(N_ACTIONS - 1 if np.all(r == r[0]) else int(np.argmax(r)) for r in v)


def compare(values: np.ndarray, paper: np.ndarray = TABLE_A1) -> Comparison:
    """Compare a learned ``(5, 11)`` table (same column order as ``paper``) with Table A1."""
    v = np.asarray(values, dtype=float)
    fo, fp = failure_cells(v), failure_cells(paper)
    go, gp = greedy(v), greedy(paper)
    rows = []
    for s in range(N_STATES):
        if np.all(v[s] == v[s][0]):
            rho = float("nan")
        else:
            rho = float(spearmanr(v[s], paper[s]).statistic)
        rows.append(RowComparison(STATE_LABELS[s], gp[s], go[s], int(np.sum(fo[s] == fp[s])), rho))
    return Comparison(tuple(rows), v)


def _cell(x: float) -> str:
    return "-1" if x == -1 else f"{x:.0f}" if abs(x) >= 10 else f"{x:.2f}"


def comparison_markdown(c: Comparison, rules: list[list[str]] | None = None) -> list[str]:
    """Markdown lines: each cell ``paper / ours``, failure cells in bold, greedy marked ``*``."""
    fo, fp = failure_cells(c.ours), failure_cells(TABLE_A1)
    go, gp = greedy(c.ours), greedy(TABLE_A1)
    head = (
        "| state | "
        + " | ".join(f"A{i + 1}" for i in range(N_ACTIONS))
        + " | greedy | -1 agree | rank corr |"
    )
    lines = [head, "|---" * (N_ACTIONS + 4) + "|"]
    for s, row in enumerate(c.rows):
        cells = []
        for a in range(N_ACTIONS):
            p = _cell(float(TABLE_A1[s, a])) + ("*" if gp[s] == a else "")
            o = _cell(float(c.ours[s, a])) + ("*" if go[s] == a else "")
            mark = "" if fo[s, a] == fp[s, a] else " ≠"
            cells.append(f"{p} / {o}{mark}")
        rho = f"{row.rank_correlation:+.2f}" if np.isfinite(row.rank_correlation) else "-"
        lines.append(
            f"| {row.state} | "
            + " | ".join(cells)
            + f" | A{row.greedy_paper + 1} / A{row.greedy_ours + 1}"
            + (" ✓" if row.greedy_match else "")
            + f" | {row.failure_agree}/11 | {rho} |"
        )
    if rules is not None:
        lines += [
            "",
            "Columns in this order: "
            + "; ".join(
                f"{STATE_LABELS[s]}: " + ", ".join(f"A{i + 1} {r}" for i, r in enumerate(rules[s]))
                for s in (0, 4)
            )
            + ".",
        ]
    return lines


@dataclass(frozen=True)
class Probe:
    """Per cell: tries and failures of uniformly random actions (the reward landscape)."""

    tries: np.ndarray
    failures: np.ndarray
    reward_sum: np.ndarray

    @property
    def failure_rate(self) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.asarray(np.where(self.tries > 0, self.failures / self.tries, np.nan))

    @property
    def mean_reward(self) -> np.ndarray:
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.asarray(np.where(self.tries > 0, self.reward_sum / self.tries, np.nan))


def probe(env: Environment, sessions: int, rng: np.random.Generator, fail: float = -1.0) -> Probe:
    """Fly ``sessions`` sessions choosing uniformly at random; count every cell's outcomes.

    Failures do not end the session here, so every state along the path is reached.
    """
    tries = np.zeros((env.n_states, env.n_actions), dtype=int)
    failures = np.zeros_like(tries)
    total = np.zeros(tries.shape)
    for _ in range(sessions):
        x = env.reset(rng)
        for _ in range(100_000):
            a = int(rng.integers(env.n_actions))
            r, x_next, over = env.step(a)
            tries[x, a] += 1
            failures[x, a] += int(r == fail)
            total[x, a] += r
            x = x_next
            if over:
                break
    return Probe(tries, failures, total)
