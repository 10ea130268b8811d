"""The pass catalogue computed once per input (TLE file, site, settings) and read back
from an HDF5 cache."""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import json
import os
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.geometry.catalog import FORMAT_VERSION, PassCatalog, read_tle_bytes
from rsolc.geometry.pass_search import find_passes
from rsolc.radiometry.profiles import Site

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# --------------------------------------------------------------------------- caching


def default_cache_dir() -> Path:
    """``$RSOLC_CACHE_DIR``, or ``~/.cache/rsolc``."""
    env = os.environ.get("RSOLC_CACHE_DIR")
    return Path(env).expanduser() if env else Path.home() / ".cache" / "rsolc"


# The settings that make a catalogue, with their defaults (taken once, here).
_KEY_DEFAULTS: dict[str, Any] = {
    name: p.default
    for name, p in inspect.signature(find_passes).parameters.items()
    if name not in ("tles", "site", "progress")
}


def cache_key(tle_bytes: bytes, site: Site, settings: Mapping[str, Any]) -> str:
    """SHA-256 naming a catalogue: TLE file bytes, site geometry, settings, format.

    Parameters
    ----------
    tle_bytes : bytes
        The TLE file's contents.
    site : Site
        The site (name, latitude, longitude and height enter the key; the
        sky and atmosphere values do not, they do not change the passes).
    settings : mapping
        Keyword arguments of :func:`find_passes` (defaults filled in here).

    Returns
    -------
    str
        Hex digest.
    """
    unknown = sorted(set(settings) - set(_KEY_DEFAULTS) - {"progress"})
    if unknown:
        raise TypeError(f"unknown find_passes argument(s): {', '.join(unknown)}")
    values = {**_KEY_DEFAULTS, **{k: v for k, v in settings.items() if k != "progress"}}
    for name in (
        "min_elevation_deg",
        "max_sun_altitude_deg",
        "step_s",
        "coarse_step_s",
        "min_duration_s",
        "max_gap_days",
    ):
        values[name] = float(values[name])
    for name in ("start_unix", "end_unix"):
        values[name] = None if values[name] is None else float(values[name])
    document = {
        "format_version": FORMAT_VERSION,
        "tle_sha256": hashlib.sha256(tle_bytes).hexdigest(),
        "site": {
            "name": site.name,
            "latitude_deg": float(site.latitude_deg),
            "longitude_deg": float(site.longitude_deg),
            "height_m": float(site.height_m),
        },
        "settings": values,
    }
    return hashlib.sha256(json.dumps(document, sort_keys=True).encode("utf-8")).hexdigest()


def cached_passes(
    tle_path: str | Path,
    site: Site,
    *,
    cache_dir: str | Path | None = None,
    **kw: Any,
) -> PassCatalog:
    """:func:`find_passes` for a TLE file, computed once and then read from a cache.

    The catalogue is stored as ``passes-<key>.h5`` in ``cache_dir``, where
    ``key`` is :func:`cache_key` (SHA-256 of the TLE file's bytes, the site's
    geometry, the settings and :data:`FORMAT_VERSION`). A hit reads that
    file and does no astropy work; a missing or unreadable file is
    (re)computed and written atomically.

    Parameters
    ----------
    tle_path : str or Path
        The TLE file.
    site : Site
        The site.
    cache_dir : str or Path, optional
        Default :func:`default_cache_dir`; created if missing.
    **kw
        Keyword arguments of :func:`find_passes` (``progress`` is not part
        of the key).

    Returns
    -------
    PassCatalog
        With ``metadata["tle_file_sha256"]``, ``["tle_file"]`` and
        ``["cache_key"]`` set.
    """
    path = Path(tle_path)
    raw = read_tle_bytes(path)
    key = cache_key(raw, site, kw)
    directory = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"cannot create the cache directory: {exc.strerror}", path=directory
        ) from None
    target = directory / f"passes-{key}.h5"
    if target.is_dir():
        raise InputError("a pass-cache entry is a directory; remove it", path=target)
    if target.is_file():
        try:
            hit = PassCatalog.load(target)
        except InputError:
            hit = None  # unreadable, damaged, hostile or old: recompute below
        if hit is not None and hit.metadata.get("cache_key") == key:
            return hit
    from rsolc.geometry.tle import read_tles

    catalog = find_passes(read_tles(path), site, **kw)
    metadata = dict(catalog.metadata)
    metadata.update(
        tle_file=path.name, tle_file_sha256=hashlib.sha256(raw).hexdigest(), cache_key=key
    )
    catalog = dataclasses.replace(catalog, metadata=metadata)
    try:
        catalog.save(target)
    except OSError as exc:
        raise InputError(
            f"cannot write the pass cache: {exc.strerror or exc}", path=directory
        ) from None
    return catalog
