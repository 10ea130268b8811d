"""``earth_shadow``: the atmosphere's share of the Earth's shadow (geometry stage).

The pass catalogue's conical model (rsolc.geometry.shadow) already dims the
signal by the visible fraction of the solar disc behind a bare spherical
Earth. Real sunlight that reaches a satellite near the shadow boundary
grazes the atmosphere, so the photometric shadow is larger and softer
(docs/physics.md §15):

* an opaque layer: the Earth's radius is enlarged to R_E + h_atm (clouds and
  the lower troposphere, where grazing rays are lost to extinction and
  refraction);
* above it, a point of the solar disc whose ray passes the Earth at tangent
  altitude h is transmitted T(h) = exp(−g τ_limb(h)), with the limb optical
  depth of an exponential atmosphere (scale height H = 8 km, V-band zenith
  optical depth τ_0 = 0.184 at sea level, i.e. 0.2 mag per airmass) along
  the full grazing path, τ_limb(h) = τ_0 √(2π (R_E + h) / H) exp(−h / H),
  and g the parameter ``grazing_scale``.

The visible fraction is then

    ν = ν_cone(R_E + h_atm) − (1 / π a²) ∫_{θ > b_atm} (1 − T(h(θ))) w(θ) dθ,

θ the angle from the Earth's centre as seen from the satellite, h(θ) =
|r| sin θ − R_E, w(θ) = 2θ φ(θ) the length of the arc of radius θ inside the
solar disc (plane circles, as in the conical model), integrated by
Gauss–Legendre over the disc. With h_atm = 0 and g = 0 it is the catalogue's
model again. Refraction (which bends some light into the umbra) is left out.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc.constants import EARTH_RADIUS_KM, SUN_RADIUS_KM
from rsolc.errors import InputError
from rsolc.geometry.shadow import illumination_fraction
from rsolc.physics.registry import Effect, Parameter, Signature, Strength, register

F64 = NDArray[np.float64]

#: Scale height of the exponential atmosphere for grazing extinction, km.
SCALE_HEIGHT_KM = 8.0
#: V-band zenith optical depth at sea level (0.2 mag per airmass).
TAU_ZENITH_V = 0.2 * math.log(10.0) / 2.5
#: Gauss–Legendre nodes across the solar disc.
N_NODES = 48
#: 1 - T below this is neglected (where a sample is left as the cone gives it).
NEGLIGIBLE = 1e-7

_NODES, _WEIGHTS = np.polynomial.legendre.leggauss(N_NODES)


def limb_optical_depth(tangent_altitude_km: ArrayLike) -> F64:
    """τ_limb(h): V-band optical depth of the full grazing path at tangent altitude h."""
    h = np.asarray(tangent_altitude_km, dtype=np.float64)
    return np.asarray(
        TAU_ZENITH_V
        * np.sqrt(2.0 * math.pi * (EARTH_RADIUS_KM + h) / SCALE_HEIGHT_KM)
        * np.exp(-h / SCALE_HEIGHT_KM)
    )


def _top_altitude_km(grazing_scale: float) -> float:
    """Tangent altitude above which 1 - T < NEGLIGIBLE (τ_limb's √ taken at 200 km)."""
    if grazing_scale <= 0.0:
        return 0.0
    tau_top = (
        grazing_scale
        * TAU_ZENITH_V
        * math.sqrt(2.0 * math.pi * (EARTH_RADIUS_KM + 200.0) / SCALE_HEIGHT_KM)
    )
    return max(SCALE_HEIGHT_KM * math.log(tau_top / NEGLIGIBLE), 0.0)


def atmospheric_illumination(
    sat_km: ArrayLike,
    sun_km: ArrayLike,
    h_atm_km: float,
    grazing_scale: float,
) -> F64:
    """Visible fraction of the solar disc behind an Earth with an atmosphere.

    Parameters
    ----------
    sat_km, sun_km : array_like, shape (..., 3)
        Geocentric satellite and Sun positions, km, in one frame.
    h_atm_km : float
        Height of the opaque layer above R_E (WGS84 equatorial radius).
    grazing_scale : float
        Scale g on the limb optical depth above it.

    Returns
    -------
    ndarray, shape (...)
        ν in [0, 1].
    """
    r = np.asarray(sat_km, dtype=np.float64)
    s = np.asarray(sun_km, dtype=np.float64)
    out = illumination_fraction(r, s, earth_radius_km=EARTH_RADIUS_KM + h_atm_km)
    h_top = max(_top_altitude_km(grazing_scale), h_atm_km)
    to_sun = s - r
    d_sun = np.linalg.norm(to_sun, axis=-1)
    d_sat = np.linalg.norm(r, axis=-1)
    a = np.arcsin(np.clip(SUN_RADIUS_KM / d_sun, 0.0, 1.0))
    c = np.arccos(np.clip(-np.einsum("...i,...i->...", r, to_sun) / (d_sat * d_sun), -1.0, 1.0))
    b_atm = np.arcsin(np.clip((EARTH_RADIUS_KM + h_atm_km) / d_sat, 0.0, 1.0))
    b_top = np.arcsin(np.clip((EARTH_RADIUS_KM + h_top) / d_sat, 0.0, 1.0))
    # Samples whose solar disc reaches into the extinguishing layer and is not
    # wholly behind the opaque one.
    near = (c - a < b_top) & (c + a > b_atm) & (grazing_scale > 0.0)
    if not np.any(near):
        return out
    an, cn, bn, rn = a[near], c[near], b_atm[near], d_sat[near]
    # θ = c − a cos ψ runs over the disc's radial extent from the Earth's centre;
    # the arc weight w(θ) dθ = 2 θ φ(θ) a sin ψ dψ is smooth in ψ at both ends.
    psi_lo = np.arccos(np.clip((cn - np.maximum(bn, cn - an)) / an, -1.0, 1.0))
    half = 0.5 * (math.pi - psi_lo)
    psi = psi_lo[:, None] + half[:, None] * (_NODES[None, :] + 1.0)
    theta = cn[:, None] - an[:, None] * np.cos(psi)
    cos_phi = (theta**2 + cn[:, None] ** 2 - an[:, None] ** 2) / (2.0 * theta * cn[:, None])
    phi = np.arccos(np.clip(cos_phi, -1.0, 1.0))
    # Beyond 90 deg from the Earth's centre a ray never comes closer than the
    # satellite itself: no atmosphere on it.
    h = np.where(theta < 0.5 * math.pi, rn[:, None] * np.sin(theta), rn[:, None]) - EARTH_RADIUS_KM
    loss = -np.expm1(-grazing_scale * limb_optical_depth(h))
    integrand = loss * 2.0 * theta * phi * an[:, None] * np.sin(psi)
    lost = (integrand @ _WEIGHTS) * half / (math.pi * an**2)
    out[near] = np.clip(out[near] - lost, 0.0, 1.0)
    return out


def _hook(geometry: object, ctx: object) -> object:
    from rsolc.pipeline import Geometry, StageContext

    assert isinstance(geometry, Geometry) and isinstance(ctx, StageContext)
    if geometry.position_m is None or geometry.sun_distance_m is None:
        raise InputError(
            "effect earth_shadow needs the satellite's geocentric position per sample "
            "(simulated passes have it; rsolc.observe does not)"
        )
    h_atm, scale = ctx.params["h_atm_km"], ctx.params["grazing_scale"]
    if h_atm == 0.0 and scale == 0.0:
        return geometry  # the catalogue's bare-Earth cone, bit for bit
    sat_km = geometry.position_m / 1e3
    sun_km = sat_km + geometry.sun * (geometry.sun_distance_m / 1e3)[..., None]
    nu = atmospheric_illumination(sat_km, sun_km, h_atm, scale)
    return dataclasses.replace(geometry, illumination=np.ascontiguousarray(nu))


EARTH_SHADOW = register(
    Effect(
        name="earth_shadow",
        stage="geometry",
        hook=_hook,
        parameters=(
            Parameter(
                "h_atm_km",
                default=12.0,
                lower=0.0,
                upper=100.0,
                unit="km",
                free=True,
                doc="height of the opaque layer added to the Earth's radius",
            ),
            Parameter(
                "grazing_scale",
                default=1.0,
                lower=0.0,
                upper=20.0,
                unit="",
                free=True,
                doc="scale on the limb optical depth of grazing sunlight (1 = 0.2 mag/airmass)",
            ),
        ),
        doc=(
            "The atmosphere's share of the Earth's shadow: an opaque layer h_atm_km above "
            "R_E and exponential-atmosphere extinction of grazing sunlight above it."
        ),
        signature=Signature(
            "residuals at shadow entry/exit: the fade starts earlier and is softer",
            (("shadow_distance_km", "mean"),),
        ),
        strengths=(
            Strength(
                "h_atm_km",
                0.0,
                30.0,
                "cloud tops to the tropopause; lunar-eclipse umbra enlargement",
            ),
            Strength("grazing_scale", 0.5, 2.0, "aerosol loads of the grazing path"),
        ),
    )
)
