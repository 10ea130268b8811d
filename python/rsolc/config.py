"""The one configuration loader: TOML files validated against a schema.

Every profile (telescope, site, material table) is read by
:func:`load_toml` and checked by :func:`validate_table`, so every bad value
is reported the same way: file, key, what was expected.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from rsolc.errors import InputError
from rsolc.reading import LIMITS, parse_toml, read_text


def load_toml(path: str | Path) -> dict[str, Any]:
    """Read a TOML file, turning every failure into an :class:`InputError`.

    The file is read by :func:`rsolc.reading.read_text` (a regular file of at
    most ``LIMITS["toml"]`` bytes, UTF-8) and parsed by
    :func:`rsolc.reading.parse_toml` (nesting and integer-size limits).

    Parameters
    ----------
    path : str or Path
        The file to read.

    Returns
    -------
    dict
        The parsed document.
    """
    p = Path(path)
    return parse_toml(read_text(p, LIMITS["toml"]), p)


@dataclass(frozen=True)
class Field:
    """One key of a table: its type, bounds and unit, for validation and errors."""

    name: str
    kind: type = float
    minimum: float | None = None
    maximum: float | None = None
    exclusive_minimum: bool = False
    unit: str = ""
    required: bool = True
    default: Any = None
    #: A sanity bound above which a value is refused, beyond any real value
    #: (unlike ``maximum``, not part of :meth:`describe` until it is exceeded).
    limit: float | None = None

    def describe(self) -> str:
        """Human wording of what the field accepts."""
        if self.kind is str:
            return "a string"
        what = "an integer" if self.kind is int else "a number"
        if self.minimum is not None and self.maximum is not None:
            lo = "(" if self.exclusive_minimum else "["
            what += f" in {lo}{self.minimum:g}, {self.maximum:g}]"
        elif self.minimum is not None:
            what += f" {'>' if self.exclusive_minimum else '>='} {self.minimum:g}"
        elif self.maximum is not None:
            what += f" <= {self.maximum:g}"
        return what + (f" ({self.unit})" if self.unit else "")


def validate_table(
    data: Mapping[str, Any],
    table: str,
    fields: tuple[Field, ...],
    path: str | Path | None = None,
    *,
    allow_extra: tuple[str, ...] = (),
) -> dict[str, Any]:
    """Check one table of a document against its fields.

    Parameters
    ----------
    data : Mapping
        The table's contents.
    table : str
        The table's dotted name, used in error messages (``telescope``).
    fields : tuple of Field
        What the table holds.
    path : str or Path, optional
        The file, for error messages.
    allow_extra : tuple of str
        Keys that are accepted and returned untouched (``source``, ``name``).

    Returns
    -------
    dict
        Validated values, ints promoted to float where a float is expected.
    """
    known = {f.name for f in fields} | set(allow_extra)
    for key in data:
        if key not in known:
            raise InputError(
                f"unknown key; expected one of {', '.join(sorted(known))}",
                path=path,
                key=f"{table}.{key}",
            )
    out: dict[str, Any] = {k: data[k] for k in allow_extra if k in data}
    for f in fields:
        key = f"{table}.{f.name}"
        if f.name not in data:
            if f.required:
                raise InputError(f"missing; expected {f.describe()}", path=path, key=key)
            out[f.name] = f.default
            continue
        out[f.name] = _check_value(data[f.name], f, key, path)
    return out


def _check_value(value: Any, f: Field, key: str, path: str | Path | None) -> Any:
    if f.kind is str:
        if not isinstance(value, str):
            raise InputError(f"expected {f.describe()}, got {value!r}", path=path, key=key)
        return value
    is_int = isinstance(value, int) and not isinstance(value, bool)
    if f.kind is int:
        if not is_int:
            raise InputError(f"expected {f.describe()}, got {value!r}", path=path, key=key)
        number = float(value)
    else:
        if not (is_int or isinstance(value, float)):
            raise InputError(f"expected {f.describe()}, got {value!r}", path=path, key=key)
        number = float(value)
        if not math.isfinite(number):
            raise InputError(f"expected {f.describe()}, got {value!r}", path=path, key=key)
    too_low = f.minimum is not None and (
        number <= f.minimum if f.exclusive_minimum else number < f.minimum
    )
    too_high = f.maximum is not None and number > f.maximum
    if too_low or too_high:
        raise InputError(f"expected {f.describe()}, got {value!r}", path=path, key=key)
    if f.limit is not None and abs(number) > f.limit:
        raise InputError(
            f"expected {f.describe()} and at most {f.limit:g} in magnitude, got {value!r}",
            path=path,
            key=key,
        )
    return int(value) if f.kind is int else number


def require_table(doc: Mapping[str, Any], name: str, path: str | Path) -> Mapping[str, Any]:
    """Return ``doc[name]`` if it is a table, else raise an InputError naming it."""
    table = doc.get(name)
    if not isinstance(table, Mapping):
        raise InputError(f"missing table [{name}]", path=path, key=name)
    return table
