"""Observed photometry: magnitudes and the Mini-MegaTORTORA track formats.

Observers record magnitudes, not counts. A magnitude becomes a relative flux,
``counts = 10**(-0.4 (mag - MAG_ZERO_POINT))`` (the flux of the source in
units of a magnitude-25 source), which is all the counts-only classifier
needs: it sees each curve standardised (rsolc.ml.preprocess). The magnitude
itself stays as the series ``magnitude``. A magnitude of NO_DETECTION_MAG or
fainter (MMT and most pipelines write 99.999 or 99.99) is a gap.

Two multi-track formats (docs/formats.md, "Observed photometry"):

* the Mini-MegaTORTORA (MMT) native download file — ``# satellite: NORAD
  NAME …`` header, whitespace-separated columns ``Date Time StdMag Mag
  Filter Penumbra Distance Phase Channel Track``;
* the CSV derived from NASA CARA's MMT tables (``date_utc, mmt_sat_id,
  mmt_track_id, mmt_channel, …, mag_observed, mag_std_mmt, …``), several
  satellites and tracks per file.

Each track (and filter: a multi-colour track gives one recording per filter,
``ID-FILTER``) becomes one :class:`~rsolc.recordings.recording.Recording`. MMT
observes with nine cameras whose zero points differ by up to a few tenths of
a magnitude; where two record the same epoch (at a hand-over the satellite
is in both fields, the stamps 1 ms or so apart), samples closer than a
quarter of the track's cadence (the median step within one camera) are one
epoch. Each camera's offset from the best-sampled one is the median
difference over the epochs both recorded (:func:`channel_offsets`; a camera
sharing fewer than MIN_SHARED_EPOCHS keeps its own zero point) and is
removed; then an epoch's samples are merged: the mean time, the mean flux,
the mean range and phase. ``channel=N`` keeps one camera instead.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError

F64 = NDArray[np.float64]

#: counts = 10**(-0.4 (mag - MAG_ZERO_POINT)) for a recording given in magnitudes.
MAG_ZERO_POINT = 25.0
#: A magnitude this faint or fainter, or its negative or lower (99.999, 99.99, 99,
#: −99), is a "no detection" sentinel: a gap.
NO_DETECTION_MAG = 50.0
#: No object in the night sky is brighter (the Sun is −26.7): below it is an error.
BRIGHTEST_MAG = -30.0
#: Samples of different channels closer than this share of the cadence are one epoch.
MERGE_FRACTION = 0.25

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
#: Columns a CARA-derived MMT CSV must have.
CARA_COLUMNS = (
    "date_utc",
    "mmt_track_id",
    "mmt_channel",
    "range_km",
    "phase_angle_deg",
    "mag_observed",
)


def magnitude_to_counts(mag: F64) -> F64:
    """Relative flux of magnitudes (NaN stays NaN): 10**(-0.4 (mag − MAG_ZERO_POINT))."""
    return np.asarray(10.0 ** (-0.4 * (np.asarray(mag, dtype=np.float64) - MAG_ZERO_POINT)))


def counts_to_magnitude(counts: F64) -> F64:
    """Inverse of :func:`magnitude_to_counts` (NaN where counts ≤ 0)."""
    c = np.asarray(counts, dtype=np.float64)
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(c > 0, MAG_ZERO_POINT - 2.5 * np.log10(np.where(c > 0, c, 1.0)), np.nan)


def parse_magnitude(text: str, path: Path, line: int, column: int, name: str = "mag") -> float:
    """One magnitude cell: a number, or a gap (empty, ``nan``, a sentinel ≥ NO_DETECTION_MAG)."""
    if not text or text.lower() == "nan":
        return math.nan
    try:
        value = float(text)
    except ValueError:
        raise InputError(
            f"{name}: expected a magnitude (or an empty cell for a gap), got {text!r}",
            path=path,
            line=line,
            column=column,
        ) from None
    if math.isnan(value) or abs(value) >= NO_DETECTION_MAG:
        return math.nan
    if not value >= BRIGHTEST_MAG:
        raise InputError(
            f"{name}: {text} is brighter than anything in the night sky "
            f"(expected a magnitude above {BRIGHTEST_MAG:g}, or ±{NO_DETECTION_MAG:g} and "
            "beyond for no detection)",
            path=path,
            line=line,
            column=column,
        )
    return value


def magnitude_error_to_counts(mag: F64, mag_err: F64) -> F64:
    """σ of the relative flux from σ of the magnitude (first order)."""
    return np.asarray(0.4 * math.log(10.0) * magnitude_to_counts(mag) * mag_err)


# --------------------------------------------------------------------------- tracks


@dataclass
class _Track:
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


def _number(text: str, name: str, path: Path, line: int, column: int) -> float:
    try:
        return float(text) if text and text.lower() != "nan" else math.nan
    except ValueError:
        raise InputError(
            f"{name}: expected a number, got {text!r}", path=path, line=line, column=column
        ) from None


def _integer(text: str, name: str, path: Path, line: int, column: int) -> int:
    try:
        return int(text)
    except ValueError:
        raise InputError(
            f"{name}: expected an integer, got {text!r}", path=path, line=line, column=column
        ) from None


def _mag(cell: tuple[str, int], name: str, path: Path, line: int) -> float:
    return parse_magnitude(cell[0], path, line, cell[1], name)


def _num(cell: tuple[str, int], name: str, path: Path, line: int) -> float:
    return _number(cell[0], name, path, line, cell[1])


def _utc(text: str, path: Path, line: int, column: int) -> float:
    from rsolc.recordings.recording import parse_utc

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
    tracks: dict[tuple[str, str], _Track], track_id: str, filt: str, meta: dict[str, Any]
) -> _Track:
    """The rows of (track, filter): a multi-colour track is one recording per filter."""
    tr = tracks.get((track_id, filt))
    if tr is None:
        tr = tracks[(track_id, filt)] = _Track(track=track_id, meta={**meta, "filter": filt})
    return tr


def _named(tracks: dict[tuple[str, str], _Track]) -> list[_Track]:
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


def read_mmt_native(path: Path, text: str) -> list[_Track]:
    """The tracks of an MMT native file, in the order they first appear."""
    meta: dict[str, Any] = {"source_format": "mmt"}
    tracks: dict[tuple[str, str], _Track] = {}
    columns_seen = False
    for number, raw in enumerate(text.splitlines(), start=1):
        s = raw.strip()
        if not s:
            continue
        if s.startswith("#"):
            body = s.lstrip("#").strip()
            if body.startswith("satellite:"):
                parts = body.split(":", 1)[1].split()
                if parts and parts[0].isdigit():
                    meta["norad"] = int(parts[0])
                    meta["satellite"] = " ".join(parts[1:]).split(" / ")[0].strip()
            elif body.split()[:4] == list(MMT_COLUMNS[:4]):
                names = body.split()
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
        tr = _track_key(tracks, vals["Track"][0], vals["Filter"][0], meta)
        tr.t_unix.append(t)
        tr.stamps.append(f"{date} {clock}")
        tr.std_mag.append(_mag(vals["StdMag"], "StdMag", path, number))
        tr.mag.append(_mag(vals["Mag"], "Mag", path, number))
        tr.penumbra.append(_num(vals["Penumbra"], "Penumbra", path, number))
        tr.range_km.append(_num(vals["Distance"], "Distance", path, number))
        tr.phase_deg.append(_num(vals["Phase"], "Phase", path, number))
        tr.channel.append(_integer(vals["Channel"][0], "Channel", path, number, vals["Channel"][1]))
        tr.lines.append(number)
    if not tracks:
        what = "no data rows" if columns_seen else "no MMT column line and no data rows"
        raise InputError(f"MMT file with {what}", path=path)
    for tr in tracks.values():
        tr.meta.update(meta)  # the header may come after the first rows
    return _named(tracks)


def read_cara_csv(path: Path, lines: list[str], header_at: int, names: list[str]) -> list[_Track]:
    """The tracks of a CARA-derived MMT CSV (comma-separated, header at ``header_at``)."""
    from rsolc.recordings.recording import csv_data_rows

    missing = [c for c in CARA_COLUMNS if c not in names]
    if missing:
        raise InputError(
            f"a CARA MMT table needs the columns {', '.join(CARA_COLUMNS)}; "
            f"missing {', '.join(missing)}",
            path=path,
            line=header_at + 1,
        )
    col = {n: names.index(n) for n in names}
    tracks: dict[tuple[str, str], _Track] = {}
    for number, fields in csv_data_rows(path, lines, header_at, len(names)):

        def cell(name: str, fields: list[tuple[str, int]] = fields) -> tuple[str, int]:
            return fields[col[name]]

        meta: dict[str, Any] = {"source_format": "cara-mmt"}
        if "mmt_sat_id" in col:
            meta["mmt_sat_id"] = cell("mmt_sat_id")[0]
        filt = cell("filter")[0] if "filter" in col else ""
        tr = _track_key(tracks, cell("mmt_track_id")[0], filt, meta)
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
            _num(cell("penumbra_flag"), "penumbra_flag", path, number)
            if "penumbra_flag" in col
            else math.nan
        )
        tr.range_km.append(_num(cell("range_km"), "range_km", path, number))
        tr.phase_deg.append(_num(cell("phase_angle_deg"), "phase_angle_deg", path, number))
        ch, cc = cell("mmt_channel")
        tr.channel.append(_integer(ch, "mmt_channel", path, number, cc))
        tr.lines.append(number)
    if not tracks:
        raise InputError("no samples after the header", path=path, line=header_at + 1)
    return _named(tracks)


#: Shared epochs a channel needs with a calibrated one for its offset to be estimated.
MIN_SHARED_EPOCHS = 5


def _cadence(t: F64, channel: F64) -> float:
    """The track's cadence: the median step between one camera's own samples
    (steps between cameras, a few ms at a hand-over, would bias it); 0 if unknown."""
    steps = [np.diff(np.sort(t[channel == c])) for c in np.unique(channel)]
    within = np.concatenate(steps) if steps else np.array([])
    within = within[within > 0]
    if within.size == 0:
        step = np.diff(t)
        within = step[step > 0]
    return float(np.median(within)) if within.size else 0.0


def channel_offsets(group: NDArray[np.int64], channel: F64, mag: F64) -> dict[int, float]:
    """Each camera's magnitude offset from the best-sampled one, from the epochs
    both recorded: off_c = median(m_c − (m_r − off_r)) over epochs shared with an
    already calibrated camera r (at least MIN_SHARED_EPOCHS); cameras sharing too
    few epochs are left out (offset unknown, taken as 0)."""
    chans = np.unique(channel)
    ref = _reference(channel)
    offsets = {ref: 0.0}
    ok = np.isfinite(mag)
    # The mean magnitude of each (epoch, camera).
    per: dict[tuple[int, float], float] = {}
    for g, c, m in zip(group[ok], channel[ok], mag[ok], strict=True):
        key = (int(g), float(c))
        per[key] = m if key not in per else 0.5 * (per[key] + m)
    by_epoch: dict[int, dict[float, float]] = {}
    for (g, c), m in per.items():
        by_epoch.setdefault(g, {})[c] = m
    progress = True
    while progress:
        progress = False
        for c in chans:
            c = float(c)
            if c in offsets:
                continue
            diffs = [
                seen[c] - (seen[r] - offsets[r])
                for seen in by_epoch.values()
                if c in seen
                for r in seen
                if r in offsets
            ]
            if len(diffs) >= MIN_SHARED_EPOCHS:
                offsets[c] = float(np.median(diffs))
                progress = True
    return {int(c): v for c, v in offsets.items() if c != ref}


def _merge(tr: _Track, channel: int | None) -> tuple[dict[str, F64], dict[str, Any]]:
    """One track's samples sorted by time, one channel kept or the channels merged
    (each camera's zero-point offset removed first), and what was done (meta)."""
    t = np.asarray(tr.t_unix)
    cols = {
        "channel": np.asarray(tr.channel, dtype=np.float64),
        "magnitude": np.asarray(tr.mag),
        "std_magnitude": np.asarray(tr.std_mag),
        "range_km": np.asarray(tr.range_km),
        "phase_angle_deg": np.asarray(tr.phase_deg),
        "penumbra": np.asarray(tr.penumbra),
        "line": np.asarray(tr.lines, dtype=np.float64),
    }
    keep = np.ones(t.size, dtype=bool) if channel is None else cols["channel"] == channel
    order = np.argsort(t[keep], kind="stable")
    t = t[keep][order]
    cols = {k: v[keep][order] for k, v in cols.items()}
    info: dict[str, Any] = {}
    if t.size < 2:
        return {"t_unix": t, **cols}, info
    cadence = _cadence(t, cols["channel"])
    # A new epoch starts where the step reaches a quarter of the cadence.
    tolerance = MERGE_FRACTION * cadence if cadence > 0 else 0.01
    starts = np.concatenate([[True], np.diff(t) >= tolerance])
    if starts.all():
        return {"t_unix": t, **cols}, info
    group = np.cumsum(starts) - 1
    n = int(group[-1]) + 1
    offsets = channel_offsets(group, cols["channel"], cols["magnitude"])
    if offsets:
        shift = np.array([offsets.get(int(c), 0.0) for c in cols["channel"]])
        cols["magnitude"] = cols["magnitude"] - shift
        cols["std_magnitude"] = cols["std_magnitude"] - shift
        info["channel_offsets_mag"] = {str(c): round(v, 4) for c, v in offsets.items()}
    uncalibrated = sorted(
        {int(c) for c in cols["channel"]} - set(offsets) - {int(_reference(cols["channel"]))}
    )
    if uncalibrated:
        info["channels_uncalibrated"] = uncalibrated

    def mean(v: F64) -> F64:
        ok = np.isfinite(v)
        s = np.bincount(group, weights=np.where(ok, v, 0.0), minlength=n)
        c = np.bincount(group, weights=ok.astype(np.float64), minlength=n)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(c > 0, s / np.where(c > 0, c, 1.0), np.nan)

    first = np.flatnonzero(starts)
    distinct = np.array(
        [
            len(set(cols["channel"][a:b].tolist()))
            for a, b in zip(first, [*first[1:], t.size], strict=True)
        ],
        dtype=np.float64,
    )
    out = {
        "t_unix": mean(t),
        "magnitude": counts_to_magnitude(mean(magnitude_to_counts(cols["magnitude"]))),
        "std_magnitude": counts_to_magnitude(mean(magnitude_to_counts(cols["std_magnitude"]))),
        "range_km": mean(cols["range_km"]),
        "phase_angle_deg": mean(cols["phase_angle_deg"]),
        "penumbra": np.fmax.reduceat(cols["penumbra"], first),
        "channel": cols["channel"][first],
        "line": cols["line"][first],
        "n_channels": distinct,
    }
    return out, info


def _reference(channel: F64) -> float:
    """The best-sampled camera (the zero point the others are moved to)."""
    chans, counts = np.unique(channel, return_counts=True)
    return float(chans[np.argmax(counts)])


def track_recordings(
    path: Path,
    tracks: list[_Track],
    *,
    track: str | None = None,
    channel: int | None = None,
) -> list[tuple[Any, list[int]]]:
    """Recordings of the tracks (``track``: that one only), channels merged or one
    kept, each with the line of each of its samples (the first merged row's)."""
    from rsolc.recordings.recording import Recording

    if track is not None:
        chosen = [tr for tr in tracks if tr.track == str(track)]
        if not chosen:
            known = ", ".join(tr.track for tr in tracks[:20])
            more = f" and {len(tracks) - 20} more" if len(tracks) > 20 else ""
            raise InputError(f"no track {track!r}; the file holds {known}{more}", path=path)
        tracks = chosen
    if channel is not None and not any(channel in tr.channel for tr in tracks):
        seen = sorted({c for tr in tracks for c in tr.channel})
        raise InputError(
            f"no samples from channel {channel} (channels {', '.join(map(str, seen))})",
            path=path,
        )
    out = []
    for tr in tracks:
        cols, info = _merge(tr, channel)
        if cols["t_unix"].size == 0:
            continue  # the other tracks have that channel
        t = cols.pop("t_unix")
        lines = [int(v) for v in cols.pop("line")]
        meta = dict(tr.meta)
        meta.update(
            t0_unix=float(t[0]),
            track=tr.track,
            counts_from="magnitude",
            mag_zero_point=MAG_ZERO_POINT,
            channels=sorted(set(tr.channel)) if channel is None else [channel],
            **info,
        )
        series = {k: v for k, v in cols.items() if np.isfinite(v).any()}
        rec = Recording(
            time_s=t - t[0],
            counts=magnitude_to_counts(cols["magnitude"]),
            series=series,
            meta=meta,
            source=path,
            units={"time_s": "s", "magnitude": "mag", "std_magnitude": "mag", "range_km": "km"},
        )
        out.append((rec, lines))
    return out


__all__ = [
    "BRIGHTEST_MAG",
    "MAG_ZERO_POINT",
    "NO_DETECTION_MAG",
    "counts_to_magnitude",
    "is_cara_csv",
    "is_mmt_native",
    "magnitude_error_to_counts",
    "magnitude_to_counts",
    "parse_magnitude",
    "read_cara_csv",
    "read_mmt_native",
    "track_recordings",
]
