"""A synthetic overhead pass, for the demo and the tests.

A circular orbit seen from a site on a spherical Earth, with the Sun fixed
below the site's horizon. It needs no TLE and no astropy; real passes come
from TLEs (``rsolc simulate``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rsolc.constants import EARTH_MEAN_RADIUS_KM, GM_EARTH_M3_S2

EARTH_RADIUS_M = EARTH_MEAN_RADIUS_KM * 1e3
GM_EARTH = GM_EARTH_M3_S2


@dataclass(frozen=True)
class Pass:
    """Per-sample geometry of one pass in an inertial frame centred on Earth."""

    t_s: NDArray[np.float64]
    sun: NDArray[np.float64]  # unit, satellite -> Sun
    observer: NDArray[np.float64]  # unit, satellite -> observer
    range_km: NDArray[np.float64]
    elevation_deg: NDArray[np.float64]
    angular_rate_deg_s: NDArray[np.float64]
    phase_angle_deg: NDArray[np.float64]


def overhead_pass(
    altitude_km: float = 600.0,
    max_elevation_deg: float = 70.0,
    duration_s: float = 120.0,
    rate_hz: float = 10.0,
    sun_altitude_deg: float = -15.0,
    sun_azimuth_deg: float = 250.0,
    offset_s: float = 0.0,
) -> Pass:
    """Geometry of a circular-orbit pass centred on its culmination.

    Parameters
    ----------
    altitude_km : float
        Orbit altitude.
    max_elevation_deg : float
        Elevation at culmination (90 = through the zenith).
    duration_s, rate_hz : float
        Track length and sampling rate.
    sun_altitude_deg, sun_azimuth_deg : float
        The Sun as seen from the site (negative altitude: site in darkness).
    offset_s : float
        Shift of the track's centre from culmination.

    Returns
    -------
    Pass
    """
    r = EARTH_RADIUS_M + altitude_km * 1e3
    n = round(duration_s * rate_hz)
    t = np.arange(n) / rate_hz
    # Site at the north pole of the local frame: zenith = +z, east = +x, north = +y.
    site = np.array([0.0, 0.0, EARTH_RADIUS_M])
    # Geocentric angle delta of culmination from the zenith for the wanted elevation.
    el = math.radians(max_elevation_deg)
    delta = math.acos(EARTH_RADIUS_M * math.cos(el) / r) - el
    a = np.array([0.0, math.sin(delta), math.cos(delta)])
    b = np.array([1.0, 0.0, 0.0])
    phase = math.sqrt(GM_EARTH / r**3) * (t - 0.5 * duration_s + offset_s)
    pos = r * (np.cos(phase)[:, None] * a + np.sin(phase)[:, None] * b)
    to_obs = site - pos
    rng = np.linalg.norm(to_obs, axis=1)
    observer = to_obs / rng[:, None]
    elevation = np.degrees(np.arcsin(np.clip(-observer[:, 2], -1.0, 1.0)))
    alt, az = math.radians(sun_altitude_deg), math.radians(sun_azimuth_deg)
    sun_dir = np.array([math.cos(alt) * math.sin(az), math.cos(alt) * math.cos(az), math.sin(alt)])
    sun = np.tile(sun_dir, (n, 1))
    # Apparent rate: change of the site->satellite direction per second.
    los = -observer
    rate = np.degrees(np.linalg.norm(np.gradient(los, t, axis=0), axis=1))
    phase_angle = np.degrees(np.arccos(np.clip(np.sum(sun * observer, axis=1), -1.0, 1.0)))
    return Pass(t, sun, observer, rng / 1e3, elevation, rate, phase_angle)
