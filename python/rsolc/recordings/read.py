"""Read a recording, whatever its format: rsolc's ECSV, a plain CSV of counts or
magnitudes, or a Mini-MegaTORTORA track file (native or CARA's CSV), each
told from its first lines, then put through the checks every recording
passes (rsolc.recordings.checks). Every problem is an
:class:`~rsolc.errors.InputError` naming the file and, where there is one,
the line.
"""

from __future__ import annotations

import os
from pathlib import Path

from rsolc.errors import InputError
from rsolc.reading import LIMITS, read_text
from rsolc.recordings.checks import check_recording, line_lookup
from rsolc.recordings.ecsv import ecsv_cell_column, ecsv_data_lines, read_ecsv
from rsolc.recordings.layout import AXIS_COLUMNS
from rsolc.recordings.merge import track_recordings
from rsolc.recordings.model import Recording, TrackError
from rsolc.recordings.plain_csv import header_names, read_csv
from rsolc.recordings.tracks import (
    TrackRows,
    is_cara_csv,
    is_mmt_native,
    read_cara_csv,
    read_mmt_native,
)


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
        (native or CARA's CSV; :mod:`rsolc.recordings.tracks`). In a CSV,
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
        A missing or unreadable file (not a regular file, over the size
        limit), a missing column or one named twice, a value that is not a
        number or is outside its column's physical range (negative counts, an
        elevation beyond 90 deg, ...: rsolc.recordings.layout.value_range;
        line and column), times not strictly increasing (the line), counts
        all NaN, fewer than ``min_samples`` samples with counts, an MMT
        camera with two magnitudes at one epoch, several tracks and no
        ``track``.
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
    if not str(path):
        raise InputError("the recording's path is empty")
    p = Path(path)
    try:
        os.stat(p)
    except FileNotFoundError:
        raise InputError("recording not found", path=p) from None
    except (OSError, ValueError):
        pass  # read_text says what is wrong
    text = read_text(p, LIMITS["recording"], what="recording", bom=True)
    rows = text.splitlines()
    if text.lstrip().startswith("# %ECSV"):
        _no_tracks(p, track, channel)
        rec = _ecsv_recording(p, text, rows)
        data_lines = ecsv_data_lines(rows)
        check_recording(
            rec,
            p,
            min_samples,
            line_lookup(data_lines),
            None,
            ecsv_cell_column(rows, data_lines),
        )
        return [rec]
    tracks = None
    if is_mmt_native(text):
        tracks = read_mmt_native(p, text)
    else:
        header_at, names = header_names(p, rows)
        if is_cara_csv(names):
            tracks = read_cara_csv(p, rows, header_at, names)
    if tracks is None:
        _no_tracks(p, track, channel)
        rec, numbers, raw_times = read_csv(p, text, rows)
        check_recording(
            rec,
            p,
            min_samples,
            line_lookup(numbers),
            lambda i: repr(raw_times[i]),
        )
        return [rec]
    return _track_results(p, tracks, min_samples, track, channel)


def _track_results(
    path: Path,
    tracks: list[TrackRows],
    min_samples: int,
    track: str | None,
    channel: int | None,
) -> list[Recording | InputError]:
    """Each track's recording, checked, or its error; with one track (or
    ``track`` chosen) the error is raised, without the track's name."""
    out: list[Recording | InputError] = []
    alone = len(tracks) == 1 or track is not None
    for got in track_recordings(path, tracks, track=track, channel=channel):
        if isinstance(got, TrackError):  # refused while merging its channels
            if alone:
                raise InputError(got.message, path=got.path, line=got.line, column=got.column)
            out.append(got)
            continue
        rec, numbers = got
        try:
            # Each cell was checked as read (tracks.py); the series are means of them.
            check_recording(rec, path, min_samples, line_lookup(numbers), None, series=False)
            out.append(rec)
        except InputError as exc:
            if alone:
                raise
            out.append(TrackError.of(exc, str(rec.meta["track"])))
    return out


def _ecsv_recording(path: Path, text: str, rows: list[str]) -> Recording:
    """The recording an ECSV holds: its numeric columns, metadata and units."""
    columns, meta, units = read_ecsv(path, text, rows)
    return Recording(
        time_s=columns["time_s"],
        counts=columns["counts"],
        series={k: v for k, v in columns.items() if k not in AXIS_COLUMNS},
        meta=meta,
        source=path,
        units=units,
    )


def _no_tracks(path: Path, track: str | None, channel: int | None) -> None:
    """Refuse --track or --channel for a file that holds one curve."""
    if track is not None or channel is not None:
        what = "--track" if track is not None else "--channel"
        raise InputError(f"{what} applies to MMT track files; this file holds one curve", path=path)


__all__ = ["read_recording", "read_tracks"]
