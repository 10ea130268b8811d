"""Guards of the layout (docs/architecture.md): module sizes, the import graph
without circles, each room importing only what lies below it, and test helpers
written once."""

from __future__ import annotations

import ast
from collections.abc import Iterator
from pathlib import Path

import pytest

from .conftest import REPO

PACKAGE = REPO / "python" / "rsolc"
CLI = REPO / "cli" / "rsolc_cli"
#: No module of the library or the CLI grows past this.
MAX_MODULE_LINES = 700
#: A command file parses, calls the library and prints: no more than this.
MAX_CLI_LINES = 300
#: The diagnosis is split by role (locate, evidence, candidates, refit, ...).
MAX_DIAGNOSIS_LINES = 500

#: What each room may not import (function-level imports included): fit/ is
#: the fitting toolkit below ml/, recordings/ reads files below the datasets,
#: diagnosis/ uses the fit and the registry, never a bench or a network.
FORBIDDEN: dict[str, tuple[str, ...]] = {
    "fit": ("ml", "bench", "diagnosis", "plots", "recordings", "dataset", "demo"),
    "recordings": ("dataset", "diagnosis", "bench", "ml", "plots", "demo"),
    "diagnosis": ("bench", "ml", "plots", "dataset", "demo"),
    "physics": ("fit", "diagnosis", "bench", "ml", "dataset", "recordings", "plots"),
    "noise": ("fit", "diagnosis", "bench", "ml", "dataset", "recordings", "pipeline"),
}


def _modules() -> dict[str, Path]:
    out = {}
    for path in PACKAGE.rglob("*.py"):
        parts = path.relative_to(PACKAGE.parent).with_suffix("").parts
        name = ".".join(parts[:-1] if parts[-1] == "__init__" else parts)
        out[name] = path
    return out


def _imported(path: Path) -> Iterator[str]:
    """Every rsolc module name an import statement in the file names (at any depth)."""
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            yield from (a.name for a in node.names)
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            yield node.module
            yield from (f"{node.module}.{a.name}" for a in node.names)


def import_graph() -> dict[str, set[str]]:
    """Module → the rsolc modules it imports. A package importing its own
    submodules (its ``__init__`` re-exporting or loading them) is not an edge,
    nor is ``from rsolc import _core`` an import of the package."""
    modules = _modules()
    graph: dict[str, set[str]] = {m: set() for m in modules}
    for name, path in modules.items():
        is_package = path.name == "__init__.py"
        for target in _imported(path):
            if target not in modules or target == name:
                continue
            if is_package and target.startswith(name + "."):
                continue
            if target == "rsolc" and name != "rsolc":
                continue  # `from rsolc import _core`: the native module, a leaf
            graph[name].add(target)
    return graph


def cycles(graph: dict[str, set[str]]) -> list[list[str]]:
    """Strongly connected components of more than one module (Tarjan)."""
    index: dict[str, int] = {}
    low: dict[str, int] = {}
    stack: list[str] = []
    on_stack: set[str] = set()
    out: list[list[str]] = []

    def visit(v: str) -> None:
        index[v] = low[v] = len(index)
        stack.append(v)
        on_stack.add(v)
        for w in sorted(graph[v]):
            if w not in index:
                visit(w)
                low[v] = min(low[v], low[w])
            elif w in on_stack:
                low[v] = min(low[v], index[w])
        if low[v] == index[v]:
            component = []
            while True:
                w = stack.pop()
                on_stack.discard(w)
                component.append(w)
                if w == v:
                    break
            if len(component) > 1:
                out.append(sorted(component))

    for v in sorted(graph):
        if v not in index:
            visit(v)
    return out


def _lines(path: Path) -> int:
    return len(path.read_text(encoding="utf-8").splitlines())


def test_no_module_is_over_the_size_limit() -> None:
    big = {
        str(p.relative_to(REPO)): _lines(p)
        for p in [*PACKAGE.rglob("*.py"), *CLI.rglob("*.py")]
        if _lines(p) > MAX_MODULE_LINES
    }
    assert big == {}


def test_commands_are_thin() -> None:
    fat = {p.name: _lines(p) for p in CLI.glob("*.py") if _lines(p) > MAX_CLI_LINES}
    assert fat == {}


def test_diagnosis_is_split_by_role() -> None:
    files = list((PACKAGE / "diagnosis").glob("*.py"))
    assert len(files) >= 5
    assert {p.name: _lines(p) for p in files if _lines(p) > MAX_DIAGNOSIS_LINES} == {}


def test_the_import_graph_has_no_circle() -> None:
    assert cycles(import_graph()) == []


def test_the_cycle_finder_finds_a_circle() -> None:
    graph = {"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}
    assert cycles(graph) == [["a", "b", "c"]]


@pytest.mark.parametrize("room", sorted(FORBIDDEN))
def test_each_room_imports_only_what_lies_below_it(room: str) -> None:
    prefix = f"rsolc.{room}"
    wrong = sorted(
        f"{name} -> {target}"
        for name, targets in import_graph().items()
        if name == prefix or name.startswith(prefix + ".")
        for target in targets
        if target.split(".")[1] in FORBIDDEN[room]
    )
    assert wrong == []


def test_cli_test_helpers_exist_once() -> None:
    """The CLI-as-a-subprocess helper lives in tests/python/harness.py alone."""
    tests = REPO / "tests" / "python"
    needle = '"rsolc_cli.' + 'main"'  # split: this file is not a copy
    copies = [p.name for p in tests.glob("test_*.py") if needle in p.read_text(encoding="utf-8")]
    assert copies == []
