"""Observed and recorded light curves: the formats rsolc reads (its own ECSV,
plain CSV of counts or magnitudes, Mini-MegaTORTORA native and CARA tracks)
behind one :func:`read_recording`, and the one step from a recording to a fit
problem (:func:`recording_problem`)."""

from __future__ import annotations

from typing import Any

from rsolc.recordings.recording import (
    Recording,
    TrackError,
    as_recording,
    read_recording,
    read_tracks,
    write_recording,
)

#: Names of recordings.problem, imported on first use (it needs the whole pipeline).
_PROBLEM = ("problem_from_recording", "recording_attitude", "fitted_recording")

__all__ = [
    "Recording",
    "TrackError",
    "as_recording",
    "read_recording",
    "read_tracks",
    "write_recording",
    *_PROBLEM,
]


def __getattr__(name: str) -> Any:
    if name in _PROBLEM:
        from rsolc.recordings import problem

        return getattr(problem, name)
    raise AttributeError(f"module 'rsolc.recordings' has no attribute {name!r}")
