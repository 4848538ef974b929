"""The operator's guide stays in step with the code: every mission key and every audited
parameter is documented, and the defaults the guide states are the models' defaults."""

from __future__ import annotations

import dataclasses
import re
import typing
from pathlib import Path
from typing import Any

from pydantic import BaseModel

from gcs.check.rules import RULES
from gcs.config.mission import MissionConfig

GUIDE = Path(__file__).resolve().parents[1] / "docs" / "operator-guide.md"


def _models(ann: Any) -> list[type[BaseModel]]:
    out: list[type[BaseModel]] = []
    for a in typing.get_args(ann):
        out += _models(a)
    if isinstance(ann, type) and issubclass(ann, BaseModel):
        out.append(ann)
    return out


def mission_keys() -> dict[str, Any]:
    """``{yaml path: pydantic field}`` for every key a mission file may carry."""
    out: dict[str, Any] = {}

    def walk(model: type[BaseModel], prefix: str) -> None:
        for name, f in model.model_fields.items():
            key = prefix + name
            out.setdefault(key, f)
            origin = typing.get_origin(f.annotation)
            if isinstance(f.annotation, type) and dataclasses.is_dataclass(f.annotation):
                for df in dataclasses.fields(f.annotation):
                    out.setdefault(f"{key}.{df.name}", df)
            for sub in _models(f.annotation):
                if origin is dict:
                    walk(sub, key + ".NAME.")
                elif origin in (tuple, list) or "tuple" in str(f.annotation):
                    walk(sub, key + "[].")
                else:
                    walk(sub, key + ".")

    walk(MissionConfig, "")
    return out


def _rows() -> dict[str, list[str]]:
    rows: dict[str, list[str]] = {}
    for line in GUIDE.read_text(encoding="utf-8").splitlines():
        m = re.match(r"^\| `([^`]+)` \| (.*?) \| (.*) \|$", line)
        if m:
            rows.setdefault(m.group(1), [m.group(2), m.group(3)])
    return rows


def test_every_mission_key_has_a_row() -> None:
    rows = _rows()
    missing = [k for k in mission_keys() if k not in rows]
    assert not missing, f"docs/operator-guide.md section 4 lacks rows for {missing}"


def _stated(default: Any) -> str | None:
    if isinstance(default, BaseModel) or dataclasses.is_dataclass(default):
        return None
    if default is None:
        return "none"
    if isinstance(default, bool):
        return "true" if default else "false"
    if (isinstance(default, (tuple, list)) and not default) or default == {}:
        return "empty"
    if isinstance(default, tuple):
        default = list(default)
    return f"`{default}`"


def test_documented_defaults_are_the_models_defaults() -> None:
    rows = _rows()
    wrong = []
    for key, f in mission_keys().items():
        if key not in rows:
            continue
        if isinstance(f, dataclasses.Field):
            want: str | None = _stated(f.default)
        elif f.is_required():
            want = "**required**"
        else:
            d = f.default_factory() if f.default_factory is not None else f.default
            want = _stated(d)
        if want is not None and rows[key][0] != want:
            wrong.append(f"{key}: guide says {rows[key][0]}, code says {want}")
    assert not wrong, "\n".join(wrong)


def test_every_audited_parameter_is_explained() -> None:
    text = GUIDE.read_text(encoding="utf-8")
    missing = sorted({r.param for r in RULES if f"`{r.param}`" not in text})
    assert not missing, f"section 2 of the guide does not mention {missing}"


def test_the_guide_has_no_placeholders() -> None:
    text = GUIDE.read_text(encoding="utf-8")
    assert not re.search(r"\b[A-Z]+_TABLE\b", text)
