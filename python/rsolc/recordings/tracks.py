"""The Mini-MegaTORTORA track formats (docs/formats.md, "Observed photometry"):

* the Mini-MegaTORTORA (MMT) native download file — ``# satellite: NORAD
  NAME …`` header, whitespace-separated columns ``Date Time StdMag Mag
  Filter Penumbra Distance Phase Channel Track``;
* the CSV derived from NASA CARA's MMT tables (``date_utc, mmt_sat_id,
  mmt_track_id, mmt_channel, …, mag_observed, mag_std_mmt, …``), several
  satellites and tracks per file.

Each is read into the rows of its tracks as written (:class:`TrackRows`; a
multi-colour track gives one per filter, ``ID-FILTER``), in the order they
first appear; rsolc.recordings.merge makes recordings of them.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rsolc.errors import InputError
from rsolc.recordings.layout import value_range
from rsolc.recordings.photometry import parse_magnitude
from rsolc.recordings.plain_csv import csv_data_rows
from rsolc.recordings.utc import parse_utc

#: Columns of the MMT native format, in order.
MMT_COLUMNS = (
    "Date",
    "Time",
    "StdMag",
    "Mag",
    "Filter",
    "Penumbra",
    "Distance",
    "Phase",
    "Channel",
    "Track",
)
#: Most tracks (track and filter) one file may hold (a 32 MiB CARA table of
#: real 10 Hz tracks holds a few hundred).
MAX_TRACKS = 10_000
#: Columns a CARA-derived MMT CSV must have.
CARA_COLUMNS = (
    "date_utc",
    "mmt_track_id",
    "mmt_channel",
    "range_km",
    "phase_angle_deg",
    "mag_observed",
)


@dataclass
class TrackRows:
    """The rows of one track as read, before channels are merged."""

    track: str
    t_unix: list[float] = field(default_factory=list)
    channel: list[int] = field(default_factory=list)
    mag: list[float] = field(default_factory=list)
    std_mag: list[float] = field(default_factory=list)
    range_km: list[float] = field(default_factory=list)
    phase_deg: list[float] = field(default_factory=list)
    penumbra: list[float] = field(default_factory=list)
    lines: list[int] = field(default_factory=list)
    stamps: list[str] = field(default_factory=list)  # each row's time as written
    meta: dict[str, Any] = field(default_factory=dict)


def _number(text: str, name: str, path: Path, line: int, column: int, series: str) -> float:
    """A number (empty or ``nan``: a gap) within the physical range of ``series``."""
    try:
        value = float(text) if text and text.lower() != "nan" else math.nan
    except ValueError:
        raise InputError(
            f"{name}: expected a number, got {text!r}", path=path, line=line, column=column
        ) from None
    rng = value_range(series)
    if not rng.accepts(value):
        raise InputError(rng.problem(name, value, text), path=path, line=line, column=column)
    return value


def _integer(text: str, name: str, path: Path, line: int, column: int) -> int:
    """A camera number, 0 to 9999."""
    try:
        value = int(text) if len(text) <= 20 else None
    except ValueError:
        value = None
    if value is None:
        raise InputError(
            f"{name}: expected an integer, got {text[:40]!r}", path=path, line=line, column=column
        )
    rng = value_range("channel")
    if not rng.accepts(float(value)):
        raise InputError(rng.problem(name, value, text), path=path, line=line, column=column)
    return value


def _mag(cell: tuple[str, int], name: str, path: Path, line: int) -> float:
    return parse_magnitude(cell[0], path, line, cell[1], name)


def _num(cell: tuple[str, int], name: str, path: Path, line: int, series: str) -> float:
    return _number(cell[0], name, path, line, cell[1], series)


def _utc(text: str, path: Path, line: int, column: int) -> float:
    try:
        return parse_utc(text).timestamp()
    except ValueError:
        raise InputError(
            f"time: expected a UTC date and time like 2021-01-03 15:48:04.696, got {text!r}",
            path=path,
            line=line,
            column=column,
        ) from None


def _split(line: str) -> list[tuple[str, int]]:
    """Whitespace-separated fields with their 1-based character column."""
    out: list[tuple[str, int]] = []
    i, n = 0, len(line)
    while i < n:
        while i < n and line[i].isspace():
            i += 1
        start = i
        while i < n and not line[i].isspace():
            i += 1
        if i > start:
            out.append((line[start:i], start + 1))
    return out


def is_mmt_native(text: str) -> bool:
    """True if ``text`` has MMT's column line (``# Date Time StdMag Mag …``) in its
    first 40 lines."""
    for line in text.splitlines()[:40]:
        s = line.strip()
        if s.startswith("#") and s.lstrip("# ").split()[:4] == list(MMT_COLUMNS[:4]):
            return True
    return False


def _track_key(
    tracks: dict[tuple[str, str], TrackRows],
    track_id: str,
    filt: str,
    meta: dict[str, Any],
    where: tuple[Path, int],
) -> TrackRows:
    """The rows of (track, filter): a multi-colour track is one recording per
    filter; more than MAX_TRACKS is an error at ``where`` (file, line)."""
    tr = tracks.get((track_id, filt))
    if tr is None:
        if len(tracks) >= MAX_TRACKS:
            raise InputError(
                f"more than {MAX_TRACKS:,} tracks in one file; split it",
                path=where[0],
                line=where[1],
            )
        tr = tracks[(track_id, filt)] = TrackRows(track=track_id, meta={**meta, "filter": filt})
    return tr


def _named(tracks: dict[tuple[str, str], TrackRows]) -> list[TrackRows]:
    """Tracks in order of appearance; ``ID-FILTER`` where a track has several filters."""
    filters: dict[str, int] = {}
    for tid, _ in tracks:
        filters[tid] = filters.get(tid, 0) + 1
    out = []
    for (tid, filt), tr in tracks.items():
        if filters[tid] > 1:
            tr.track = f"{tid}-{filt}"
        out.append(tr)
    return out


def is_cara_csv(header: Sequence[str]) -> bool:
    """True if a CSV header names the CARA MMT columns."""
    return "mmt_track_id" in header and "mag_observed" in header


def read_mmt_native(path: Path, text: str) -> list[TrackRows]:
    """The tracks of an MMT native file, in the order they first appear."""
    meta: dict[str, Any] = {"source_format": "mmt"}
    tracks: dict[tuple[str, str], TrackRows] = {}
    columns_seen = False
    for number, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s:
            continue
        if s.startswith("#"):
            body = s.lstrip("#").strip()
            if body.startswith("satellite:"):
                parts = body.split(":", 1)[1].split()
                if parts and parts[0].isascii() and parts[0].isdigit() and len(parts[0]) < 16:
                    meta["norad"] = int(parts[0])
                    meta["satellite"] = " ".join(parts[1:]).split(" / ")[0].strip()
            elif body.split()[:4] == list(MMT_COLUMNS[:4]):
                names = body.split()
                twice = next((n for i, n in enumerate(names) if n in names[:i]), None)
                if twice is not None:
                    raise InputError(
                        f"MMT columns: {twice!r} appears twice", path=path, line=number
                    )
                if names != list(MMT_COLUMNS):
                    raise InputError(
                        f"MMT columns: expected {' '.join(MMT_COLUMNS)}, got {body!r}",
                        path=path,
                        line=number,
                    )
                columns_seen = True
            continue
        fields = _split(raw)
        if len(fields) != len(MMT_COLUMNS):
            raise InputError(
                f"expected {len(MMT_COLUMNS)} whitespace-separated values "
                f"({' '.join(MMT_COLUMNS)}), got {len(fields)}",
                path=path,
                line=number,
            )
        (date, c0), (clock, _), *rest = fields
        t = _utc(f"{date} {clock}", path, number, c0)
        vals = dict(zip(MMT_COLUMNS[2:], rest, strict=True))
        tr = _track_key(tracks, vals["Track"][0], vals["Filter"][0], meta, (path, number))
        tr.t_unix.append(t)
        tr.stamps.append(f"{date} {clock}")
        tr.std_mag.append(_mag(vals["StdMag"], "StdMag", path, number))
        tr.mag.append(_mag(vals["Mag"], "Mag", path, number))
        tr.penumbra.append(_num(vals["Penumbra"], "Penumbra", path, number, "penumbra"))
        tr.range_km.append(_num(vals["Distance"], "Distance", path, number, "range_km"))
        tr.phase_deg.append(_num(vals["Phase"], "Phase", path, number, "phase_angle_deg"))
        tr.channel.append(_integer(vals["Channel"][0], "Channel", path, number, vals["Channel"][1]))
        tr.lines.append(number)
    if not tracks:
        what = "no data rows" if columns_seen else "no MMT column line and no data rows"
        raise InputError(f"MMT file with {what}", path=path)
    for tr in tracks.values():
        tr.meta.update(meta)  # the header may come after the first rows
    return _named(tracks)


def read_cara_csv(
    path: Path, lines: list[str], header_at: int, names: list[str]
) -> list[TrackRows]:
    """The tracks of a CARA-derived MMT CSV (comma-separated, header at ``header_at``)."""
    missing = [c for c in CARA_COLUMNS if c not in names]
    if missing:
        raise InputError(
            f"a CARA MMT table needs the columns {', '.join(CARA_COLUMNS)}; "
            f"missing {', '.join(missing)}",
            path=path,
            line=header_at + 1,
        )
    col = {n: names.index(n) for n in names}
    tracks: dict[tuple[str, str], TrackRows] = {}
    for number, fields in csv_data_rows(path, lines, header_at, len(names)):

        def cell(name: str, fields: list[tuple[str, int]] = fields) -> tuple[str, int]:
            return fields[col[name]]

        meta: dict[str, Any] = {"source_format": "cara-mmt"}
        if "mmt_sat_id" in col:
            meta["mmt_sat_id"] = cell("mmt_sat_id")[0]
        filt = cell("filter")[0] if "filter" in col else ""
        tr = _track_key(tracks, cell("mmt_track_id")[0], filt, meta, (path, number))
        date, c0 = cell("date_utc")
        tr.t_unix.append(_utc(date, path, number, c0))
        tr.stamps.append(date)
        tr.mag.append(_mag(cell("mag_observed"), "mag_observed", path, number))
        tr.std_mag.append(
            _mag(cell("mag_std_mmt"), "mag_std_mmt", path, number)
            if "mag_std_mmt" in col
            else math.nan
        )
        tr.penumbra.append(
            _num(cell("penumbra_flag"), "penumbra_flag", path, number, "penumbra")
            if "penumbra_flag" in col
            else math.nan
        )
        tr.range_km.append(_num(cell("range_km"), "range_km", path, number, "range_km"))
        tr.phase_deg.append(
            _num(cell("phase_angle_deg"), "phase_angle_deg", path, number, "phase_angle_deg")
        )
        ch, cc = cell("mmt_channel")
        tr.channel.append(_integer(ch, "mmt_channel", path, number, cc))
        tr.lines.append(number)
    if not tracks:
        raise InputError("no samples after the header", path=path, line=header_at + 1)
    return _named(tracks)


__all__ = [
    "CARA_COLUMNS",
    "MAX_TRACKS",
    "MMT_COLUMNS",
    "TrackRows",
    "is_cara_csv",
    "is_mmt_native",
    "read_cara_csv",
    "read_mmt_native",
]
