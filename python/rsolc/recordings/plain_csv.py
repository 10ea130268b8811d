"""Plain CSV recordings: the columns ``time`` and ``counts`` (or ``mag``,
magnitudes), optional error, range and phase columns, times in seconds or as
ISO-8601 UTC timestamps (docs/formats.md). Every problem is an
:class:`~rsolc.errors.InputError` naming the file, the line and the column.

:func:`csv_data_rows` is also how the CARA track tables
(rsolc.recordings.tracks) are split into rows.
"""

from __future__ import annotations

import math
from collections.abc import Iterator
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np

from rsolc.errors import InputError
from rsolc.recordings.layout import F64, MAX_TIME_S, quoted_columns, value_range
from rsolc.recordings.model import Recording
from rsolc.recordings.photometry import (
    MAG_ZERO_POINT,
    magnitude_error_to_counts,
    magnitude_to_counts,
    parse_magnitude,
)
from rsolc.recordings.utc import parse_utc

#: Columns of a plain CSV recording (other columns are ignored).
CSV_COLUMNS = ("time", "counts")
#: The brightness columns of a plain CSV, in order of preference (``mag``: magnitudes).
BRIGHTNESS_COLUMNS = ("counts", "mag")
#: Optional per-sample columns of a plain CSV, kept as series.
OPTIONAL_CSV_COLUMNS = ("counts_err", "mag_err", "range_km", "phase_angle_deg")


def _fields(text: str) -> list[tuple[str, int]]:
    """Comma-separated fields with their 1-based character column; whitespace and
    surrounding double quotes are removed."""
    out: list[tuple[str, int]] = []
    start = 0
    for raw in text.split(","):
        value = raw.strip()
        column = start + (len(raw) - len(raw.lstrip())) + 1
        if len(value) >= 2 and value[0] == value[-1] == '"':
            value = value[1:-1].strip()
        out.append((value, column))
        start += len(raw) + 1
    return out


def header_names(path: Path, lines: list[str]) -> tuple[int, list[str]]:
    """The index of a CSV's header line (the first not blank nor a comment) and its
    names; a name that appears twice (empty names aside) is an error."""
    header_at = next(
        (i for i, ln in enumerate(lines) if ln.strip() and not ln.lstrip().startswith("#")),
        None,
    )
    if header_at is None:
        raise InputError(
            "empty file: expected a CSV header with the columns time and counts (or mag), "
            "an ECSV starting with '# %ECSV' or an MMT track",
            path=path,
        )
    fields = _fields(lines[header_at])
    seen: set[str] = set()
    for name, column in fields:
        if name in seen:
            raise InputError(
                f"column {name!r} appears twice in the header",
                path=path,
                line=header_at + 1,
                column=column,
            )
        if name:
            seen.add(name)
    return header_at, [name for name, _ in fields]


def _csv_header(path: Path, lines: list[str]) -> tuple[int, list[str]]:
    """The index of the header line and its column names, which must hold
    ``time`` and one brightness column (``counts`` or ``mag``); no name twice."""
    header_at, names = header_names(path, lines)
    header_line = header_at + 1
    missing = [c for c in ("time",) if c not in names]
    if not any(b in names for b in BRIGHTNESS_COLUMNS):
        missing.append("counts")
    if missing:
        found = ", ".join(repr(n) for n in names)
        also = " (or 'mag')" if "counts" in missing else ""
        raise InputError(
            f"missing {quoted_columns(missing)}{also}; found columns: {found}",
            path=path,
            line=header_line,
        )
    return header_at, names


def read_csv(
    path: Path, text: str, lines: list[str] | None = None
) -> tuple[Recording, list[int], list[str]]:
    """The recording, the line number of each sample and its time as written."""
    lines = text.splitlines() if lines is None else lines
    header_at, names = _csv_header(path, lines)
    # counts if given, else magnitudes (converted to a relative flux).
    bright = "counts" if "counts" in names else "mag"
    wanted = [bright, *(c for c in OPTIONAL_CSV_COLUMNS if c in names)]
    raw_times, values, numbers = _csv_rows(path, lines, header_at, names, wanted)
    for c in wanted:
        if c != "mag":  # parse_magnitude checked those
            _check_range(path, lines, numbers, names.index(c), c, values[c])
    time_s, t0_unix = _parse_times(raw_times, numbers, path, names.index("time"), lines)
    meta: dict[str, Any] = {}
    if t0_unix is not None:
        meta["t0_unix"] = t0_unix
    counts, series, units = _brightness({c: np.array(v) for c, v in values.items()}, meta)
    rec = Recording(
        time_s=time_s, counts=counts, series=series, meta=meta, source=path, units=units
    )
    return rec, numbers, raw_times


#: The range a plain CSV's column is checked against (by its series' name).
_RANGE_OF = {"mag_err": "magnitude_err"}


def _check_range(
    path: Path, lines: list[str], numbers: list[int], index: int, name: str, values: list[float]
) -> None:
    """Refuse the first value of column ``name`` outside its physical range
    (rsolc.recordings.layout.value_range), naming its line and column."""
    rng = value_range(_RANGE_OF.get(name, name))
    arr = np.asarray(values, dtype=np.float64)
    bad = np.flatnonzero(rng.outside(arr))
    if bad.size:
        i = int(bad[0])
        raw, column = _fields(lines[numbers[i] - 1])[index]
        raise InputError(
            rng.problem(name, float(arr[i]), raw),
            path=path,
            line=numbers[i],
            column=column,
        )


def csv_data_rows(
    path: Path, lines: list[str], header_at: int, n_fields: int
) -> Iterator[tuple[int, list[tuple[str, int]]]]:
    """(line number, fields with their columns) of each data row of a CSV after
    the header at ``header_at``; blank and ``#`` lines skipped; a row without
    ``n_fields`` fields is an error naming its line."""
    for k in range(header_at + 1, len(lines)):
        text = lines[k]
        if not text.strip() or text.lstrip().startswith("#"):
            continue
        fields = _fields(text)
        if len(fields) != n_fields:
            raise InputError(
                f"expected {n_fields} comma-separated values (as in the header), got {len(fields)}",
                path=path,
                line=k + 1,
            )
        yield k + 1, fields


def _csv_rows(
    path: Path, lines: list[str], header_at: int, names: list[str], wanted: list[str]
) -> tuple[list[str], dict[str, list[float]], list[int]]:
    """Each data row's time as written, the ``wanted`` columns' values, its line."""
    i_time = names.index("time")
    at = {c: names.index(c) for c in wanted}
    raw_times: list[str] = []
    values: dict[str, list[float]] = {c: [] for c in wanted}
    numbers: list[int] = []
    for number, fields in csv_data_rows(path, lines, header_at, len(names)):
        t_raw, t_col = fields[i_time]
        if not t_raw:
            raise InputError("time is empty", path=path, line=number, column=t_col)
        for c in wanted:
            raw, col = fields[at[c]]
            if c == "mag":
                values[c].append(parse_magnitude(raw, path, number, col, c))
            elif not raw or raw.lower() == "nan":
                values[c].append(math.nan)
            else:
                try:
                    values[c].append(float(raw))
                except ValueError:
                    raise InputError(
                        f"{c}: expected a number (or an empty cell for a gap), got {raw!r}",
                        path=path,
                        line=number,
                        column=col,
                    ) from None
        raw_times.append(t_raw)
        numbers.append(number)
    if not raw_times:
        raise InputError("no samples after the header", path=path, line=header_at + 1)
    return raw_times, values, numbers


def _brightness(
    arrays: dict[str, F64], meta: dict[str, Any]
) -> tuple[F64, dict[str, F64], dict[str, str]]:
    """Counts, series and units of a plain CSV's columns; magnitudes become a
    relative flux (rsolc.recordings.photometry), noted in ``meta``."""
    series: dict[str, F64] = {}
    units = {"time_s": "s"}
    if "counts" in arrays:
        counts = arrays["counts"]
        if "counts_err" in arrays:
            series["counts_err"] = arrays["counts_err"]
    else:
        counts = magnitude_to_counts(arrays["mag"])
        series["magnitude"] = arrays["mag"]
        units["magnitude"] = "mag"
        meta.update(counts_from="magnitude", mag_zero_point=MAG_ZERO_POINT)
        if "mag_err" in arrays:
            series["magnitude_err"] = arrays["mag_err"]
            series["counts_err"] = magnitude_error_to_counts(arrays["mag"], arrays["mag_err"])
    for c in ("range_km", "phase_angle_deg"):
        if c in arrays:
            series[c] = arrays[c]
    return counts, series, units


def _parse_times(
    raw: list[str], numbers: list[int], path: Path, index: int, lines: list[str]
) -> tuple[F64, float | None]:
    """Seconds since the first sample and, for ISO-8601 times, the first one's UNIX time."""

    def column(k: int) -> int:
        return _fields(lines[numbers[k] - 1])[index][1]

    try:
        float(raw[0])
        iso = False
    except ValueError:
        iso = True
    if not iso:
        out = np.empty(len(raw))
        for k, s in enumerate(raw):
            try:
                out[k] = float(s)
            except ValueError:
                raise InputError(
                    f"time: expected seconds (a number) like the first sample, got {s!r}",
                    path=path,
                    line=numbers[k],
                    column=column(k),
                ) from None
            if not abs(out[k]) <= MAX_TIME_S:
                raise InputError(
                    f"time: {s!r} is not finite or beyond {MAX_TIME_S:g} s",
                    path=path,
                    line=numbers[k],
                    column=column(k),
                )
        return out - out[0], None
    stamps: list[datetime] = []
    for k, s in enumerate(raw):
        try:
            stamps.append(parse_utc(s))
        except ValueError:
            expected = (
                "seconds or an ISO-8601 UTC timestamp (like 2024-03-01T12:00:00.5Z)"
                if k == 0
                else "an ISO-8601 UTC timestamp like the first sample"
            )
            raise InputError(
                f"time: expected {expected}, got {s!r}",
                path=path,
                line=numbers[k],
                column=column(k),
            ) from None
    t0 = stamps[0]
    seconds = np.array([(s - t0).total_seconds() for s in stamps], dtype=np.float64)
    return seconds, t0.timestamp()


__all__ = [
    "BRIGHTNESS_COLUMNS",
    "CSV_COLUMNS",
    "OPTIONAL_CSV_COLUMNS",
    "csv_data_rows",
    "header_names",
    "read_csv",
]
