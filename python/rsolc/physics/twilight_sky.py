"""``twilight_sky``: a sky background that follows the Sun's depression at the site
(radiometry stage).

Patat, Ugolnikov & Postylyakov (2006, A&A 455, 385), V band at the zenith,
for solar depressions d = 5–15°:

    m_tw(d) = 11.84 + 1.518 (d − 5) − 0.057 (d − 5)²   mag/arcsec²

Beyond 15° the fit's magnitude is continued along its slope there
(0.378 mag/deg), so the twilight term keeps fading instead of turning back
at the parabola's vertex; below 5° (not a dark site) the fit is used as is.
The twilight surface brightness is added, as flux, to the site's night sky
(``sky_brightness_mag_arcsec2``), scaled by the parameter ``scale``:

    F_sky(d) = F_night + scale · F_tw(d),   F = 10^(−0.4 m)

so the sky rate of Eq. 19 becomes q_sky · F_sky / F_night per sample, and
Eq. 26's variance and Eq. 25's SNR take the larger background
(docs/physics.md §14).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc.errors import InputError
from rsolc.physics.registry import Effect, Parameter, Signature, Strength, register

F64 = NDArray[np.float64]

#: The fit's range of solar depression, deg.
FIT_RANGE_DEG = (5.0, 15.0)


def twilight_magnitude(depression_deg: ArrayLike) -> F64:
    """m_tw(d), the twilight sky's V surface brightness at the zenith, mag/arcsec²."""
    d = np.asarray(depression_deg, dtype=np.float64)
    top = FIT_RANGE_DEG[1]

    def fit(x: F64) -> F64:
        return np.asarray(11.84 + 1.518 * (x - 5.0) - 0.057 * (x - 5.0) ** 2, dtype=np.float64)

    slope = 1.518 - 2.0 * 0.057 * (top - 5.0)
    return np.where(d <= top, fit(d), fit(np.asarray(top)) + slope * (d - top))


def sky_flux_ratio(sun_altitude_rad: ArrayLike, night_sky_mag_arcsec2: float, scale: float) -> F64:
    """F_sky / F_night: how much brighter than the night sky the sky is, per sample."""
    depression = -np.degrees(np.asarray(sun_altitude_rad, dtype=np.float64))
    excess = 10.0 ** (-0.4 * (twilight_magnitude(depression) - night_sky_mag_arcsec2))
    return np.asarray(1.0 + scale * excess, dtype=np.float64)


def _hook(signal: object, ctx: object) -> object:
    from rsolc.pipeline import Signal, StageContext

    assert isinstance(signal, Signal) and isinstance(ctx, StageContext)
    altitude = ctx.geometry.sun_altitude_rad
    if altitude is None:
        raise InputError(
            "effect twilight_sky needs the Sun's altitude at the site per sample "
            "(simulated passes have it; rsolc.observe does not)"
        )
    if ctx.params["scale"] == 0.0:
        return signal  # no twilight term: the site's night sky, bit for bit
    ratio = sky_flux_ratio(altitude, ctx.site.sky_brightness_mag_arcsec2, ctx.params["scale"])
    extra_rate = signal.q_sky * (ratio - 1.0)  # e-/pixel/s
    t = ctx.telescope.integration_time_s
    source = signal.q_so * t
    # Eq. 26 counts the background over the m_dl extracted pixels, Eq. 25 twice
    # over the m occupied ones.
    denominator2 = (
        np.divide(source, signal.snr, out=np.zeros_like(source), where=signal.snr > 0) ** 2
        + 2.0 * signal.m * extra_rate * t
    )
    snr = np.divide(
        source, np.sqrt(denominator2), out=np.zeros_like(source), where=denominator2 > 0
    )
    return dataclasses.replace(
        signal,
        q_sky=signal.q_sky * ratio,
        variance=signal.variance + signal.m_dl * extra_rate * t,
        snr=snr,
    )


TWILIGHT_SKY = register(
    Effect(
        name="twilight_sky",
        stage="radiometry",
        hook=_hook,
        parameters=(
            Parameter(
                "scale",
                default=1.0,
                lower=0.0,
                upper=10.0,
                unit="",
                free=True,
                doc="scale on Patat et al.'s twilight flux (1 = their zenith V-band fit)",
            ),
        ),
        doc=(
            "Sky background following the Sun's depression (Patat et al. 2006 V-band "
            "twilight fit added to the site's night sky), per sample."
        ),
        signature=Signature(
            "excess variance at faint levels, growing as the Sun's depression shrinks",
            (("sun_altitude_deg", "variance"), ("brightness", "variance")),
        ),
        strengths=(Strength("scale", 0.5, 2.0, "site and season spread about Patat et al. 2006"),),
    )
)
