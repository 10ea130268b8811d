"""Two-line element sets: reading, checking and choosing the nearest epoch.

A TLE file holds element sets of one or more objects, each either two lines
(``1 ...`` and ``2 ...``) or three (a name line first, optionally starting
with ``"0 "`` as in Space-Track's 3LE format). Blank lines and CRLF line ends
are accepted. Every line is checked before it is used: its line number, its
length (at least 69 columns), its mod-10 checksum (column 69: the sum of all
digits in columns 1-68, each ``-`` counting 1, modulo 10), that both lines
name the same catalogue number and that the epoch field can be read. A
mistake is an :class:`~rsolc.errors.InputError` naming the file and the
1-based line (and column, where one column is at fault).

Nothing here imports astropy; :mod:`sgp4` is imported only to build a
propagator (:meth:`Tle.satrec`).
"""

from __future__ import annotations

import calendar
import math
from collections.abc import Sequence
from dataclasses import dataclass
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc.errors import InputError
from rsolc.reading import LIMITS, read_bytes

__all__ = [
    "DEFAULT_MAX_GAP_DAYS",
    "Tle",
    "check_coverage",
    "coverage_gap",
    "nearest",
    "read_tles",
    "select_object",
    "tle_checksum",
]

#: Default largest distance, in days, between a requested time and the nearest
#: TLE epoch. SGP4 errors of LEO objects grow to kilometres within days.
DEFAULT_MAX_GAP_DAYS = 3.0

_DAY_S = 86400.0
_MIN_LENGTH = 69


@dataclass(frozen=True)
class Tle:
    """One element set, as read from a file.

    Attributes
    ----------
    name : str or None
        The name line (without a leading ``"0 "``), or None for a 2-line set.
    norad_id : int
        Satellite catalogue number (Alpha-5 numbers are decoded).
    epoch : datetime
        The epoch, timezone-aware UTC (rounded to the microsecond).
    epoch_unix : float
        The epoch as Unix seconds (UTC, no leap seconds), full precision.
    line1, line2 : str
        The two element lines, trailing whitespace removed.
    line_number : int
        1-based line of ``line1`` in the source file.
    source : str
        The file the set came from.
    """

    name: str | None
    norad_id: int
    epoch: datetime
    epoch_unix: float
    line1: str
    line2: str
    line_number: int
    source: str = ""

    def satrec(self) -> Any:
        """An :class:`sgp4.api.Satrec` propagator for this set (TEME, km, km/s)."""
        from sgp4.api import Satrec

        return Satrec.twoline2rv(self.line1, self.line2)


def tle_checksum(line: str) -> int:
    """The mod-10 checksum of a TLE line's first 68 columns.

    Parameters
    ----------
    line : str
        A TLE line (only columns 1-68 are used).

    Returns
    -------
    int
        Sum of the digits, each ``-`` counting 1, modulo 10.
    """
    total = 0
    for ch in line[:68]:
        if ch.isdigit():
            total += ord(ch) - 48
        elif ch == "-":
            total += 1
    return total % 10


def _catalogue_number(field: str, path: Path, line: int) -> int:
    """Columns 3-7: digits, or Alpha-5 (a letter then four digits)."""
    text = field.strip()
    if text.isdigit():
        return int(text)
    if len(text) == 5 and text[0].isalpha() and text[0] not in "IO" and text[1:].isdigit():
        letter = text[0].upper()
        # Alpha-5: A=10 .. H=17, J=18 .. N=22, P=23 .. Z=33 (I and O are skipped).
        value = ord(letter) - ord("A") + 10
        if letter > "I":
            value -= 1
        if letter > "O":
            value -= 1
        return value * 10000 + int(text[1:])
    raise InputError(
        f"bad catalogue number {field!r} in columns 3-7", path=path, line=line, column=3
    )


def _epoch_unix(line1: str, path: Path, line: int) -> float:
    """Columns 19-32 of line 1: two-digit year and fractional day of year."""
    field = line1[18:32]
    try:
        yy = int(field[:2])
        day = float(field[2:])
    except ValueError:
        raise InputError(
            f"bad epoch {field.strip()!r} in columns 19-32", path=path, line=line, column=19
        ) from None
    year = 1900 + yy if yy >= 57 else 2000 + yy
    days_in_year = 366 if calendar.isleap(year) else 365
    if not (1.0 <= day < days_in_year + 1.0) or not math.isfinite(day):
        raise InputError(
            f"bad epoch day of year {field[2:].strip()!r} (columns 21-32)",
            path=path,
            line=line,
            column=21,
        )
    return float(calendar.timegm((year, 1, 1, 0, 0, 0, 0, 1, 0))) + (day - 1.0) * _DAY_S


def _check_line(text: str, number: str, path: Path, line: int) -> None:
    if len(text) < _MIN_LENGTH:
        raise InputError(
            f"TLE line {number} has {len(text)} columns, expected at least 69", path=path, line=line
        )
    if text[0] != number or text[1] != " ":
        raise InputError(
            f"expected TLE line {number} (starting {number!r} and a space)",
            path=path,
            line=line,
            column=1,
        )
    check = text[68]
    if not check.isdigit():
        raise InputError(
            f"checksum column 69 holds {check!r}, expected a digit", path=path, line=line, column=69
        )
    expected = tle_checksum(text)
    if int(check) != expected:
        raise InputError(
            f"checksum mismatch: column 69 says {check}, the line sums to {expected}",
            path=path,
            line=line,
            column=69,
        )


def _parse_set(name: str | None, l1: str, n1: int, l2: str, n2: int, path: Path) -> Tle:
    _check_line(l1, "1", path, n1)
    _check_line(l2, "2", path, n2)
    id1 = _catalogue_number(l1[2:7], path, n1)
    id2 = _catalogue_number(l2[2:7], path, n2)
    if id1 != id2:
        raise InputError(
            f"catalogue number {l2[2:7].strip()} differs from line {n1}'s {l1[2:7].strip()}",
            path=path,
            line=n2,
            column=3,
        )
    epoch_unix = _epoch_unix(l1, path, n1)
    from sgp4.api import Satrec

    try:
        Satrec.twoline2rv(l1, l2)
    except (ValueError, IndexError) as exc:
        raise InputError(f"sgp4 cannot read this element set: {exc}", path=path, line=n1) from None
    epoch = datetime.fromtimestamp(round(epoch_unix, 6), tz=timezone.utc)
    return Tle(
        name=name,
        norad_id=id1,
        epoch=epoch,
        epoch_unix=epoch_unix,
        line1=l1,
        line2=l2,
        line_number=n1,
        source=str(path),
    )


def _looks_like(text: str, number: str) -> bool:
    return text.startswith(number + " ")


def read_tles(path: str | Path) -> list[Tle]:
    """Read every element set of a 2-line or 3-line TLE file.

    Parameters
    ----------
    path : str or Path
        The file (ASCII; blank lines and CRLF line ends are accepted; 2-line
        and 3-line sets may be mixed).

    Returns
    -------
    list of Tle
        Sorted by epoch (stable: file order among equal epochs); a set with
        the same catalogue number and epoch as an earlier one is dropped.

    Raises
    ------
    InputError
        The file cannot be read, holds no element set, or a line is bad
        (structure, length, checksum, catalogue numbers, epoch): the message
        names the file and the 1-based line.
    """
    p = Path(path)
    raw = read_bytes(p, LIMITS["tle"])  # a regular file only, size-limited
    try:
        text = raw.decode("ascii")
    except UnicodeDecodeError as exc:
        line = raw[: exc.start].count(b"\n") + 1
        raise InputError("not an ASCII TLE file (non-ASCII byte)", path=p, line=line) from None
    rows = [(i + 1, s.rstrip()) for i, s in enumerate(text.splitlines())]
    rows = [(n, s) for n, s in rows if s]
    sets: list[Tle] = []
    i = 0
    while i < len(rows):
        name, i = _set_start(rows, i, p)
        n, s = rows[i]
        if i + 1 >= len(rows):
            raise InputError(
                "TLE line 1 at the end of the file, expected line 2 after it", path=p, line=n
            )
        n2, s2 = rows[i + 1]
        if not _looks_like(s2, "2"):
            raise InputError("expected TLE line 2 (starting '2 ')", path=p, line=n2, column=1)
        sets.append(_parse_set(name, s, n, s2, n2, p))
        i += 2
    if not sets:
        raise InputError("no TLE sets in the file", path=p)
    sets.sort(key=lambda t: t.epoch_unix)
    return _drop_repeats(sets)


def _set_start(rows: list[tuple[int, str]], i: int, p: Path) -> tuple[str | None, int]:
    """The name of the element set starting at ``rows[i]`` (None: a 2-line set)
    and the index of its line 1."""
    n, s = rows[i]
    nxt = rows[i + 1][1] if i + 1 < len(rows) else ""
    # A short line starting "1 " or "2 " is a name when a line 1 follows it.
    if _looks_like(s, "1") and (len(s) >= _MIN_LENGTH or not _looks_like(nxt, "1")):
        return None, i
    if _looks_like(s, "2") and (len(s) >= _MIN_LENGTH or not _looks_like(nxt, "1")):
        raise InputError("TLE line 2 without a line 1 before it", path=p, line=n)
    name = s[2:].strip() if s.startswith("0 ") else s.strip()
    i += 1
    if i >= len(rows):
        raise InputError(
            f"name line {name!r} at the end of the file, expected TLE lines 1 and 2 after it",
            path=p,
            line=n,
        )
    n, s = rows[i]
    if not _looks_like(s, "1"):
        raise InputError("expected TLE line 1 after the name line", path=p, line=n, column=1)
    return name, i


def _drop_repeats(sets: list[Tle]) -> list[Tle]:
    """The sets less any with the catalogue number and epoch of an earlier one."""
    seen: set[tuple[int, float]] = set()
    unique: list[Tle] = []
    for t in sets:
        key = (t.norad_id, t.epoch_unix)
        if key not in seen:
            seen.add(key)
            unique.append(t)
    return unique


def select_object(tles: Sequence[Tle], norad_id: int | None = None) -> list[Tle]:
    """The sets of one object.

    Parameters
    ----------
    tles : sequence of Tle
        Sets as returned by :func:`read_tles`.
    norad_id : int, optional
        The object wanted; may be left out when the sets hold only one.

    Returns
    -------
    list of Tle
        That object's sets, in epoch order.

    Raises
    ------
    InputError
        No sets, the object is absent, or several objects and no choice.
    """
    source = tles[0].source if tles else None
    if not tles:
        raise InputError("no TLE sets given")
    ids = sorted({t.norad_id for t in tles})
    shown = ", ".join(map(str, ids[:5])) + (", ..." if len(ids) > 5 else "")
    if norad_id is None:
        if len(ids) > 1:
            raise InputError(
                f"the TLE sets hold {len(ids)} objects ({shown}); choose one catalogue number",
                path=source,
            )
        return list(tles)
    chosen = [t for t in tles if t.norad_id == norad_id]
    if not chosen:
        held = f"{len(ids)} objects: {shown}" if len(ids) > 1 else f"only {shown}"
        raise InputError(
            f"no TLE sets for catalogue number {norad_id}; the sets hold {held}", path=source
        )
    return chosen


def _epochs(tles: Sequence[Tle] | NDArray[np.float64]) -> NDArray[np.float64]:
    if isinstance(tles, np.ndarray):
        return np.asarray(tles, dtype=np.float64)
    return np.array([t.epoch_unix for t in tles], dtype=np.float64)


def nearest(
    tles: Sequence[Tle] | NDArray[np.float64], t_unix: ArrayLike
) -> tuple[NDArray[np.intp], NDArray[np.float64]]:
    """Index of the nearest epoch for each time, and the gap in days.

    Parameters
    ----------
    tles : sequence of Tle or array of float
        One object's sets sorted by epoch (or their epochs, Unix seconds).
    t_unix : array_like
        Times, Unix seconds (UTC).

    Returns
    -------
    index : ndarray of intp
        Index into ``tles`` of the nearest epoch (the earlier one on a tie).
    gap_days : ndarray of float
        ``|t - epoch|`` in days.
    """
    epochs = _epochs(tles)
    if epochs.size == 0:
        raise InputError("no TLE sets given")
    t = np.asarray(t_unix, dtype=np.float64)
    right = np.clip(np.searchsorted(epochs, t, side="left"), 0, epochs.size - 1)
    left = np.clip(right - 1, 0, epochs.size - 1)
    d_left = np.abs(t - epochs[left])
    d_right = np.abs(epochs[right] - t)
    index = np.where(d_left <= d_right, left, right).astype(np.intp)
    return index, np.minimum(d_left, d_right) / _DAY_S


def coverage_gap(
    tles: Sequence[Tle] | NDArray[np.float64], start_unix: float, end_unix: float
) -> tuple[float, float]:
    """The time in ``[start, end]`` farthest from every epoch, and that gap.

    Parameters
    ----------
    tles : sequence of Tle or array of float
        One object's sets sorted by epoch (or their epochs).
    start_unix, end_unix : float
        The interval, Unix seconds.

    Returns
    -------
    gap_days : float
        The largest distance to the nearest epoch, in days.
    t_worst : float
        Where it occurs (Unix seconds).
    """
    epochs = _epochs(tles)
    mids = 0.5 * (epochs[1:] + epochs[:-1])
    candidates = np.concatenate(
        [[start_unix, end_unix], mids[(mids > start_unix) & (mids < end_unix)]]
    )
    _, gaps = nearest(epochs, candidates)
    k = int(np.argmax(gaps))
    return float(gaps[k]), float(candidates[k])


def _iso(t_unix: float) -> str:
    return datetime.fromtimestamp(round(t_unix), tz=timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


def check_coverage(
    tles: Sequence[Tle],
    start_unix: float,
    end_unix: float | None = None,
    *,
    max_gap_days: float = DEFAULT_MAX_GAP_DAYS,
    raise_error: bool = True,
) -> str | None:
    """Check that every requested time is near a TLE epoch.

    Parameters
    ----------
    tles : sequence of Tle
        One object's sets sorted by epoch.
    start_unix : float
        First requested time, Unix seconds.
    end_unix : float, optional
        Last requested time (default: ``start_unix``, a single time).
    max_gap_days : float
        The largest accepted distance to the nearest epoch, days.
    raise_error : bool
        If True (the default) a gap too large raises; if False it is
        returned as a message.

    Returns
    -------
    str or None
        None when every time is within ``max_gap_days`` of an epoch; else
        (with ``raise_error=False``) the message, giving the gap in days.

    Raises
    ------
    InputError
        With ``raise_error=True``, when the gap is too large.
    """
    if not tles:
        raise InputError("no TLE sets given")
    end = start_unix if end_unix is None else end_unix
    if not (math.isfinite(start_unix) and math.isfinite(end)) or end < start_unix:
        raise InputError(f"bad time interval [{start_unix}, {end}] (Unix seconds)")
    gap, worst = coverage_gap(tles, start_unix, end)
    if gap <= max_gap_days:
        return None
    idx, _ = nearest(tles, np.array([worst]))
    near = tles[int(idx[0])]
    message = (
        f"requested time {_iso(worst)} is {gap:.2f} days from the nearest TLE epoch "
        f"({_iso(near.epoch_unix)}, line {near.line_number}); at most {max_gap_days:g} days "
        f"allowed (TLEs cover {_iso(tles[0].epoch_unix)} to {_iso(tles[-1].epoch_unix)})"
    )
    if raise_error:
        raise InputError(message, path=near.source or None)
    return message
