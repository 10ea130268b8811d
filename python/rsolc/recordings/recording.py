"""The names this module held before rsolc.recordings was split by role, kept
for the importers that still use the old path; new code imports them from
:mod:`rsolc.recordings` (or the module named with each).
"""

from __future__ import annotations

from rsolc.recordings.ecsv import write_recording
from rsolc.recordings.layout import RECORDING_VERSION, UNITS, column_unit
from rsolc.recordings.model import Recording, TrackError, as_recording
from rsolc.recordings.plain_csv import CSV_COLUMNS
from rsolc.recordings.read import read_recording, read_tracks
from rsolc.recordings.utc import parse_utc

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
