"""Constants, types and small helpers shared by the NumPy twin's stages."""

from __future__ import annotations

import math
from typing import Final, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

FloatArray: TypeAlias = NDArray[np.float64]
_Real: TypeAlias = "FloatArray | float"

# --------------------------------------------------------------------------
# Constants (CODATA 2018 exact values, IAU nominal solar values).
# --------------------------------------------------------------------------
H_PLANCK: Final[float] = 6.62607015e-34  # J s
C_LIGHT: Final[float] = 299792458.0  # m s^-1
K_BOLTZMANN: Final[float] = 1.380649e-23  # J K^-1
R_SUN_M: Final[float] = 6.957e8  # m, IAU 2015 nominal solar radius
AU_M: Final[float] = 1.495978707e11  # m
T_SUN_K: Final[float] = 5772.0  # K, IAU 2015 nominal effective temperature
SUN_MAG: Final[float] = -26.74  # apparent V magnitude of the Sun
PANEL_WIDTH_M: Final = 100e-9
"""Widest panel of the composite band quadrature, m."""
LOG_FLOOR: Final[float] = 1e-12  # sr^-1, floor of ln(rho) in Eq. 8

#: Reference wavelength of the Fried parameter (Eq. 21), m.
LAMBDA_FRIED_M: Final[float] = 500e-9
#: Arcseconds per radian, (180 * 3600 / pi).
_ARCSEC_PER_RAD: Final[float] = 180.0 * 3600.0 / math.pi
#: Kasten & Young (1989) air-mass coefficients (zenith angle in degrees).
_KY_A: Final[float] = 0.50572
_KY_B: Final[float] = 96.07995
_KY_C: Final[float] = -1.6364

#: Attitude-maneuver kinds understood by :func:`angular_rate_and_angle`.
MANEUVER_KINDS: Final[tuple[str, ...]] = (
    "inactive",
    "tumbling",
    "stabilizing_damped",
    "stabilizing_constant",
    "accelerating_damped",
    "accelerating_constant",
)

# SplitMix64 constants.
_SM_GAMMA: Final = np.uint64(0x9E3779B97F4A7C15)
_SM_MUL1: Final = np.uint64(0xBF58476D1CE4E5B9)
_SM_MUL2: Final = np.uint64(0x94D049BB133111EB)
_U64_MAX: Final[int] = 2**64 - 1

_N_PARAMS: Final[int] = 8


# --------------------------------------------------------------------------
# Small helpers.
# --------------------------------------------------------------------------
def _vectors(x: ArrayLike, name: str) -> FloatArray:
    """Return ``x`` as a float64 array whose last axis has length 3."""
    arr = np.asarray(x, dtype=np.float64)
    if arr.ndim == 0 or arr.shape[-1] != 3:
        msg = f"{name} must have a last axis of length 3, got shape {arr.shape}"
        raise ValueError(msg)
    return arr


def _dot(a: FloatArray, b: FloatArray) -> FloatArray:
    """Row-wise dot product over the last axis, summed x, y, z in order."""
    out: FloatArray = a[..., 0] * b[..., 0] + a[..., 1] * b[..., 1] + a[..., 2] * b[..., 2]
    return out


def _material_table(params: ArrayLike, name: str) -> FloatArray:
    """Return Beard-Maxwell parameters as a ``(M, 8)`` float64 array."""
    arr = np.asarray(params, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != _N_PARAMS:
        msg = f"{name} must have shape (M, 8), got {arr.shape}"
        raise ValueError(msg)
    return arr


def _pair_terms(
    sun: FloatArray, observer: FloatArray
) -> tuple[FloatArray, FloatArray, FloatArray, NDArray[np.bool_]]:
    """Sample-only terms of Eq. 29-30.

    Parameters
    ----------
    sun, observer : ndarray, shape (..., 3)
        Unit directions to the Sun and to the observer.

    Returns
    -------
    half : ndarray, shape (..., 3)
        Unit half vector h = (s + o) / |s + o| (zero where s = -o).
    cos_beta : ndarray, shape (...)
        cos beta = |s + o| / 2.
    beta : ndarray, shape (...)
        beta = atan2(|s - o|, |s + o|), rad.
    valid : ndarray of bool, shape (...)
        False where s + o = 0 (no half vector).
    """
    total = sun + observer
    diff = sun - observer
    sum_norm = np.sqrt(_dot(total, total))
    beta: FloatArray = np.arctan2(np.sqrt(_dot(diff, diff)), sum_norm)
    valid: NDArray[np.bool_] = sum_norm > 0.0
    safe = np.where(valid, sum_norm, 1.0)
    half: FloatArray = np.where(valid[..., None], total / safe[..., None], 0.0)
    cos_beta: FloatArray = 0.5 * sum_norm
    return half, cos_beta, beta, valid


def _fresnel(cos_beta: FloatArray, n: _Real, k: _Real) -> FloatArray:
    """Broadcasting unpolarised Fresnel reflectance (Eq. 31, ERRATA sign)."""
    n_b, k_b = np.broadcast_arrays(np.asarray(n, dtype=np.float64), np.asarray(k, dtype=np.float64))
    index = np.empty(n_b.shape, dtype=np.complex128)
    index.real = n_b
    index.imag = k_b
    index2 = index * index
    sin2 = np.maximum(0.0, 1.0 - cos_beta * cos_beta)
    with np.errstate(divide="ignore", invalid="ignore"):
        w = np.sqrt(index2 - sin2)
        rs = (cos_beta - w) / (cos_beta + w)
        rp = (index2 * cos_beta - w) / (index2 * cos_beta + w)
    out: FloatArray = 0.5 * (
        (rs.real * rs.real + rs.imag * rs.imag) + (rp.real * rp.real + rp.imag * rp.imag)
    )
    return out


def _specular(
    fresnel: FloatArray,
    shadow_exp: FloatArray,
    q: FloatArray,
    b_coef: _Real,
    sigma: _Real,
    omega: _Real,
) -> FloatArray:
    """Specular term times cos(theta_i) cos(theta_r) (division-free form).

    Returns R_f B S cos(theta_n) / (4 (sigma^2 cos^2 theta_n + sin^2 theta_n))
    with the well-conditioned forms of theta_n from ``q = |n - h|^2``.
    Degenerate parameters (psi = 0, Omega = 0, sigma = 0 at the exact
    specular point) follow IEEE arithmetic without warnings.
    """
    cos_n = 1.0 - 0.5 * q
    sin2_n = q - 0.25 * q * q
    theta_n = 2.0 * np.arcsin(0.5 * np.sqrt(q))
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        ratio = theta_n / omega
        shadow = (1.0 + ratio * shadow_exp) / (1.0 + ratio)
        out: FloatArray = (
            fresnel * b_coef * shadow * cos_n / (4.0 * (sigma * sigma * cos_n * cos_n + sin2_n))
        )
    return out


def _shadow_exponential(beta: FloatArray, psi: _Real) -> FloatArray:
    """exp(-2 beta / psi) of Eq. 33 (IEEE semantics for psi = 0)."""
    with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
        out: FloatArray = np.exp(-2.0 * beta / psi)
    return out


def _diffuse_weighted(rho_d: _Real, rho_v: _Real, ci: FloatArray, cr: FloatArray) -> FloatArray:
    """(rho_D + rho_V / (cos theta_i + cos theta_r)) cos theta_i cos theta_r."""
    out: FloatArray = (rho_d + rho_v / (ci + cr)) * ci * cr
    return out
