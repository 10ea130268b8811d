"""One light curve in memory: :class:`Recording` (sample times, digital counts,
other series, metadata), whatever file it came from, and :class:`TrackError`,
the error of one track of a multi-track file.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rsolc.errors import InputError
from rsolc.recordings.ecsv import write_recording
from rsolc.recordings.layout import F64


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


__all__ = ["Recording", "TrackError", "as_recording"]
