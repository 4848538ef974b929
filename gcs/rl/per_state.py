"""The five-scenario reading of Appendix A: one training scenario per state, rows assembled.

Appendix A's S1..S5 are "different obstacle scenarios", which may mean five separate training
scenarios, one per state, rather than five situations along one path. Here scenario ``k`` (the
``table-a1-s*.yaml`` files) keeps the virtual leader in state ``k`` for nearly its whole path; a
table is trained on each with the same hyperparameters and seed, and row ``k`` of the assembled
table is row ``k`` of the table trained on scenario ``k``. The other rows of each training are
dropped (they hold the few decisions at the scenario's edges). Every scenario must share the
classifier thresholds and the base gain, so the assembled table flies consistently.
"""

from __future__ import annotations

import datetime as _dt
from collections.abc import Callable, Sequence

import numpy as np

from gcs.rl.actions import ORDER_3A, ColumnOrder
from gcs.rl.qlearning import QLearningParams, TrainingResult
from gcs.rl.qtable import Provenance, build_table_file
from gcs.rl.scenario import ScenarioConfig
from gcs.rl.states import N_STATES
from gcs.rl.training import Trained, train_scenario


def check_per_state(scenarios: Sequence[ScenarioConfig]) -> None:
    """``ValueError`` unless there are five scenarios with one classifier and base gain."""
    if len(scenarios) != N_STATES:
        raise ValueError(
            f"per-state training needs {N_STATES} scenarios (S1..S5), got {len(scenarios)}"
        )
    first = scenarios[0]
    for sc in scenarios[1:]:
        if sc.state_params() != first.state_params() or sc.base_gain != first.base_gain:
            raise ValueError(
                f"scenario {sc.name}: states and base_gain must equal {first.name}'s, so the "
                "assembled rows fly consistently"
            )


def assemble_rows(tables: Sequence[np.ndarray]) -> np.ndarray:
    """``(5, 11)``: row ``k`` of ``tables[k]``."""
    if len(tables) != N_STATES:
        raise ValueError(f"expected {N_STATES} tables, got {len(tables)}")
    return np.stack([np.asarray(t, dtype=float)[k] for k, t in enumerate(tables)])


def train_per_state(
    scenarios: Sequence[ScenarioConfig],
    params: QLearningParams,
    seed: int,
    on_session: Callable[[int, int, float], None] | None = None,
    name: str = "reproduce-table-a1-per-state",
    date: str | None = None,
    order: ColumnOrder = ORDER_3A,
) -> tuple[Trained, list[Trained]]:
    """Train one table per scenario (``on_session(k, num, return)``); assemble row ``k`` of the
    ``k``-th. Returns the assembled table and the five trainings."""
    check_per_state(scenarios)
    parts: list[Trained] = []
    for k, sc in enumerate(scenarios):
        cb = None if on_session is None else (lambda num, ret, k=k: on_session(k, num, ret))
        parts.append(train_scenario(sc, params, seed, cb, date=date, order=order))
    values = assemble_rows([p.result.q for p in parts])
    visits = assemble_rows([p.result.visits for p in parts]).astype(int)
    provenance = Provenance(
        source="trained by gcs train with five scenarios: row k of Algorithm 1 on scenario k",
        scenario=" ".join(sc.name for sc in scenarios),
        seed=seed,
        sessions=params.sessions,
        alpha=params.alpha,
        gamma=params.gamma,
        column_order=None if order == ORDER_3A else order,
        failure_ends=params.failure_ends or None,
        date=date or _dt.date.today().isoformat(),
    )
    table = build_table_file(
        name, values, scenarios[0].base_gain, scenarios[0].state_params(), provenance, order=order
    )
    result = TrainingResult(
        q=values,
        policy=values.argmax(axis=1),
        returns=[r for p in parts for r in p.result.returns],
        decisions=sum(p.result.decisions for p in parts),
        visits=visits,
    )
    return Trained(table, result), parts
