"""NumPy twin of the light-curve kernel (Eq. 9, 10, 12–14)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from rsolc.reference._common import (
    SUN_MAG,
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
