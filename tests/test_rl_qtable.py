"""Q-table files: the shipped tables, round trip, and bad files that must name the problem."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import pytest
import yaml

from gcs.rl.actions import gains
from gcs.rl.qtable import Provenance, build_table_file, load_qtable, save_qtable
from gcs.rl.states import StateParams
from spacetime.loader import ConfigError

QTABLES = Path(__file__).resolve().parents[1] / "mission_configs" / "qtables"
TABLE_A1 = [
    [81, 97, 113, 124, 133, 265, 173, 256, 867, 647, 345],
    [159, 130, 106, 88, 84, 217, 1014, -1, -1, -1, -1],
    [32, 58, 65, 72, 102, 124, 156, 221, 268, 391, 215],
    [85, 100, 127, 164, 245, 630, -1, -1, -1, -1, -1],
    [-1, -1, -1, -1, -1, -1, -1, -1, 79, 397, -1],
]


@pytest.mark.parametrize("name", ["paper-table-a1.yaml", "paper-table-a1-indoor.yaml"])
def test_paper_table_holds_appendix_a(name: str) -> None:
    t = load_qtable(QTABLES / name)
    assert np.array_equal(t.values, np.array(TABLE_A1, dtype=float))
    assert [t.greedy_action(s) + 1 for s in range(5)] == [9, 7, 10, 6, 10]
    assert t.rule(0, 8) == "k_rep = 40 k_coh"


def test_gains_follow_the_greedy_rule_at_any_base_gain() -> None:
    t = load_qtable(QTABLES / "paper-table-a1.yaml")
    for g in (0.1, 1.0, 3.0):
        kc, kr = t.gains(0, g)  # S1 -> A9: k_rep = 40 k_coh
        assert kr == pytest.approx(g) and kr / kc == pytest.approx(40)
        kc, kr = t.gains(3, g)  # S4 -> A6: k_rep = 4 k_coh (this project's S4 row)
        assert kr / kc == pytest.approx(4)
    with pytest.raises(ValueError, match="state"):
        t.greedy_action(5)


@pytest.mark.parametrize("name", sorted(p.name for p in QTABLES.glob("*.yaml")))
def test_every_shipped_table_loads_with_provenance(name: str) -> None:
    t = load_qtable(QTABLES / name)
    assert t.file.provenance.date and t.file.provenance.source
    assert t.values.shape == (5 if t.file.fileversion == 1 else 20, 11)


def test_round_trip(tmp_path: Path) -> None:
    values = np.random.default_rng(3).normal(size=(5, 11)) * 100
    params = StateParams(lookahead=3.0)
    f = build_table_file(
        "t", values, 0.7, params, Provenance(source="test", seed=3, date="2026-01-01")
    )
    t = load_qtable(save_qtable(f, tmp_path / "t.yaml"))
    assert np.allclose(t.values, values, atol=1e-6)
    assert t.state_params == params
    assert t.file.provenance.seed == 3
    for s in range(5):
        a = t.greedy_action(s)
        assert a == int(np.argmax(values[s]))
        assert t.gains(s, 0.7) == pytest.approx(gains(s, a, 0.7))


def _mutated(tmp_path: Path, mutate: Any) -> Path:
    data = yaml.safe_load((QTABLES / "paper-table-a1.yaml").read_text())
    mutate(data)
    p = tmp_path / "bad.yaml"
    p.write_text(yaml.safe_dump(data, sort_keys=False))
    return p


@pytest.mark.parametrize(
    ("mutate", "expected"),
    [
        (lambda d: d["values"]["S2"].pop(), "values: Value error, S2: expected 11 values"),
        (lambda d: d["values"].pop("S5"), "expected labels S1, S2, S3, S4, S5"),
        (lambda d: d["values"].update(S6=[0] * 11), "unknown label 'S6'"),
        (lambda d: d["actions"]["S3"][4].update(label="A12"), "unknown label 'A12'"),
        (lambda d: d["states"][0].update(label="S9"), "unknown label 'S9'"),
        (lambda d: d["actions"]["S1"][0].update(k_rep=-1), "actions.S1[0].k_rep"),
        (lambda d: d["values"]["S1"].__setitem__(0, "many"), "values.S1[0]"),
        (lambda d: d.pop("fileversion"), "fileversion: required key is missing"),
        (lambda d: d.update(fileversion=2), "fileversion 2 needs a swarm_state"),
        (lambda d: d.update(fileversion=3), "fileversion: 3 is not supported"),
        (lambda d: d.pop("provenance"), "provenance: required key is missing"),
        (lambda d: d.update(extra=1), "extra: unknown key"),
    ],
)
def test_bad_table_names_the_problem(tmp_path: Path, mutate: Any, expected: str) -> None:
    path = _mutated(tmp_path, mutate)
    with pytest.raises(ConfigError) as info:
        load_qtable(path)
    assert expected in str(info.value)
    assert str(path) in str(info.value)


def test_unlearned_row_falls_back_to_the_neutral_action(tmp_path: Path) -> None:
    values = np.zeros((5, 11))
    values[0, 3] = 5.0
    values[1, [2, 6]] = 4.0
    f = build_table_file(
        "t", values, 1.0, StateParams(), Provenance(source="test", date="2026-01-01")
    )
    t = load_qtable(save_qtable(f, tmp_path / "t.yaml"))
    assert t.greedy_action(0) == 3
    assert t.greedy_action(1) == 2  # a tie between learned values goes to the lower index
    assert t.greedy_action(2) == 10 and t.gains(2, 1.0) == (1.0, 1.0)
