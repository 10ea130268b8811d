"""Pure-NumPy reference implementation of the rsolc physics.

Every function here is the NumPy twin of a C++ function of the engine and
implements the formulas of ``docs/physics.md`` (the paper's equation numbers
are quoted, read with ``shared/reference/ERRATA.md``). The tests hold the
engine to a relative error of 1e-10 of these functions, so the numerically
careful forms the document names are used verbatim:

* beta = atan2(|s - o|, |s + o|) and cos beta = |s + o| / 2;
* q = |n - h|^2, cos theta_n = 1 - q/2, sin^2 theta_n = q - q^2/4 and
  theta_n = 2 asin(sqrt(q)/2) instead of acos(n . h);
* the division-free light-curve kernel of section 2;
* the SplitMix64 counter-based random numbers of section 6.

Everything is SI: metres, seconds, radians, watts, electrons. The code is
vectorised with broadcasting and fancy indexing; there are no Python loops
over facets, samples or parameter sets.
"""

from __future__ import annotations

from rsolc.reference._common import (
    AU_M,
    C_LIGHT,
    H_PLANCK,
    K_BOLTZMANN,
    LAMBDA_FRIED_M,
    LOG_FLOOR,
    MANEUVER_KINDS,
    R_SUN_M,
    SUN_MAG,
    T_SUN_K,
)
from rsolc.reference.attitude import (
    angular_rate_and_angle,
    rodrigues,
    rotate_to_mesh_frame,
)
from rsolc.reference.brdf import (
    beard_maxwell,
    brdf_residual,
    fresnel_reflectance,
)
from rsolc.reference.effects import (
    atmospheric_illumination,
    earthshine_intensity,
    saturated_transect,
    scintillation_variance,
    self_shadowed_share,
    shifted_linear,
    torque_free_rotation,
    twilight_sky_rate,
)
from rsolc.reference.lightcurve import (
    apparent_magnitude,
    reflected_intensity,
)
from rsolc.reference.noise import (
    digital_counts,
    rng_bits,
    rng_key,
    rng_uniform,
    splitmix64,
    standard_normal,
)
from rsolc.reference.radiometry import (
    air_mass,
    atmospheric_transmittance,
    band_solar_irradiance,
    expected_signal,
    fried_parameter,
    ifov,
    sky_electron_rate,
    structure_constant,
)

__all__ = [
    "AU_M",
    "C_LIGHT",
    "H_PLANCK",
    "K_BOLTZMANN",
    "LAMBDA_FRIED_M",
    "LOG_FLOOR",
    "MANEUVER_KINDS",
    "R_SUN_M",
    "SUN_MAG",
    "T_SUN_K",
    "air_mass",
    "angular_rate_and_angle",
    "apparent_magnitude",
    "atmospheric_illumination",
    "atmospheric_transmittance",
    "band_solar_irradiance",
    "beard_maxwell",
    "brdf_residual",
    "digital_counts",
    "earthshine_intensity",
    "expected_signal",
    "fresnel_reflectance",
    "fried_parameter",
    "ifov",
    "reflected_intensity",
    "rng_bits",
    "rng_key",
    "rng_uniform",
    "rodrigues",
    "rotate_to_mesh_frame",
    "saturated_transect",
    "scintillation_variance",
    "self_shadowed_share",
    "shifted_linear",
    "sky_electron_rate",
    "splitmix64",
    "standard_normal",
    "structure_constant",
    "torque_free_rotation",
    "twilight_sky_rate",
]
