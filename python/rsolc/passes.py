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
(:func:`rsolc.astro.configure_offline`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import inspect
import itertools
import json
import math
import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc._version import __version__
from rsolc.errors import InputError
from rsolc.fileio import atomic_output
from rsolc.profiles import Site
from rsolc.tle import DEFAULT_MAX_GAP_DAYS, Tle, check_coverage, nearest, select_object

__all__ = [
    "EARTH_RADIUS_KM",
    "FORMAT_VERSION",
    "PER_PASS_FIELDS",
    "SAMPLE_FIELDS",
    "SUN_RADIUS_KM",
    "PassCatalog",
    "cache_key",
    "cached_passes",
    "default_cache_dir",
    "find_passes",
    "illumination_fraction",
]

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: Version of the catalogue file format and of the algorithm (part of the cache key).
FORMAT_VERSION = 1
#: Equatorial radius of the (spherical) Earth of the shadow model, km (WGS84 a).
EARTH_RADIUS_KM = 6378.137
#: Nominal solar radius, km (IAU 2015 Resolution B3).
SUN_RADIUS_KM = 695700.0

#: Per-sample arrays of a catalogue, concatenated over passes.
SAMPLE_FIELDS = (
    "t_unix",
    "sun",
    "observer",
    "range_km",
    "elevation_deg",
    "azimuth_deg",
    "sun_altitude_deg",
    "illumination",
    "phase_angle_deg",
    "angular_rate_deg_s",
)
#: Per-pass arrays of a catalogue.
PER_PASS_FIELDS = ("tle_index", "tle_epoch_unix", "norad_id")

_MU_KM3_S2 = 398600.4418
_OMEGA_EARTH = 7.292115e-5  # rad/s
# Earth rotation angle rate: 2π · 1.00273781191135448 rad per UT1 day (IAU 2000).
_ERA_RATE_PER_DAY = 2.0 * math.pi * 1.00273781191135448
_DAY_S = 86400.0
_JD_UNIX_EPOCH = 2440587.5
_FRAME_STEP_S = 600.0
_MAX_WINDOW_S = 3600.0
_DARK_MARGIN_DEG = 0.05
_COARSE_CHUNK = 1 << 17
_FINE_BATCH = 1 << 18

Progress = Callable[[float], None]


# --------------------------------------------------------------------------- shadow model


def illumination_fraction(
    sat_km: ArrayLike,
    sun_km: ArrayLike,
    *,
    earth_radius_km: float = EARTH_RADIUS_KM,
    sun_radius_km: float = SUN_RADIUS_KM,
) -> F64:
    """Fraction of the solar disc visible from the satellite (conical shadow).

    The Earth is a sphere of radius ``earth_radius_km`` (no atmosphere, no
    oblateness) and the Sun a sphere of radius ``sun_radius_km``. Seen from
    the satellite the Sun is a disc of angular radius
    ``a = asin(R_sun / |s - r|)`` and the Earth one of ``b = asin(R_E / |r|)``,
    their centres ``c`` apart (angle between ``s - r`` and ``-r``). Then

    - ``c >= a + b``: no overlap, fraction 1 (sunlit);
    - ``c <= b - a``: the Sun is hidden, 0 (umbra);
    - ``c <= a - b``: the Earth is inside the solar disc (not for Earth
      orbits), ``1 - b²/a²`` (antumbra);
    - otherwise (penumbra) the overlap of two discs of radii ``a``, ``b`` at
      distance ``c`` (treated as plane circles, as in Montenbruck & Gill,
      *Satellite Orbits*, 2000, Sect. 3.4.2):
      ``x = (c² + a² - b²) / 2c``, ``y = sqrt(a² - x²)``,
      ``A = a² acos(x/a) + b² acos((c - x)/b) - c y``, fraction ``1 - A/(π a²)``.

    The solar disc is taken as uniformly bright (no limb darkening).

    Parameters
    ----------
    sat_km : array_like, shape (..., 3)
        Satellite position, geocentric, km (any frame).
    sun_km : array_like, shape (..., 3)
        Sun position, geocentric, km, in the same frame.
    earth_radius_km, sun_radius_km : float
        The two radii.

    Returns
    -------
    ndarray
        Visible fraction of the solar disc in [0, 1], shape (...).
    """
    r = np.asarray(sat_km, dtype=np.float64)
    s = np.asarray(sun_km, dtype=np.float64)
    to_sun = s - r
    d_sun = np.linalg.norm(to_sun, axis=-1)
    d_earth = np.linalg.norm(r, axis=-1)
    a = np.arcsin(np.clip(sun_radius_km / d_sun, 0.0, 1.0))
    b = np.arcsin(np.clip(earth_radius_km / np.maximum(d_earth, earth_radius_km), 0.0, 1.0))
    cos_c = -np.einsum("...i,...i->...", r, to_sun) / (d_earth * d_sun)
    c = np.arccos(np.clip(cos_c, -1.0, 1.0))
    out = np.ones(np.broadcast(a, b, c).shape, dtype=np.float64)
    a, b, c = np.broadcast_arrays(a, b, c)
    umbra = c <= b - a
    antumbra = (c <= a - b) & ~umbra
    partial = (c < a + b) & ~umbra & ~antumbra
    out[umbra] = 0.0
    out[antumbra] = 1.0 - (b[antumbra] / a[antumbra]) ** 2
    if np.any(partial):
        ap, bp, cp = a[partial], b[partial], c[partial]
        x = (cp**2 + ap**2 - bp**2) / (2.0 * cp)
        y = np.sqrt(np.maximum(ap**2 - x**2, 0.0))
        area = (
            ap**2 * np.arccos(np.clip(x / ap, -1.0, 1.0))
            + bp**2 * np.arccos(np.clip((cp - x) / bp, -1.0, 1.0))
            - cp * y
        )
        out[partial] = np.clip(1.0 - area / (math.pi * ap**2), 0.0, 1.0)
    return out


# --------------------------------------------------------------------------- the catalogue


def _as(a: ArrayLike, dtype: type[np.generic]) -> NDArray[Any]:
    return np.ascontiguousarray(np.asarray(a, dtype=dtype))


@dataclass(frozen=True, eq=False)
class PassCatalog:
    """Passes of one satellite over one site: per-sample arrays, concatenated.

    Pass ``i`` holds samples ``offsets[i]:offsets[i + 1]``. Times are Unix
    seconds (UTC); vectors are unit vectors in GCRS; angles in degrees.

    Attributes
    ----------
    t_unix : ndarray (S,)
        Sample times.
    sun, observer : ndarray (S, 3)
        Unit vectors from the satellite to the Sun and to the observer, GCRS.
    range_km : ndarray (S,)
        Distance from the observer to the satellite.
    elevation_deg, azimuth_deg : ndarray (S,)
        The satellite at the site (AltAz, no refraction; azimuth from north
        through east).
    sun_altitude_deg : ndarray (S,)
        The Sun's altitude at the site.
    illumination : ndarray (S,)
        Visible fraction of the solar disc from the satellite, [0, 1]
        (:func:`illumination_fraction`): 1 sunlit, 0 in the umbra.
    phase_angle_deg : ndarray (S,)
        Angle between ``sun`` and ``observer``.
    angular_rate_deg_s : ndarray (S,)
        Apparent angular rate of the satellite across the site's sky
        (Earth-fixed frame, what a tracking mount follows).
    offsets : ndarray (P + 1,) of int64
        Pass boundaries.
    tle_index : ndarray (P,) of int64
        Index of each pass's TLE in the epoch-sorted list.
    tle_epoch_unix : ndarray (P,)
        That TLE's epoch.
    norad_id : ndarray (P,) of int64
        Catalogue number.
    metadata : dict
        Site, thresholds, steps, TLE digests, versions and counts
        (str, int or float values).
    """

    t_unix: F64
    sun: F64
    observer: F64
    range_km: F64
    elevation_deg: F64
    azimuth_deg: F64
    sun_altitude_deg: F64
    illumination: F64
    phase_angle_deg: F64
    angular_rate_deg_s: F64
    offsets: I64
    tle_index: I64
    tle_epoch_unix: F64
    norad_id: I64
    metadata: Mapping[str, str | int | float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in (*SAMPLE_FIELDS, "tle_epoch_unix"):
            object.__setattr__(self, name, _as(getattr(self, name), np.float64))
        for name in ("offsets", "tle_index", "norad_id"):
            object.__setattr__(self, name, _as(getattr(self, name), np.int64))
        object.__setattr__(self, "metadata", dict(self.metadata))
        n = self.t_unix.shape[0]
        if self.t_unix.ndim != 1:
            raise ValueError("t_unix must be 1-D")
        for name in SAMPLE_FIELDS:
            shape = getattr(self, name).shape
            want = (n, 3) if name in ("sun", "observer") else (n,)
            if shape != want:
                raise ValueError(f"{name} has shape {shape}, expected {want}")
        p = self.offsets.shape[0] - 1
        if self.offsets.ndim != 1 or p < 0 or self.offsets[0] != 0 or self.offsets[-1] != n:
            raise ValueError("offsets must run from 0 to the number of samples")
        if np.any(np.diff(self.offsets) < 1):
            raise ValueError("offsets must increase (every pass has a sample)")
        for name in PER_PASS_FIELDS:
            if getattr(self, name).shape != (p,):
                raise ValueError(f"{name} must have one value per pass ({p})")

    @property
    def n_passes(self) -> int:
        """Number of passes."""
        return int(self.offsets.shape[0] - 1)

    @property
    def n_samples(self) -> int:
        """Number of samples, all passes together."""
        return int(self.t_unix.shape[0])

    def _slice(self, i: int) -> slice:
        if not -self.n_passes <= i < self.n_passes:
            raise IndexError(f"pass {i} out of range (catalogue has {self.n_passes})")
        i %= self.n_passes
        return slice(int(self.offsets[i]), int(self.offsets[i + 1]))

    def pass_arrays(self, i: int) -> dict[str, F64]:
        """The per-sample arrays of pass ``i`` (read-only views).

        Parameters
        ----------
        i : int
            Pass index (negative counts from the end).

        Returns
        -------
        dict
            One entry per name in :data:`SAMPLE_FIELDS`.
        """
        sl = self._slice(i)
        out: dict[str, F64] = {}
        for name in SAMPLE_FIELDS:
            view = getattr(self, name)[sl]
            view.flags.writeable = False
            out[name] = view
        return out

    def duration_s(self, i: int) -> float:
        """Time from the first to the last sample of pass ``i``, seconds."""
        sl = self._slice(i)
        return float(self.t_unix[sl.stop - 1] - self.t_unix[sl.start])

    def durations_s(self) -> F64:
        """:meth:`duration_s` of every pass."""
        if self.n_passes == 0:
            return np.zeros(0)
        return np.asarray(self.t_unix[self.offsets[1:] - 1] - self.t_unix[self.offsets[:-1]])

    def save(self, path: str | Path) -> Path:
        """Write the catalogue as HDF5, atomically.

        Layout: ``samples/<name>`` for :data:`SAMPLE_FIELDS`, ``passes/<name>``
        for :data:`PER_PASS_FIELDS`, ``offsets``; the metadata as attributes of
        the root (with ``format_version`` and ``kind = "rsolc pass catalogue"``).

        Parameters
        ----------
        path : str or Path
            The output file.

        Returns
        -------
        Path
            ``path``.
        """
        import h5py

        target = Path(path)
        with atomic_output(target) as tmp, h5py.File(tmp, "w") as f:
            f.attrs["kind"] = "rsolc pass catalogue"
            f.attrs["format_version"] = FORMAT_VERSION
            for key, value in self.metadata.items():
                f.attrs[f"meta/{key}"] = value
            for name in SAMPLE_FIELDS:
                f.create_dataset(f"samples/{name}", data=getattr(self, name))
            for name in PER_PASS_FIELDS:
                f.create_dataset(f"passes/{name}", data=getattr(self, name))
            f.create_dataset("offsets", data=self.offsets)
        return target

    @classmethod
    def load(cls, path: str | Path) -> PassCatalog:
        """Read a catalogue written by :meth:`save` (uses no astropy).

        Parameters
        ----------
        path : str or Path
            The HDF5 file.

        Returns
        -------
        PassCatalog

        Raises
        ------
        InputError
            The file cannot be read or is not a pass catalogue of this format.
        """
        import h5py

        p = Path(path)
        try:
            with h5py.File(p, "r") as f:
                if f.attrs.get("kind") != "rsolc pass catalogue":
                    raise InputError("not an rsolc pass catalogue", path=p)
                version = int(f.attrs.get("format_version", -1))
                if version != FORMAT_VERSION:
                    raise InputError(
                        f"pass catalogue format {version}, this rsolc reads "
                        f"{FORMAT_VERSION}; recompute it",
                        path=p,
                    )
                metadata: dict[str, str | int | float] = {}
                for key, value in f.attrs.items():
                    if key.startswith("meta/"):
                        metadata[key[5:]] = _attr_value(value)
                arrays: dict[str, Any] = {}
                for name in SAMPLE_FIELDS:
                    arrays[name] = f[f"samples/{name}"][()]
                for name in PER_PASS_FIELDS:
                    arrays[name] = f[f"passes/{name}"][()]
                arrays["offsets"] = f["offsets"][()]
        except OSError as exc:
            raise InputError(f"cannot read pass catalogue: {exc}", path=p) from None
        except KeyError as exc:
            raise InputError(f"pass catalogue lacks a dataset ({exc})", path=p) from None
        try:
            return cls(metadata=metadata, **arrays)
        except ValueError as exc:
            raise InputError(f"inconsistent pass catalogue: {exc}", path=p) from None


def _attr_value(value: Any) -> str | int | float:
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, (str, int, float)):
        return value
    return str(value)


# --------------------------------------------------------------------------- astropy helpers


def _site_location(site: Site) -> tuple[Any, F64]:
    """The site as an astropy EarthLocation (WGS84) and its ITRS position, km."""
    import astropy.units as u  # type: ignore[import-untyped, unused-ignore]
    from astropy.coordinates import EarthLocation  # type: ignore[import-untyped, unused-ignore]

    loc = EarthLocation.from_geodetic(
        lon=site.longitude_deg * u.deg, lat=site.latitude_deg * u.deg, height=site.height_m * u.m
    )
    xyz = np.array([loc.x.to_value(u.km), loc.y.to_value(u.km), loc.z.to_value(u.km)])
    return loc, xyz


def _times(t_unix: F64) -> Any:
    from astropy.time import Time  # type: ignore[import-untyped, unused-ignore]

    return Time(t_unix, format="unix", scale="utc")


def _teme_to_itrs(r_teme: F64, time: Any) -> F64:
    """TEME positions (n, 3) km → ITRS (n, 3) km (astropy; positions only)."""
    import astropy.units as u  # type: ignore[import-untyped, unused-ignore]
    from astropy.coordinates import (  # type: ignore[import-untyped, unused-ignore]
        ITRS,
        TEME,
        CartesianRepresentation,
    )

    teme = TEME(CartesianRepresentation(r_teme.T, unit=u.km, copy=False), obstime=time)
    itrs = teme.transform_to(ITRS(obstime=time))
    return np.ascontiguousarray(itrs.cartesian.xyz.to_value(u.km).T)


def _topocentric_altaz(topo_itrs: F64, time: Any, location: Any) -> tuple[F64, F64]:
    """Altitude and azimuth (deg) of topocentric ITRS vectors (n, 3) at ``location``."""
    import astropy.units as u  # type: ignore[import-untyped, unused-ignore]
    from astropy.coordinates import (  # type: ignore[import-untyped, unused-ignore]
        ITRS,
        AltAz,
        CartesianRepresentation,
    )

    topo = ITRS(
        CartesianRepresentation(topo_itrs.T, unit=u.km, copy=False),
        obstime=time,
        location=location,
    )
    aa = topo.transform_to(AltAz(obstime=time, location=location))
    return (
        np.asarray(aa.alt.to_value(u.deg), dtype=np.float64),
        np.asarray(aa.az.to_value(u.deg), dtype=np.float64),
    )


def _ut1(time: Any) -> tuple[F64, F64]:
    ut1 = time.ut1
    return np.asarray(ut1.jd1, dtype=np.float64), np.asarray(ut1.jd2, dtype=np.float64)


def _itrs_to_gcrs_matrices(time: Any) -> F64:
    """Rotation matrices (K, 3, 3) taking ITRS to GCRS at K times (astropy).

    For geocentric positions astropy's ITRS→GCRS is a rotation, so its
    matrix is the image of the three basis vectors.
    """
    import astropy.units as u  # type: ignore[import-untyped, unused-ignore]
    from astropy.coordinates import (  # type: ignore[import-untyped, unused-ignore]
        GCRS,
        ITRS,
        CartesianRepresentation,
    )

    k = len(time)
    rep_time = time[np.repeat(np.arange(k), 3)]
    basis = np.tile(np.eye(3), (k, 1))
    gcrs = ITRS(CartesianRepresentation(basis.T, unit=u.km), obstime=rep_time).transform_to(
        GCRS(obstime=rep_time)
    )
    images = gcrs.cartesian.xyz.to_value(u.km).T.reshape(k, 3, 3)
    return np.ascontiguousarray(images.transpose(0, 2, 1))  # column j = image of e_j


def _sun_gcrs(time: Any) -> F64:
    """Geocentric apparent Sun (astropy ``get_sun``), GCRS, km, shape (K, 3)."""
    import astropy.units as u  # type: ignore[import-untyped, unused-ignore]
    from astropy.coordinates import get_sun  # type: ignore[import-untyped, unused-ignore]

    return np.ascontiguousarray(get_sun(time).cartesian.xyz.to_value(u.km).T)


def _rotate_z(v: F64, angle: F64) -> F64:
    """Rotate vectors (n, 3) by ``angle`` (n,) rad about +z (active)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]])


def _unit(v: F64) -> F64:
    return np.asarray(v / np.linalg.norm(v, axis=-1, keepdims=True))


# --------------------------------------------------------------------------- propagation


def _jd_fr(t_unix: F64) -> tuple[F64, F64]:
    day = np.floor(t_unix / _DAY_S)
    return _JD_UNIX_EPOCH + day, (t_unix - day * _DAY_S) / _DAY_S


class _Propagator:
    """SGP4 for a list of TLEs, Satrec objects built on first use."""

    def __init__(self, tles: Sequence[Tle]) -> None:
        self.tles = tles
        self.epochs = np.array([t.epoch_unix for t in tles], dtype=np.float64)
        self._satrecs: dict[int, Any] = {}

    def satrec(self, i: int) -> Any:
        if i not in self._satrecs:
            self._satrecs[i] = self.tles[i].satrec()
        return self._satrecs[i]

    def teme(self, index: int, t_unix: F64) -> tuple[F64, NDArray[np.bool_]]:
        """TEME positions (n, 3) km from TLE ``index``, and which are valid."""
        jd, fr = _jd_fr(t_unix)
        err, r, _ = self.satrec(index).sgp4_array(jd, fr)
        r = np.asarray(r, dtype=np.float64)
        ok = (np.asarray(err) == 0) & np.all(np.isfinite(r), axis=1)
        return r, ok

    def teme_nearest(self, t_unix: F64) -> tuple[F64, NDArray[np.bool_]]:
        """TEME positions, each time from the TLE with the nearest epoch."""
        idx, _ = nearest(self.epochs, t_unix)
        r = np.empty((t_unix.size, 3))
        ok = np.empty(t_unix.size, dtype=bool)
        cuts = np.concatenate([[0], np.flatnonzero(np.diff(idx)) + 1, [t_unix.size]])
        for a, b in itertools.pairwise(cuts.tolist()):
            r[a:b], ok[a:b] = self.teme(int(idx[a]), t_unix[a:b])
        return r, ok

    def max_angular_rate(self, site_height_km: float) -> float:
        """Upper bound (rad/s) on the satellite's apparent angular rate at a site."""
        worst = 0.0
        for i in range(len(self.tles)):
            sat = self.satrec(i)
            n = float(sat.no_kozai) / 60.0  # rad/s
            e = min(float(sat.ecco), 0.99)
            a = (_MU_KM3_S2 / n**2) ** (1.0 / 3.0)
            perigee = a * (1.0 - e)
            v_perigee = math.sqrt(_MU_KM3_S2 * (2.0 / perigee - 1.0 / a))
            v_rel = v_perigee + _OMEGA_EARTH * a * (1.0 + e)  # Earth-fixed speed bound
            nearest_range = max(perigee - EARTH_RADIUS_KM - site_height_km - 25.0, 80.0)
            worst = max(worst, v_rel / nearest_range)
        return worst


# --------------------------------------------------------------------------- pass finding


@dataclass
class _Windows:
    """Candidate windows: fine-grid sample index ranges and their TLE."""

    first: I64  # first fine-grid index (inclusive)
    last: I64  # last fine-grid index (inclusive)
    tle: I64


def _coarse_windows(
    prop: _Propagator,
    start: float,
    end: float,
    coarse_step: float,
    step: float,
    threshold_deg: float,
    site_xyz: F64,
    location: Any,
    progress: Progress | None,
    weight: float,
) -> _Windows:
    # The grid runs to the first sample at or after ``end``, so that every
    # time in [start, end] is within half a step of a sample.
    n = math.ceil((end - start) / coarse_step - 1e-9) + 1
    flagged: list[I64] = []
    antipode = -site_xyz / np.linalg.norm(site_xyz) * 7000.0
    for a in range(0, n, _COARSE_CHUNK):
        k = np.arange(a, min(a + _COARSE_CHUNK, n), dtype=np.int64)
        t = np.asarray(start + k * coarse_step, dtype=np.float64)
        r, ok = prop.teme_nearest(t)
        r[~ok] = 0.0
        time = _times(t)
        itrs = _teme_to_itrs(r, time)
        itrs[~ok] = antipode  # far below the horizon
        alt, _ = _topocentric_altaz(itrs - site_xyz, time, location)
        flagged.append(k[(alt > threshold_deg) & ok])
        if progress is not None:
            progress(weight * min(a + _COARSE_CHUNK, n) / n)
    hits = np.concatenate(flagged) if flagged else np.zeros(0, dtype=np.int64)
    if hits.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return _Windows(empty, empty, empty)
    # Windows: each flagged coarse sample ± one coarse step, overlaps merged.
    breaks = np.flatnonzero(np.diff(hits) > 2) + 1
    run_first = hits[np.concatenate([[0], breaks])]
    run_last = hits[np.concatenate([breaks - 1, [hits.size - 1]])]
    t_first = np.maximum(start + (run_first - 1) * coarse_step, start)
    t_last = np.minimum(start + (run_last + 1) * coarse_step, end)
    first = np.ceil((t_first - start) / step - 1e-9).astype(np.int64)
    last = np.floor((t_last - start) / step + 1e-9).astype(np.int64)
    # Split windows longer than _MAX_WINDOW_S (not LEO) so each has one TLE.
    per = max(int(_MAX_WINDOW_S // step), 1)
    f_out: list[int] = []
    l_out: list[int] = []
    for f, last_i in zip(first.tolist(), last.tolist(), strict=True):
        for s in range(f, last_i + 1, per):
            f_out.append(s)
            l_out.append(min(s + per - 1, last_i))
    f_arr = np.array(f_out, dtype=np.int64)
    l_arr = np.array(l_out, dtype=np.int64)
    mid = start + 0.5 * (f_arr + l_arr) * step
    tle_idx, _ = nearest(prop.epochs, mid)
    return _Windows(f_arr, l_arr, tle_idx.astype(np.int64))


@dataclass
class _Segments:
    """Per-window frame grid: segments of at most _FRAME_STEP_S."""

    window_first_seg: I64  # (W + 1,) segment offsets per window
    t0: F64  # segment start time
    t1: F64  # segment end time
    matrix: F64  # (G, 3, 3) ITRS -> GCRS at the segment middle
    mid_ut1: tuple[F64, F64]
    sun0: F64  # Sun GCRS at t0
    sun1: F64  # Sun GCRS at t1


def _segments(windows: _Windows, start: float, step: float) -> _Segments:
    t_first = start + windows.first * step
    t_last = start + windows.last * step
    length = t_last - t_first
    n_seg = np.maximum(np.ceil(length / _FRAME_STEP_S - 1e-9), 1).astype(np.int64)
    offsets = np.concatenate([[0], np.cumsum(n_seg)]).astype(np.int64)
    w = np.repeat(np.arange(n_seg.size), n_seg)
    j = np.arange(offsets[-1]) - offsets[w]
    seg_len = length[w] / n_seg[w]
    t0 = t_first[w] + j * seg_len
    t1 = t0 + seg_len
    mid_time = _times(0.5 * (t0 + t1))
    matrix = _itrs_to_gcrs_matrices(mid_time) if t0.size else np.zeros((0, 3, 3))
    ends = _times(np.concatenate([t0, t1]))
    sun = _sun_gcrs(ends) if t0.size else np.zeros((0, 3))
    return _Segments(
        window_first_seg=offsets,
        t0=t0,
        t1=t1,
        matrix=matrix,
        mid_ut1=_ut1(mid_time),
        sun0=sun[: t0.size],
        sun1=sun[t0.size :],
    )


def _era_offset(time: Any, seg: I64, segs: _Segments) -> F64:
    """Earth rotation angle of each time minus that of its segment's middle, rad."""
    jd1, jd2 = _ut1(time)
    days = (jd1 - segs.mid_ut1[0][seg]) + (jd2 - segs.mid_ut1[1][seg])
    return np.asarray(_ERA_RATE_PER_DAY * days)


def _sun_at(t: F64, seg: I64, segs: _Segments) -> F64:
    span = segs.t1[seg] - segs.t0[seg]
    frac = np.where(span > 0, (t - segs.t0[seg]) / np.where(span > 0, span, 1.0), 0.5)
    return np.asarray(segs.sun0[seg] + frac[:, None] * (segs.sun1[seg] - segs.sun0[seg]))


def _dark_windows(
    segs: _Segments, site_xyz: F64, location: Any, max_sun_alt: float
) -> NDArray[np.bool_]:
    """Windows where the site may be dark (Sun altitude at segment ends)."""
    g = segs.t0.size
    if g == 0:
        return np.zeros(0, dtype=bool)
    seg = np.concatenate([np.arange(g), np.arange(g)])
    t = np.concatenate([segs.t0, segs.t1])
    sun = np.concatenate([segs.sun0, segs.sun1])
    time = _times(t)
    dtheta = _era_offset(time, seg, segs)
    sun_itrs = _rotate_z(np.einsum("kji,kj->ki", segs.matrix[seg], sun), -dtheta)
    alt, _ = _topocentric_altaz(sun_itrs - site_xyz, time, location)
    seg_min = np.minimum(alt[:g], alt[g:])
    off = segs.window_first_seg
    win_min = np.minimum.reduceat(seg_min, off[:-1]) if off.size > 1 else np.zeros(0)
    return np.asarray(win_min <= max_sun_alt + _DARK_MARGIN_DEG)


def _longest_run(mask: NDArray[np.bool_]) -> tuple[int, int] | None:
    """[start, stop) of the longest run of True (the first on a tie)."""
    if not mask.any():
        return None
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    starts, stops = edges[::2], edges[1::2]
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k])


@dataclass
class _Counts:
    windows: int = 0
    dark_windows: int = 0
    above: int = 0
    dark: int = 0
    kept: int = 0


def _fine_passes(
    prop: _Propagator,
    windows: _Windows,
    segs: _Segments,
    keep: NDArray[np.int64],
    start: float,
    step: float,
    min_el: float,
    max_sun_alt: float,
    min_duration: float,
    site_xyz: F64,
    location: Any,
    counts: _Counts,
    progress: Progress | None,
    progress_base: float,
) -> tuple[dict[str, list[F64]], list[int], list[int]]:
    out: dict[str, list[F64]] = {name: [] for name in SAMPLE_FIELDS}
    lengths: list[int] = []
    pass_tle: list[int] = []
    sizes = windows.last[keep] - windows.first[keep] + 1
    batch: list[int] = []
    total = int(sizes.sum()) or 1
    done = 0

    def run_batch(ws: list[int]) -> None:
        idx = np.array(ws, dtype=np.int64)
        n = windows.last[idx] - windows.first[idx] + 1
        w_of = np.repeat(np.arange(idx.size), n)
        k = np.concatenate(
            [
                np.arange(f, last + 1)
                for f, last in zip(windows.first[idx], windows.last[idx], strict=True)
            ]
        )
        t = start + k * step
        r = np.empty((t.size, 3))
        ok = np.empty(t.size, dtype=bool)
        bounds = np.concatenate([[0], np.cumsum(n)])
        for j, wi in enumerate(idx):
            a, b = int(bounds[j]), int(bounds[j + 1])
            r[a:b], ok[a:b] = prop.teme(int(windows.tle[wi]), t[a:b])
        r[~ok] = 0.0
        time = _times(t)
        sat = _teme_to_itrs(r, time)
        sat[~ok] = -site_xyz / np.linalg.norm(site_xyz) * 7000.0
        topo = sat - site_xyz
        el, az = _topocentric_altaz(topo, time, location)
        # Segment of each sample and the frames there.
        seg_first = segs.window_first_seg[idx][w_of]
        seg_count = segs.window_first_seg[idx + 1][w_of] - seg_first
        span = segs.t1[seg_first + seg_count - 1] - segs.t0[seg_first]
        rel = np.where(span > 0, (t - segs.t0[seg_first]) / np.where(span > 0, span, 1.0), 0.0)
        seg = seg_first + np.minimum((rel * seg_count).astype(np.int64), seg_count - 1)
        dtheta = _era_offset(time, seg, segs)
        sun_gcrs = _sun_at(t, seg, segs)
        sun_itrs = _rotate_z(np.einsum("kji,kj->ki", segs.matrix[seg], sun_gcrs), -dtheta)
        sun_alt, _ = _topocentric_altaz(sun_itrs - site_xyz, time, location)
        illum = illumination_fraction(sat, sun_itrs)
        above_all = (el >= min_el) & ok
        for j, wi in enumerate(idx):
            a, b = int(bounds[j]), int(bounds[j + 1])
            above = above_all[a:b]
            if not above.any():
                continue
            padded = np.concatenate([[False], above, [False]])
            edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
            for s0, s1 in zip(edges[::2], edges[1::2], strict=True):
                counts.above += 1
                lo, hi = a + int(s0), a + int(s1)
                run = _longest_run(sun_alt[lo:hi] <= max_sun_alt)
                if run is None:
                    continue
                counts.dark += 1
                lo, hi = lo + run[0], lo + run[1]
                if hi - lo < 2 or t[hi - 1] - t[lo] < min_duration:
                    continue
                if not np.any(illum[lo:hi] > 0.0):
                    continue
                counts.kept += 1
                sl = slice(lo, hi)
                rot = segs.matrix[seg[sl]]
                sat_g = np.einsum("kij,kj->ki", rot, _rotate_z(sat[sl], dtheta[sl]))
                site_g = np.einsum(
                    "kij,kj->ki",
                    rot,
                    _rotate_z(np.broadcast_to(site_xyz, (hi - lo, 3)), dtheta[sl]),
                )
                sun_u = _unit(sun_gcrs[sl] - sat_g)
                obs_u = _unit(site_g - sat_g)
                rng = np.linalg.norm(topo[sl], axis=1)
                u_topo = topo[sl] / rng[:, None]
                du = np.gradient(u_topo, t[sl], axis=0, edge_order=2 if hi - lo > 2 else 1)
                cos_phase = np.clip(np.einsum("ki,ki->k", sun_u, obs_u), -1.0, 1.0)
                out["t_unix"].append(t[sl])
                out["sun"].append(sun_u)
                out["observer"].append(obs_u)
                out["range_km"].append(rng)
                out["elevation_deg"].append(el[sl])
                out["azimuth_deg"].append(az[sl])
                out["sun_altitude_deg"].append(sun_alt[sl])
                out["illumination"].append(illum[sl])
                out["phase_angle_deg"].append(np.degrees(np.arccos(cos_phase)))
                out["angular_rate_deg_s"].append(np.degrees(np.linalg.norm(du, axis=1)))
                lengths.append(hi - lo)
                pass_tle.append(int(windows.tle[wi]))

    size = 0
    for wi, n_w in zip(keep.tolist(), sizes.tolist(), strict=True):
        batch.append(wi)
        size += n_w
        if size >= _FINE_BATCH:
            run_batch(batch)
            done += size
            batch, size = [], 0
            if progress is not None:
                progress(progress_base + (1.0 - progress_base) * done / total)
    if batch:
        run_batch(batch)
    return out, lengths, pass_tle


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
        The object's TLE history (:func:`rsolc.tle.read_tles`); sorted by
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
    from rsolc.astro import (
        astropy_errors,
        check_iers_coverage,
        configure_offline,
        iers_data_version,
    )

    configure_offline()
    chosen = sorted(select_object(tles, norad_id), key=lambda t: t.epoch_unix)
    source = chosen[0].source or None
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
    check_coverage(chosen, start, end, max_gap_days=max_gap)
    check_iers_coverage(start, end, source)

    prop = _Propagator(chosen)
    counts = _Counts()
    with astropy_errors(source):
        location, site_xyz = _site_location(site)
        omega = prop.max_angular_rate(site.height_m / 1000.0)
        threshold = min_el - math.degrees(omega * coarse / 2.0)
        windows = _coarse_windows(
            prop, start, end, coarse, step, threshold, site_xyz, location, progress, 0.5
        )
        counts.windows = int(windows.first.size)
        segs = _segments(windows, start, step)
        dark = _dark_windows(segs, site_xyz, location, max_sun)
        counts.dark_windows = int(dark.sum())
        if progress is not None:
            progress(0.55)
        arrays, lengths, pass_tle = _fine_passes(
            prop,
            windows,
            segs,
            np.flatnonzero(dark).astype(np.int64),
            start,
            step,
            min_el,
            max_sun,
            min_dur,
            site_xyz,
            location,
            counts,
            progress,
            0.55,
        )
    if progress is not None:
        progress(1.0)

    import astropy  # type: ignore[import-untyped, unused-ignore]
    import sgp4

    def cat(name: str) -> F64:
        parts = arrays[name]
        if parts:
            return np.concatenate(parts)
        return np.zeros((0, 3) if name in ("sun", "observer") else (0,))

    tle_index = np.array(pass_tle, dtype=np.int64)
    epochs = np.array([t.epoch_unix for t in chosen], dtype=np.float64)
    metadata: dict[str, str | int | float] = {
        "site_name": site.name,
        "site_latitude_deg": site.latitude_deg,
        "site_longitude_deg": site.longitude_deg,
        "site_height_m": site.height_m,
        "min_elevation_deg": min_el,
        "max_sun_altitude_deg": max_sun,
        "step_s": step,
        "coarse_step_s": coarse,
        "min_duration_s": min_dur,
        "max_gap_days": max_gap,
        "start_unix": start,
        "end_unix": end,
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
    return PassCatalog(
        **{name: cat(name) for name in SAMPLE_FIELDS},
        offsets=np.concatenate([[0], np.cumsum(lengths, dtype=np.int64)]).astype(np.int64),
        tle_index=tle_index,
        tle_epoch_unix=epochs[tle_index] if tle_index.size else np.zeros(0),
        norad_id=np.full(tle_index.size, chosen[0].norad_id, dtype=np.int64),
        metadata=metadata,
    )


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
    try:
        raw = path.read_bytes()
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror}", path=path) from None
    key = cache_key(raw, site, kw)
    directory = Path(cache_dir).expanduser() if cache_dir is not None else default_cache_dir()
    try:
        directory.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise InputError(
            f"cannot create the cache directory: {exc.strerror}", path=directory
        ) from None
    target = directory / f"passes-{key}.h5"
    if target.is_file():
        try:
            hit = PassCatalog.load(target)
        except InputError:
            hit = None  # unreadable or old: recompute below
        if hit is not None and hit.metadata.get("cache_key") == key:
            return hit
    from rsolc.tle import read_tles

    catalog = find_passes(read_tles(path), site, **kw)
    metadata = dict(catalog.metadata)
    metadata.update(
        tle_file=path.name, tle_file_sha256=hashlib.sha256(raw).hexdigest(), cache_key=key
    )
    catalog = dataclasses.replace(catalog, metadata=metadata)
    catalog.save(target)
    return catalog
