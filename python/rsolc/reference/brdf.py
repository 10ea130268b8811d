"""NumPy twin of the Beard–Maxwell BRDF (Eq. 7, 28–33) and the Eq. 8 residual."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from rsolc.reference._common import (
    _N_PARAMS,
    LOG_FLOOR,
    FloatArray,
    _diffuse_weighted,
    _dot,
    _fresnel,
    _material_table,
    _pair_terms,
    _shadow_exponential,
    _specular,
    _vectors,
)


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
