#!/usr/bin/env python3
"""Prebuild the pass catalogue of the shipped TLE history over the shipped site.

Runs :func:`rsolc.geometry.cache.cached_passes` on ``data/tle/cryosat2_2010_2022.tle``
(CryoSat-2, 2010-2022) and ``data/site_atlanta.toml`` with the default
thresholds (elevation >= 30 deg, Sun <= -12 deg, 1 s samples), printing
progress, so that later ``rsolc simulate`` runs find the catalogue in the
cache and repeat no astropy work. A second run is a cache hit and returns
at once.

Usage::

    .venv/bin/python scripts/build_pass_cache.py [--cache-dir DIR] [--tle FILE]
        [--site FILE] [--min-elevation DEG] [--max-sun-altitude DEG] [--quiet]

The cache directory defaults to ``$RSOLC_CACHE_DIR`` or ``~/.cache/rsolc``.
Exit status 2 with a one-line message on bad input.
"""

from __future__ import annotations

import argparse
import sys
import time
from datetime import datetime, timezone

from rsolc.errors import InputError
from rsolc.geometry.cache import cache_key, cached_passes, default_cache_dir
from rsolc.paths import DEFAULT_SITE, DEFAULT_TLE, data_path
from rsolc.radiometry.profiles import load_site


def _iso(t: float) -> str:
    return datetime.fromtimestamp(t, tz=timezone.utc).strftime("%Y-%m-%d")


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--tle", default=str(data_path(DEFAULT_TLE)), help="TLE history")
    parser.add_argument("--site", default=str(data_path(DEFAULT_SITE)), help="site profile")
    parser.add_argument("--cache-dir", default=None, help="cache directory")
    parser.add_argument("--min-elevation", type=float, default=30.0, help="degrees")
    parser.add_argument("--max-sun-altitude", type=float, default=-12.0, help="degrees")
    parser.add_argument("--quiet", action="store_true", help="no progress")
    args = parser.parse_args(argv)

    shown = [-1]

    def progress(fraction: float) -> None:
        percent = int(100 * fraction)
        if not args.quiet and percent >= shown[0] + 5:
            shown[0] = percent
            print(f"passes: {percent:3d}%", file=sys.stderr, flush=True)

    settings = {
        "min_elevation_deg": args.min_elevation,
        "max_sun_altitude_deg": args.max_sun_altitude,
    }
    started = time.perf_counter()
    try:
        site = load_site(args.site)
        with open(args.tle, "rb") as fh:
            key = cache_key(fh.read(), site, settings)
        catalog = cached_passes(
            args.tle, site, cache_dir=args.cache_dir, progress=progress, **settings
        )
    except InputError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    except OSError as exc:
        print(f"error: {args.tle}: {exc.strerror}", file=sys.stderr)
        return 2
    elapsed = time.perf_counter() - started
    directory = args.cache_dir or str(default_cache_dir())
    meta = catalog.metadata
    first = _iso(float(meta["start_unix"]))
    last = _iso(float(meta["end_unix"]))
    durations = catalog.durations_s()
    print(
        f"{catalog.n_passes} passes ({catalog.n_samples} samples, "
        f"{int((durations >= 120.0).sum())} of them >= 120 s) of {meta['tle_name'] or 'NORAD'} "
        f"{meta['norad_id']} over {meta['site_name']}, {first} to {last}; "
        f"{meta['n_passes_above']} runs above {meta['min_elevation_deg']} deg in windows with "
        f"a dark site, {meta['n_passes_dark']} of them dark for a while; {elapsed:.1f} s"
    )
    print(f"cache: {directory}/passes-{key}.h5")
    return 0


if __name__ == "__main__":
    sys.exit(main())
