"""Mutants of a rule table: module-level data, which mutmut (functions only) does not touch.

Every ``Rule(...)`` call in the module's source gets one mutant per field that decides a verdict:
the severity flipped (fail <-> warn), the mission kind it applies to changed (indoor <-> outdoor,
mocap <-> gps, no_rc -> always, always -> indoor), each numeric range bound moved in and out by
half, each listed value dropped (a single value moved by one), each mask bit dropped (a single
bit moved up), the ``unless`` exemption dropped and a numeric fix moved by one. Each mutant runs
the module's tests in a forked child that imports the mutated source in place of the module.
"""

from __future__ import annotations

import ast
import os
import signal
import sys
import time
import types
from collections.abc import Iterator
from pathlib import Path

OPPOSITE = {"indoor": "outdoor", "outdoor": "indoor", "mocap": "gps", "gps": "mocap"}
TIMEOUT_S = 300.0


def _offsets(src: str) -> list[int]:
    out, pos = [0], 0
    for line in src.splitlines(keepends=True):
        pos += len(line)
        out.append(pos)
    return out


def _span(node: ast.AST, starts: list[int]) -> tuple[int, int]:
    a = starts[node.lineno - 1] + node.col_offset  # type: ignore[attr-defined]
    b = starts[node.end_lineno - 1] + node.end_col_offset  # type: ignore[attr-defined]
    return a, b


def _number(node: ast.AST) -> float | None:
    if isinstance(node, ast.Constant) and isinstance(node.value, int | float):
        return float(node.value)
    if (
        isinstance(node, ast.UnaryOp)
        and isinstance(node.op, ast.USub)
        and isinstance(node.operand, ast.Constant)
    ):
        return -float(node.operand.value)
    return None


def _fmt(x: float) -> str:
    return repr(int(x)) if float(x).is_integer() else repr(round(x, 6))


def table_mutants(src: str) -> Iterator[tuple[str, str]]:
    """``(description, mutated source)`` for every verdict-deciding field of every rule."""
    starts = _offsets(src)
    tree = ast.parse(src)
    for node in ast.walk(tree):
        if not (isinstance(node, ast.Call) and getattr(node.func, "id", None) == "Rule"):
            continue
        if len(node.args) < 4:
            continue
        name = f"{ast.literal_eval(node.args[0])} {ast.literal_eval(node.args[1])}"
        sev = ast.literal_eval(node.args[3])
        where = f"line {node.lineno}"
        kw = {k.arg: k.value for k in node.keywords if k.arg}

        def replace(target: ast.AST, text: str) -> str:
            a, b = _span(target, starts)
            return src[:a] + text + src[b:]

        flip = "warn" if sev == "fail" else "fail"
        yield f"{name} ({where}): severity {sev} -> {flip}", replace(node.args[3], repr(flip))
        if "applies" in kw:
            applies = ast.literal_eval(kw["applies"])
            to = OPPOSITE.get(applies, "always")
            yield f"{name} ({where}): applies {applies} -> {to}", replace(kw["applies"], repr(to))
        else:
            last = max(
                [*node.args, *(k.value for k in node.keywords)], key=lambda n: _span(n, starts)
            )
            _, b = _span(last, starts)
            yield (
                f"{name} ({where}): applies always -> indoor",
                src[:b] + ', applies="indoor"' + src[b:],
            )
        for bound in ("lo", "hi"):
            if bound in kw and (x := _number(kw[bound])) is not None:
                for factor in (0.5, 1.5):
                    y = x * factor if x != 0 else (factor - 1.0)
                    yield (
                        f"{name} ({where}): {bound} {_fmt(x)} -> {_fmt(y)}",
                        replace(kw[bound], _fmt(y)),
                    )
        if "values" in kw and isinstance(kw["values"], ast.Tuple):
            elts = kw["values"].elts
            if len(elts) > 1:
                for i, e in enumerate(elts):
                    rest = [
                        ast.get_source_segment(src, x) or "" for j, x in enumerate(elts) if j != i
                    ]
                    yield (
                        f"{name} ({where}): value {ast.get_source_segment(src, e)} dropped",
                        replace(kw["values"], "(" + ", ".join(rest) + ",)"),
                    )
            elif (x := _number(elts[0])) is not None:
                yield (
                    f"{name} ({where}): value {_fmt(x)} -> {_fmt(x + 1)}",
                    replace(elts[0], _fmt(x + 1)),
                )
        if "mask" in kw:
            mask = int(
                eval(compile(ast.Expression(kw["mask"]), "<mask>", "eval"), _mask_names(src))
            )
            bits = [1 << i for i in range(mask.bit_length()) if mask >> i & 1]
            if len(bits) > 1:
                for bit in bits:
                    yield (
                        f"{name} ({where}): mask bit {bit.bit_length() - 1} dropped",
                        replace(kw["mask"], str(mask & ~bit)),
                    )
            else:
                yield (
                    f"{name} ({where}): mask {mask} -> {mask << 1}",
                    replace(kw["mask"], str(mask << 1)),
                )
        if "unless" in kw:
            yield f"{name} ({where}): unless dropped", replace(kw["unless"], "()")
        if "fix" in kw and (x := _number(kw["fix"])) is not None:
            yield (
                f"{name} ({where}): fix {_fmt(x)} -> {_fmt(x + 1)}",
                replace(kw["fix"], _fmt(x + 1)),
            )


def _mask_names(src: str) -> dict[str, int]:
    """The module's integer constants (mask names such as ``EV_HPOS``)."""
    names: dict[str, int] = {}
    for node in ast.parse(src).body:
        if isinstance(node, ast.Assign):
            try:
                value = eval(compile(ast.Expression(node.value), "<c>", "eval"), dict(names))
            except Exception:
                continue
            targets = node.targets[0]
            if isinstance(targets, ast.Tuple) and isinstance(value, tuple):
                for t, v in zip(targets.elts, value, strict=False):
                    if isinstance(t, ast.Name) and isinstance(v, int):
                        names[t.id] = v
            elif isinstance(targets, ast.Name) and isinstance(value, int):
                names[targets.id] = value
    return names


def _child(module: str, path: Path, source: str, tests: list[str]) -> int:
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)
    mod = types.ModuleType(module)
    mod.__file__ = str(path)
    sys.modules[module] = mod
    exec(compile(source, str(path), "exec"), mod.__dict__)
    import pytest

    return int(pytest.main(["-x", "-q", "-p", "no:cacheprovider", *tests]))


def run_table_mutants(
    root: Path, table: str, tests: tuple[str, ...], jobs: int
) -> tuple[int, int, list[str]]:
    """Run every table mutant of ``table`` against ``tests``: (killed, total, survivors)."""
    os.chdir(root)
    sys.path.insert(0, str(root))
    os.environ.setdefault("MAVLINK20", "1")
    path = root / table
    module = table.removesuffix(".py").replace("/", ".")
    # imported once here and shared by every child; none of them imports the table
    import hypothesis  # noqa: F401
    import numpy  # noqa: F401
    import pydantic  # noqa: F401
    import pytest  # noqa: F401
    from pymavlink import mavutil  # noqa: F401

    import gcs.config.mission  # noqa: F401
    import sitl.params  # noqa: F401

    assert module not in sys.modules, f"{module} was imported before its mutants"

    src = path.read_text(encoding="utf-8")
    selected = [t for t in tests if (root / t).exists()]
    mutants = list(table_mutants(src))
    running: dict[int, tuple[str, float]] = {}
    survivors: list[str] = []
    killed = 0

    def reap_one() -> None:
        """Wait for one child to finish (killing any past TIMEOUT_S) and count its verdict."""
        nonlocal killed
        while True:
            for pid, (_desc, t0) in list(running.items()):
                if time.monotonic() - t0 > TIMEOUT_S:
                    os.kill(pid, signal.SIGKILL)  # a hang counts as killed, like mutmut's
            pid, status = os.waitpid(-1, os.WNOHANG)
            if pid == 0:
                time.sleep(0.05)
                continue
            desc, _ = running.pop(pid)
            if os.waitstatus_to_exitcode(status) == 0:
                survivors.append(desc)
            else:
                killed += 1
            return

    for desc, mutated in mutants:
        while len(running) >= jobs:
            reap_one()
        pid = os.fork()
        if pid == 0:
            code = 1
            try:
                code = _child(module, path, mutated, selected)
            finally:
                os._exit(code)
        running[pid] = (desc, time.monotonic())
    while running:
        reap_one()
    return killed, len(mutants), survivors
