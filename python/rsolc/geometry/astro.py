"""Astropy, offline: the one place rsolc configures it.

rsolc never downloads anything. Astropy would, by default, fetch a fresh
IERS-A table (Earth orientation) and leap-second list when its bundled ones
look old; :func:`configure_offline` turns that off, so the tables of the
installed ``astropy-iers-data`` package are used whatever their age:

- ``astropy.utils.iers.conf.auto_download = False``: no download;
- ``astropy.utils.iers.conf.auto_max_age = None``: no age check either
  (with the first alone, times after the bundled table's first prediction
  raise once the table is 30 days old, and an expired leap-second list
  warns);
- ``astropy.utils.data.conf.allow_internet = False``: any other remote file
  request fails at once instead of reaching the network.

Every function of rsolc that uses astropy calls :func:`configure_offline`
first and imports astropy inside the function, so that importing rsolc (and
``rsolc --help``) stays fast. :func:`astropy_errors` turns astropy's
complaints about times it cannot handle into :class:`~rsolc.errors.InputError`.
"""

from __future__ import annotations

import contextlib
import warnings
from collections.abc import Iterator
from datetime import datetime, timezone
from pathlib import Path

import numpy as np

from rsolc.errors import InputError

__all__ = [
    "astropy_errors",
    "check_iers_coverage",
    "configure_offline",
    "iers_coverage",
    "iers_data_version",
]

_CONFIGURED = False
_MJD_UNIX_EPOCH = 40587.0


def configure_offline() -> None:
    """Make astropy work from its bundled tables only (idempotent, cheap)."""
    global _CONFIGURED
    if _CONFIGURED:
        return
    from astropy.utils import data, iers  # type: ignore[import-untyped, unused-ignore]

    iers.conf.auto_download = False
    iers.conf.auto_max_age = None
    data.conf.allow_internet = False
    _CONFIGURED = True


def iers_data_version() -> str:
    """Version of the installed ``astropy-iers-data`` package ("unknown" if absent)."""
    try:
        from importlib.metadata import version

        return version("astropy-iers-data")
    except Exception:  # pragma: no cover - metadata missing
        return "unknown"


def iers_coverage() -> tuple[float, float]:
    """First and last time (Unix seconds) of the bundled Earth-orientation table.

    The table (IERS-A: measurements from 1973 and about a year of
    predictions, joined with IERS-B where that has values) gives UT1 - UTC
    and polar motion; outside it astropy extrapolates or refuses.

    Returns
    -------
    tuple of float
        ``(first, last)``.
    """
    configure_offline()
    import astropy.units as u  # type: ignore[import-untyped, unused-ignore]
    from astropy.utils import iers  # type: ignore[import-untyped, unused-ignore]

    table = iers.earth_orientation_table.get()
    mjd = np.asarray(u.Quantity(table["MJD"], u.d).to_value(u.d), dtype=np.float64)
    return float((mjd[0] - _MJD_UNIX_EPOCH) * 86400.0), float((mjd[-1] - _MJD_UNIX_EPOCH) * 86400.0)


def check_iers_coverage(start_unix: float, end_unix: float, path: str | Path | None = None) -> None:
    """Raise :class:`InputError` unless ``[start, end]`` lies in the bundled IERS table.

    Parameters
    ----------
    start_unix, end_unix : float
        The interval, Unix seconds.
    path : str or Path, optional
        The input the times came from, for the message.
    """
    first, last = iers_coverage()
    if start_unix >= first and end_unix <= last:
        return
    bad = start_unix if start_unix < first else end_unix
    side = (
        "before the bundled Earth-orientation table starts"
        if bad < first
        else ("after the bundled Earth-orientation table ends")
    )
    raise InputError(
        f"requested time {_iso(bad)} is {side} ({_iso(first)} to {_iso(last)}, "
        f"astropy-iers-data {iers_data_version()}); rsolc works offline, so install a newer "
        "astropy-iers-data for later times",
        path=path,
    )


def _iso(t_unix: float) -> str:
    return datetime.fromtimestamp(round(t_unix), tz=timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ")


@contextlib.contextmanager
def astropy_errors(path: str | Path | None = None) -> Iterator[None]:
    """Turn astropy's time-range problems into one-line :class:`InputError`.

    Inside the block, ``ErfaWarning`` (e.g. "dubious year": a UTC time
    outside the leap-second table), ``IERSRangeError`` / ``IERSWarning`` and
    astropy warnings about IERS data (a time outside the bundled
    Earth-orientation table) raise InputError naming ``path`` instead of
    printing a warning or a traceback. Other warnings are left alone.

    Parameters
    ----------
    path : str or Path, optional
        The input the times came from, for the message.
    """
    configure_offline()
    from astropy.utils import iers  # type: ignore[import-untyped, unused-ignore]
    from astropy.utils.exceptions import (  # type: ignore[import-untyped, unused-ignore]
        AstropyWarning,
    )
    from erfa import ErfaWarning  # type: ignore[import-untyped, unused-ignore]

    with warnings.catch_warnings():
        warnings.simplefilter("error", ErfaWarning)
        warnings.simplefilter("error", iers.IERSWarning)
        # e.g. "Tried to get polar motions for times after IERS data is valid."
        warnings.filterwarnings("error", message=".*IERS", category=AstropyWarning)
        try:
            yield
        except ErfaWarning as exc:
            raise InputError(
                f"time outside the range astropy/ERFA handles reliably ({exc})", path=path
            ) from None
        except (iers.IERSRangeError, iers.IERSWarning, AstropyWarning) as exc:
            raise InputError(
                "time outside the bundled IERS Earth-orientation table (astropy-iers-data "
                f"{iers_data_version()}): {exc}",
                path=path,
            ) from None
