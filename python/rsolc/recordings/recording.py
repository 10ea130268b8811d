"""Light-curve recordings: one curve in a file (docs/formats.md).

rsolc writes a curve as ECSV (astropy's CSV with a YAML header): the
per-sample columns and, in the header's ``meta``, everything needed to
simulate it again. :func:`read_recording` reads that ECSV or a plain CSV
with the columns ``time`` and ``counts`` (an observed curve), and checks
what every consumer (classify, fit-curve, diagnose) relies on: increasing
times, some counts, enough samples. Every problem is an
:class:`~rsolc.errors.InputError` naming the file and, where there is one,
the line.

astropy is imported inside the functions, so importing this module is cheap.
"""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc._version import __version__
from rsolc.errors import InputError
from rsolc.fileio import atomic_output
from rsolc.reading import LIMITS, MAX_DEPTH, printable, read_text
from rsolc.vocabulary import CLASS_NAMES, SERIES

F64 = NDArray[np.float64]

#: Version of the recording layout, stored as ``meta["rsolc_recording_version"]``.
RECORDING_VERSION = 1

#: Columns of a plain CSV recording (other columns are ignored).
CSV_COLUMNS = ("time", "counts")
#: The brightness columns of a plain CSV, in order of preference (``mag``: magnitudes).
BRIGHTNESS_COLUMNS = ("counts", "mag")
#: Optional per-sample columns of a plain CSV, kept as series.
OPTIONAL_CSV_COLUMNS = ("counts_err", "mag_err", "range_km", "phase_angle_deg")

#: Largest magnitude of a count accepted (a 32-bit ADC gives at most 4.3e9).
MAX_COUNTS = 1e15
#: Largest magnitude of a time accepted, seconds (UNIX times are ~1.7e9).
MAX_TIME_S = 1e10
#: Largest YAML header of an ECSV recording, bytes (rsolc writes ~12 kB).
MAX_ECSV_HEADER = 1 << 20

#: Units of the known per-sample columns (astropy unit strings); see :func:`column_unit`.
UNITS: dict[str, str] = {
    "time_s": "s",
    "counts": "adu",
    "electrons": "electron",
    "variance": "electron2",
    "magnitude": "mag",
    "range_km": "km",
    "angular_rate_deg_s": "deg / s",
}

#: Columns that are not series: the time axis, its UTC labels, the counts.
_AXIS_COLUMNS = ("time_s", "t_utc", "counts")

_SERIES_ORDER = SERIES
_CLASS_NAMES = CLASS_NAMES


def column_unit(name: str) -> str | None:
    """The unit of a per-sample column, or None where it is dimensionless or unknown.

    Parameters
    ----------
    name : str
        Column name, e.g. ``"variance"`` or ``"area_white_paint"``.

    Returns
    -------
    str or None
        An astropy unit string: ``electron`` (electrons), ``electron2``
        (variance), ``mag`` (magnitude), ``deg`` (``*_deg``), ``km``
        (range_km), ``deg / s`` (angular_rate_deg_s), ``m2`` (``area_*``),
        ``s`` (time_s), ``adu`` (counts); None for snr, illumination and
        anything else.
    """
    if name in UNITS:
        return UNITS[name]
    if name.startswith("area_"):
        return "m2"
    if name.endswith("_deg"):
        return "deg"
    return None


class TrackError(InputError):
    """An error in one track of a multi-track file (``track``: its id), shown as
    ``PATH[:LINE[:COL]]: track ID: what``."""

    def __init__(self, message: str, *, track: str, **where: Any) -> None:
        self.track = track
        super().__init__(message, key=f"track {track}", **where)

    @classmethod
    def of(cls, exc: InputError, track: str) -> TrackError:
        """``exc`` as an error of ``track`` (its file, line and column kept)."""
        return cls(exc.message, track=track, path=exc.path, line=exc.line, column=exc.column)


@dataclass
class Recording:
    """One light curve: sample times, digital counts, other series, metadata.

    Attributes
    ----------
    time_s : ndarray, shape (T,)
        Seconds since the first sample, strictly increasing.
    counts : ndarray, shape (T,)
        Digital counts (float64; NaN marks a gap).
    series : dict of str to ndarray (T,)
        Other per-sample columns (float64), e.g. ``snr``, ``elevation_deg``,
        ``area_<material>``; empty for a plain CSV.
    meta : dict
        The metadata (nested dicts, lists, strings, numbers); for a
        simulated curve the keys of docs/formats.md, for a plain CSV with
        ISO-8601 times ``{"t0_unix": ...}``.
    source : Path or None
        The file it was read from.
    units : dict of str to str
        Unit of each column that has one (``time_s``, ``counts`` and series).
    """

    time_s: F64
    counts: F64
    series: dict[str, F64] = field(default_factory=dict)
    meta: dict[str, Any] = field(default_factory=dict)
    source: Path | None = None
    units: dict[str, str] = field(default_factory=dict)

    def __post_init__(self) -> None:
        self.time_s = np.asarray(self.time_s, dtype=np.float64)
        self.counts = np.asarray(self.counts, dtype=np.float64)
        self.series = {k: np.asarray(v, dtype=np.float64) for k, v in self.series.items()}
        n = self.time_s.shape
        if self.time_s.ndim != 1 or self.counts.shape != n:
            raise ValueError(
                f"time_s and counts must be 1-D of one length, got {self.time_s.shape} "
                f"and {self.counts.shape}"
            )
        for name, values in self.series.items():
            if values.shape != n:
                raise ValueError(f"series {name!r} has shape {values.shape}, expected {n}")

    @property
    def n_samples(self) -> int:
        """Number of samples T."""
        return int(self.time_s.size)

    def columns(self) -> dict[str, F64]:
        """``time_s``, ``counts`` and the series, in order (for :func:`write_recording`)."""
        return {"time_s": self.time_s, "counts": self.counts, **self.series}

    def write(self, path: str | Path, *, overwrite: bool = True) -> Path:
        """Write this recording as ECSV (see :func:`write_recording`)."""
        return write_recording(path, self.columns(), self.meta, overwrite=overwrite)


# --------------------------------------------------------------------------- writing


def _plain(value: Any, where: str) -> Any:
    """``value`` as plain YAML/JSON data (dict, list, str, int, float, bool, None)."""
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"meta{where}: keys must be strings, got {k!r}")
            out[k] = _plain(v, f"{where}[{k!r}]")
        return out
    if isinstance(value, np.ndarray):
        return _plain(value.tolist(), where)
    if isinstance(value, (list, tuple)):
        return [_plain(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, np.generic):
        return _plain(value.item(), where)
    if isinstance(value, bytes):
        return _plain(value.decode("utf-8"), where)
    if isinstance(value, Path):
        return str(value)
    if isinstance(value, str):
        if "\n" in value or "\r" in value:
            # astropy's ECSV reader drops the blank header lines that YAML uses
            # for line breaks, so such a string would come back joined by spaces.
            raise ValueError(
                f"meta{where}: strings with line breaks do not survive ECSV; "
                "store a list of lines (text.splitlines())"
            )
        return value
    if value is None or isinstance(value, (bool, int, float)):
        return value
    raise TypeError(f"meta{where}: cannot store a {type(value).__name__} in a recording")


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
    plain_meta = _plain(dict(meta), "")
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
        if name not in _AXIS_COLUMNS:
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


def read_recording(
    path: str | Path,
    *,
    min_samples: int = 2,
    track: str | None = None,
    channel: int | None = None,
) -> Recording:
    """Read one curve: an ECSV written by :func:`write_recording`, a plain CSV
    or one track of an MMT file.

    Parameters
    ----------
    path : str or Path
        An ECSV (first line ``# %ECSV ...``) with columns ``time_s`` and
        ``counts``; a CSV whose header (the first line that is neither blank
        nor a ``#`` comment) names the columns ``time`` and ``counts`` (or
        ``mag``, magnitudes; optional ``counts_err``, ``mag_err``,
        ``range_km``, ``phase_angle_deg``); or a Mini-MegaTORTORA track file
        (native or CARA's CSV; :mod:`rsolc.recordings.photometry`). In a CSV,
        ``time`` is either seconds (numbers) or ISO-8601 UTC timestamps
        (converted to seconds since the first sample; a naive timestamp is
        UTC, a trailing ``Z`` or an offset is honoured); an empty ``counts``
        cell (or ``nan``), or a magnitude of 50 or more (99.999), is a gap.
        Other columns are ignored.
    min_samples : int
        The fewest samples with counts (not NaN) that are accepted.
    track : str, optional
        The track to read from a file holding several (required there).
    channel : int, optional
        Keep this MMT channel only (default: channels at one epoch merged).

    Returns
    -------
    Recording

    Raises
    ------
    InputError
        A missing file or column, a value that is not a number (line and
        column), times not strictly increasing (the line), counts all NaN,
        fewer than ``min_samples`` samples with counts, several tracks and
        no ``track``.
    """
    results = read_tracks(path, min_samples=min_samples, track=track, channel=channel)
    if len(results) > 1:
        ids = ", ".join(str(r.meta.get("track")) for r in results[:10] if isinstance(r, Recording))
        raise InputError(
            f"the file holds {len(results)} tracks ({ids}{', ...' if len(results) > 10 else ''}); "
            "pass --track ID",
            path=Path(path),
        )
    rec = results[0]
    if isinstance(rec, InputError):
        raise rec
    return rec


def read_tracks(
    path: str | Path,
    *,
    min_samples: int = 2,
    track: str | None = None,
    channel: int | None = None,
) -> list[Recording | InputError]:
    """Every curve in a file: one for an ECSV or plain CSV, one per track of an
    MMT file (native or CARA's CSV), in the order the tracks first appear.

    Parameters are those of :func:`read_recording`. A file that cannot be read
    raises :class:`~rsolc.errors.InputError`; a track of a multi-track file
    that fails the checks every recording passes is returned as its error
    (so the other tracks can still be used).
    """
    p = Path(path)
    if not p.exists():
        raise InputError("recording not found", path=p)
    text = read_text(p, LIMITS["recording"], what="recording", bom=True)
    if text.lstrip().startswith("# %ECSV"):
        _no_tracks(p, track, channel)
        rec = _read_ecsv(p, text)
        lines = _ecsv_data_lines(text)
        _check(rec, p, min_samples, _line_lookup(lines), None)
        return [rec]
    from rsolc.recordings import photometry

    tracks = None
    rows = text.splitlines()
    if photometry.is_mmt_native(text):
        tracks = photometry.read_mmt_native(p, text)
    else:
        header_at, names = _header_names(p, rows)
        if photometry.is_cara_csv(names):
            tracks = photometry.read_cara_csv(p, rows, header_at, names)
    if tracks is None:
        _no_tracks(p, track, channel)
        rec, numbers, raw_times = _read_csv(p, text, rows)
        _check(
            rec,
            p,
            min_samples,
            _line_lookup(numbers),
            lambda i: repr(raw_times[i]),
        )
        return [rec]
    out: list[Recording | InputError] = []
    for rec, numbers in photometry.track_recordings(p, tracks, track=track, channel=channel):
        try:
            _check(rec, p, min_samples, _line_lookup(numbers), None)
            out.append(rec)
        except InputError as exc:
            if len(tracks) == 1 or track is not None:
                raise
            out.append(TrackError.of(exc, str(rec.meta["track"])))
    return out


def _line_lookup(numbers: list[int]) -> Callable[[int], int | None]:
    """Sample index to its line in the file (None past the end)."""
    return lambda i: numbers[i] if i < len(numbers) else None


def _no_tracks(path: Path, track: str | None, channel: int | None) -> None:
    """Refuse --track or --channel for a file that holds one curve."""
    if track is not None or channel is not None:
        what = "--track" if track is not None else "--channel"
        raise InputError(f"{what} applies to MMT track files; this file holds one curve", path=path)


def _check(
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


# ECSV ------------------------------------------------------------------------------


def _ecsv_data_lines(text: str) -> list[int]:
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


def _read_ecsv(path: Path, text: str) -> Recording:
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
            f"missing {_names(missing)}; found columns: {', '.join(names) or 'none'}",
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
    series = {k: v for k, v in columns.items() if k not in _AXIS_COLUMNS}
    return Recording(
        time_s=columns["time_s"],
        counts=columns["counts"],
        series=series,
        meta=meta,
        source=path,
        units=units,
    )


def _plain_loaded(value: Any) -> Any:
    """YAML-loaded metadata as plain dicts and lists (astropy gives OrderedDicts)."""
    if isinstance(value, Mapping):
        return {str(k): _plain_loaded(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain_loaded(v) for v in value]
    return value


def _names(names: Sequence[str]) -> str:
    """``column 'a'`` or ``columns 'a' and 'b'``."""
    quoted = [repr(n) for n in names]
    return ("column " if len(quoted) == 1 else "columns ") + " and ".join(quoted)


# Plain CSV --------------------------------------------------------------------------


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


def parse_utc(text: str) -> datetime:
    """An ISO-8601 timestamp as an aware UTC datetime.

    Parameters
    ----------
    text : str
        E.g. ``2024-03-01T12:00:00.5Z``, ``2024-03-01 12:00:00+01:00`` or
        ``2024-03-01T12:00:00`` (naive: taken as UTC).

    Returns
    -------
    datetime

    Raises
    ------
    ValueError
        If ``text`` is not such a timestamp.
    """
    s = text.strip()
    if s[-1:] in ("Z", "z"):
        s = s[:-1] + "+00:00"
    dt = datetime.fromisoformat(s)
    if dt.tzinfo is None:
        return dt.replace(tzinfo=timezone.utc)
    return dt.astimezone(timezone.utc)


def _header_names(path: Path, lines: list[str]) -> tuple[int, list[str]]:
    """The index of a CSV's header line (the first not blank nor a comment) and its names."""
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
    return header_at, [name for name, _ in _fields(lines[header_at])]


def _csv_header(path: Path, lines: list[str]) -> tuple[int, list[str]]:
    """The index of the header line and its column names, which must hold
    ``time`` and one brightness column (``counts`` or ``mag``), each once."""
    header_at, names = _header_names(path, lines)
    header_line = header_at + 1
    missing = [c for c in ("time",) if c not in names]
    if not any(b in names for b in BRIGHTNESS_COLUMNS):
        missing.append("counts")
    if missing:
        found = ", ".join(repr(n) for n in names)
        also = " (or 'mag')" if "counts" in missing else ""
        raise InputError(
            f"missing {_names(missing)}{also}; found columns: {found}",
            path=path,
            line=header_line,
        )
    for c in ("time", *BRIGHTNESS_COLUMNS, *OPTIONAL_CSV_COLUMNS):
        if names.count(c) > 1:
            raise InputError(
                f"column {c!r} appears twice in the header", path=path, line=header_line
            )
    return header_at, names


def _read_csv(
    path: Path, text: str, lines: list[str] | None = None
) -> tuple[Recording, list[int], list[str]]:
    """The recording, the line number of each sample and its time as written."""
    lines = text.splitlines() if lines is None else lines
    header_at, names = _csv_header(path, lines)
    # counts if given, else magnitudes (converted to a relative flux).
    bright = "counts" if "counts" in names else "mag"
    wanted = [bright, *(c for c in OPTIONAL_CSV_COLUMNS if c in names)]
    raw_times, values, numbers = _csv_rows(path, lines, header_at, names, wanted)
    time_s, t0_unix = _parse_times(raw_times, numbers, path, names.index("time"), lines)
    meta: dict[str, Any] = {}
    if t0_unix is not None:
        meta["t0_unix"] = t0_unix
    counts, series, units = _brightness({c: np.array(v) for c, v in values.items()}, meta)
    rec = Recording(
        time_s=time_s, counts=counts, series=series, meta=meta, source=path, units=units
    )
    return rec, numbers, raw_times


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
    from rsolc.recordings.photometry import parse_magnitude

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
    from rsolc.recordings.photometry import (
        MAG_ZERO_POINT,
        magnitude_error_to_counts,
        magnitude_to_counts,
    )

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


# --------------------------------------------------------------------------- datasets


def _text(value: Any) -> str:
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def _json_attr(attrs: Mapping[str, Any], key: str) -> Any:
    raw = attrs.get(key)
    if raw is None:
        return None
    try:
        return json.loads(_text(raw))
    except json.JSONDecodeError:
        return None


def as_recording(curve: Recording | Mapping[str, Any]) -> Recording:
    """A Recording from a Recording (returned as is) or a mapping of arrays.

    Parameters
    ----------
    curve : Recording or mapping
        A mapping needs ``time_s`` and ``counts``; its ``series`` (a mapping)
        or else its other array-valued entries are the series, and its
        ``meta`` (a mapping) the metadata.

    Returns
    -------
    Recording
    """
    if isinstance(curve, Recording):
        return curve
    for required in ("time_s", "counts"):
        if required not in curve:
            raise ValueError(f"a curve needs {required!r}; got {', '.join(map(str, curve))}")
    if isinstance(curve.get("series"), Mapping):
        series = dict(curve["series"])
    else:
        series = {
            k: v
            for k, v in curve.items()
            if k not in ("time_s", "counts", "meta", "source", "units")
            and isinstance(v, (np.ndarray, list, tuple))
        }
    meta = curve.get("meta")
    return Recording(
        time_s=np.asarray(curve["time_s"], dtype=np.float64),
        counts=np.asarray(curve["counts"], dtype=np.float64),
        series={k: np.asarray(v, dtype=np.float64) for k, v in series.items()},
        meta=dict(meta) if isinstance(meta, Mapping) else {},
    )


__all__ = [
    "CSV_COLUMNS",
    "RECORDING_VERSION",
    "UNITS",
    "Recording",
    "TrackError",
    "as_recording",
    "column_unit",
    "parse_utc",
    "read_recording",
    "read_tracks",
    "write_recording",
]
