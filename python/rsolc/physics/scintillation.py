"""``scintillation``: multiplicative scintillation noise (noise stage).

Young (1967) in the form of Osborn et al. (2015, MNRAS 452, 1707):

    sigma_I^2 = 1e-5 C_Y^2 D^(-4/3) t^(-1) X^3 exp(-2 h / 8000 m)

with D the aperture (m), t the exposure (s), X the airmass, h the site's
height (m) and C_Y the correction factor (1 = Young; median measured 1.5).
The relative intensity fluctuation adds mu^2 sigma_I^2 to the noise variance
of every sample, and Eq. 25's SNR becomes 1/SNR'^2 = 1/SNR^2 + sigma_I^2
(docs/physics.md §12).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc import _core
from rsolc.physics.registry import Effect, Parameter, Signature, Strength, register

#: Scale height of the turbulence in Young's formula, m.
SCINTILLATION_SCALE_HEIGHT_M = 8000.0


def scintillation_variance_fraction(
    aperture_m: float,
    exposure_s: float,
    airmass: ArrayLike,
    height_m: float,
    c_y: float,
) -> NDArray[np.float64]:
    """sigma_I^2, the relative intensity variance of Young's formula (Osborn et al. 2015).

    Parameters
    ----------
    aperture_m : float
        Telescope aperture D, m.
    exposure_s : float
        Exposure time t, s.
    airmass : array_like
        Airmass X of each sample.
    height_m : float
        Height of the site above sea level, m.
    c_y : float
        Correction factor C_Y (1 = Young 1967).
    """
    x = np.asarray(airmass, dtype=np.float64)
    return np.asarray(
        1e-5
        * c_y**2
        * aperture_m ** (-4.0 / 3.0)
        / exposure_s
        * x**3
        * np.exp(-2.0 * height_m / SCINTILLATION_SCALE_HEIGHT_M),
        dtype=np.float64,
    )


def _hook(signal: object, ctx: object) -> object:
    from rsolc.pipeline import Signal, StageContext

    assert isinstance(signal, Signal) and isinstance(ctx, StageContext)
    airmass = _core.air_mass(np.ascontiguousarray(ctx.geometry.zenith_rad.ravel()))
    fraction = scintillation_variance_fraction(
        ctx.telescope.aperture_m,
        ctx.telescope.integration_time_s,
        airmass.reshape(ctx.geometry.shape),
        ctx.site.height_m,
        ctx.params["c_y"],
    )
    # Eq. 26's variance and Eq. 25's SNR each gain the term (signal)^2 sigma_I^2:
    # 1/SNR'^2 = 1/SNR^2 + sigma_I^2.
    return dataclasses.replace(
        signal,
        variance=signal.variance + signal.mean**2 * fraction,
        snr=signal.snr / np.sqrt(1.0 + signal.snr**2 * fraction),
    )


SCINTILLATION = register(
    Effect(
        name="scintillation",
        stage="noise",
        hook=_hook,
        parameters=(
            Parameter(
                "c_y",
                default=1.5,
                lower=0.0,
                upper=5.0,
                unit="",
                free=True,
                doc="Osborn et al.'s correction factor C_Y of Young's formula (1 = Young)",
            ),
        ),
        doc=(
            "Multiplicative scintillation noise: variance mu^2 sigma_I^2 with Young's "
            "sigma_I^2 = 1e-5 C_Y^2 D^-4/3 t^-1 X^3 exp(-2h/8000 m)."
        ),
        signature=Signature(
            "excess variance proportional to mu^2, growing as airmass^3",
            (("brightness", "variance"), ("airmass", "variance")),
        ),
        strengths=(Strength("c_y", 1.0, 2.5, "Osborn et al. 2015, measured C_Y at good sites"),),
    )
)
