"""Frames through astropy: the site, TEME -> ITRS -> AltAz, ITRS -> GCRS, the Sun.

astropy is imported inside the functions."""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.radiometry.profiles import Site

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

# --------------------------------------------------------------------------- astropy helpers


def site_location(site: Site) -> tuple[Any, F64]:
    """The site as an astropy EarthLocation (WGS84) and its ITRS position, km."""
    import astropy.units as u  # type: ignore[import-untyped, unused-ignore]
    from astropy.coordinates import EarthLocation  # type: ignore[import-untyped, unused-ignore]

    loc = EarthLocation.from_geodetic(
        lon=site.longitude_deg * u.deg, lat=site.latitude_deg * u.deg, height=site.height_m * u.m
    )
    xyz = np.array([loc.x.to_value(u.km), loc.y.to_value(u.km), loc.z.to_value(u.km)])
    return loc, xyz


def astropy_times(t_unix: F64) -> Any:
    from astropy.time import Time  # type: ignore[import-untyped, unused-ignore]

    return Time(t_unix, format="unix", scale="utc")


def teme_to_itrs(r_teme: F64, time: Any) -> F64:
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


def topocentric_altaz(topo_itrs: F64, time: Any, location: Any) -> tuple[F64, F64]:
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


def ut1_jd(time: Any) -> tuple[F64, F64]:
    ut1 = time.ut1
    return np.asarray(ut1.jd1, dtype=np.float64), np.asarray(ut1.jd2, dtype=np.float64)


def itrs_to_gcrs_matrices(time: Any) -> F64:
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


def sun_gcrs(time: Any) -> F64:
    """Geocentric apparent Sun (astropy ``get_sun``), GCRS, km, shape (K, 3)."""
    import astropy.units as u  # type: ignore[import-untyped, unused-ignore]
    from astropy.coordinates import get_sun  # type: ignore[import-untyped, unused-ignore]

    return np.ascontiguousarray(get_sun(time).cartesian.xyz.to_value(u.km).T)


def rotate_z(v: F64, angle: F64) -> F64:
    """Rotate vectors (n, 3) by ``angle`` (n,) rad about +z (active)."""
    c, s = np.cos(angle), np.sin(angle)
    return np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2]])


def unit_rows(v: F64) -> F64:
    return np.asarray(v / np.linalg.norm(v, axis=-1, keepdims=True))
