"""The Earth's shadow with penumbra: the fraction of the solar disc seen from a satellite
(conical model, spherical Earth and Sun; docs/physics.md)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc.constants import (
    EARTH_RADIUS_KM,
    SUN_RADIUS_KM,
)

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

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
