"""The public surface: every module says what it exports, and one exceptions module."""

from __future__ import annotations

import ast
import importlib
import pkgutil
from pathlib import Path

import pytest

import drake_sdre
from drake_sdre.core import errors

MODULES = sorted(info.name for info in pkgutil.iter_modules(drake_sdre.__path__)
                 if not info.name.startswith("_"))


@pytest.mark.parametrize("name", MODULES)
def test_every_public_module_declares_what_it_exports(name):
    module = importlib.import_module(f"drake_sdre.{name}")
    assert module.__all__, f"drake_sdre.{name} exports nothing"
    assert [entry for entry in module.__all__ if not hasattr(module, entry)] == []


def test_the_exceptions_live_in_one_module():
    from drake_sdre.control.riccati import RiccatiError
    from drake_sdre.core.errors import ScenarioError
    from drake_sdre.model.dynamics import ModelError

    assert (ModelError, RiccatiError, ScenarioError) == (
        errors.ModelError, errors.RiccatiError, errors.ScenarioError)
    assert issubclass(errors.ModelError, ValueError)
    assert issubclass(errors.ScenarioError, ValueError)
    assert issubclass(errors.RiccatiError, ArithmeticError)


def _internal_imports() -> dict[str, set[str]]:
    """Every drake_sdre module and the drake_sdre modules it imports, at any depth of its
    code (function-level imports included)."""
    root = Path(drake_sdre.__file__).parent
    names = {".".join(("drake_sdre", *path.relative_to(root).with_suffix("").parts))
             .removesuffix(".__init__"): path for path in root.rglob("*.py")}
    graph = {}
    for name, path in names.items():
        imported = set()
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("drake_sdre"):
                imported.add(node.module)
                imported.update(f"{node.module}.{alias.name}" for alias in node.names
                                if f"{node.module}.{alias.name}" in names)
            elif isinstance(node, ast.Import):
                imported.update(alias.name for alias in node.names
                                if alias.name.startswith("drake_sdre"))
        graph[name] = imported - {name, "drake_sdre"}
    return graph


def test_no_import_cycle():
    graph = _internal_imports()
    state: dict[str, str] = {}

    def visit(name: str, path: list[str]) -> None:
        state[name] = "open"
        for other in sorted(graph.get(name, ())):
            assert state.get(other) != "open", f"import cycle: {[*path, name, other]}"
            if other not in state:
                visit(other, [*path, name])
        state[name] = "done"

    for name in sorted(graph):
        if name not in state:
            visit(name, [])
    assert "drake_sdre.results.store" in graph["drake_sdre.apps.study"]  # the graph is really read
