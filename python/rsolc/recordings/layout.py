"""The layout every recording shares, whatever its file format (docs/formats.md):
the layout version, the units of the known columns, the physical range of each
(:data:`VALUE_RANGES`, :func:`value_range`), which columns are the time axis
and the counts, and the metadata as plain data.

The bottom of rsolc.recordings: it imports no other module of the package.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

#: Version of the recording layout, stored as ``meta["rsolc_recording_version"]``.
RECORDING_VERSION = 1

#: Largest magnitude of a time accepted, seconds (UNIX times are ~1.7e9).
MAX_TIME_S = 1e10

#: Largest count accepted (a 32-bit ADC gives at most 4.3e9).
MAX_COUNTS = 1e15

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
AXIS_COLUMNS = ("time_s", "t_utc", "counts")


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


@dataclass(frozen=True)
class ValueRange:
    """The physical range of a per-sample column: ``low`` to ``high`` (``low``
    itself excluded where ``open_low``); NaN is a gap and always accepted, +inf
    only where ``inf_ok`` (a magnitude of no flux), -inf never. ``unit`` and
    ``why`` (a hint) are for messages."""

    low: float
    high: float
    unit: str = ""
    why: str = ""
    open_low: bool = False
    inf_ok: bool = False

    def outside(self, values: F64) -> NDArray[np.bool_]:
        """Where ``values`` are outside the range (NaN is not)."""
        v = np.asarray(values, dtype=np.float64)
        with np.errstate(invalid="ignore"):
            ok = (v > self.low) if self.open_low else (v >= self.low)
            ok &= v <= self.high
        ok &= np.isfinite(v)
        ok |= np.isnan(v)
        if self.inf_ok:
            ok |= np.isposinf(v)
        return ~ok

    def accepts(self, value: float) -> bool:
        """Whether one value is inside the range (NaN is)."""
        if math.isnan(value):
            return True
        if math.isinf(value):
            return self.inf_ok and value > 0.0
        above = value > self.low if self.open_low else value >= self.low
        return above and value <= self.high

    def expected(self) -> str:
        """The range in words: ``-90 to 90 deg``, ``above 0, at most 1e+06 km``."""
        unit = f" {self.unit}" if self.unit else ""
        if math.isinf(self.low) and math.isinf(self.high):
            return "a finite number"
        if self.open_low:
            text = f"above {self.low:g}, at most {self.high:g}{unit}"
        else:
            text = f"{self.low:g} to {self.high:g}{unit}"
        return text + (" or inf" if self.inf_ok else "")

    def problem(self, name: str, value: float, text: str | None = None) -> str:
        """What is wrong with ``value`` of column ``name`` (``text``: as written)."""
        shown = text if text is not None else f"{value:.6g}"
        unit = f" {self.unit}" if self.unit else ""
        if math.isinf(value):
            what = "is infinite"
        elif value > self.high:
            what = f"is beyond {self.high:g}{unit}"
        elif value < 0.0 <= self.low:
            what = "is negative"
        elif value < self.low:
            what = f"is below {self.low:g}{unit}"
        else:
            what = f"is not above {self.low:g}{unit}"
        why = f"; {self.why}" if self.why and value < self.low else ""
        return f"{name}: {shown} {what} (expected {self.expected()}{why})"


#: The physical range of each known per-sample column, whatever the format
#: (docs/formats.md, "Checks"); see :func:`value_range` for the others.
VALUE_RANGES: dict[str, ValueRange] = {
    "counts": ValueRange(
        0.0, MAX_COUNTS, why="ADC counts are never negative; magnitudes go in a 'mag' column"
    ),
    "counts_err": ValueRange(0.0, 1e20),
    "electrons": ValueRange(0.0, MAX_COUNTS, "electron"),
    "variance": ValueRange(0.0, 1e30, "electron2"),
    "snr": ValueRange(0.0, 1e8),
    "magnitude": ValueRange(-30.0, 100.0, "mag", inf_ok=True),
    "std_magnitude": ValueRange(-30.0, 100.0, "mag", inf_ok=True),
    "magnitude_err": ValueRange(0.0, 100.0, "mag"),
    "elevation_deg": ValueRange(-90.0, 90.0, "deg"),
    "sun_altitude_deg": ValueRange(-90.0, 90.0, "deg"),
    "range_km": ValueRange(0.0, 1e6, "km", open_low=True),
    "phase_angle_deg": ValueRange(0.0, 180.0, "deg"),
    "illumination": ValueRange(0.0, 1.0),
    "angular_rate_deg_s": ValueRange(0.0, 1e4, "deg / s"),
    "penumbra": ValueRange(0.0, 1.0),
    "channel": ValueRange(0.0, 9999.0),
    "n_channels": ValueRange(1.0, 9999.0),
    "sigma_dn": ValueRange(0.0, MAX_COUNTS),
    "residual_sigma": ValueRange(-MAX_COUNTS, MAX_COUNTS),
}
#: ``area_<material>``: a visible-illuminated area.
AREA_RANGE = ValueRange(0.0, 1e5, "m2")
#: Any other ``*_deg`` column: an angle.
ANGLE_RANGE = ValueRange(-360.0, 360.0, "deg")
#: Any other numeric column: a finite number (rsolc does not use it).
ANY_RANGE = ValueRange(-math.inf, math.inf)


def value_range(name: str) -> ValueRange:
    """The physical range of a per-sample column (:data:`VALUE_RANGES`;
    ``area_*`` 0 to 1e5 m², other ``*_deg`` −360 to 360, anything else finite)."""
    if name in VALUE_RANGES:
        return VALUE_RANGES[name]
    if name.startswith("area_"):
        return AREA_RANGE
    if name.endswith("_deg"):
        return ANGLE_RANGE
    return ANY_RANGE


def plain_value(value: Any, where: str) -> Any:
    """``value`` as plain YAML/JSON data (dict, list, str, int, float, bool, None);
    ``where`` names it in errors (``meta<where>: ...``)."""
    if isinstance(value, Mapping):
        out: dict[str, Any] = {}
        for k, v in value.items():
            if not isinstance(k, str):
                raise TypeError(f"meta{where}: keys must be strings, got {k!r}")
            out[k] = plain_value(v, f"{where}[{k!r}]")
        return out
    if isinstance(value, np.ndarray):
        return plain_value(value.tolist(), where)
    if isinstance(value, (list, tuple)):
        return [plain_value(v, f"{where}[{i}]") for i, v in enumerate(value)]
    if isinstance(value, np.generic):
        return plain_value(value.item(), where)
    if isinstance(value, bytes):
        return plain_value(value.decode("utf-8"), where)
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


def quoted_columns(names: Sequence[str]) -> str:
    """``column 'a'`` or ``columns 'a' and 'b'``."""
    quoted = [repr(n) for n in names]
    return ("column " if len(quoted) == 1 else "columns ") + " and ".join(quoted)


__all__ = [
    "ANGLE_RANGE",
    "ANY_RANGE",
    "AREA_RANGE",
    "AXIS_COLUMNS",
    "F64",
    "MAX_COUNTS",
    "MAX_TIME_S",
    "RECORDING_VERSION",
    "UNITS",
    "VALUE_RANGES",
    "ValueRange",
    "column_unit",
    "plain_value",
    "quoted_columns",
    "value_range",
]
