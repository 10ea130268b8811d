"""The tools beside the library still import against it: every file of
benchmarks/ and scripts/, imported as a module, so that one naming a name the
library moved or dropped fails here rather than when someone next runs it; and
importing one runs nothing (its main sits behind a ``__main__`` guard)."""

from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path

import pytest

from .conftest import REPO

BENCHMARKS = REPO / "benchmarks"
TOOLS = sorted([*BENCHMARKS.glob("*.py"), *(REPO / "scripts").glob("*.py")])


def _id(path: Path) -> str:
    return f"{path.parent.name}/{path.name}"


def _module_level_calls(path: Path) -> list[str]:
    """Calls made as statements at module level (outside any ``if`` block,
    the ``__main__`` guard included)."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    return [
        ast.unparse(node)
        for node in tree.body
        if isinstance(node, ast.Expr) and isinstance(node.value, ast.Call)
    ]


def test_there_are_tools_to_import() -> None:
    names = {_id(p) for p in TOOLS}
    assert {"benchmarks/timing.py", "benchmarks/bench_brdf_fit.py"} <= names
    assert "scripts/diagnose_figure.py" in names


@pytest.mark.parametrize("path", TOOLS, ids=_id)
def test_tool_imports_and_runs_nothing(
    path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    assert _module_level_calls(path) == []
    # The benchmarks import their shared helper (timing) as a top-level module.
    monkeypatch.syspath_prepend(str(BENCHMARKS))
    # A main run on import would parse these arguments: none.
    monkeypatch.setattr(sys, "argv", [str(path)])
    name = f"_tool_{path.parent.name}_{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    assert spec is not None and spec.loader is not None
    module = importlib.util.module_from_spec(spec)
    # Registered while it runs, as an import would (dataclasses look their module up).
    monkeypatch.setitem(sys.modules, name, module)
    spec.loader.exec_module(module)
    printed = capsys.readouterr()
    assert (printed.out, printed.err) == ("", "")
