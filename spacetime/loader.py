"""Load a YAML file into a pydantic model, with errors that name the file and the YAML path."""

from __future__ import annotations

from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ConfigDict, ValidationError, ValidationInfo

from spacetime.errors import InputError

SUPPORTED_FILEVERSION = 1

M = TypeVar("M", bound=BaseModel)


class ConfigError(InputError, ValueError):
    """A configuration file is unreadable or invalid; the message names the file and key."""


class FrozenModel(BaseModel):
    """Base for every config model: immutable, unknown keys rejected."""

    model_config = ConfigDict(frozen=True, extra="forbid")


def relative_to_file(value: str, info: ValidationInfo) -> Path:
    """A path from a config file, resolved against that file's folder (``base_dir`` context)."""
    base = (info.context or {}).get("base_dir")
    p = Path(value)
    if base is not None and not p.is_absolute():
        p = Path(base) / p
    return p


def yaml_path(loc: tuple[int | str, ...]) -> str:
    """Render a pydantic error location as a YAML path: ``vehicles.alpha.link`` or ``path[2]``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += ("." if out else "") + str(part)
    return out or "<top level>"


def format_validation_error(source: str, err: ValidationError) -> str:
    lines = [f"{source}: {err.error_count()} problem(s)"]
    for e in err.errors():
        loc = tuple(p for p in e["loc"] if not (isinstance(p, str) and p.startswith("function-")))
        # Drop the discriminator tag pydantic inserts for tagged unions (e.g. 'cylinder').
        path = yaml_path(loc)
        msg = e["msg"]
        if e["type"] in ("extra_forbidden", "unexpected_keyword_argument"):
            msg = "unknown key (check the spelling; see docs/operator-guide.md)"
        elif e["type"] == "missing":
            msg = "required key is missing"
        lines.append(f"  {path}: {msg}")
    return "\n".join(lines)


def _yaml_problem(exc: yaml.YAMLError) -> str:
    """PyYAML's several-line message as one line: the problem and where it is."""
    mark = getattr(exc, "problem_mark", None)
    problem = getattr(exc, "problem", None) or str(exc).splitlines()[0]
    where = f" at line {mark.line + 1}, column {mark.column + 1}" if mark is not None else ""
    return f"{problem}{where}"


def read_yaml(path: Path) -> dict[str, Any]:
    """Read a YAML mapping from ``path``; raises ConfigError naming the file on any problem."""
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ConfigError(f"{path}: cannot read ({exc.strerror or exc})") from exc
    except UnicodeDecodeError as exc:
        raise ConfigError(
            f"{path}: not a YAML text file (byte {exc.start} is not UTF-8; a binary file?)"
        ) from None
    try:
        data = yaml.safe_load(text)
    except yaml.YAMLError as exc:
        raise ConfigError(f"{path}: not valid YAML: {_yaml_problem(exc)}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"{path}: expected a YAML mapping at the top level")
    return data


def check_fileversion(
    path: Path | str, data: dict[str, Any], supported: tuple[int, ...] = (SUPPORTED_FILEVERSION,)
) -> None:
    """``supported``: the versions this kind of file has (most files: only 1)."""
    if "fileversion" not in data:
        raise ConfigError(f"{path}: fileversion: required key is missing (use 'fileversion: 1')")
    if data["fileversion"] not in supported:
        raise ConfigError(
            f"{path}: fileversion: {data['fileversion']!r} is not supported "
            f"(this version reads {' or '.join(str(v) for v in supported)})"
        )


def validate_model(model: type[M], data: dict[str, Any], source: str, **context: Any) -> M:
    try:
        return model.model_validate(data, context={"source": source, **context})
    except ValidationError as exc:
        raise ConfigError(format_validation_error(source, exc)) from None


def load_yaml_model(
    model: type[M],
    path: str | Path,
    fileversions: tuple[int, ...] = (SUPPORTED_FILEVERSION,),
    **context: Any,
) -> M:
    """Load ``path`` as ``model``: read, check ``fileversion``, validate, freeze.

    ``fileversions``: the versions the file kind has (a Q-table also reads 2).
    ``context`` is passed to validators (``base_dir`` is always set to the file's folder so
    that relative paths inside the file resolve against it).
    """
    p = Path(path)
    data = read_yaml(p)
    check_fileversion(p, data, fileversions)
    return validate_model(model, data, str(p), base_dir=p.parent, **context)
