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
from pathlib import Path

from rsolc.errors import InputError

__all__ = ["astropy_errors", "configure_offline", "iers_data_version"]

_CONFIGURED = False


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


@contextlib.contextmanager
def astropy_errors(path: str | Path | None = None) -> Iterator[None]:
    """Turn astropy's time-range problems into one-line :class:`InputError`.

    Inside the block, ``ErfaWarning`` (e.g. "dubious year": a UTC time
    outside the leap-second table) and ``IERSRangeError`` / ``IERSWarning``
    (a time outside the bundled Earth-orientation table) raise InputError
    naming ``path`` instead of printing a warning or a traceback.

    Parameters
    ----------
    path : str or Path, optional
        The input the times came from, for the message.
    """
    configure_offline()
    from astropy.utils import iers  # type: ignore[import-untyped, unused-ignore]
    from erfa import ErfaWarning  # type: ignore[import-untyped, unused-ignore]

    with warnings.catch_warnings():
        warnings.simplefilter("error", ErfaWarning)
        warnings.simplefilter("error", iers.IERSWarning)
        try:
            yield
        except ErfaWarning as exc:
            raise InputError(
                f"time outside the range astropy/ERFA handles reliably ({exc})", path=path
            ) from None
        except (iers.IERSRangeError, iers.IERSWarning) as exc:
            raise InputError(
                "time outside the bundled IERS Earth-orientation table (astropy-iers-data "
                f"{iers_data_version()}): {exc}",
                path=path,
            ) from None
