"""The link layer's import graph: no cycle, not even through imports hidden in functions.

The graph is read from the source with ``ast`` (every ``import`` anywhere in a module: at the
top, under ``TYPE_CHECKING``, inside a function), so an import moved into a function to dodge a
cycle still counts as the edge it is.
"""

from __future__ import annotations

import ast
import subprocess
import sys
from graphlib import CycleError, TopologicalSorter
from pathlib import Path

import pytest

import gcs.link

LINK_DIR = Path(gcs.link.__file__).parent
PACKAGE = "gcs.link"


def _module_names(root: Path, package: str) -> dict[str, Path]:
    names = {package: root / "__init__.py"}
    for p in root.glob("*.py"):
        if p.name != "__init__.py":
            names[f"{package}.{p.stem}"] = p
    return names


def _target(name: str, modules: dict[str, Path]) -> str | None:
    """The package module an imported dotted name lands on (None: outside the package)."""
    while name:
        if name in modules:
            return name
        name = name.rpartition(".")[0]
    return None


def _imports(tree: ast.AST, module: str, modules: dict[str, Path]) -> list[tuple[str, ast.stmt]]:
    """(imported package module, the statement) for every import statement in ``tree``."""
    out: list[tuple[str, ast.stmt]] = []
    is_pkg = modules[module].name == "__init__.py"
    for node in ast.walk(tree):
        names: list[str] = []
        if isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                parts = module.split(".")
                anchor = parts if is_pkg else parts[:-1]
                anchor = anchor[: len(anchor) - (node.level - 1)]
                base = ".".join([*anchor, base] if base else anchor)
            # ``from pkg import sub`` imports the submodule when there is one, else the package
            names = [
                f"{base}.{a.name}" if f"{base}.{a.name}" in modules else base for a in node.names
            ]
        for n in names:
            t = _target(n, modules)
            if t is not None and t != module:
                assert isinstance(node, ast.stmt)
                out.append((t, node))
    return out


def import_graph(root: Path, package: str) -> dict[str, set[str]]:
    """Module -> the package modules it imports, from every import statement in its source."""
    modules = _module_names(root, package)
    graph: dict[str, set[str]] = {}
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), str(path))
        graph[name] = {t for t, _ in _imports(tree, name, modules)}
    return graph


def function_level_imports(root: Path, package: str) -> list[str]:
    """``module:line -> target`` for each import of a package module made inside a function."""
    modules = _module_names(root, package)
    found = []
    for name, path in modules.items():
        tree = ast.parse(path.read_text(), str(path))
        for fn in ast.walk(tree):
            if isinstance(fn, ast.FunctionDef | ast.AsyncFunctionDef):
                for t, node in _imports(fn, name, modules):
                    found.append(f"{name}:{node.lineno} -> {t}")
    return found


def find_cycle(graph: dict[str, set[str]]) -> list[str] | None:
    try:
        tuple(TopologicalSorter(graph).static_order())
    except CycleError as e:
        return list(e.args[1])
    return None


def test_the_link_layer_has_no_import_cycle() -> None:
    graph = import_graph(LINK_DIR, PACKAGE)
    assert len(graph) > 10 and graph[PACKAGE]  # the whole package was read
    cycle = find_cycle(graph)
    assert cycle is None, f"import cycle in {PACKAGE}: {' -> '.join(cycle or [])}"


def test_no_module_of_the_link_layer_imports_another_inside_a_function() -> None:
    assert function_level_imports(LINK_DIR, PACKAGE) == []


def test_the_parameter_codec_and_the_errors_are_leaves() -> None:
    graph = import_graph(LINK_DIR, PACKAGE)
    assert graph[f"{PACKAGE}.param_codec"] == set()
    assert graph[f"{PACKAGE}.errors"] == set()
    # the telemetry state knows no strategy, command or parameter protocol
    assert graph[f"{PACKAGE}.vehicle_state"] == {f"{PACKAGE}.param_codec"}


def test_the_checker_sees_a_cycle_held_by_a_function_level_import(tmp_path: Path) -> None:
    pkg = tmp_path / "pkg"
    pkg.mkdir()
    (pkg / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from pkg.b import g\n\ndef f():\n    return g()\n")
    (pkg / "b.py").write_text(
        "from typing import TYPE_CHECKING\nif TYPE_CHECKING:\n    from pkg import c\n"
        "def g():\n    from . import a\n    return a\n"
    )
    (pkg / "c.py").write_text("import pkg.a as _a\n")
    graph = import_graph(pkg, "pkg")
    assert graph["pkg.a"] == {"pkg.b"} and graph["pkg.b"] == {"pkg.a", "pkg.c"}
    assert graph["pkg.c"] == {"pkg.a"}
    cycle = find_cycle(graph)
    assert cycle is not None and {"pkg.a", "pkg.b"} <= set(cycle)
    assert function_level_imports(pkg, "pkg") == ["pkg.b:5 -> pkg.a"]


@pytest.mark.parametrize("module", ["gcs.config.mission", "gcs.config.signing"])
def test_loading_a_mission_imports_nothing_of_the_link_layer(module: str) -> None:
    code = f"import sys, {module}; print([m for m in sys.modules if m.startswith('gcs.link')])"
    out = subprocess.run(
        [sys.executable, "-c", code], capture_output=True, text=True, check=True, timeout=120
    )
    assert out.stdout.strip() == "[]"
