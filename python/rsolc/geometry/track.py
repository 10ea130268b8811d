"""The geometry of one track at given times: what the pass catalogue stores for its
passes, computed directly at a recording's own sample times (fit-curve, recordings
made by other code).

The same frames as the pass search (rsolc.geometry.pass_search): SGP4 in TEME,
astropy's TEME → ITRS, the site's AltAz without refraction, astropy's ITRS →
GCRS and ``get_sun``, the conical Earth shadow — but every transform at every
sample rather than interpolated between frame segments, and without the
search's thresholds (a track may dip below them). :func:`pass_geometry` makes
the pipeline's Geometry of such fields.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc.errors import InputError
from rsolc.geometry.tle import Tle
from rsolc.pipeline import Geometry
from rsolc.radiometry.profiles import Site

F64 = NDArray[np.float64]


def track_fields(tles: Sequence[Tle], site: Site, t_unix: ArrayLike) -> dict[str, F64]:
    """The catalogue's per-sample fields (rsolc.geometry.catalog.SAMPLE_FIELDS) at
    ``t_unix``, each time from the TLE nearest in epoch.

    Raises
    ------
    InputError
        SGP4 fails at a sample, or the satellite is below the horizon or behind
        the Earth for the site at one (named by its index and time).
    """
    from rsolc.geometry.astro import astropy_errors, configure_offline
    from rsolc.geometry.frames import (
        astropy_times,
        itrs_to_gcrs_matrices,
        site_location,
        sun_gcrs,
        teme_to_itrs,
        topocentric_altaz,
        unit_rows,
    )
    from rsolc.geometry.propagation import Propagator
    from rsolc.geometry.shadow import illumination_fraction

    t = np.ascontiguousarray(t_unix, dtype=np.float64)
    if t.ndim != 1 or t.size < 2 or not np.all(np.isfinite(t)) or np.any(np.diff(t) <= 0):
        raise InputError("a track needs at least 2 finite, increasing sample times")
    if not tles:
        raise InputError("a track needs at least one TLE")
    configure_offline()
    with astropy_errors():
        r_teme, ok = Propagator(tles).teme_nearest(t)
        if not ok.all():
            bad = int(np.flatnonzero(~ok)[0])
            raise InputError(f"SGP4 fails at sample {bad} (t = {t[bad]:.3f} s Unix)")
        time = astropy_times(t)
        location, site_xyz = site_location(site)
        sat = teme_to_itrs(r_teme, time)
        topo = sat - site_xyz
        el, az = topocentric_altaz(topo, time, location)
        rot = itrs_to_gcrs_matrices(time)
        sun_g = sun_gcrs(time)
    if np.any(el <= 0.0):
        bad = int(np.flatnonzero(el <= 0.0)[0])
        raise InputError(
            f"the satellite is below the horizon at sample {bad} (elevation {el[bad]:.2f} deg)"
        )
    sat_g = np.einsum("kij,kj->ki", rot, sat)
    site_g = np.einsum("kij,kj->ki", rot, np.broadcast_to(site_xyz, sat.shape))
    to_sun = sun_g - sat_g
    sun_u = unit_rows(to_sun)
    obs_u = unit_rows(site_g - sat_g)
    # The Sun at the site: its topocentric direction in ITRS.
    sun_itrs = np.einsum("kji,kj->ki", rot, sun_g)
    sun_alt, _ = topocentric_altaz(sun_itrs - site_xyz, time, location)
    rng = np.linalg.norm(topo, axis=1)
    u_topo = topo / rng[:, None]
    du = np.gradient(u_topo, t, axis=0, edge_order=2 if t.size > 2 else 1)
    cos_phase = np.clip(np.einsum("ki,ki->k", sun_u, obs_u), -1.0, 1.0)
    return {
        "t_unix": t,
        "sun": sun_u,
        "observer": obs_u,
        "range_km": rng,
        "elevation_deg": el,
        "azimuth_deg": az,
        "sun_altitude_deg": sun_alt,
        "illumination": illumination_fraction(sat, sun_itrs),
        "phase_angle_deg": np.degrees(np.arccos(cos_phase)),
        "angular_rate_deg_s": np.degrees(np.linalg.norm(du, axis=1)),
        "position_km": sat_g,
        "sun_distance_km": np.linalg.norm(to_sun, axis=1),
    }


def pass_geometry(
    times_s: F64, sun: F64, observer: F64, position_km: F64, geo: dict[str, F64]
) -> Geometry:
    """The pipeline's Geometry from catalogue-style fields of C curves: unit vectors
    (C, T, 3), the geocentric position in km (C, T, 3) and the series of
    GEOMETRY_SERIES plus ``sun_distance_km`` (C, T) each."""
    return Geometry(
        times_s=times_s,
        sun=sun,
        observer=observer,
        range_m=geo["range_km"] * 1e3,
        zenith_rad=np.radians(90.0 - geo["elevation_deg"]),
        angular_rate_rad_s=np.radians(geo["angular_rate_deg_s"]),
        illumination=np.clip(geo["illumination"], 0.0, 1.0),
        sun_altitude_rad=np.radians(geo["sun_altitude_deg"]),
        position_m=position_km * 1e3,
        sun_distance_m=geo["sun_distance_km"] * 1e3,
    )
