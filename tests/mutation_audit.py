"""A mutation audit: does a test file catch a wrong number in the code it tests?

Each mutant changes one place of one module (a comparison flipped or loosened, an
arithmetic operator swapped, a constant moved, a condition negated, ``and``/``or`` swapped,
a returned value dropped), in a scratch copy of the repository, and runs the given test
files there (``pytest -x``). A mutant the tests pass is a survivor: a gap, or an
equivalent mutant (one that cannot change any result), which the audit's reader decides.

Usage (from the repository's root; not collected by pytest):

    python tests/mutation_audit.py drake_sdre/learning/rules.py --tests tests/test_learning.py \\
        [--functions NAME,...] [--keyword EXPR] [--kernels numpy|numba] [--most 40] \\
        [--lines N,...] [--seed 0] [--timeout 600] [--json OUT]

The kernels are NumPy's by default (no compile per mutant); ``--kernels numba`` audits the
branches that call the compiled kernels (they compile once, in the scratch copy).
"""

from __future__ import annotations

import argparse
import ast
import json
import random
import shutil
import subprocess
import sys
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

_SWAPS = {ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt,
          ast.Eq: ast.NotEq, ast.NotEq: ast.Eq, ast.Is: ast.IsNot, ast.IsNot: ast.Is,
          ast.In: ast.NotIn, ast.NotIn: ast.In, ast.Add: ast.Sub, ast.Sub: ast.Add,
          ast.Mult: ast.Div, ast.Div: ast.Mult, ast.And: ast.Or, ast.Or: ast.And}


@dataclass
class Mutant:
    """One change: where (line), what (a description) and the verdict."""

    line: int
    change: str
    verdict: str = ""
    seconds: float = 0.0


def _sites(tree: ast.Module, functions: set[str] | None,
           lines: set[int] | None = None) -> list[tuple[ast.AST, str]]:
    """The mutable places (node, kind) inside the chosen functions (all, by default), on
    the chosen lines (all, by default); docstrings and annotations excluded."""
    chosen, seen = [], set()
    for function in ast.walk(tree):
        if not isinstance(function, ast.FunctionDef | ast.AsyncFunctionDef):
            continue
        if functions is not None and function.name not in functions:
            continue
        for node in ast.walk(function):
            if isinstance(node, ast.Compare):
                chosen += [(node, f"compare{index}") for index, op in enumerate(node.ops)
                           if type(op) in _SWAPS]
            elif isinstance(node, ast.BinOp) and type(node.op) in _SWAPS:
                chosen.append((node, "binop"))
            elif isinstance(node, ast.BoolOp):
                chosen.append((node, "boolop"))
            elif (isinstance(node, ast.Constant) and isinstance(node.value, int | float)
                  and not isinstance(node.value, bool)):
                chosen.append((node, "constant"))
            elif isinstance(node, ast.If | ast.While):
                chosen.append((node, "negate"))
            elif isinstance(node, ast.Return) and not (
                    node.value is None
                    or (isinstance(node.value, ast.Constant) and node.value.value is None)):
                chosen.append((node, "return"))
    unique = []
    for node, kind in chosen:  # a nested function's places are walked twice
        key = (node.lineno, node.col_offset, kind, type(node).__name__)
        if key not in seen and (lines is None or node.lineno in lines):
            seen.add(key)
            unique.append((node, kind))
    return unique


def _mutate(node: ast.AST, kind: str) -> str:
    """Changes ``node`` in place; returns a description."""
    if kind.startswith("compare"):
        index = int(kind.removeprefix("compare"))
        old = node.ops[index]
        node.ops[index] = _SWAPS[type(old)]()
        return f"{type(old).__name__} -> {type(node.ops[index]).__name__}"
    if kind in ("binop", "boolop"):
        old = node.op
        node.op = _SWAPS[type(old)]()
        return f"{type(old).__name__} -> {type(node.op).__name__}"
    if kind == "constant":
        old = node.value
        node.value = (old + 1 if isinstance(old, int) else
                      (1.0 if old == 0.0 else old * 1.5))
        return f"{old!r} -> {node.value!r}"
    if kind == "negate":
        node.test = ast.UnaryOp(op=ast.Not(), operand=node.test)
        return "condition negated"
    node.value = ast.Constant(value=None)
    return "returns None"


def _scratch_copy() -> Path:
    """The repository's tracked files, copied to a scratch folder (the mutants never touch
    the working tree)."""
    target = Path(tempfile.mkdtemp(prefix="mutation-"))
    files = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True,
                           check=True).stdout.split()
    for name in files:
        destination = target / name
        destination.parent.mkdir(parents=True, exist_ok=True)
        source = ROOT / name
        if source.is_symlink():
            destination.symlink_to(source.readlink())
        elif source.is_file():
            shutil.copy2(source, destination)
    return target


def _run_tests(copy: Path, tests: list[str], keyword: str | None, kernels: str,
               timeout: float) -> str:
    # sbin for iproute2's ip (the wire's tests make network namespaces); franka-sim's
    # environment is the repository's own (it is not tracked, so not in the copy).
    environment = {"PYTHONPATH": str(copy), "PATH": "/usr/sbin:/usr/bin:/sbin:/bin",
                   "OPENBLAS_NUM_THREADS": "1", "HOME": str(Path.home()),
                   "DRAKE_SDRE_KERNELS": kernels,
                   "FRANKA_SIM_VENV": str(ROOT / ".venv-franka-sim")}
    try:
        result = subprocess.run([sys.executable, "-m", "pytest", "-x", "-q",
                                 "-p", "no:cacheprovider", *tests,
                                 *(["-k", keyword] if keyword else [])], cwd=copy,
                                capture_output=True, text=True, timeout=timeout,
                                env=environment)
    except subprocess.TimeoutExpired:
        return "killed (timeout)"
    if result.returncode != 0:
        return "killed"
    # A run whose every test skipped (no network namespace, no franka-sim) checked nothing.
    return "survived" if " passed" in result.stdout else "untested (every test skipped)"


def audit(module: str, tests: list[str], functions: set[str] | None, most: int, seed: int,
          timeout: float, keyword: str | None = None, kernels: str = "numpy",
          lines: set[int] | None = None) -> list[Mutant]:
    """Runs the audit of ``module`` (a path from the root) against ``tests`` (those whose
    names match the pytest ``-k`` expression ``keyword``, when given)."""
    source = (ROOT / module).read_text()
    sites = _sites(ast.parse(source), functions, lines)
    order = list(range(len(sites)))
    random.Random(seed).shuffle(order)
    copy = _scratch_copy()
    baseline = _run_tests(copy, tests, keyword, kernels, timeout)
    if baseline != "survived":
        raise SystemExit(f"the tests on the unmutated code: {baseline}")
    mutants = []
    try:
        for index in sorted(order[:most]):
            tree = ast.parse(source)
            node, kind = _sites(tree, functions, lines)[index]
            change = _mutate(node, kind)
            (copy / module).write_text(ast.unparse(tree))
            start = time.perf_counter()
            mutant = Mutant(node.lineno, change)
            mutant.verdict = _run_tests(copy, tests, keyword, kernels, timeout)
            mutant.seconds = round(time.perf_counter() - start, 1)
            mutants.append(mutant)
            print(f"{module}:{mutant.line} {change}: {mutant.verdict} ({mutant.seconds} s)",
                  flush=True)
    finally:
        shutil.rmtree(copy, ignore_errors=True)
    return mutants


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("module")
    parser.add_argument("--tests", nargs="+", required=True)
    parser.add_argument("--functions", help="comma-separated function names")
    parser.add_argument("--keyword", help="a pytest -k expression choosing the tests")
    parser.add_argument("--lines", help="comma-separated line numbers (a survivor's recheck)")
    parser.add_argument("--kernels", choices=["numpy", "numba"], default="numpy")
    parser.add_argument("--most", type=int, default=40)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--timeout", type=float, default=600.0)
    parser.add_argument("--json", type=Path)
    arguments = parser.parse_args(argv)
    functions = set(arguments.functions.split(",")) if arguments.functions else None
    lines = {int(line) for line in arguments.lines.split(",")} if arguments.lines else None
    mutants = audit(arguments.module, arguments.tests, functions, arguments.most,
                    arguments.seed, arguments.timeout, arguments.keyword, arguments.kernels, lines)
    killed = sum(mutant.verdict.startswith("killed") for mutant in mutants)
    survived = sum(mutant.verdict == "survived" for mutant in mutants)
    print(f"{arguments.module}: {len(mutants)} mutants, {killed} killed, {survived} survived"
          + (f", {len(mutants) - killed - survived} untested" if killed + survived < len(mutants)
             else ""))
    if arguments.json:
        arguments.json.write_text(json.dumps([asdict(mutant) for mutant in mutants],
                                             indent=2) + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
