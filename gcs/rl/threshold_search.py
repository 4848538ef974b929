"""Tuning the state classifier's thresholds: a coordinate search over ``StateParams``.

The thresholds of S1..S5 (``gcs.rl.states``) decide which situations a table can tell apart, and
the paper gives none. Each candidate set of thresholds costs a training run and a validation run
(``bench/tune_states.py``), so the search is coordinate-wise: one threshold at a time, over the
values given for it, with the others at the best found so far, in passes until a pass changes
nothing (or ``passes`` runs out). No candidate is scored twice.

Pure: the score is a function handed in (higher is better, any orderable value); this module does
no training and no I/O.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field, fields, replace
from typing import Any

from gcs.rl.states import StateParams

TUNABLE = tuple(f.name for f in fields(StateParams))


@dataclass
class SearchResult:
    best: StateParams
    best_score: Any
    scored: list[tuple[StateParams, Any]] = field(default_factory=list)
    """Every candidate in the order scored, with its score."""


def coordinate_search(
    start: StateParams,
    grid: Mapping[str, Sequence[float]],
    score: Callable[[StateParams], Any],
    passes: int = 2,
    on_score: Callable[[StateParams, Any], None] | None = None,
) -> SearchResult:
    """The best thresholds found by changing one of ``grid``'s keys at a time.

    ``grid`` maps a ``StateParams`` field to the values to try for it (``start``'s own value is
    always among them). Ties keep the candidate met first, so ``start`` wins a tie.
    """
    for name, values in grid.items():
        if name not in TUNABLE:
            raise ValueError(f"grid: unknown threshold {name!r} (one of {', '.join(TUNABLE)})")
        if not values:
            raise ValueError(f"grid: {name}: no values to try")
    if passes < 1:
        raise ValueError(f"passes: must be >= 1, got {passes}")
    seen: dict[StateParams, Any] = {}
    result = SearchResult(start, None)

    def scored(p: StateParams) -> Any:
        if p not in seen:
            seen[p] = score(p)
            result.scored.append((p, seen[p]))
            if on_score is not None:
                on_score(p, seen[p])
        return seen[p]

    best, best_score = start, scored(start)
    for _ in range(passes):
        changed = False
        for name, values in grid.items():
            kind = type(getattr(start, name))
            for v in values:
                cand = replace(best, **{name: kind(v)})
                s = scored(cand)
                if s > best_score:
                    best, best_score, changed = cand, s, True
        if not changed:
            break
    result.best, result.best_score = best, best_score
    return result
