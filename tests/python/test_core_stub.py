"""``rsolc/_core.pyi`` says exactly what the bindings bind.

Every name bound in ``_core`` has a stub and every stub a binding; each
function's parameters (names, order, which have defaults) and each class's
methods and attributes match. The bound signatures are read from pybind11's
docstrings (``name(a: T, b: T = ...) -> R``), the stub with ``ast``.
"""

from __future__ import annotations

import ast
import inspect
import re
from pathlib import Path

import pytest

from rsolc import _core

STUB = Path(__file__).resolve().parents[2] / "python" / "rsolc" / "_core.pyi"


def _stub() -> ast.Module:
    return ast.parse(STUB.read_text(encoding="utf-8"))


def _stub_params(fn: ast.FunctionDef) -> list[tuple[str, bool]]:
    args = fn.args
    positional = [*args.posonlyargs, *args.args]
    n_plain = len(positional) - len(args.defaults)
    out = [(a.arg, i >= n_plain) for i, a in enumerate(positional)]
    out += [(a.arg, d is not None) for a, d in zip(args.kwonlyargs, args.kw_defaults, strict=True)]
    return [(n, d) for n, d in out if n != "self"]


def _split_top(text: str) -> list[str]:
    """Split a parameter list on commas outside brackets."""
    parts, depth, cur = [], 0, ""
    for ch in text:
        if ch in "([{":
            depth += 1
        elif ch in ")]}":
            depth -= 1
        if ch == "," and depth == 0:
            parts.append(cur)
            cur = ""
        else:
            cur += ch
    if cur.strip():
        parts.append(cur)
    return parts


def _bound_params(name: str, doc: str) -> list[list[tuple[str, bool]]]:
    """The parameters of every overload in a pybind11 docstring."""
    sigs = []
    for line in doc.splitlines():
        m = re.match(rf"^\s*(?:\d+\.\s*)?{re.escape(name)}\((.*)\)\s*->", line)
        if not m:
            continue
        params = []
        for part in _split_top(m.group(1)):
            pname = part.split(":")[0].split("=")[0].strip()
            if pname and pname != "self":
                params.append((pname, "=" in part))
        sigs.append(params)
    return sigs


def _bound_names() -> set[str]:
    return {n for n in dir(_core) if not n.startswith("__")}


def _stub_names() -> set[str]:
    names = set()
    for node in _stub().body:
        if isinstance(node, (ast.FunctionDef, ast.ClassDef)):
            names.add(node.name)
        elif isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            names.add(node.target.id)
    return names - {"F64"}


def test_every_binding_has_a_stub_and_every_stub_a_binding() -> None:
    bound = _bound_names() - {"__version__"}
    stub = _stub_names() - {"__version__"}
    assert sorted(bound - stub) == [], "bound but not in _core.pyi"
    assert sorted(stub - bound) == [], "in _core.pyi but not bound"
    assert isinstance(_core.__version__, str)


FUNCTIONS = sorted(node.name for node in _stub().body if isinstance(node, ast.FunctionDef))


@pytest.mark.parametrize("name", FUNCTIONS)
def test_function_parameters_match(name: str) -> None:
    node = next(n for n in _stub().body if isinstance(n, ast.FunctionDef) and n.name == name)
    bound = _bound_params(name, getattr(_core, name).__doc__ or "")
    assert bound, f"no signature in the docstring of _core.{name}"
    assert _stub_params(node) in bound


CLASSES = sorted(
    node.name
    for node in _stub().body
    if isinstance(node, ast.ClassDef) and not node.bases  # the exceptions derive ValueError
)


@pytest.mark.parametrize("name", CLASSES)
def test_class_members_match(name: str) -> None:
    node = next(n for n in _stub().body if isinstance(n, ast.ClassDef) and n.name == name)
    cls = getattr(_core, name)
    stub_members = set()
    for item in node.body:
        if isinstance(item, ast.FunctionDef):
            stub_members.add(item.name)
            if item.name != "__init__" and not any(
                isinstance(d, ast.Name) and d.id == "property" for d in item.decorator_list
            ):
                bound = _bound_params(item.name, getattr(cls, item.name).__doc__ or "")
                assert _stub_params(item) in bound, f"{name}.{item.name}"
        elif isinstance(item, ast.AnnAssign) and isinstance(item.target, ast.Name):
            stub_members.add(item.target.id)
    bound_members = {
        m for m, v in inspect.getmembers(cls) if not m.startswith("_") and not inspect.isbuiltin(v)
    } | {"__init__"}
    assert sorted(bound_members - stub_members) == [], f"{name}: bound but not in the stub"
    assert sorted(stub_members - bound_members) == [], f"{name}: in the stub but not bound"


def test_exceptions_are_value_errors() -> None:
    assert issubclass(_core.InvalidArgument, ValueError)
    assert issubclass(_core.MeshError, ValueError)
