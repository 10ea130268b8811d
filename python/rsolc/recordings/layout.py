"""The layout every recording shares, whatever its file format (docs/formats.md):
the layout version, the units of the known columns, which columns are the
time axis and the counts, and the metadata as plain data.

The bottom of rsolc.recordings: it imports no other module of the package.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

#: Version of the recording layout, stored as ``meta["rsolc_recording_version"]``.
RECORDING_VERSION = 1

#: Largest magnitude of a time accepted, seconds (UNIX times are ~1.7e9).
MAX_TIME_S = 1e10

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
    "AXIS_COLUMNS",
    "F64",
    "MAX_TIME_S",
    "RECORDING_VERSION",
    "UNITS",
    "column_unit",
    "plain_value",
    "quoted_columns",
]
