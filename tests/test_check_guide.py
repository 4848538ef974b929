"""The operator's guide stays in step with the code: the mission-key table is the one the
models render, and every audited parameter is explained."""

from __future__ import annotations

import re
from pathlib import Path

from gcs.check import keys_doc, rules_doc
from gcs.check.rules import RULES, Ref
from gcs.config.mission import MissionConfig

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "operator-guide.md"


def test_the_mission_key_table_is_the_models_table() -> None:
    have = keys_doc.current_block(GUIDE.read_text(encoding="utf-8"))
    assert have is not None, "the guide lost its mission-keys markers"
    want = keys_doc.block()
    if have != want:
        old = set(have.splitlines())
        diff = [line for line in want.splitlines() if line not in old]
        raise AssertionError(
            "docs/operator-guide.md's mission keys differ from the models; run "
            "`python -m gcs.check.keys_doc docs/operator-guide.md`. New or changed rows:\n"
            + "\n".join(diff)
        )


def test_the_table_has_every_key_and_default() -> None:
    rows = {r.key: r for r in keys_doc.rows()}
    assert rows["flight.altitude"].default == "`1.5`"
    assert rows["vehicles.NAME.link"].default == "**required**"
    assert rows["world.obstacles"].default == "empty"
    top = set(MissionConfig.model_fields)
    assert top <= set(rows)
    for r in rows.values():  # every key explained
        assert r.meaning, r.key


def test_every_audited_parameter_is_explained() -> None:
    text = GUIDE.read_text(encoding="utf-8")
    missing = sorted({r.param for r in RULES if f"`{r.param}`" not in text})
    assert not missing, f"section 2 of the guide does not mention {missing}"


def test_the_guide_has_no_placeholders() -> None:
    text = GUIDE.read_text(encoding="utf-8")
    assert not re.search(r"\b[A-Z]+_TABLE\b", text)


def test_the_guides_rule_tables_are_the_rule_tables() -> None:
    text = GUIDE.read_text(encoding="utf-8")
    for name in rules_doc.SECTIONS:
        have = rules_doc.current_block(text, name)
        assert have is not None, f"the guide lost its rules:{name} markers"
        assert have == rules_doc.block(name), (
            f"docs/operator-guide.md's {name} table differs from gcs/check/rules.py; run "
            "`python -m gcs.check.rules_doc docs/operator-guide.md`"
        )


def test_every_reference_a_rule_table_names_is_explained() -> None:
    text = GUIDE.read_text(encoding="utf-8")
    for name, rules in rules_doc.SECTIONS.items():
        refs = {v.name for r in rules for v in (*r.values, r.lo, r.hi, r.fix) if isinstance(v, Ref)}
        legend = text.split(rules_doc.markers(name)[0], 1)[0]  # named before its table
        missing = sorted(n for n in refs if f"`{n}`" not in legend)
        assert not missing, f"the guide does not explain {missing} before its {name} table"
