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

import math
from typing import TYPE_CHECKING, Final, TypeAlias

import numpy as np
from numpy.typing import ArrayLike, NDArray

if TYPE_CHECKING:
    from collections.abc import Mapping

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
    "atmospheric_transmittance",
    "band_solar_irradiance",
    "beard_maxwell",
    "brdf_residual",
    "digital_counts",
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
    "sky_electron_rate",
    "splitmix64",
    "standard_normal",
    "structure_constant",
]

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


# --------------------------------------------------------------------------
# 1. Beard-Maxwell BRDF (Eq. 7, 28-33).
# --------------------------------------------------------------------------
def fresnel_reflectance(cos_beta: ArrayLike, n: float, k: float) -> FloatArray:
    """Unpolarised Fresnel reflectance R_f(beta) of Eq. 31.

    Parameters
    ----------
    cos_beta : array_like
        Cosine of the half angle beta between the Sun and observer directions.
    n, k : float
        Real and imaginary parts of the complex refractive index n* = n + ik.

    Returns
    -------
    ndarray
        R_f = (|r_s|^2 + |r_p|^2) / 2 with w = sqrt(n*^2 - sin^2 beta) on the
        principal branch, r_s = (cos beta - w)/(cos beta + w) and
        r_p = (n*^2 cos beta - w)/(n*^2 cos beta + w); sin^2 beta = 1 - cos^2
        beta, clamped at 0 against rounding. Same shape as ``cos_beta``.
    """
    cb = np.asarray(cos_beta, dtype=np.float64)
    return np.asarray(_fresnel(cb, float(n), float(k)), dtype=np.float64)


def beard_maxwell(
    params: ArrayLike, normals: ArrayLike, sun: ArrayLike, observer: ArrayLike
) -> FloatArray:
    """Beard-Maxwell BRDF rho (Eq. 7) in sr^-1.

    Parameters
    ----------
    params : array_like, shape (8,)
        ``n, k, sigma, psi, omega, B, rho_d, rho_v``.
    normals : array_like, shape (N, 3) or (3,)
        Unit surface normals (a single normal broadcasts to all samples).
    sun, observer : array_like, shape (N, 3)
        Unit directions to the Sun and to the observer, pointing away from
        the surface.

    Returns
    -------
    ndarray, shape (N,)
        rho = R_f(beta) B S cos(theta_n) / (4 (sigma^2 cos^2 theta_n +
        sin^2 theta_n) cos theta_i cos theta_r) + rho_D + rho_V/(cos theta_i
        + cos theta_r); 0 where cos theta_i <= 0 or cos theta_r <= 0.
    """
    p = np.asarray(params, dtype=np.float64)
    if p.shape != (_N_PARAMS,):
        msg = f"params must have shape (8,), got {p.shape}"
        raise ValueError(msg)
    s = _vectors(sun, "sun")
    o = _vectors(observer, "observer")
    nrm = _vectors(normals, "normals")
    nrm, s, o = np.broadcast_arrays(nrm, s, o)
    ci = _dot(nrm, s)
    cr = _dot(nrm, o)
    half, cos_beta, beta, valid = _pair_terms(s, o)
    lit = (ci > 0.0) & (cr > 0.0) & valid
    out = np.zeros(ci.shape, dtype=np.float64)
    ci_v, cr_v = ci[lit], cr[lit]
    d = nrm[lit] - half[lit]
    q = _dot(d, d)
    n_, k_, sigma, psi, omega, b_coef, rho_d, rho_v = (p[i] for i in range(_N_PARAMS))
    rf = _fresnel(cos_beta[lit], n_, k_)
    shadow_exp = _shadow_exponential(beta[lit], psi)
    spec = _specular(rf, shadow_exp, q, b_coef, sigma, omega)
    weighted = spec + _diffuse_weighted(rho_d, rho_v, ci_v, cr_v)
    out[lit] = weighted / (ci_v * cr_v)
    return out


def brdf_residual(
    params: ArrayLike,
    sun: ArrayLike,
    observer: ArrayLike,
    measured: ArrayLike,
    weights: ArrayLike | None = None,
    log_space: bool = False,
) -> FloatArray | float:
    """Eq. 8 residual of Beard-Maxwell parameter sets against measurements.

    Parameters
    ----------
    params : array_like, shape (P, 8) or (8,)
        Parameter sets (for instance a particle swarm).
    sun, observer : array_like, shape (N, 3)
        Unit directions of the measurements; the surface normal is +z.
    measured : array_like, shape (N,)
        Measured BRDF values, sr^-1.
    weights : array_like, shape (N,), optional
        Per-measurement weights (default 1).
    log_space : bool, optional
        If True, compare ln max(rho, 1e-12) instead of rho.

    Returns
    -------
    ndarray, shape (P,), or float
        P = sum_v w_v (rho_exp,v - rho_BM,v)^2 (linear) or
        sum_v w_v (ln max(rho_exp,v, eps) - ln max(rho_BM,v, eps))^2 (log);
        a float when ``params`` has shape (8,).
    """
    p = np.asarray(params, dtype=np.float64)
    single = p.ndim == 1
    table = _material_table(p[None, :] if single else p, "params")
    s = _vectors(sun, "sun")
    o = _vectors(observer, "observer")
    if s.ndim != 2 or s.shape != o.shape:
        msg = f"sun and observer must both have shape (N, 3), got {s.shape}, {o.shape}"
        raise ValueError(msg)
    n_meas = s.shape[0]
    meas = np.asarray(measured, dtype=np.float64)
    if meas.shape != (n_meas,):
        msg = f"measured must have shape ({n_meas},), got {meas.shape}"
        raise ValueError(msg)
    if weights is None:
        w = np.ones(n_meas, dtype=np.float64)
    else:
        w = np.asarray(weights, dtype=np.float64)
        if w.shape != (n_meas,):
            msg = f"weights must have shape ({n_meas},), got {w.shape}"
            raise ValueError(msg)

    normal = np.array([0.0, 0.0, 1.0])
    ci = _dot(normal, s)
    cr = _dot(normal, o)
    half, cos_beta, beta, valid = _pair_terms(s, o)
    lit = (ci > 0.0) & (cr > 0.0) & valid
    ci_v, cr_v = ci[lit], cr[lit]
    d = normal - half[lit]
    q = _dot(d, d)[None, :]  # (1, Nv)

    col = [table[:, i, None] for i in range(_N_PARAMS)]  # each (P, 1)
    n_, k_, sigma, psi, omega, b_coef, rho_d, rho_v = col
    rf = _fresnel(cos_beta[lit][None, :], n_, k_)  # (P, Nv)
    shadow_exp = _shadow_exponential(beta[lit][None, :], psi)
    spec = _specular(rf, shadow_exp, q, b_coef, sigma, omega)
    weighted = spec + _diffuse_weighted(rho_d, rho_v, ci_v[None, :], cr_v[None, :])
    model = np.zeros((table.shape[0], n_meas), dtype=np.float64)
    model[:, lit] = weighted / (ci_v * cr_v)[None, :]

    if log_space:
        target = np.log(np.maximum(meas, LOG_FLOOR))
        model = np.log(np.maximum(model, LOG_FLOOR))
    else:
        target = meas
    diff = target[None, :] - model
    total: FloatArray = np.sum(w[None, :] * diff * diff, axis=1)
    if single:
        return float(total[0])
    return total


# --------------------------------------------------------------------------
# 2. Light-curve kernel (Eq. 9, 10, 12-14).
# --------------------------------------------------------------------------
def reflected_intensity(
    normals: ArrayLike,
    areas: ArrayLike,
    material_index: ArrayLike,
    materials: ArrayLike,
    sun: ArrayLike,
    observer: ArrayLike,
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Reflected intensity, lit-and-seen area per material, projected area.

    Parameters
    ----------
    normals : array_like, shape (F, 3)
        Mesh-frame unit facet normals.
    areas : array_like, shape (F,)
        Facet areas, m^2.
    material_index : array_like of int, shape (F,)
        Index of each facet's material into ``materials``.
    materials : array_like, shape (M, 8)
        Beard-Maxwell parameters per material.
    sun, observer : array_like, shape (N, 3)
        Mesh-frame unit directions to the Sun and the observer per sample.

    Returns
    -------
    intensity : ndarray, shape (N,)
        I = sum_j A_j rho_j cos theta_i cos theta_r over facets with
        cos theta_i > 0 and cos theta_r > 0, m^2 sr^-1, in the division-free
        form A_j [R_f B S cos theta_n / (4 (sigma^2 cos^2 theta_n + sin^2
        theta_n)) + (rho_D + rho_V/(cos theta_i + cos theta_r)) cos theta_i
        cos theta_r].
    material_area : ndarray, shape (N, M)
        A_v/i,m = sum_{j: m(j)=m} A_j cos theta_r cos theta_i over the same
        facets (Eq. 9), m^2.
    projected_area : ndarray, shape (N,)
        A_SO = sum_j A_j max(0, cos theta_r) over all facets, m^2.
    """
    nrm = _vectors(normals, "normals")
    if nrm.ndim != 2:
        msg = f"normals must have shape (F, 3), got {nrm.shape}"
        raise ValueError(msg)
    n_facets = nrm.shape[0]
    area = np.asarray(areas, dtype=np.float64)
    if area.shape != (n_facets,):
        msg = f"areas must have shape ({n_facets},), got {area.shape}"
        raise ValueError(msg)
    mat_idx = np.asarray(material_index)
    if mat_idx.shape != (n_facets,) or not (
        np.issubdtype(mat_idx.dtype, np.integer) or n_facets == 0
    ):
        msg = f"material_index must be integers of shape ({n_facets},)"
        raise ValueError(msg)
    mat_idx = mat_idx.astype(np.intp)
    table = _material_table(materials, "materials")
    n_mat = table.shape[0]
    if n_facets and (mat_idx.min() < 0 or mat_idx.max() >= n_mat):
        msg = f"material_index must lie in [0, {n_mat})"
        raise ValueError(msg)
    s = _vectors(sun, "sun")
    o = _vectors(observer, "observer")
    if s.ndim != 2 or s.shape != o.shape:
        msg = f"sun and observer must both have shape (N, 3), got {s.shape}, {o.shape}"
        raise ValueError(msg)
    n_samples = s.shape[0]

    # (N, F) cosines, summed x, y, z in order.
    ci = _dot(s[:, None, :], nrm[None, :, :])
    cr = _dot(o[:, None, :], nrm[None, :, :])
    projected: FloatArray = np.sum(np.maximum(cr, 0.0) * area[None, :], axis=1)

    half, cos_beta, beta, valid = _pair_terms(s, o)  # per sample
    lit = (ci > 0.0) & (cr > 0.0) & valid[:, None]
    i_s, j_f = np.nonzero(lit)  # row-major: per sample, facets in order
    m_f = mat_idx[j_f]

    # Terms that depend only on (sample, material): (N, M).
    rf_nm = _fresnel(cos_beta[:, None], table[None, :, 0], table[None, :, 1])
    exp_nm = _shadow_exponential(beta[:, None], table[None, :, 3])

    ci_v = ci[i_s, j_f]
    cr_v = cr[i_s, j_f]
    d = nrm[j_f] - half[i_s]
    q = _dot(d, d)
    p_f = table[m_f]  # (K, 8)
    spec = _specular(rf_nm[i_s, m_f], exp_nm[i_s, m_f], q, p_f[:, 5], p_f[:, 2], p_f[:, 4])
    a_v = area[j_f]
    contrib = a_v * (spec + _diffuse_weighted(p_f[:, 6], p_f[:, 7], ci_v, cr_v))
    intensity: FloatArray = np.bincount(i_s, weights=contrib, minlength=n_samples).astype(
        np.float64
    )
    mat_area: FloatArray = (
        np.bincount(i_s * n_mat + m_f, weights=a_v * cr_v * ci_v, minlength=n_samples * n_mat)
        .astype(np.float64)
        .reshape(n_samples, n_mat)
    )
    return intensity, mat_area, projected


def apparent_magnitude(intensity: ArrayLike, range_m: ArrayLike) -> FloatArray:
    """Apparent magnitude of Eq. 10 (no atmosphere).

    Parameters
    ----------
    intensity : array_like, shape (N,)
        Reflected intensity I, m^2 sr^-1.
    range_m : array_like, shape (N,)
        Observer-satellite range R, m.

    Returns
    -------
    ndarray, shape (N,)
        m = -26.74 - 2.5 log10(I / R^2); +inf where I <= 0.
    """
    inten = np.asarray(intensity, dtype=np.float64)
    rng = np.asarray(range_m, dtype=np.float64)
    inten, rng = np.broadcast_arrays(inten, rng)
    positive = inten > 0.0
    ratio = np.where(positive, inten, 1.0) / (rng * rng)
    with np.errstate(divide="ignore"):
        mag = SUN_MAG - 2.5 * np.log10(ratio)
    out: FloatArray = np.where(positive, mag, np.inf)
    return out


# --------------------------------------------------------------------------
# 3. Attitude (Sect. 4.1, Eq. 4-6).
# --------------------------------------------------------------------------
def _damped(
    t: FloatArray, omega0: float, half_life_s: float, period_s: float
) -> tuple[FloatArray, FloatArray]:
    """Eq. 4 rate and its closed-form integral."""
    a = math.log(2.0) / half_life_s
    b = 2.0 * math.pi / period_s
    decay = np.exp(-a * t)
    cos_bt = np.cos(b * t)
    sin_bt = np.sin(b * t)
    rate: FloatArray = omega0 * decay * cos_bt
    angle: FloatArray = omega0 * (decay * (b * sin_bt - a * cos_bt) + a) / (a * a + b * b)
    return rate, angle


def _constant(t: FloatArray, omega0: float, alpha: float) -> tuple[FloatArray, FloatArray]:
    """Eq. 5 rate (alpha > 0) and its integral; 0 after omega0 / alpha."""
    t_stop = omega0 / alpha
    spinning = t < t_stop
    rate: FloatArray = np.where(spinning, omega0 - alpha * t, 0.0)
    angle: FloatArray = np.where(
        spinning, omega0 * t - 0.5 * alpha * t * t, omega0 * omega0 / (2.0 * alpha)
    )
    return rate, angle


def _validate_maneuver(
    kind: str,
    omega0: float,
    half_life_s: float,
    period_s: float,
    alpha: float,
    duration_s: float,
) -> None:
    """Raise ValueError for an unknown kind or an out-of-range parameter."""
    if kind not in MANEUVER_KINDS:
        msg = f"unknown maneuver kind {kind!r}; expected one of {MANEUVER_KINDS}"
        raise ValueError(msg)
    # (name, value, strictly positive?)
    checks: list[tuple[str, float, bool]] = [("omega0", omega0, False)]
    if kind.endswith("_damped"):
        checks += [("half_life_s", half_life_s, True), ("period_s", period_s, True)]
    if kind.endswith("_constant"):
        checks.append(("alpha", alpha, False))
    if kind.startswith("accelerating"):
        checks.append(("duration_s", duration_s, False))
    for name, value, strict in checks:
        ok = math.isfinite(value) and (value > 0.0 if strict else value >= 0.0)
        if not ok:
            bound = "> 0" if strict else ">= 0"
            msg = f"{name} must be finite and {bound} for {kind}, got {value}"
            raise ValueError(msg)


def angular_rate_and_angle(
    kind: str,
    t: ArrayLike,
    omega0: float,
    half_life_s: float = 0.0,
    period_s: float = 0.0,
    alpha: float = 0.0,
    duration_s: float = 0.0,
) -> tuple[FloatArray, FloatArray]:
    """Angular rate omega(t) and rotation angle theta(t) of a maneuver.

    Parameters
    ----------
    kind : str
        One of :data:`MANEUVER_KINDS`.
    t : array_like, shape (T,)
        Times since the start of the curve, s.
    omega0 : float
        Initial (stabilizing) or final (accelerating) rate, rad/s, >= 0.
    half_life_s : float, optional
        Half-life gamma of the damped forms (Eq. 4), s, > 0.
    period_s : float, optional
        Oscillation period T of the damped forms (Eq. 4), s, > 0.
    alpha : float, optional
        Deceleration of the constant forms (Eq. 5), rad/s^2, >= 0; 0 means
        tumbling.
    duration_s : float, optional
        Curve length T_s over which the accelerating forms reverse the
        stabilizing ones in time, s, >= 0.

    Returns
    -------
    rate : ndarray, shape (T,)
        omega(t), rad/s.
    angle : ndarray, shape (T,)
        theta(t) = int_0^t omega dt', rad.

    Raises
    ------
    ValueError
        For an unknown kind, a non-positive half-life or period of a damped
        form, a negative or non-finite omega0, alpha or duration.

    Notes
    -----
    Accelerating forms are omega_a(t) = omega_s(T_s - t) and
    theta_a(t) = Theta_s(T_s) - Theta_s(T_s - t).
    """
    _validate_maneuver(kind, omega0, half_life_s, period_s, alpha, duration_s)
    tt = np.asarray(t, dtype=np.float64)
    if kind == "inactive":
        return np.zeros(tt.shape), np.zeros(tt.shape)
    if kind == "tumbling" or (kind.endswith("_constant") and alpha == 0.0):
        return np.full(tt.shape, float(omega0)), omega0 * tt
    damped = kind.endswith("_damped")

    def stabilizing(x: FloatArray) -> tuple[FloatArray, FloatArray]:
        if damped:
            return _damped(x, omega0, half_life_s, period_s)
        return _constant(x, omega0, alpha)

    if kind.startswith("stabilizing"):
        return stabilizing(tt)

    rate_rev, angle_rev = stabilizing(duration_s - tt)
    _, angle_end = stabilizing(np.array([duration_s]))
    angle: FloatArray = angle_end[0] - angle_rev
    return rate_rev, angle


def rodrigues(axis: ArrayLike, angle: ArrayLike) -> FloatArray:
    """Rotation matrices about a fixed axis (Eq. 6).

    Parameters
    ----------
    axis : array_like, shape (3,)
        Rotation axis (normalised here; must be non-zero).
    angle : array_like, shape (T,)
        Rotation angles theta, rad.

    Returns
    -------
    ndarray, shape (T, 3, 3)
        R = I + sin(theta) [k x] + (1 - cos(theta)) [k x]^2.
    """
    k = np.asarray(axis, dtype=np.float64)
    if k.shape != (3,):
        msg = f"axis must have shape (3,), got {k.shape}"
        raise ValueError(msg)
    norm = math.sqrt(float(k[0] * k[0] + k[1] * k[1] + k[2] * k[2]))
    if not (norm > 0.0 and math.isfinite(norm)):
        msg = "axis must be a finite non-zero vector"
        raise ValueError(msg)
    k = k / norm
    cross = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]], dtype=np.float64)
    cross2 = cross @ cross
    theta = np.asarray(angle, dtype=np.float64)[..., None, None]
    out: FloatArray = np.eye(3) + np.sin(theta) * cross + (1.0 - np.cos(theta)) * cross2
    return out


def rotate_to_mesh_frame(
    axis: ArrayLike, initial: ArrayLike, angle: ArrayLike, vectors: ArrayLike
) -> FloatArray:
    """Rotate observation-frame vectors into the mesh frame.

    Parameters
    ----------
    axis : array_like, shape (3,)
        Spin axis k (normalised here).
    initial : array_like, shape (3, 3)
        Initial orientation R0 (mesh frame to observation frame at t = 0).
    angle : array_like, shape (T,)
        Rotation angles theta(t), rad.
    vectors : array_like, shape (T, 3)
        Observation-frame vectors, one per angle.

    Returns
    -------
    ndarray, shape (T, 3)
        v_mesh = (R_att(theta) R0)^T v.
    """
    r0 = np.asarray(initial, dtype=np.float64)
    if r0.shape != (3, 3):
        msg = f"initial must have shape (3, 3), got {r0.shape}"
        raise ValueError(msg)
    v = _vectors(vectors, "vectors")
    total = rodrigues(axis, angle) @ r0
    out: FloatArray = np.einsum("...ji,...j->...i", total, v)
    return out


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


# --------------------------------------------------------------------------
# 6. Random numbers and digitisation (Eq. 25-27).
# --------------------------------------------------------------------------
def _as_u64(value: int, name: str) -> NDArray[np.uint64]:
    """Return a Python int in [0, 2^64) as a shape-(1,) uint64 array."""
    v = int(value)
    if not 0 <= v <= _U64_MAX:
        msg = f"{name} must lie in [0, 2**64), got {v}"
        raise ValueError(msg)
    return np.array([v], dtype=np.uint64)


def splitmix64(x: ArrayLike) -> NDArray[np.uint64]:
    """Apply the SplitMix64 mixer elementwise, modulo 2^64.

    Parameters
    ----------
    x : array_like of int
        Values in [0, 2^64).

    Returns
    -------
    ndarray of uint64, same shape as ``x``
        x += 0x9E3779B97F4A7C15; z = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EB; z ^ (z >> 31).
    """
    arr = np.asarray(x, dtype=np.uint64)
    shape = arr.shape
    # Arithmetic on (at least 1-d) arrays wraps silently; on scalars it warns.
    z = arr.reshape(-1) + _SM_GAMMA
    z = (z ^ (z >> np.uint64(30))) * _SM_MUL1
    z = (z ^ (z >> np.uint64(27))) * _SM_MUL2
    z = z ^ (z >> np.uint64(31))
    out: NDArray[np.uint64] = z.reshape(shape)
    return out


def rng_key(seed: int, curve_index: int) -> int:
    """Key of the counter-based generator of one curve.

    Parameters
    ----------
    seed, curve_index : int
        Values in [0, 2^64).

    Returns
    -------
    int
        key = mix(mix(seed) ^ curve_index).
    """
    key = splitmix64(splitmix64(_as_u64(seed, "seed")) ^ _as_u64(curve_index, "curve_index"))
    return int(key[0])


def rng_bits(seed: int, curve_index: int, counters: ArrayLike) -> NDArray[np.uint64]:
    """Raw 64-bit outputs bits(i) = mix(key ^ mix(i)).

    Parameters
    ----------
    seed, curve_index : int
        Generator key inputs, in [0, 2^64).
    counters : array_like of int
        Counters i, in [0, 2^64).

    Returns
    -------
    ndarray of uint64, same shape as ``counters``
    """
    key = _as_u64(rng_key(seed, curve_index), "key")
    mixed = splitmix64(counters)
    shape = mixed.shape
    out: NDArray[np.uint64] = splitmix64(mixed.reshape(-1) ^ key).reshape(shape)
    return out


def rng_uniform(seed: int, curve_index: int, counters: ArrayLike) -> FloatArray:
    """Uniform numbers u(i) = ((bits(i) >> 11) + 0.5) 2^-53.

    Parameters
    ----------
    seed, curve_index : int
        Generator key inputs, in [0, 2^64).
    counters : array_like of int
        Counters i, in [0, 2^64).

    Returns
    -------
    ndarray, same shape as ``counters``
        Values in (0, 1] (the sum rounds to 1.0 only for the very top
        53-bit value).
    """
    bits = rng_bits(seed, curve_index, counters)
    mantissa = (bits >> np.uint64(11)).astype(np.float64)
    out: FloatArray = (mantissa + 0.5) * 2.0**-53
    return out


def standard_normal(seed: int, curve_index: int, n: int) -> FloatArray:
    """Draw the standard normal numbers z_j of one curve (Box-Muller).

    Parameters
    ----------
    seed, curve_index : int
        Generator key inputs, in [0, 2^64).
    n : int
        Number of values.

    Returns
    -------
    ndarray, shape (n,)
        z_j = sqrt(-2 ln u(2j)) cos(2 pi u(2j+1)), j = 0 .. n-1.
    """
    count = int(n)
    if count < 0:
        msg = f"n must be >= 0, got {count}"
        raise ValueError(msg)
    u = rng_uniform(seed, curve_index, np.arange(2 * count, dtype=np.uint64))
    out: FloatArray = np.sqrt(-2.0 * np.log(u[0::2])) * np.cos(2.0 * math.pi * u[1::2])
    return out


def digital_counts(
    mean: ArrayLike,
    variance: ArrayLike,
    seed: int,
    curve_index: int,
    full_well_e: float,
    adc_bits: int,
) -> tuple[FloatArray, NDArray[np.int64]]:
    """Noisy signal and digital counts of one curve (Eq. 26-27).

    Parameters
    ----------
    mean, variance : array_like, shape (N,)
        Expected signal mu (e-) and its variance sigma^2 (e-^2) per sample.
    seed, curve_index : int
        Generator key inputs; sample j uses z_j of :func:`standard_normal`.
    full_well_e : float
        Full-well capacity N_well, e-.
    adc_bits : int
        ADC resolution b, bits.

    Returns
    -------
    signal_e : ndarray, shape (N,)
        s = mu + sigma z, e-.
    counts : ndarray of int64, shape (N,)
        DC = clamp(floor(s 2^b / N_well), 0, 2^b - 1).
    """
    mu = np.asarray(mean, dtype=np.float64)
    var = np.asarray(variance, dtype=np.float64)
    mu, var = np.broadcast_arrays(mu, var)
    if mu.ndim != 1:
        msg = f"mean and variance must be 1-d, got shape {mu.shape}"
        raise ValueError(msg)
    bits = int(adc_bits)
    if not 1 <= bits <= 53:  # 2^b - 1 exact in double
        msg = f"adc_bits must lie in [1, 53], got {bits}"
        raise ValueError(msg)
    well = float(full_well_e)
    if not (well > 0.0 and math.isfinite(well)):
        msg = f"full_well_e must be finite and > 0, got {well}"
        raise ValueError(msg)
    z = standard_normal(seed, curve_index, mu.shape[0])
    signal: FloatArray = mu + np.sqrt(var) * z
    levels = 2.0**bits
    scaled = np.floor(signal * levels / well)
    counts: NDArray[np.int64] = np.clip(scaled, 0.0, levels - 1.0).astype(np.int64)
    return signal, counts
