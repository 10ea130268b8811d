"""The checks every recording passes, whatever its format: finite, bounded,
strictly increasing times; counts that are not infinite nor beyond any
detector, and enough of them. Each failure is an
:class:`~rsolc.errors.InputError` naming the file and, where there is one,
the sample's line.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from rsolc.errors import InputError
from rsolc.recordings.layout import F64, MAX_TIME_S
from rsolc.recordings.model import Recording

#: Largest magnitude of a count accepted (a 32-bit ADC gives at most 4.3e9).
MAX_COUNTS = 1e15


def line_lookup(numbers: list[int]) -> Callable[[int], int | None]:
    """Sample index to its line in the file (None past the end)."""
    return lambda i: numbers[i] if i < len(numbers) else None


def check_recording(
    rec: Recording,
    path: Path,
    min_samples: int,
    line_of: Callable[[int], int | None],
    time_text: Callable[[int], str] | None,
) -> None:
    """The checks every recording passes, whatever its format (``time_text``:
    a sample's time as written; default its seconds)."""
    if time_text is None:

        def time_text(i: int) -> str:
            return f"{rec.time_s[i]:.10g} s"

    if rec.time_s.size == 0:
        raise InputError("no samples", path=path)
    _check_times(rec.time_s, path, line_of, time_text)
    _check_counts(rec, path, min_samples, line_of)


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


def _check_counts(
    rec: Recording, path: Path, min_samples: int, line_of: Callable[[int], int | None]
) -> None:
    counts = rec.counts
    bad = np.flatnonzero(np.isinf(counts))
    if bad.size:
        i = int(bad[0])
        raise InputError(f"counts are infinite ({counts[i]})", path=path, line=line_of(i))
    with np.errstate(invalid="ignore"):
        bad = np.flatnonzero(np.abs(counts) > MAX_COUNTS)
    if bad.size:
        i = int(bad[0])
        raise InputError(
            f"counts of {counts[i]:.6g} are beyond {MAX_COUNTS:g} (no detector gives them)",
            path=path,
            line=line_of(i),
        )
    n_good = int(np.isfinite(counts).sum())
    if n_good == 0:
        raise InputError(f"counts are all NaN or empty ({counts.size} samples)", path=path)
    if n_good < min_samples:
        raise InputError(
            f"{n_good} samples with counts; at least {min_samples} are needed", path=path
        )


__all__ = ["MAX_COUNTS", "check_recording", "line_lookup"]
