"""The Q-table file (``mission_configs/qtables/*.yaml``): format, validation, load and save.

A table is self-describing: it names its states with their definitions and the classifier
thresholds it was trained with, lists each state's actions with the gains they mean, holds the
values, and says where it came from. The flight controller needs only::

    table = load_qtable(path)
    s = classify_state(leader, heading, geometry, table.state_params)
    k_coh, k_rep = table.gains(s, base_gain)

Gains in the file are written at the table's ``base_gain``; ``gains(state, g)`` rescales them so
that the dominant gain equals ``g`` (see ``gcs.rl.actions``).
"""

from __future__ import annotations

import json
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import Field, ValidationInfo, field_validator

from gcs.rl.actions import (
    ACTION_LABELS,
    N_ACTIONS,
    ORDER_3A,
    PAPER_ACTIONS,
    ActionSet,
    ColumnOrder,
    action_table,
)
from gcs.rl.states import N_STATES, STATE_DEFINITIONS, STATE_LABELS, STATE_NAMES, StateParams
from gcs.rl.swarm_state import (
    SWARM_CLASSES,
    SwarmFeatures,
    SwarmStateParams,
    geometric_state,
    row_index,
    row_labels,
    swarm_class,
)
from spacetime.loader import FrozenModel, load_yaml_model

Finite = Annotated[float, Field(allow_inf_nan=False)]
Gain = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class StateEntry(FrozenModel):
    label: str
    name: str = Field(min_length=1)
    definition: str = Field(min_length=1)


class ActionEntry(FrozenModel):
    label: str
    rule: str = Field(min_length=1, description="the Figure 3a cell, e.g. 'k_coh = 10 k_rep'")
    k_coh: Gain
    k_rep: Gain


class ClassifierEntry(FrozenModel):
    """The ``StateParams`` the table was trained with (metres)."""

    lookahead: Annotated[float, Field(gt=0)]
    samples: Annotated[int, Field(ge=1)]
    narrow_width: Annotated[float, Field(gt=0)]
    field_radius: Annotated[float, Field(gt=0)]
    wall_distance: Annotated[float, Field(gt=0)]


class SwarmStateEntry(FrozenModel):
    """The swarm-class extension of the state (``gcs.rl.swarm_state``), fileversion 2 only."""

    classes: tuple[str, ...] = Field(description="row suffixes after S1..S5, in row order")
    crowded_distance_m: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    lag_m: Annotated[float, Field(gt=0, allow_inf_nan=False)]
    contracted_spacing_m: Annotated[float, Field(gt=0, allow_inf_nan=False)]

    @field_validator("classes")
    @classmethod
    def _classes(cls, v: tuple[str, ...]) -> tuple[str, ...]:
        if tuple(v) != SWARM_CLASSES:
            raise ValueError(
                f"expected the classes {', '.join(SWARM_CLASSES)} in that order, got "
                f"{', '.join(v) or 'none'}"
            )
        return v

    def params(self) -> SwarmStateParams:
        return SwarmStateParams(self.crowded_distance_m, self.lag_m, self.contracted_spacing_m)


class Provenance(FrozenModel):
    source: str = Field(min_length=1, description="who or what produced the values")
    scenario: str | None = None
    seed: int | None = None
    sessions: int | None = None
    alpha: float | None = None
    gamma: float | None = None
    column_order: str | None = Field(default=None, description="Figure 3a or 3b (default 3a)")
    failure_ends: bool | None = Field(default=None, description="a -1 ended the session")
    action_set: str | None = Field(default=None, description="gcs.rl.actions set (paper)")
    date: str = Field(min_length=1, description="ISO date the values were produced")


def _check_labels(where: str, got: list[str], expected: tuple[str, ...]) -> None:
    for i, label in enumerate(got):
        if label not in expected:
            raise ValueError(
                f"{where}[{i}]: unknown label {label!r} (expected one of {', '.join(expected)})"
            )
    if tuple(got) != expected:
        raise ValueError(
            f"{where}: expected labels {', '.join(expected)} in that order, got {', '.join(got)}"
        )


class QTableFile(FrozenModel):
    """A Q-table YAML file.

    ``fileversion: 1``: five rows S1..S5. ``fileversion: 2`` adds ``swarm_state:`` (the swarm
    classes of ``gcs.rl.swarm_state`` and their thresholds) and the rows ``S1/crowded`` ..
    ``S5/contracted`` after S1..S5 in ``values``; ``actions`` stay per S1..S5.
    """

    fileversion: Literal[1, 2]
    name: str = Field(min_length=1)
    base_gain: Gain = Field(description="base gain at which the listed action gains are written")
    classifier: ClassifierEntry
    swarm_state: SwarmStateEntry | None = Field(default=None, validate_default=True)
    states: tuple[StateEntry, ...]
    actions: dict[str, tuple[ActionEntry, ...]]
    values: dict[str, tuple[Finite, ...]]
    provenance: Provenance
    # States training never met, each with the action it flies instead, chosen and written down
    # by the trainer (``gcs.rl.task_training``); without this key such a row yields A11.
    fallback: dict[str, str] | None = None

    @field_validator("swarm_state")
    @classmethod
    def _swarm_state(
        cls, v: SwarmStateEntry | None, info: ValidationInfo
    ) -> SwarmStateEntry | None:
        version = info.data.get("fileversion")
        if version == 1 and v is not None:
            raise ValueError("the swarm-state extension needs fileversion: 2")
        if version == 2 and v is None:
            raise ValueError("fileversion 2 needs a swarm_state: entry (gcs.rl.swarm_state)")
        return v

    @field_validator("fallback")
    @classmethod
    def _fallback(cls, v: dict[str, str] | None, info: ValidationInfo) -> dict[str, str] | None:
        rows = row_labels(info.data.get("swarm_state") is not None)
        for s, a in (v or {}).items():
            if s not in rows:
                raise ValueError(f"unknown row label {s!r} (expected one of {', '.join(rows)})")
            if a not in ACTION_LABELS:
                raise ValueError(f"{s}: unknown action label {a!r} (expected one of A1..A11)")
        return v

    @field_validator("states")
    @classmethod
    def _states(cls, v: tuple[StateEntry, ...]) -> tuple[StateEntry, ...]:
        if len(v) != N_STATES:
            raise ValueError(f"expected {N_STATES} states (S1..S5), got {len(v)}")
        _check_labels("states", [s.label for s in v], STATE_LABELS)
        return v

    @field_validator("actions")
    @classmethod
    def _actions(cls, v: dict[str, tuple[ActionEntry, ...]]) -> dict[str, tuple[ActionEntry, ...]]:
        _check_labels("actions", list(v), STATE_LABELS)
        for s, acts in v.items():
            if len(acts) != N_ACTIONS:
                raise ValueError(f"{s}: expected {N_ACTIONS} actions (A1..A11), got {len(acts)}")
            _check_labels(s, [a.label for a in acts], ACTION_LABELS)
        return v

    @field_validator("values")
    @classmethod
    def _values(
        cls, v: dict[str, tuple[float, ...]], info: ValidationInfo
    ) -> dict[str, tuple[float, ...]]:
        rows = row_labels(info.data.get("swarm_state") is not None)
        _check_labels("values", list(v), rows)
        for s, row in v.items():
            if len(row) != N_ACTIONS:
                raise ValueError(
                    f"{s}: expected {N_ACTIONS} values (A1..A11), got {len(row)} "
                    f"(the table must be {len(rows)} x {N_ACTIONS})"
                )
        return v


@dataclass(frozen=True, eq=False)
class QTable:
    """A loaded table: ``values`` ``(rows, 11)`` and ``relative_gains`` ``(5, 11, 2)`` (max 1).

    ``rows`` is 5 (S1..S5), or 20 with the swarm-state extension (``swarm_params`` set): row
    ``s + 5 c`` is state ``s`` with swarm class ``c`` and flies state ``s``'s actions.
    """

    name: str
    values: np.ndarray
    relative_gains: np.ndarray
    state_params: StateParams
    file: QTableFile
    swarm_params: SwarmStateParams | None = None

    @property
    def n_rows(self) -> int:
        return len(row_labels(self.swarm_params is not None))

    def __post_init__(self) -> None:
        if self.values.shape != (self.n_rows, N_ACTIONS):
            raise ValueError(
                f"values: expected shape {(self.n_rows, N_ACTIONS)}, got {self.values.shape}"
            )
        if self.relative_gains.shape != (N_STATES, N_ACTIONS, 2):
            raise ValueError(
                f"relative_gains: expected shape (5, 11, 2), got {self.relative_gains.shape}"
            )

    @classmethod
    def from_file(cls, f: QTableFile) -> QTable:
        swarm = f.swarm_state.params() if f.swarm_state is not None else None
        labels = row_labels(swarm is not None)
        values = np.array([f.values[s] for s in labels], dtype=float)
        g = np.array([[[a.k_coh, a.k_rep] for a in f.actions[s]] for s in STATE_LABELS])
        rel = g / g.max(axis=-1, keepdims=True)
        values.setflags(write=False)
        rel.setflags(write=False)
        return cls(f.name, values, rel, StateParams(**f.classifier.model_dump()), f, swarm)

    def _state(self, state: int) -> int:
        if not (isinstance(state, int | np.integer) and 0 <= state < self.n_rows):
            raise ValueError(
                f"state: expected a row index 0..{self.n_rows - 1} "
                f"({', '.join(row_labels(self.swarm_params is not None))}), got {state!r}"
            )
        return int(state)

    def row(self, state: int, swarm: SwarmFeatures | None) -> int:
        """The row a live controller reads in geometric ``state`` (0..4) with ``swarm``.

        Without the extension (or without features) the row is ``state`` itself.
        """
        if not (isinstance(state, int | np.integer) and 0 <= state < N_STATES):
            raise ValueError(f"state: expected an index 0..{N_STATES - 1} (S1..S5), got {state!r}")
        if self.swarm_params is None or swarm is None:
            return int(state)
        return row_index(int(state), swarm_class(swarm, self.swarm_params))

    def row_label(self, row: int) -> str:
        return row_labels(self.swarm_params is not None)[self._state(row)]

    def greedy_action(self, state: int) -> int:
        """Action index 0..10 with the largest value in row ``state``; ties go to the lower index.

        A row listed in the file's ``fallback`` flies the action listed there. Otherwise a row
        whose values are all equal was never learned (training never met the state): it
        yields A11 (``k_rep = k_coh``), the neutral action, rather than whatever A1 means there.
        """
        s = self._state(state)
        fb = self.file.fallback or {}
        label = self.row_label(s)
        if label in fb:
            return ACTION_LABELS.index(fb[label])
        row = self.values[s]
        if np.all(row == row[0]):
            return N_ACTIONS - 1
        return int(np.argmax(row))

    def action_gains(self, state: int, action: int, base_gain: float) -> tuple[float, float]:
        """Gains of ``action`` in row ``state`` (the actions of its geometric state)."""
        if not (np.isfinite(base_gain) and base_gain > 0):
            raise ValueError(f"base_gain: must be a finite number > 0, got {base_gain!r}")
        c, r = self.relative_gains[geometric_state(self._state(state)), action]
        return float(c * base_gain), float(r * base_gain)

    def gains(self, state: int, base_gain: float) -> tuple[float, float]:
        """``(k_coh, k_rep)`` of the greedy action in row ``state`` at ``base_gain``."""
        return self.action_gains(state, self.greedy_action(state), base_gain)

    def rule(self, state: int, action: int) -> str:
        return self.file.actions[STATE_LABELS[geometric_state(self._state(state))]][action].rule


def load_qtable(path: str | Path) -> QTable:
    """Load and validate a Q-table file; raises ``ConfigError`` naming the file and the key."""
    return QTable.from_file(load_yaml_model(QTableFile, path, fileversions=(1, 2)))


def build_table_file(
    name: str,
    values: np.ndarray,
    base_gain: float,
    state_params: StateParams,
    provenance: Provenance,
    order: ColumnOrder = ORDER_3A,
    fallback: dict[str, str] | None = None,
    swarm_state: SwarmStateParams | None = None,
    action_set: ActionSet = PAPER_ACTIONS,
) -> QTableFile:
    """A file model for ``values`` over this project's states and actions (``gcs.rl.actions``).

    ``order`` is the column order the values were learned in and ``action_set`` the ratios; the
    file lists each column's gains, so a loaded table flies the same gains whatever the order.
    With ``swarm_state`` the file is fileversion 2 and ``values`` has 20 rows.
    """
    table = action_table(order, action_set)
    labels = row_labels(swarm_state is not None)
    v = np.asarray(values, dtype=float)
    if v.shape != (len(labels), N_ACTIONS):
        raise ValueError(f"values: expected shape {(len(labels), N_ACTIONS)}, got {v.shape}")
    data: dict[str, Any] = {
        "fileversion": 1 if swarm_state is None else 2,
        "name": name,
        "base_gain": base_gain,
        "classifier": state_params.as_dict(),
        "states": [
            {"label": lab, "name": nm, "definition": df}
            for lab, nm, df in zip(STATE_LABELS, STATE_NAMES, STATE_DEFINITIONS, strict=True)
        ],
        "actions": {
            STATE_LABELS[s]: [
                {
                    "label": a.label,
                    "rule": a.rule(),
                    "k_coh": round(a.gains(base_gain)[0], 9),
                    "k_rep": round(a.gains(base_gain)[1], 9),
                }
                for a in table[s]
            ]
            for s in range(N_STATES)
        },
        "values": {lab: [round(float(x), 6) for x in v[i]] for i, lab in enumerate(labels)},
        "provenance": provenance.model_dump(exclude_none=True),
    }
    if swarm_state is not None:
        data["swarm_state"] = {"classes": list(SWARM_CLASSES), **swarm_state.as_dict()}
    if fallback:
        data["fallback"] = dict(fallback)
    return QTableFile.model_validate(data)


def dump_qtable(f: QTableFile, header: str = "") -> str:
    """YAML text for ``f``: one line per state, action and row, so a diff reads like the table."""
    lines = [f"# {line}" for line in header.splitlines()]
    lines += [
        f"fileversion: {f.fileversion}",
        f"name: {json.dumps(f.name)}",
        f"base_gain: {f.base_gain:g}",
        f"classifier: {json.dumps(f.classifier.model_dump())}",
    ]
    if f.swarm_state is not None:
        lines.append(f"swarm_state: {json.dumps(f.swarm_state.model_dump())}")
    lines.append("states:")
    lines += [f"  - {json.dumps(s.model_dump())}" for s in f.states]
    lines.append("actions:")
    for s, acts in f.actions.items():
        lines.append(f"  {s}:")
        lines += [f"    - {json.dumps(a.model_dump())}" for a in acts]
    lines.append("values:  # columns A1..A11")
    lines += [f"  {s}: {json.dumps([float(x) for x in row])}" for s, row in f.values.items()]
    lines.append(f"provenance: {json.dumps(f.provenance.model_dump(exclude_none=True))}")
    if f.fallback:
        lines.append(f"fallback: {json.dumps(f.fallback)}  # states training never met")
    return "\n".join(lines) + "\n"


def save_qtable(f: QTableFile, path: str | Path, header: str = "") -> Path:
    p = Path(path)
    p.parent.mkdir(parents=True, exist_ok=True)
    p.write_text(dump_qtable(f, header), encoding="utf-8")
    return p
