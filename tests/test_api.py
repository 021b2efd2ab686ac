"""The public surface and the layers: every module says what it exports, the package's face
names what users call, and no module imports from a layer above its own or in a cycle."""

from __future__ import annotations

import ast
import importlib
import json
import pkgutil
import re
import subprocess
import sys
from pathlib import Path

import pytest

import drake_sdre
from drake_sdre.core import errors

ROOT = Path(drake_sdre.__file__).parent
REPOSITORY = ROOT.parent
# The layers, lowest first: a module may import from its own layer and the ones below.
LAYERS = ("core", "model", "control", "learning", "systems", "experiments", "results",
          "wire", "apps")
MODULES = sorted(info.name for info in pkgutil.walk_packages(drake_sdre.__path__, "drake_sdre.")
                 if not info.ispkg and not info.name.rpartition(".")[2].startswith("_"))


@pytest.mark.parametrize("name", MODULES)
def test_every_public_module_declares_what_it_exports(name):
    module = importlib.import_module(name)
    assert module.__all__, f"{name} exports nothing"
    assert [entry for entry in module.__all__ if not hasattr(module, entry)] == []


def test_every_public_name_resolves_to_what_its_module_defines():
    from drake_sdre.experiments.build import build_experiment
    from drake_sdre.results import plots

    assert len(drake_sdre.__all__) == len(set(drake_sdre.__all__)) > 40
    for name in drake_sdre.__all__:
        assert getattr(drake_sdre, name).__name__.rpartition(".")[2] == name
    assert drake_sdre.build_experiment is build_experiment and drake_sdre.plots is plots
    assert set(dir(drake_sdre)) >= set(drake_sdre.__all__)
    with pytest.raises(AttributeError, match="has no attribute 'nonexistent'"):
        drake_sdre.nonexistent  # noqa: B018


def test_the_face_imports_a_name_on_its_first_use_only():
    code = ("import sys, drake_sdre\n"
            "before = 'pydrake' in sys.modules\n"
            "first = drake_sdre.load_scenario\n"
            "print(before, first.__module__, 'pydrake' in sys.modules,\n"
            "      drake_sdre.load_scenario is first)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.split() == ["False", "drake_sdre.experiments.scenario_loading",
                                     "True", "True"]


def test_the_exceptions_live_in_one_module():
    from drake_sdre.control.riccati import RiccatiError
    from drake_sdre.experiments.scenario_loading import ScenarioError
    from drake_sdre.model.dynamics import ModelError

    assert (ModelError, RiccatiError, ScenarioError) == (
        errors.ModelError, errors.RiccatiError, errors.ScenarioError)
    assert (drake_sdre.ModelError, drake_sdre.ScenarioError) == (ModelError, ScenarioError)
    assert issubclass(errors.ModelError, ValueError)
    assert issubclass(errors.ScenarioError, ValueError)
    assert issubclass(errors.RiccatiError, ArithmeticError)


def _module_names() -> dict[str, Path]:
    return {".".join(("drake_sdre", *path.relative_to(ROOT).with_suffix("").parts))
            .removesuffix(".__init__"): path for path in ROOT.rglob("*.py")}


def _imports(path: Path, names: dict[str, Path]) -> set[str]:
    """The drake_sdre modules (or the package itself) that ``path`` imports, at any depth of
    its code (function-level imports included)."""
    imported = set()
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.ImportFrom) and (node.module or "").startswith("drake_sdre"):
            submodules = {f"{node.module}.{alias.name}" for alias in node.names} & set(names)
            imported |= submodules or {node.module}
        elif isinstance(node, ast.Import):
            imported.update(alias.name for alias in node.names
                            if alias.name.startswith("drake_sdre"))
    return imported


def _internal_imports() -> dict[str, set[str]]:
    names = _module_names()
    return {name: _imports(path, names) - {name} for name, path in names.items()}


def _layer(module: str) -> str:
    return module.split(".")[1]


def test_every_module_lives_in_a_layer():
    loose = [name for name in _module_names() if name != "drake_sdre"
             and _layer(name) not in LAYERS]
    assert loose == []
    assert sorted(path.name for path in ROOT.glob("*.py")) == ["__init__.py"]


def test_no_module_imports_from_a_layer_above_its_own():
    graph = _internal_imports()
    upward = sorted(f"{name} imports {other}" for name, imported in graph.items()
                    if name != "drake_sdre" for other in imported
                    if other == "drake_sdre" or LAYERS.index(_layer(other))
                    > LAYERS.index(_layer(name)))
    # The package's face is above every layer; only its version string may be read below it.
    allowed = {"drake_sdre.apps.cli imports drake_sdre"}
    assert [entry for entry in upward if entry not in allowed] == []
    cli = ast.parse((ROOT / "apps" / "cli.py").read_text())
    from_face = {alias.name for node in ast.walk(cli) if isinstance(node, ast.ImportFrom)
                 and node.module == "drake_sdre" for alias in node.names}
    assert from_face == {"__version__"}
    assert "drake_sdre.results.store" in graph["drake_sdre.apps.study"]  # the graph is read


def test_the_layer_check_catches_an_upward_import(tmp_path):
    names = _module_names()
    wrong = tmp_path / "gains.py"
    wrong.write_text("def f():\n    from drake_sdre.experiments.trials import TrialRunner\n")
    imported = _imports(wrong, names)
    assert imported == {"drake_sdre.experiments.trials"}
    assert LAYERS.index(_layer(next(iter(imported)))) > LAYERS.index("control")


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
        if name not in state and name != "drake_sdre":
            visit(name, [])
    assert len(state) > 60


@pytest.mark.parametrize("layer", LAYERS)
def test_each_layer_says_what_it_holds_and_what_it_may_import(layer):
    package = importlib.import_module(f"drake_sdre.{layer}")
    doc = package.__doc__
    assert doc.startswith(f"Layer {LAYERS.index(layer)}, {layer}: ")
    allowed = re.search(r"May import: (.+?)\.\n", doc).group(1)
    below = LAYERS[:LAYERS.index(layer)]
    expected = ("no other drake_sdre layer" if not below
                else "every layer" if layer == LAYERS[-1] else ", ".join(below))
    assert allowed == expected
    modules = sorted(info.name for info in pkgutil.iter_modules(package.__path__))
    assert [name for name in modules if f"``{name}``" not in doc] == []


def _documented_imports() -> list[tuple[str, ast.ImportFrom | ast.Import]]:
    """Every import of README's and docs/method.md's Python blocks and of the notebooks'
    code cells, as (where, node)."""
    chunks = []
    documents = ["README.md", "docs/method.md",
                 *(f"docs/guide/{page.name}" for page in sorted(
                     (REPOSITORY / "docs" / "guide").glob("*.md")))]
    for document in documents:
        text = (REPOSITORY / document).read_text()
        chunks += [(document, block) for block in re.findall(r"```python\n(.*?)```", text, re.S)]
    for notebook in sorted((REPOSITORY / "notebooks").glob("*.ipynb")):
        chunks += [(notebook.name, "".join(cell["source"]))
                   for cell in json.loads(notebook.read_text())["cells"]
                   if cell["cell_type"] == "code"]
    found = []
    for where, code in chunks:
        code = "\n".join(line for line in code.split("\n") if not line.startswith(("%", "!")))
        found += [(where, node) for node in ast.walk(ast.parse(code))
                  if isinstance(node, ast.Import | ast.ImportFrom)]
    return found


def test_readme_docs_and_notebooks_use_only_the_public_face():
    imports = _documented_imports()
    used = set()
    for where, node in imports:
        if isinstance(node, ast.Import):
            inside = [alias.name for alias in node.names if alias.name.startswith("drake_sdre.")]
            assert inside == [], f"{where}: imports {inside} from inside the package"
        elif (node.module or "").startswith("drake_sdre"):
            assert node.module == "drake_sdre", f"{where}: imports from {node.module}"
            names = {alias.name for alias in node.names}
            assert names <= set(drake_sdre.__all__), (
                f"{where}: {sorted(names - set(drake_sdre.__all__))} are not public")
            used |= names
    assert len(used) >= 10  # the documents are really read


def test_readme_says_which_names_are_public_and_where_each_is_documented():
    text = (REPOSITORY / "README.md").read_text()
    assert "`drake_sdre.__all__`" in text and "(docs/api.md)" in text
