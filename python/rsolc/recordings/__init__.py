"""Observed and recorded light curves: the formats rsolc reads (its own ECSV,
plain CSV of counts or magnitudes, Mini-MegaTORTORA native and CARA tracks)
behind one :func:`read_recording`, and the one step from a recording to a fit
problem (:func:`problem_from_recording`).

The modules, each importing only those above it:

* ``layout``: the layout every recording shares (version, column units, the
  metadata as plain data);
* ``utc``: ISO-8601 UTC timestamps;
* ``photometry``: magnitudes as counts;
* ``ecsv``: rsolc's ECSV, written and read;
* ``model``: :class:`Recording`, :class:`TrackError`, :func:`as_recording`;
* ``plain_csv``: plain CSV of counts or magnitudes;
* ``tracks``: the Mini-MegaTORTORA track formats (native, CARA's CSV);
* ``merge``: a track's cameras merged by epoch, its recordings;
* ``checks``: the checks every recording passes;
* ``read``: :func:`read_recording` and :func:`read_tracks`, one reader per format;
* ``attitude``: a recording's attitude metadata, written and read;
* ``problem``: recording + profiles + TLE -> fit problem (imported on first use:
  it needs the whole pipeline).

``recording`` keeps the names it held before the split, for the importers
that still use it.
"""

from __future__ import annotations

from typing import Any

from rsolc.recordings.ecsv import write_recording
from rsolc.recordings.model import Recording, TrackError, as_recording
from rsolc.recordings.read import read_recording, read_tracks

#: Names imported on first use, by module: the attitude needs the engine, the
#: fit problem the whole pipeline.
_LAZY = {
    "attitude_metadata": "attitude",
    "recording_attitude": "attitude",
    "problem_from_recording": "problem",
    "fitted_recording": "problem",
}

__all__ = [
    "Recording",
    "TrackError",
    "as_recording",
    "read_recording",
    "read_tracks",
    "write_recording",
    *_LAZY,
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        import importlib

        return getattr(importlib.import_module(f"rsolc.recordings.{_LAZY[name]}"), name)
    raise AttributeError(f"module 'rsolc.recordings' has no attribute {name!r}")
