"""Physical constants, each defined once (SI unless the name says otherwise)."""

from __future__ import annotations

import math

#: Equatorial radius of the Earth, km (WGS84 a): the spherical Earth of the
#: shadow model (docs/physics.md §9).
EARTH_RADIUS_KM = 6378.137
#: Mean radius of the Earth, km (IUGG R1): the spherical Earth of the synthetic
#: test pass (rsolc.geometry.synthetic), kept so the golden curves stay fixed.
EARTH_MEAN_RADIUS_KM = 6371.0
#: Nominal solar radius, km (IAU 2015 Resolution B3).
SUN_RADIUS_KM = 695700.0
#: Earth's gravitational parameter GM, km^3 s^-2 (WGS84 / EGM96).
GM_EARTH_KM3_S2 = 398600.4418
#: Earth's gravitational parameter GM, m^3 s^-2 (the same value in SI).
GM_EARTH_M3_S2 = 3.986004418e14
#: Earth's rotation rate, rad/s (WGS84).
OMEGA_EARTH_RAD_S = 7.292115e-5
#: Earth rotation angle rate: 2π · 1.00273781191135448 rad per UT1 day (IAU 2000).
ERA_RATE_PER_DAY = 2.0 * math.pi * 1.00273781191135448
#: Seconds per day.
DAY_S = 86400.0
#: Julian date of the Unix epoch (1970-01-01T00:00:00 UTC).
JD_UNIX_EPOCH = 2440587.5
