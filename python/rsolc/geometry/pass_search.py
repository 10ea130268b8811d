"""Visible passes of a satellite over a site, from a TLE history (paper Sect. 4.2).

A *pass* here is a stretch of time in which the satellite is above
``min_elevation_deg`` at the site, the site is dark (the Sun's altitude
there at most ``max_sun_altitude_deg``) and the satellite is sunlit for at
least part of it, so that a ground telescope can record its light curve.

How passes are found (:func:`find_passes`)
------------------------------------------
1. **Coarse scan.** The satellite is propagated with SGP4 (:mod:`sgp4`,
   vectorised ``Satrec.sgp4_array``; every time from the TLE whose epoch is
   nearest) every ``coarse_step_s`` over the whole interval, converted from
   TEME to ITRS with astropy and to topocentric AltAz at the site (astropy's
   fast path: topocentric ITRS with ``location=site``). Samples above
   ``min_elevation_deg - ω_max·coarse_step_s/2`` (ω_max: an upper bound on
   the apparent angular rate, from the orbit's perigee height and speed)
   mark candidate windows, padded by one coarse step on each side. Since the
   line of sight cannot turn faster than ω_max, no pass reaching the
   threshold is missed, however short.
2. **Frames and the Sun per window.** Each window (one TLE: the one whose
   epoch is nearest the window's middle) is cut into segments of at most
   ``frame_step_s`` (600 s). For each segment astropy gives the
   ITRS→GCRS rotation at its middle and the Sun (``get_sun``, GCRS) at its
   ends. Within a segment the rotation is that matrix times the Earth's
   rotation by the ERA difference (from UT1), the Sun is interpolated
   linearly: both errors are below a metre (checked against astropy in
   the tests). Windows where the site is not dark at any segment end (with a
   0.05° margin for the curvature of the Sun's altitude) are dropped.
3. **Fine sampling.** The remaining windows are sampled every ``step_s``
   (on a grid ``start + k·step_s``): SGP4, TEME→ITRS and topocentric AltAz
   with astropy as above; the Sun's altitude at the site from the Sun's
   topocentric ITRS position (astropy AltAz, no refraction);
   :func:`illumination_fraction` for the Earth's shadow.
4. **Selection.** Each contiguous run above ``min_elevation_deg`` is one
   pass. *The pass is trimmed to its dark part*: its samples with the Sun
   at or below ``max_sun_altitude_deg`` (the longest contiguous such stretch
   if, unusually, there are several), so every stored sample has a dark
   site. The trimmed pass is kept if it has at least two samples, lasts at
   least ``min_duration_s``, and the satellite is at least partly sunlit
   (illumination > 0) at one sample or more; samples in the Earth's shadow
   are kept (illumination 0), so a pass can run into or out of eclipse.

Per sample a :class:`PassCatalog` stores the time, unit vectors from the
satellite to the Sun and to the observer in GCRS (inertial), the range,
elevation and azimuth (astropy AltAz: azimuth from north through east), the
Sun's altitude at the site, the illumination, the phase angle and the
apparent angular rate. :func:`cached_passes` computes a catalogue once per
input and reuses it from an HDF5 cache; reading it back uses no astropy.

Nothing reaches the network: astropy runs from its bundled IERS tables
(:func:`rsolc.geometry.astro.configure_offline`).
"""

from __future__ import annotations

import hashlib
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc._version import __version__
from rsolc.errors import InputError
from rsolc.geometry.catalog import FORMAT_VERSION, SAMPLE_FIELDS, VECTOR_FIELDS, PassCatalog
from rsolc.geometry.frames import (
    astropy_times,
    rotate_z,
    site_location,
    teme_to_itrs,
    topocentric_altaz,
    unit_rows,
)
from rsolc.geometry.pass_windows import (
    Progress,
    Segments,
    Windows,
    coarse_windows,
    dark_windows,
    era_offset,
    longest_run,
    segments,
    sun_at,
)
from rsolc.geometry.propagation import Propagator
from rsolc.geometry.shadow import illumination_fraction
from rsolc.geometry.tle import DEFAULT_MAX_GAP_DAYS, Tle, check_coverage, select_object
from rsolc.radiometry.profiles import Site

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

_FINE_BATCH = 1 << 18


@dataclass
class _Counts:
    windows: int = 0
    dark_windows: int = 0
    above: int = 0
    dark: int = 0
    kept: int = 0


@dataclass(frozen=True)
class _Settings:
    """The validated settings of :func:`find_passes` (degrees, seconds, days)."""

    min_el: float
    max_sun: float
    step: float
    coarse: float
    min_dur: float
    max_gap: float
    start: float
    end: float


def _check_settings(
    chosen: Sequence[Tle],
    source: str | None,
    *,
    start_unix: float | None,
    end_unix: float | None,
    min_elevation_deg: float,
    max_sun_altitude_deg: float,
    step_s: float,
    coarse_step_s: float,
    min_duration_s: float,
    max_gap_days: float,
) -> _Settings:
    """The settings, checked one by one in this order; the interval defaults to the TLEs'."""
    min_el = _check_float(
        "min_elevation_deg", min_elevation_deg, 0.0, 90.0, open_lo=True, open_hi=True
    )
    max_sun = _check_float("max_sun_altitude_deg", max_sun_altitude_deg, -90.0, 90.0)
    step = _check_float("step_s", step_s, 0.0, 3600.0, open_lo=True)
    coarse = _check_float("coarse_step_s", coarse_step_s, step, 3600.0)
    min_dur = _check_float("min_duration_s", min_duration_s, 0.0, math.inf, open_hi=True)
    max_gap = _check_float("max_gap_days", max_gap_days, 0.0, math.inf, open_lo=True, open_hi=True)
    start = chosen[0].epoch_unix if start_unix is None else float(start_unix)
    end = chosen[-1].epoch_unix if end_unix is None else float(end_unix)
    if not (math.isfinite(start) and math.isfinite(end)) or end <= start:
        raise InputError(
            f"empty search interval: start {start} is not before end {end} (Unix seconds)",
            path=source,
        )
    return _Settings(min_el, max_sun, step, coarse, min_dur, max_gap, start, end)


@dataclass(frozen=True)
class _FineSearch:
    """What the fine sampling of the candidate windows works from."""

    prop: Propagator
    windows: Windows
    segs: Segments
    settings: _Settings
    site_xyz: F64
    location: Any


@dataclass
class _Found:
    """The kept passes in time order: per-field parts, lengths and TLE indices."""

    parts: dict[str, list[F64]] = field(
        default_factory=lambda: {name: [] for name in SAMPLE_FIELDS}
    )
    lengths: list[int] = field(default_factory=list)
    tle: list[int] = field(default_factory=list)

    def add(self, fields: dict[str, F64], length: int, tle: int) -> None:
        for name, value in fields.items():
            self.parts[name].append(value)
        self.lengths.append(length)
        self.tle.append(tle)

    def concatenated(self, name: str) -> F64:
        """All passes' samples of one field (an empty array of its shape if none)."""
        parts = self.parts[name]
        if parts:
            return np.concatenate(parts)
        return np.zeros((0, 3) if name in VECTOR_FIELDS else (0,))


@dataclass
class _BatchSamples:
    """The fine samples of a batch of windows, with the geometry at each."""

    t: F64
    bounds: I64  # (windows + 1,) sample offsets per window of the batch
    ok: NDArray[np.bool_]  # SGP4 succeeded
    sat: F64  # ITRS
    topo: F64  # topocentric ITRS, site to satellite
    el: F64
    az: F64
    seg: I64  # frame segment of each sample
    dtheta: F64  # Earth rotation angle relative to the segment's middle
    sun_gcrs: F64
    sun_alt: F64
    illum: F64


def _propagate_windows(
    prop: Propagator, windows: Windows, idx: I64, t: F64, bounds: I64
) -> tuple[F64, NDArray[np.bool_]]:
    """TEME positions of the samples, each window from its own TLE (0 where SGP4 fails)."""
    r = np.empty((t.size, 3))
    ok = np.empty(t.size, dtype=bool)
    for j, wi in enumerate(idx):
        a, b = int(bounds[j]), int(bounds[j + 1])
        r[a:b], ok[a:b] = prop.teme(int(windows.tle[wi]), t[a:b])
    r[~ok] = 0.0
    return r, ok


def _segment_of(segs: Segments, idx: I64, w_of: I64, t: F64) -> I64:
    """The frame segment of each sample (``w_of``: its window within ``idx``)."""
    seg_first = segs.window_first_seg[idx][w_of]
    seg_count = segs.window_first_seg[idx + 1][w_of] - seg_first
    span = segs.t1[seg_first + seg_count - 1] - segs.t0[seg_first]
    rel = np.where(span > 0, (t - segs.t0[seg_first]) / np.where(span > 0, span, 1.0), 0.0)
    return np.asarray(seg_first + np.minimum((rel * seg_count).astype(np.int64), seg_count - 1))


def _sample_batch(search: _FineSearch, idx: I64) -> _BatchSamples:
    """SGP4, the satellite's AltAz, the Sun and the shadow at every sample of the windows."""
    windows, segs, site_xyz = search.windows, search.segs, search.site_xyz
    n = windows.last[idx] - windows.first[idx] + 1
    w_of = np.repeat(np.arange(idx.size), n)
    k = np.concatenate(
        [
            np.arange(f, last + 1)
            for f, last in zip(windows.first[idx], windows.last[idx], strict=True)
        ]
    )
    t = search.settings.start + k * search.settings.step
    bounds = np.concatenate([[0], np.cumsum(n)])
    r, ok = _propagate_windows(search.prop, windows, idx, t, bounds)
    time = astropy_times(t)
    sat = teme_to_itrs(r, time)
    sat[~ok] = -site_xyz / np.linalg.norm(site_xyz) * 7000.0
    topo = sat - site_xyz
    el, az = topocentric_altaz(topo, time, search.location)
    seg = _segment_of(segs, idx, w_of, t)
    dtheta = era_offset(time, seg, segs)
    sun_g = sun_at(t, seg, segs)
    sun_itrs = rotate_z(np.einsum("kji,kj->ki", segs.matrix[seg], sun_g), -dtheta)
    sun_alt, _ = topocentric_altaz(sun_itrs - site_xyz, time, search.location)
    illum = illumination_fraction(sat, sun_itrs)
    return _BatchSamples(
        t=t,
        bounds=bounds,
        ok=ok,
        sat=sat,
        topo=topo,
        el=el,
        az=az,
        seg=seg,
        dtheta=dtheta,
        sun_gcrs=sun_g,
        sun_alt=sun_alt,
        illum=illum,
    )


def _kept_runs(
    above: NDArray[np.bool_], a: int, s: _BatchSamples, settings: _Settings, counts: _Counts
) -> list[tuple[int, int]]:
    """[lo, hi) in the batch of each kept pass of one window (its samples from ``a``).

    Each run above the elevation threshold is trimmed to its longest dark
    stretch and kept if long enough and partly sunlit; ``counts`` is updated.
    """
    kept: list[tuple[int, int]] = []
    padded = np.concatenate([[False], above, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    for s0, s1 in zip(edges[::2], edges[1::2], strict=True):
        counts.above += 1
        lo, hi = a + int(s0), a + int(s1)
        run = longest_run(s.sun_alt[lo:hi] <= settings.max_sun)
        if run is None:
            continue
        counts.dark += 1
        lo, hi = lo + run[0], lo + run[1]
        if hi - lo < 2 or s.t[hi - 1] - s.t[lo] < settings.min_dur:
            continue
        if not np.any(s.illum[lo:hi] > 0.0):
            continue
        counts.kept += 1
        kept.append((lo, hi))
    return kept


def _pass_fields(
    s: _BatchSamples, lo: int, hi: int, segs: Segments, site_xyz: F64
) -> dict[str, F64]:
    """The stored per-sample fields (:data:`SAMPLE_FIELDS`) of the pass [lo, hi)."""
    sl = slice(lo, hi)
    rot = segs.matrix[s.seg[sl]]
    sat_g = np.einsum("kij,kj->ki", rot, rotate_z(s.sat[sl], s.dtheta[sl]))
    site_g = np.einsum(
        "kij,kj->ki",
        rot,
        rotate_z(np.broadcast_to(site_xyz, (hi - lo, 3)), s.dtheta[sl]),
    )
    to_sun = s.sun_gcrs[sl] - sat_g
    sun_u = unit_rows(to_sun)
    obs_u = unit_rows(site_g - sat_g)
    rng = np.linalg.norm(s.topo[sl], axis=1)
    u_topo = s.topo[sl] / rng[:, None]
    du = np.gradient(u_topo, s.t[sl], axis=0, edge_order=2 if hi - lo > 2 else 1)
    cos_phase = np.clip(np.einsum("ki,ki->k", sun_u, obs_u), -1.0, 1.0)
    return {
        "t_unix": s.t[sl],
        "sun": sun_u,
        "observer": obs_u,
        "range_km": rng,
        "elevation_deg": s.el[sl],
        "azimuth_deg": s.az[sl],
        "sun_altitude_deg": s.sun_alt[sl],
        "illumination": s.illum[sl],
        "phase_angle_deg": np.degrees(np.arccos(cos_phase)),
        "angular_rate_deg_s": np.degrees(np.linalg.norm(du, axis=1)),
        "position_km": sat_g,
        "sun_distance_km": np.linalg.norm(to_sun, axis=1),
    }


def _run_batch(search: _FineSearch, ws: list[int], counts: _Counts, found: _Found) -> None:
    """Sample a batch of windows and add its kept passes to ``found``."""
    idx = np.array(ws, dtype=np.int64)
    s = _sample_batch(search, idx)
    above_all = (s.el >= search.settings.min_el) & s.ok
    for j, wi in enumerate(idx):
        a, b = int(s.bounds[j]), int(s.bounds[j + 1])
        above = above_all[a:b]
        if not above.any():
            continue
        for lo, hi in _kept_runs(above, a, s, search.settings, counts):
            fields = _pass_fields(s, lo, hi, search.segs, search.site_xyz)
            found.add(fields, hi - lo, int(search.windows.tle[wi]))


def _fine_passes(
    search: _FineSearch,
    keep: NDArray[np.int64],
    counts: _Counts,
    progress: Progress | None,
    progress_base: float,
) -> _Found:
    """The passes in windows ``keep``, sampled in batches of about _FINE_BATCH samples."""
    found = _Found()
    windows = search.windows
    sizes = windows.last[keep] - windows.first[keep] + 1
    batch: list[int] = []
    total = int(sizes.sum()) or 1
    done = 0
    size = 0
    for wi, n_w in zip(keep.tolist(), sizes.tolist(), strict=True):
        batch.append(wi)
        size += n_w
        if size >= _FINE_BATCH:
            _run_batch(search, batch, counts, found)
            done += size
            batch, size = [], 0
            if progress is not None:
                progress(progress_base + (1.0 - progress_base) * done / total)
    if batch:
        _run_batch(search, batch, counts, found)
    return found


def _search(
    chosen: Sequence[Tle],
    site: Site,
    settings: _Settings,
    source: str | None,
    progress: Progress | None,
) -> tuple[_Found, _Counts]:
    """Steps 1 to 4 of the module docstring: the kept passes and the counts."""
    from rsolc.geometry.astro import astropy_errors

    prop = Propagator(chosen)
    counts = _Counts()
    with astropy_errors(source):
        location, site_xyz = site_location(site)
        omega = prop.max_angular_rate(site.height_m / 1000.0)
        threshold = settings.min_el - math.degrees(omega * settings.coarse / 2.0)
        windows = coarse_windows(
            prop,
            settings.start,
            settings.end,
            settings.coarse,
            settings.step,
            threshold,
            site_xyz,
            location,
            progress,
            0.5,
        )
        counts.windows = int(windows.first.size)
        segs = segments(windows, settings.start, settings.step)
        dark = dark_windows(segs, site_xyz, location, settings.max_sun)
        counts.dark_windows = int(dark.sum())
        if progress is not None:
            progress(0.55)
        search = _FineSearch(prop, windows, segs, settings, site_xyz, location)
        found = _fine_passes(search, np.flatnonzero(dark).astype(np.int64), counts, progress, 0.55)
    if progress is not None:
        progress(1.0)
    return found, counts


def _tle_digest(tles: Sequence[Tle]) -> str:
    h = hashlib.sha256()
    for t in tles:
        h.update(f"{t.line1}\n{t.line2}\n".encode("ascii"))
    return h.hexdigest()


def _check_float(
    name: str, value: float, lo: float, hi: float, *, open_lo: bool = False, open_hi: bool = False
) -> float:
    v = float(value)
    bad_lo = v <= lo if open_lo else v < lo
    bad_hi = v >= hi if open_hi else v > hi
    if not math.isfinite(v) or bad_lo or bad_hi:
        left = "(" if open_lo else "["
        right = ")" if open_hi else "]"
        raise InputError(f"{name} must be in {left}{lo:g}, {hi:g}{right}, got {value!r}")
    return v


def _metadata(
    chosen: Sequence[Tle], site: Site, settings: _Settings, counts: _Counts
) -> dict[str, str | int | float]:
    """The catalogue's metadata: settings, TLEs, counts and software versions."""
    import astropy  # type: ignore[import-untyped, unused-ignore]
    import sgp4

    from rsolc.geometry.astro import iers_data_version

    return {
        "site_name": site.name,
        "site_latitude_deg": site.latitude_deg,
        "site_longitude_deg": site.longitude_deg,
        "site_height_m": site.height_m,
        "min_elevation_deg": settings.min_el,
        "max_sun_altitude_deg": settings.max_sun,
        "step_s": settings.step,
        "coarse_step_s": settings.coarse,
        "min_duration_s": settings.min_dur,
        "max_gap_days": settings.max_gap,
        "start_unix": settings.start,
        "end_unix": settings.end,
        "norad_id": chosen[0].norad_id,
        "tle_name": chosen[0].name or "",
        "tle_source": chosen[0].source,
        "n_tles": len(chosen),
        "tle_sets_sha256": _tle_digest(chosen),
        "tle_file_sha256": "",
        "frame": "GCRS",
        "sun": "astropy get_sun (apparent, geocentric), GCRS",
        "shadow_model": "conical, penumbra; spherical Earth R=6378.137 km, Sun R=695700 km",
        "pass_rule": "above min elevation, trimmed to dark site, partly sunlit",
        "n_windows": counts.windows,
        "n_dark_windows": counts.dark_windows,
        "n_passes_above": counts.above,
        "n_passes_dark": counts.dark,
        "n_passes": counts.kept,
        "rsolc_version": __version__,
        "astropy_version": str(astropy.__version__),
        "sgp4_version": str(sgp4.__version__),
        "iers_data_version": iers_data_version(),
        "format_version": FORMAT_VERSION,
        "created_utc": datetime.now(timezone.utc).strftime("%Y-%m-%dT%H:%M:%SZ"),
    }


def _catalog(
    chosen: Sequence[Tle], site: Site, settings: _Settings, counts: _Counts, found: _Found
) -> PassCatalog:
    tle_index = np.array(found.tle, dtype=np.int64)
    epochs = np.array([t.epoch_unix for t in chosen], dtype=np.float64)
    return PassCatalog(
        **{name: found.concatenated(name) for name in SAMPLE_FIELDS},
        offsets=np.concatenate([[0], np.cumsum(found.lengths, dtype=np.int64)]).astype(np.int64),
        tle_index=tle_index,
        tle_epoch_unix=epochs[tle_index] if tle_index.size else np.zeros(0),
        norad_id=np.full(tle_index.size, chosen[0].norad_id, dtype=np.int64),
        metadata=_metadata(chosen, site, settings, counts),
    )


def find_passes(
    tles: Sequence[Tle],
    site: Site,
    *,
    start_unix: float | None = None,
    end_unix: float | None = None,
    min_elevation_deg: float = 30.0,
    max_sun_altitude_deg: float = -12.0,
    step_s: float = 1.0,
    coarse_step_s: float = 30.0,
    min_duration_s: float = 0.0,
    max_gap_days: float = DEFAULT_MAX_GAP_DAYS,
    norad_id: int | None = None,
    progress: Progress | None = None,
) -> PassCatalog:
    """Find the visible, sunlit passes of one satellite over a dark site.

    See the module docstring for the method; every time is propagated from
    one TLE per pass, the one whose epoch is nearest the pass.

    Parameters
    ----------
    tles : sequence of Tle
        The object's TLE history (:func:`rsolc.geometry.tle.read_tles`); sorted by
        epoch here if it is not.
    site : Site
        The observing site (geodetic WGS84 latitude, longitude, height).
    start_unix, end_unix : float, optional
        The interval searched, Unix seconds (default: first to last epoch).
        Samples lie in it; a pass crossing an end is cut there.
    min_elevation_deg : float
        Lowest elevation of a sample, degrees, in (0, 90).
    max_sun_altitude_deg : float
        Highest altitude of the Sun at the site (the site is dark), degrees.
    step_s : float
        Sampling step of the passes, seconds.
    coarse_step_s : float
        Step of the coarse scan, seconds (>= ``step_s``; a larger step only
        widens the candidate windows, it misses no pass).
    min_duration_s : float
        Shortest kept (trimmed) pass, seconds.
    max_gap_days : float
        Largest accepted distance from a requested time to the nearest TLE
        epoch, days.
    norad_id : int, optional
        Which object, when ``tles`` holds several.
    progress : callable, optional
        Called with the fraction done, in [0, 1].

    Returns
    -------
    PassCatalog
        The passes in time order; ``metadata`` holds the settings, TLE and
        software versions and counts: ``n_windows`` (candidate windows of
        the coarse scan), ``n_dark_windows`` (of those, where the site may be
        dark), ``n_passes_above`` (runs above the elevation threshold in the
        dark windows), ``n_passes_dark`` (of those, with a dark part),
        ``n_passes`` (kept).

    Raises
    ------
    InputError
        Bad settings, an empty interval, a requested time more than
        ``max_gap_days`` from every epoch, or times astropy cannot handle.
    """
    from rsolc.geometry.astro import check_iers_coverage, configure_offline

    configure_offline()
    chosen = sorted(select_object(tles, norad_id), key=lambda t: t.epoch_unix)
    source = chosen[0].source or None
    settings = _check_settings(
        chosen,
        source,
        start_unix=start_unix,
        end_unix=end_unix,
        min_elevation_deg=min_elevation_deg,
        max_sun_altitude_deg=max_sun_altitude_deg,
        step_s=step_s,
        coarse_step_s=coarse_step_s,
        min_duration_s=min_duration_s,
        max_gap_days=max_gap_days,
    )
    check_coverage(chosen, settings.start, settings.end, max_gap_days=settings.max_gap)
    check_iers_coverage(settings.start, settings.end, source)
    found, counts = _search(chosen, site, settings, source, progress)
    return _catalog(chosen, site, settings, counts, found)
