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
from collections.abc import Mapping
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


def ecsv_data_lines(text: str) -> list[int]:
    """1-based line numbers of an ECSV's data rows (after the column-name line)."""
    numbers: list[int] = []
    seen_names = False
    for number, line in enumerate(text.splitlines(), start=1):
        stripped = line.strip()
        if not stripped or stripped.startswith("#"):
            continue
        if not seen_names:
            seen_names = True
            continue
        numbers.append(number)
    return numbers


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


def read_ecsv(path: Path, text: str) -> tuple[dict[str, F64], dict[str, Any], dict[str, str]]:
    """The numeric columns (float64, masked cells NaN; ``time_s`` and ``counts``
    among them), the metadata and the column units of an ECSV recording
    (``text``: the file's text); any problem is an InputError naming ``path``."""
    import warnings

    from astropy.table import Table  # type: ignore[import-untyped,unused-ignore]
    from astropy.units import UnitsWarning  # type: ignore[import-untyped,unused-ignore]
    from astropy.utils.exceptions import (  # type: ignore[import-untyped,unused-ignore]
        AstropyWarning,
    )

    # One split for the check and for astropy, so both see the same lines
    # (and a list: a string without a line break would be taken for a file name).
    rows = text.splitlines()
    _check_ecsv_header(rows, path)
    try:
        with warnings.catch_warnings():
            # Astropy's warnings about the file (a datatype ECSV does not
            # allow, ...) are errors, one line like the others; but a unit
            # astropy does not know is kept as its string (what we return).
            warnings.simplefilter("error", AstropyWarning)
            warnings.simplefilter("ignore", UnitsWarning)
            table = Table.read(rows, format="ascii.ecsv")
    except _ECSV_ERRORS as exc:
        raise InputError(f"not a readable ECSV table: {printable(str(exc))}", path=path) from None
    names = list(table.colnames)
    missing = [c for c in ("time_s", "counts") if c not in names]
    if missing:
        raise InputError(
            f"missing {quoted_columns(missing)}; found columns: {', '.join(names) or 'none'}",
            path=path,
        )
    meta = _plain_loaded(dict(table.meta))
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


def _plain_loaded(value: Any) -> Any:
    """YAML-loaded metadata as plain dicts and lists (astropy gives OrderedDicts)."""
    if isinstance(value, Mapping):
        return {str(k): _plain_loaded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain_loaded(v) for v in value]
    return value


__all__ = ["MAX_ECSV_HEADER", "ecsv_data_lines", "read_ecsv", "write_recording"]
