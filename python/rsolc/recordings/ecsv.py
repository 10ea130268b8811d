"""rsolc's own recording format: ECSV (astropy's CSV with a YAML header), the
per-sample columns and, in the header's ``meta``, everything needed to
simulate the curve again (docs/formats.md).

:func:`write_recording` writes one; :func:`read_ecsv` reads one back as its
columns, metadata and units, refusing first a header that would make astropy
expand an alias bomb, nest without end or allocate declared cell shapes.

astropy (and PyYAML) are imported inside the functions, so importing this
module is cheap.
"""

from __future__ import annotations

import csv
import math
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc._version import __version__
from rsolc.errors import InputError
from rsolc.fileio import atomic_output
from rsolc.reading import MAX_DEPTH, printable
from rsolc.recordings.layout import (
    AXIS_COLUMNS,
    F64,
    MAX_TIME_S,
    RECORDING_VERSION,
    column_unit,
    plain_value,
    quoted_columns,
)

#: Largest YAML header of an ECSV recording, bytes (rsolc writes ~12 kB).
MAX_ECSV_HEADER = 1 << 20

# --------------------------------------------------------------------------- writing


def _utc_labels(t0_unix: float, time_s: F64) -> list[str]:
    """ISO-8601 UTC labels of the samples, to the millisecond, with a trailing Z."""
    ms = np.round(float(t0_unix) * 1e3) + np.round(time_s * 1e3)
    stamps = ms.astype(np.int64).astype("datetime64[ms]")
    return [s + "Z" for s in np.datetime_as_string(stamps, unit="ms")]


def _column(name: str, values: ArrayLike, n: int | None) -> NDArray[Any]:
    arr = np.asarray(values)
    if arr.ndim != 1:
        raise ValueError(f"series {name!r} must be 1-D, got shape {arr.shape}")
    if n is not None and arr.size != n:
        raise ValueError(f"series {name!r} has {arr.size} samples, time_s has {n}")
    if arr.dtype.kind not in "biuf":
        raise ValueError(f"series {name!r} must be numeric, got dtype {arr.dtype}")
    return arr.astype(np.int64) if arr.dtype.kind == "b" else arr


def write_recording(
    path: str | Path,
    series: Mapping[str, ArrayLike],
    meta: Mapping[str, Any],
    *,
    overwrite: bool = True,
) -> Path:
    """Write one curve as ECSV, atomically.

    Parameters
    ----------
    path : str or Path
        The output file (conventionally ``*.ecsv``).
    series : mapping of str to array (T,)
        Must hold ``time_s`` (seconds since the first sample) and ``counts``;
        every other entry becomes a column, in the given order.
    meta : mapping
        Metadata: nested mappings (string keys), lists, strings (without line
        breaks: store texts as lists of lines), numbers, booleans, None;
        numpy scalars and arrays are converted. If it holds ``t0_unix`` (the
        UNIX time of the first sample), a ``t_utc`` column of ISO-8601 labels
        is added.
    overwrite : bool
        If False, an existing ``path`` is an InputError.

    Returns
    -------
    Path
        ``path``.

    Raises
    ------
    ValueError, TypeError
        For series or metadata that cannot be stored (a programming error).

    Notes
    -----
    Columns: ``time_s``, ``t_utc`` (with ``t0_unix``), ``counts``, then the
    series, each with its :func:`column_unit`. ``counts`` is written as
    integers when every value is a finite integer, else as floats with
    ``nan`` for gaps. ``meta`` gains ``rsolc_recording_version`` and
    ``rsolc_version``.
    """
    from astropy.table import Table  # type: ignore[import-untyped,unused-ignore]

    for required in ("time_s", "counts"):
        if required not in series:
            raise ValueError(f"series must include {required!r}")
    if "t_utc" in series:
        raise ValueError("'t_utc' is derived from meta['t0_unix']; do not pass it as a series")
    time_s = np.asarray(_column("time_s", series["time_s"], None), dtype=np.float64)
    n = time_s.size
    counts = _column("counts", series["counts"], n)
    if counts.dtype.kind == "f":
        whole = bool(np.all(np.isfinite(counts)) and np.all(counts == np.round(counts)))
        counts = counts.astype(np.int64) if whole else counts.astype(np.float64)
    plain_meta = plain_value(dict(meta), "")
    header: dict[str, Any] = {
        "rsolc_recording_version": RECORDING_VERSION,
        "rsolc_version": __version__,
    }
    header.update({k: v for k, v in plain_meta.items() if k not in header})

    table = Table()
    table["time_s"] = time_s
    if plain_meta.get("t0_unix") is not None:
        table["t_utc"] = _utc_labels(float(plain_meta["t0_unix"]), time_s)
    table["counts"] = counts
    for name, values in series.items():
        if name not in AXIS_COLUMNS:
            table[name] = _column(name, values, n)
    for name in table.colnames:
        unit = column_unit(name)
        if unit is not None:
            table[name].unit = unit
    table.meta.update(header)
    with atomic_output(path, overwrite=overwrite) as tmp:
        table.write(tmp, format="ascii.ecsv", overwrite=True)
    return Path(path)


# --------------------------------------------------------------------------- reading


def ecsv_data_lines(text: str | list[str]) -> list[int]:
    """1-based line numbers of an ECSV's data rows (after the column-name line);
    ``text``: the file's text or its lines."""
    numbers: list[int] = []
    seen_names = False
    for number, line in enumerate(text.splitlines() if isinstance(text, str) else text, start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        if not seen_names:
            seen_names = True
            continue
        numbers.append(number)
    return numbers


def _ecsv_fields(line: str) -> list[tuple[str, int]]:
    """An ECSV row's space-separated fields (double quotes group, ``""`` is a
    quote) with their 1-based character column."""
    out: list[tuple[str, int]] = []
    i, n = 0, len(line)
    while i < n:
        if line[i] in " \t":
            i += 1
            continue
        start = i
        if line[i] == '"':
            i += 1
            while i < n:
                if line[i] == '"':
                    if i + 1 < n and line[i + 1] == '"':
                        i += 2
                        continue
                    i += 1
                    break
                i += 1
        while i < n and line[i] not in " \t":
            i += 1
        field = line[start:i]
        if len(field) >= 2 and field[0] == field[-1] == '"':
            field = field[1:-1].replace('""', '"')
        out.append((field, start + 1))
    return out


def _names_row(rows: list[str]) -> int | None:
    """The index of an ECSV's column-name row (the first not blank nor ``#``)."""
    return next(
        (i for i, ln in enumerate(rows) if ln.strip() and not ln.lstrip().startswith("#")), None
    )


def ecsv_cell_column(rows: list[str], data_lines: list[int]) -> Callable[[str, int], int | None]:
    """(column name, sample index) to the cell's 1-based character column in
    the ECSV ``rows`` (``data_lines``: each sample's line); None if unknown."""
    at = _names_row(rows)
    names = [] if at is None else [name for name, _ in _ecsv_fields(rows[at])]
    index = {name: k for k, name in enumerate(names)}

    def column(name: str, i: int) -> int | None:
        if name not in index or not 0 <= i < len(data_lines):
            return None
        fields = _ecsv_fields(rows[data_lines[i] - 1])
        return fields[index[name]][1] if len(fields) == len(names) else None

    return column


def _check_names(rows: list[str], path: Path) -> None:
    """Refuse a column name that appears twice (astropy would rename it)."""
    at = _names_row(rows)
    if at is None:
        return
    seen: set[str] = set()
    for name, column in _ecsv_fields(rows[at]):
        if name in seen:
            raise InputError(
                f"column {printable(name)!r} appears twice in the header",
                path=path,
                line=at + 1,
                column=column,
            )
        seen.add(name)


def _check_t0(meta: Mapping[str, Any], path: Path) -> None:
    """``t0_unix``, where given, is a UNIX time within MAX_TIME_S."""
    t0 = meta.get("t0_unix")
    if t0 is None:
        return
    if isinstance(t0, bool) or not isinstance(t0, (int, float)):
        raise InputError(
            "meta t0_unix: expected the UNIX time of the first sample (seconds), "
            f"got {printable(repr(t0))[:40]}",
            path=path,
        )
    if not (math.isfinite(t0) and abs(t0) <= MAX_TIME_S):
        raise InputError(
            f"meta t0_unix: {float(t0):.6g} s is not finite or beyond {MAX_TIME_S:g} s "
            "(about 300 years)",
            path=path,
        )


def _ecsv_header(rows: list[str], path: Path) -> tuple[str, list[int]]:
    """The YAML of an ECSV header as astropy reads it from the same ``rows``
    (the leading ``#`` lines, the mark and blank lines dropped, dedented),
    with each line's number in the file; the ``%ECSV`` line is left blank
    (it is no YAML)."""
    import textwrap

    lines: list[str] = []
    numbers: list[int] = []
    size = 0
    for number, raw in enumerate(rows, start=1):
        line = raw.strip()
        if not line:
            continue
        if not line.startswith("#"):
            break
        body = line[1:]
        if not body:
            continue
        size += len(body) + 1
        if size > MAX_ECSV_HEADER:
            raise InputError(
                f"the ECSV header is larger than {MAX_ECSV_HEADER >> 10} KiB", path=path
            )
        lines.append("" if not numbers else body)
        numbers.append(number)
    return textwrap.dedent("\n".join(lines)), numbers


_YAML_OPEN = (
    "FlowSequenceStartToken",
    "FlowMappingStartToken",
    "BlockSequenceStartToken",
    "BlockMappingStartToken",
)
_YAML_CLOSE = ("FlowSequenceEndToken", "FlowMappingEndToken", "BlockEndToken")


def _check_ecsv_header(rows: list[str], path: Path) -> None:
    """Refuse, before astropy loads it, an ECSV header that uses YAML anchors or
    aliases (an alias bomb expands to gigabytes), nests deeper than MAX_DEPTH,
    or declares column subtypes (multidimensional or JSON cells: astropy
    allocates their declared shapes)."""
    import yaml  # type: ignore[import-untyped,unused-ignore]

    header, numbers = _ecsv_header(rows, path)
    # libyaml's scanner is fast; where it fails, PyYAML's (astropy's) decides.
    try:
        problem = _header_problem(header, getattr(yaml, "CSafeLoader", yaml.SafeLoader))
    except yaml.YAMLError:
        try:
            problem = _header_problem(header, yaml.SafeLoader)
        except yaml.YAMLError as exc:
            what = getattr(exc, "problem", None) or "invalid YAML"
            raise InputError(
                f"not a readable ECSV table: bad YAML header ({what})", path=path
            ) from None
    if problem is not None:
        message, index = problem
        line = numbers[index] if 0 <= index < len(numbers) else None
        raise InputError(f"ECSV header: {message}", path=path, line=line)


def _header_problem(header: str, loader: Any) -> tuple[str, int] | None:
    """What is refused in a YAML header and on which of its lines, or None."""
    import yaml  # type: ignore[import-untyped,unused-ignore]

    depth = 0
    previous = ""
    for token in yaml.scan(header, Loader=loader):
        kind = type(token).__name__
        line = int(token.start_mark.line)
        if kind in ("AliasToken", "AnchorToken"):
            return "YAML anchors and aliases (& and *) are not accepted", line
        if kind in _YAML_OPEN:
            depth += 1
            if depth > MAX_DEPTH:
                return f"nested more than {MAX_DEPTH} levels deep", line
        elif kind in _YAML_CLOSE:
            depth -= 1
        elif kind == "ScalarToken" and previous == "KeyToken" and token.value == "subtype":
            return "column subtypes (array or JSON cells) are not accepted", line
        previous = kind
    return None


#: What astropy's ECSV reader raises on a damaged file (InconsistentTableError
#: is a ValueError; a header of the wrong shape gives the others).
_ECSV_ERRORS = (
    csv.Error,  # e.g. a field longer than the csv module's field limit
    ValueError,
    TypeError,
    KeyError,
    AttributeError,
    IndexError,
    RecursionError,
    Warning,
)


def read_ecsv(
    path: Path, text: str, rows: list[str] | None = None
) -> tuple[dict[str, F64], dict[str, Any], dict[str, str]]:
    """The numeric columns (float64, masked cells NaN; ``time_s`` and ``counts``
    among them), the metadata and the column units of an ECSV recording
    (``text``: the file's text; ``rows``: its lines, if the caller has them);
    any problem is an InputError naming ``path``."""
    import warnings

    from astropy.table import Table  # type: ignore[import-untyped,unused-ignore]
    from astropy.units import UnitsWarning  # type: ignore[import-untyped,unused-ignore]
    from astropy.utils.exceptions import (  # type: ignore[import-untyped,unused-ignore]
        AstropyWarning,
    )

    # One split for the check and for astropy, so both see the same lines
    # (and a list: a string without a line break would be taken for a file name).
    rows = text.splitlines() if rows is None else rows
    _check_ecsv_header(rows, path)
    _check_names(rows, path)
    try:
        with warnings.catch_warnings():
            # Astropy's warnings about the file (a datatype ECSV does not
            # allow, ...) are errors, one line like the others; but a unit
            # astropy does not know is kept as its string (what we return).
            warnings.simplefilter("error", AstropyWarning)
            warnings.simplefilter("ignore", UnitsWarning)
            table = Table.read(rows, format="ascii.ecsv")
    except _ECSV_ERRORS as exc:
        message = printable(str(exc))
        line, column = _failed_cell(rows, message)
        raise InputError(
            f"not a readable ECSV table: {message}", path=path, line=line, column=column
        ) from None
    names = list(table.colnames)
    missing = [c for c in ("time_s", "counts") if c not in names]
    if missing:
        raise InputError(
            f"missing {quoted_columns(missing)}; found columns: {', '.join(names) or 'none'}",
            path=path,
        )
    meta = _plain_loaded(dict(table.meta))
    _check_t0(meta, path)
    version = meta.get("rsolc_recording_version", RECORDING_VERSION)
    if isinstance(version, int) and version > RECORDING_VERSION:
        raise InputError(
            f"recording version {version} is newer than this rsolc reads "
            f"({RECORDING_VERSION}); upgrade rsolc",
            path=path,
        )
    columns: dict[str, F64] = {}
    units: dict[str, str] = {}
    for name in names:
        col = table[name]
        if col.dtype.kind not in "biuf":
            if name in ("time_s", "counts"):
                raise InputError(
                    f"column {name!r} must be numeric, got datatype {col.dtype}", path=path
                )
            continue  # t_utc and other text columns
        columns[name] = np.ma.filled(np.ma.asarray(col, dtype=np.float64), np.nan)
        if col.unit is not None:
            units[name] = col.unit.to_string()
    return columns, meta, units


def _failed_cell(rows: list[str], message: str) -> tuple[int | None, int | None]:
    """Where astropy's ``column 'NAME' failed to convert: ...`` is: the line and
    character column of the first cell of NAME that is not an integer (or, for a
    float column, a number); (None, None) if unknown."""
    import re

    found = re.match(r"column '([^']*)' failed to convert", message)
    at = _names_row(rows)
    if found is None or at is None:
        return None, None
    names = [name for name, _ in _ecsv_fields(rows[at])]
    if found.group(1) not in names:
        return None, None
    k = names.index(found.group(1))
    parse: Any = int if "int()" in message or "C long" in message else float
    for number in range(at + 1, len(rows)):
        text = rows[number].strip()
        if not text or text.startswith("#"):
            continue
        fields = _ecsv_fields(rows[number])
        if len(fields) != len(names):
            return number + 1, None
        cell, column = fields[k]
        try:
            value = parse(cell)
        except ValueError:
            return number + 1, column
        if parse is int and not -(2**63) <= value < 2**63:
            return number + 1, column
    return None, None


def _plain_loaded(value: Any) -> Any:
    """YAML-loaded metadata as plain dicts and lists (astropy gives OrderedDicts)."""
    if isinstance(value, Mapping):
        return {str(k): _plain_loaded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain_loaded(v) for v in value]
    return value


__all__ = [
    "MAX_ECSV_HEADER",
    "ecsv_cell_column",
    "ecsv_data_lines",
    "read_ecsv",
    "write_recording",
]
