"""Observed photometry: magnitudes as counts.

Observers record magnitudes, not counts. A magnitude becomes a relative flux,
``counts = 10**(-0.4 (mag - MAG_ZERO_POINT))`` (the flux of the source in
units of a magnitude-25 source), which is all the counts-only classifier
needs: it sees each curve standardised (rsolc.ml.preprocess). The magnitude
itself stays as the series ``magnitude``. A magnitude of NO_DETECTION_MAG or
fainter (MMT and most pipelines write 99.999 or 99.99) is a gap.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from rsolc.errors import InputError
from rsolc.recordings.layout import F64

#: counts = 10**(-0.4 (mag - MAG_ZERO_POINT)) for a recording given in magnitudes.
MAG_ZERO_POINT = 25.0
#: A magnitude this faint or fainter, or its negative or lower (99.999, 99.99, 99,
#: −99), is a "no detection" sentinel: a gap.
NO_DETECTION_MAG = 50.0
#: No object in the night sky is brighter (the Sun is −26.7): below it is an error.
BRIGHTEST_MAG = -30.0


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


__all__ = [
    "BRIGHTEST_MAG",
    "MAG_ZERO_POINT",
    "NO_DETECTION_MAG",
    "counts_to_magnitude",
    "magnitude_error_to_counts",
    "magnitude_to_counts",
    "parse_magnitude",
]
