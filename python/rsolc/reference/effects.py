"""NumPy twins of the optional physics effects (rsolc.physics), written
independently of them: plain per-sample arithmetic, no shared code."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike

from rsolc.reference._common import FloatArray
from rsolc.reference.radiometry import air_mass, sky_electron_rate


def scintillation_variance(
    mean_e: ArrayLike,
    zenith_rad: ArrayLike,
    aperture_m: float,
    exposure_s: float,
    height_m: float,
    c_y: float,
) -> FloatArray:
    """The variance scintillation adds to each sample, e^2: mu^2 sigma_I^2 with
    Young's sigma_I^2 = 1e-5 C_Y^2 D^-4/3 t^-1 X^3 exp(-2h / 8000 m)."""
    mu = np.asarray(mean_e, dtype=np.float64).ravel()
    x = air_mass(np.asarray(zenith_rad, dtype=np.float64).ravel())
    out = np.empty_like(mu)
    for i in range(mu.size):
        sigma2 = (
            1e-5
            * c_y
            * c_y
            * math.pow(aperture_m, -4.0 / 3.0)
            / exposure_s
            * x[i] ** 3
            * math.exp(-2.0 * height_m / 8000.0)
        )
        out[i] = mu[i] * mu[i] * sigma2
    return out.reshape(np.shape(mean_e))


def shifted_linear(times_s: ArrayLike, values: ArrayLike, at_s: ArrayLike) -> FloatArray:
    """One series sampled at increasing ``times_s``, evaluated at ``at_s`` by linear
    interpolation and linear extension past the ends (the clock-offset geometry)."""
    t = np.asarray(times_s, dtype=np.float64)
    v = np.asarray(values, dtype=np.float64)
    out = np.empty(np.size(at_s))
    for j, a in enumerate(np.asarray(at_s, dtype=np.float64)):
        k = 0 if a < t[1] else min(int(np.searchsorted(t, a, side="right")) - 1, t.size - 2)
        out[j] = v[k] + (v[k + 1] - v[k]) * (a - t[k]) / (t[k + 1] - t[k])
    return out


def twilight_sky_rate(
    sun_altitude_rad: ArrayLike,
    telescope: Mapping[str, float],
    atmosphere: Mapping[str, float],
    scale: float,
) -> FloatArray:
    """The sky rate (e-/pixel/s) under a twilight sky, per sample: the night sky
    and Patat et al.'s zenith V twilight (continued past 15 deg along its slope)
    summed as surface brightness, through the reference's Eq. 17-19."""
    out = []
    night = atmosphere["sky_brightness_mag_arcsec2"]
    for alt in np.asarray(sun_altitude_rad, dtype=np.float64).ravel():
        d = -math.degrees(alt)
        x = min(d, 15.0) - 5.0
        m_tw = 11.84 + 1.518 * x - 0.057 * x * x + max(d - 15.0, 0.0) * (1.518 - 0.114 * 10.0)
        total = -2.5 * math.log10(10.0 ** (-0.4 * night) + scale * 10.0 ** (-0.4 * m_tw))
        out.append(
            sky_electron_rate(telescope, {**atmosphere, "sky_brightness_mag_arcsec2": total})
        )
    return np.asarray(out, dtype=np.float64).reshape(np.shape(sun_altitude_rad))
