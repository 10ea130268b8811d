"""The checks every recording passes, whatever its format: finite, bounded,
strictly increasing times; counts within their physical range (not negative,
not infinite, not beyond any detector), and enough of them; every other
column within its physical range (rsolc.recordings.layout.value_range), so
that no value can overflow what is computed from it. Each failure is an
:class:`~rsolc.errors.InputError` naming the file and, where there is one,
the sample's line (and the cell's column, where the format gives it).
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from rsolc.errors import InputError
from rsolc.recordings.layout import F64, MAX_COUNTS, MAX_TIME_S, value_range
from rsolc.recordings.model import Recording

#: Where a cell is: (column name, sample index) to its 1-based character column.
CellColumn = Callable[[str, int], int | None]


def line_lookup(numbers: list[int]) -> Callable[[int], int | None]:
    """Sample index to its line in the file (None past the end)."""
    return lambda i: numbers[i] if i < len(numbers) else None


def check_recording(
    rec: Recording,
    path: Path,
    min_samples: int,
    line_of: Callable[[int], int | None],
    time_text: Callable[[int], str] | None,
    cell_column: CellColumn | None = None,
    *,
    series: bool = True,
) -> None:
    """The checks every recording passes, whatever its format (``time_text``:
    a sample's time as written, default its seconds; ``cell_column``: where a
    cell is on its line, default unknown; ``series=False``: the series were
    checked cell by cell as they were read, as an MMT track's are)."""
    if time_text is None:

        def time_text(i: int) -> str:
            return f"{rec.time_s[i]:.10g} s"

    if rec.time_s.size == 0:
        raise InputError("no samples", path=path)
    _check_times(rec.time_s, path, line_of, time_text)
    column_of = cell_column or (lambda name, i: None)
    check_values("counts", rec.counts, path, line_of, column_of)
    for name, values in rec.series.items() if series else ():
        check_values(name, values, path, line_of, column_of)
    _check_counts(rec, path, min_samples)


def check_values(
    name: str,
    values: F64,
    path: Path,
    line_of: Callable[[int], int | None],
    column_of: CellColumn,
    text_of: Callable[[int], str] | None = None,
) -> None:
    """Refuse the first of ``values`` (column ``name``) outside its physical
    range, naming its line and column (``text_of``: a value as written)."""
    rng = value_range(name)
    bad = np.flatnonzero(rng.outside(values))
    if bad.size:
        i = int(bad[0])
        raise InputError(
            rng.problem(name, float(values[i]), None if text_of is None else text_of(i)),
            path=path,
            line=line_of(i),
            column=column_of(name, i),
        )


def _check_times(
    t: F64,
    path: Path,
    line_of: Callable[[int], int | None],
    time_text: Callable[[int], str],
) -> None:
    bad = np.flatnonzero(~np.isfinite(t))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"time is not finite ({t[i]})", path=path, line=line_of(i))
    bad = np.flatnonzero(np.abs(t) > MAX_TIME_S)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"time {t[i]:.6g} s is beyond {MAX_TIME_S:g} s (about 300 years)",
            path=path,
            line=line_of(i),
        )
    if t.size > 1:
        step = np.diff(t)
        bad = np.flatnonzero(step <= 0.0)
        if bad.size:
            i = int(bad[0]) + 1
            prev = line_of(i - 1)
            prev_txt = f"line {prev}" if prev is not None else f"sample {i - 1}"
            if step[i - 1] == 0.0:
                what = f"duplicated time: {time_text(i)} is also the time on {prev_txt}"
            else:
                what = (
                    f"times must increase: {time_text(i)} comes after "
                    f"{time_text(i - 1)} on {prev_txt}"
                )
            raise InputError(what, path=path, line=line_of(i))


def _check_counts(rec: Recording, path: Path, min_samples: int) -> None:
    counts = rec.counts
    n_good = int(np.isfinite(counts).sum())
    if n_good == 0:
        raise InputError(f"counts are all NaN or empty ({counts.size} samples)", path=path)
    if n_good < min_samples:
        raise InputError(
            f"{n_good} samples with counts; at least {min_samples} are needed", path=path
        )


__all__ = ["MAX_COUNTS", "CellColumn", "check_recording", "check_values", "line_lookup"]
