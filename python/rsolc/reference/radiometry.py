"""NumPy twin of the radiometry, atmosphere and sampling (Appendix A.1–A.3, Eq. 11–24)."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

if TYPE_CHECKING:
    from collections.abc import Mapping

from rsolc.reference._common import (
    _ARCSEC_PER_RAD,
    _KY_A,
    _KY_B,
    _KY_C,
    AU_M,
    C_LIGHT,
    H_PLANCK,
    K_BOLTZMANN,
    LAMBDA_FRIED_M,
    PANEL_WIDTH_M,
    R_SUN_M,
    SUN_MAG,
    T_SUN_K,
    FloatArray,
)


# --------------------------------------------------------------------------
# 4. Radiometry (Appendix A.1-A.2, Eq. 11-19).
# --------------------------------------------------------------------------
def band_solar_irradiance(
    lambda_lo_m: float, lambda_hi_m: float, t_sun_k: float = T_SUN_K
) -> float:
    """Solar irradiance at 1 AU in a band (Eq. 11), W m^-2.

    Parameters
    ----------
    lambda_lo_m, lambda_hi_m : float
        Band edges, m, 0 < lo < hi.
    t_sun_k : float, optional
        Solar effective temperature, K.

    Returns
    -------
    float
        int (r_sun/1 AU)^2 2 pi h c^2 / (lambda^5 (exp(hc/(lambda k T)) - 1))
        d lambda by composite Gauss-Legendre quadrature: ceil((hi - lo)/100 nm)
        equal panels of 16 nodes.
    """
    lo, hi, temp = float(lambda_lo_m), float(lambda_hi_m), float(t_sun_k)
    if not (0.0 < lo < hi and math.isfinite(hi)):
        msg = f"need 0 < lambda_lo_m < lambda_hi_m, got {lo}, {hi}"
        raise ValueError(msg)
    if not (temp > 0.0 and math.isfinite(temp)):
        msg = f"t_sun_k must be finite and > 0, got {temp}"
        raise ValueError(msg)
    nodes, weights = np.polynomial.legendre.leggauss(16)
    panels = max(1, math.ceil((hi - lo) / PANEL_WIDTH_M))
    width = (hi - lo) / panels
    mids = lo + (np.arange(panels) + 0.5) * width
    lam = mids[:, None] + 0.5 * width * nodes[None, :]
    dilution = (R_SUN_M / AU_M) ** 2
    with np.errstate(over="ignore"):
        planck = (
            2.0
            * math.pi
            * H_PLANCK
            * C_LIGHT**2
            / (lam**5 * np.expm1(H_PLANCK * C_LIGHT / (lam * K_BOLTZMANN * temp)))
        )
    return float(dilution * np.sum(0.5 * width * (planck @ weights)))


def air_mass(zenith_rad: ArrayLike) -> FloatArray:
    """Kasten & Young (1989) relative air mass.

    Parameters
    ----------
    zenith_rad : array_like
        Zenith angle z, rad.

    Returns
    -------
    ndarray
        X = 1 / (cos z + 0.50572 (96.07995 - z_deg)^-1.6364); NaN (without a
        warning) beyond z = 96.07995 deg, where the formula is undefined.
    """
    z = np.asarray(zenith_rad, dtype=np.float64)
    with np.errstate(invalid="ignore", divide="ignore"):
        out: FloatArray = np.asarray(
            1.0 / (np.cos(z) + _KY_A * (_KY_B - np.degrees(z)) ** _KY_C),
            dtype=np.float64,
        )
    return out


def atmospheric_transmittance(zenith_rad: ArrayLike, tau_zenith: float) -> FloatArray:
    """Atmospheric transmittance tau_zenith ** X(z).

    Parameters
    ----------
    zenith_rad : array_like
        Zenith angle z, rad.
    tau_zenith : float
        Transmittance at zenith.

    Returns
    -------
    ndarray
        tau_atm(z) = tau_zenith ** air_mass(z).
    """
    out: FloatArray = np.asarray(np.power(float(tau_zenith), air_mass(zenith_rad)))
    return out


def sky_electron_rate(telescope: Mapping[str, float], atmosphere: Mapping[str, float]) -> float:
    """Sky background electron rate per pixel (Eq. 17-19), e-/px/s.

    Parameters
    ----------
    telescope : Mapping[str, float]
        Needs ``aperture_m``, ``focal_length_m``, ``pixel_pitch_m``,
        ``quantum_efficiency``, ``optical_transmittance``, ``lambda_lo_m``,
        ``lambda_hi_m``.
    atmosphere : Mapping[str, float]
        Needs ``sky_brightness_mag_arcsec2``; ``t_sun_k`` (default 5772 K).

    Returns
    -------
    float
        L_sky pi tau_opt QE p^2 / (1 + 4 f#^2) with L_sky = M_orbit (lambda/hc)
        (180 3600/pi)^2 10^(-0.4 (I_sky + 26.74)).
    """
    lo = float(telescope["lambda_lo_m"])
    hi = float(telescope["lambda_hi_m"])
    lam = 0.5 * (lo + hi)
    m_orbit = band_solar_irradiance(lo, hi, float(atmosphere.get("t_sun_k", T_SUN_K)))
    photons_per_joule = lam / (H_PLANCK * C_LIGHT)
    sky_mag = float(atmosphere["sky_brightness_mag_arcsec2"])
    l_sky = m_orbit * photons_per_joule * _ARCSEC_PER_RAD**2 * 10.0 ** (-0.4 * (sky_mag - SUN_MAG))
    f_number = float(telescope["focal_length_m"]) / float(telescope["aperture_m"])
    pitch = float(telescope["pixel_pitch_m"])
    return float(
        l_sky
        * math.pi
        * float(telescope["optical_transmittance"])
        * float(telescope["quantum_efficiency"])
        * pitch
        * pitch
        / (1.0 + 4.0 * f_number * f_number)
    )


# --------------------------------------------------------------------------
# 5. Atmosphere and sampling (Appendix A.3, Eq. 20-24).
# --------------------------------------------------------------------------
def fried_parameter(r0_zenith_m: float, zenith_rad: ArrayLike) -> FloatArray:
    """Fried parameter at 500 nm at a zenith angle (Eq. 21 inverted).

    Parameters
    ----------
    r0_zenith_m : float
        Fried parameter at zenith and 500 nm, m.
    zenith_rad : array_like
        Zenith angle, rad.

    Returns
    -------
    ndarray
        r0(z) = r0_zenith (cos z)^(3/5), m.
    """
    z = np.asarray(zenith_rad, dtype=np.float64)
    with np.errstate(invalid="ignore"):
        out: FloatArray = np.asarray(float(r0_zenith_m) * np.cos(z) ** 0.6, dtype=np.float64)
    return out


def structure_constant(r0_zenith_m: float) -> float:
    """Path-integrated C_n^2 implied by Eq. 21 at zenith, m^(1/3).

    Parameters
    ----------
    r0_zenith_m : float
        Fried parameter at zenith and 500 nm, m.

    Returns
    -------
    float
        C_n^2 = (r0 / 2.1)^(-5/3) / (1.46 (2 pi / 500 nm)^2), the inverse of
        r0 = 2.1 [1.46 (2 pi / 500 nm)^2 C_n^2]^(-3/5).
    """
    r0 = float(r0_zenith_m)
    if not (r0 > 0.0 and math.isfinite(r0)):
        msg = f"r0_zenith_m must be finite and > 0, got {r0}"
        raise ValueError(msg)
    wavenumber = 2.0 * math.pi / LAMBDA_FRIED_M
    return float((r0 / 2.1) ** (-5.0 / 3.0) / (1.46 * wavenumber * wavenumber))


def ifov(pixel_pitch_m: float, focal_length_m: float) -> float:
    """Instantaneous field of view of one pixel, rad/px.

    Parameters
    ----------
    pixel_pitch_m : float
        Pixel pitch p, m.
    focal_length_m : float
        Focal length f, m.

    Returns
    -------
    float
        IFOV = 2 atan(p / (2 f)).
    """
    return 2.0 * math.atan(float(pixel_pitch_m) / (2.0 * float(focal_length_m)))


def expected_signal(
    intensity: ArrayLike,
    range_m: ArrayLike,
    zenith_rad: ArrayLike,
    angular_rate_rad_s: ArrayLike,
    projected_area_m2: ArrayLike,
    illumination: ArrayLike,
    telescope: Mapping[str, float],
    atmosphere: Mapping[str, float],
) -> dict[str, FloatArray]:
    """Compute expected signal, sampling and noise per sample (Eq. 12-26).

    Parameters
    ----------
    intensity : array_like, shape (N,)
        Reflected intensity I, m^2 sr^-1.
    range_m : array_like, shape (N,)
        Range R, m.
    zenith_rad : array_like, shape (N,)
        Zenith angle of the satellite seen from the site, rad.
    angular_rate_rad_s : array_like, shape (N,)
        Apparent angular rate of the satellite on the sky, rad/s.
    projected_area_m2 : array_like, shape (N,)
        Projected area toward the observer A_SO, m^2.
    illumination : array_like, shape (N,)
        Fraction f_ill of the solar disc seen by the satellite, [0, 1].
    telescope : Mapping[str, float]
        ``aperture_m, focal_length_m, pixel_pitch_m, quantum_efficiency,
        optical_transmittance, lambda_lo_m, lambda_hi_m, integration_time_s,
        dark_current_e_s, read_noise_e, binning, transect_width_px`` (also
        ``full_well_e, adc_bits``, unused here).
    atmosphere : Mapping[str, float]
        ``r0_zenith_m, sky_brightness_mag_arcsec2, zenith_transmittance,
        t_sun_k``.

    Returns
    -------
    dict of str to ndarray, each shape (N,)
        ``q_so`` (e-/s), ``q_sky`` (e-/px/s), ``m0`` (px at rest, Eq. 23),
        ``m`` (px occupied, Eq. 22), ``m_dl`` (px in the transect, Eq. 24),
        ``fraction`` (captured fraction), ``mean`` (e-), ``variance`` (e-^2)
        and ``snr`` (Eq. 25).
    """
    arrays = np.broadcast_arrays(
        *(
            np.asarray(x, dtype=np.float64)
            for x in (
                intensity,
                range_m,
                zenith_rad,
                angular_rate_rad_s,
                projected_area_m2,
                illumination,
            )
        )
    )
    inten, rng, zen, rate, a_so, f_ill = arrays
    shape = inten.shape

    lo = float(telescope["lambda_lo_m"])
    hi = float(telescope["lambda_hi_m"])
    lam = 0.5 * (lo + hi)
    aperture = float(telescope["aperture_m"])
    focal = float(telescope["focal_length_m"])
    pitch = float(telescope["pixel_pitch_m"])
    qe = float(telescope["quantum_efficiency"])
    tau_opt = float(telescope["optical_transmittance"])
    t_int = float(telescope["integration_time_s"])
    q_dark = float(telescope["dark_current_e_s"])
    q_read = float(telescope["read_noise_e"])
    n_bin = float(telescope["binning"])
    width = float(telescope["transect_width_px"])
    t_sun = float(atmosphere.get("t_sun_k", T_SUN_K))

    # Eq. 11-16: object signal.
    m_orbit = band_solar_irradiance(lo, hi, t_sun)
    photons_per_joule = lam / (H_PLANCK * C_LIGHT)
    tau_atm = atmospheric_transmittance(zen, float(atmosphere["zenith_transmittance"]))
    collecting = math.pi * aperture * aperture / 4.0
    q_so: FloatArray = (
        m_orbit
        * f_ill
        * (inten / (rng * rng))
        * tau_atm
        * tau_opt
        * collecting
        * photons_per_joule
        * qe
    )

    # Eq. 17-19: sky background per pixel.
    q_sky_value = sky_electron_rate(telescope, {**atmosphere, "t_sun_k": t_sun})
    q_sky: FloatArray = np.full(shape, q_sky_value, dtype=np.float64)

    # Eq. 20-24: pixels.
    pix = ifov(pitch, focal)
    r0_lam = fried_parameter(float(atmosphere["r0_zenith_m"]), zen) * (lam / LAMBDA_FRIED_M) ** 1.2
    with np.errstate(divide="ignore", invalid="ignore"):
        m0: FloatArray = (np.sqrt(a_so) / (rng * pix) + lam / (r0_lam * pix)) ** 2
        sqrt_m0 = np.sqrt(m0)
        m: FloatArray = m0 + sqrt_m0 * rate * t_int / pix
        m_dl: FloatArray = width * m / sqrt_m0
        fraction: FloatArray = np.clip(m_dl / m, 0.0, 1.0)

    # Eq. 25-26: mean, variance, SNR.
    background = (q_dark + q_sky) * t_int
    read_var = q_read * q_read / (n_bin * n_bin)
    mean: FloatArray = fraction * q_so * t_int
    variance: FloatArray = mean + m_dl * background + m_dl * read_var
    signal = q_so * t_int
    with np.errstate(divide="ignore", invalid="ignore"):
        snr: FloatArray = signal / np.sqrt(signal + 2.0 * m * background + m * read_var)

    return {
        "q_so": np.asarray(q_so, dtype=np.float64),
        "q_sky": q_sky,
        "m0": np.asarray(m0, dtype=np.float64),
        "m": np.asarray(m, dtype=np.float64),
        "m_dl": np.asarray(m_dl, dtype=np.float64),
        "fraction": np.asarray(fraction, dtype=np.float64),
        "mean": np.asarray(mean, dtype=np.float64),
        "variance": np.asarray(variance, dtype=np.float64),
        "snr": np.asarray(snr, dtype=np.float64),
    }
