"""Reports as JSON: the one place a result becomes a JSON document
(docs/formats.md, "JSON reports").

A report is a dataclass (or a mapping, list, number, string). Its JSON form
has every field by name, NumPy scalars and arrays as plain numbers and lists,
and one policy for values that are not finite: **NaN and ±inf are written as
``null``** (JSON has no NaN; an uncertainty the curvature could not give is
"unknown", not a number). A field whose metadata has ``json=False`` is left
out (arrays kept for plots); ``json_name`` gives a key that is no Python
name (``class``).
"""

from __future__ import annotations

import dataclasses
import json
import math
import sys
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np

#: The target that means standard output (``--json -``).
STDOUT = "-"


def jsonable(obj: Any) -> Any:
    """``obj`` as plain JSON values: dataclasses and mappings as dicts, tuples and
    arrays as lists, non-finite floats as None."""
    if dataclasses.is_dataclass(obj) and not isinstance(obj, type):
        return {
            f.metadata.get("json_name", f.name): jsonable(getattr(obj, f.name))
            for f in dataclasses.fields(obj)
            if f.metadata.get("json", True)
        }
    if isinstance(obj, Mapping):
        return {str(k): jsonable(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [jsonable(v) for v in obj]
    if isinstance(obj, np.ndarray):
        return [jsonable(v) for v in obj.tolist()]
    if isinstance(obj, (bool, np.bool_)):
        return bool(obj)
    if isinstance(obj, (int, np.integer)):
        return int(obj)
    if isinstance(obj, (float, np.floating)):
        value = float(obj)
        return value if math.isfinite(value) else None
    return obj


def json_text(obj: Any) -> str:
    """The JSON document of ``obj`` (indented, ending in a newline)."""
    return json.dumps(jsonable(obj), indent=2, allow_nan=False) + "\n"


def write_json(obj: Any, target: str | Path) -> None:
    """Write ``obj``'s JSON to ``target``: a path (atomically: a temporary file,
    then renamed) or ``-`` for standard output."""
    from rsolc.fileio import atomic_output

    text = json_text(obj)
    if str(target) == STDOUT:
        sys.stdout.write(text)
        sys.stdout.flush()
        return
    with atomic_output(target) as tmp:
        tmp.write_text(text, encoding="utf-8")
