"""NumPy twins of the optional physics effects (rsolc.physics), written
independently of them: plain per-sample arithmetic, no shared code."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import ArrayLike, NDArray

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


def atmospheric_illumination(
    sat_km: ArrayLike,
    sun_km: ArrayLike,
    h_atm_km: float,
    grazing_scale: float,
    *,
    n_radial: int = 120,
    n_angular: int = 240,
) -> FloatArray:
    """Visible fraction of the solar disc behind an Earth with an opaque layer and
    grazing extinction, by brute force: the disc (uniform, spherical geometry) is cut
    into n_radial x n_angular cells of equal solid angle, each cell's ray from the
    satellite traced to its closest approach to the Earth's centre, blocked below
    R_E + h_atm (or where it strikes the Earth), else transmitted
    exp(-g tau0 sqrt(2 pi (R_E + h) / H) exp(-h / H)), H = 8 km, tau0 = 0.2 ln10 / 2.5."""
    r_e, r_sun, scale_h = 6378.137, 695700.0, 8.0
    tau0 = 0.2 * math.log(10.0) / 2.5
    sats = np.atleast_2d(np.asarray(sat_km, dtype=np.float64))
    suns = np.atleast_2d(np.asarray(sun_km, dtype=np.float64))
    out = np.empty(sats.shape[0])
    for i in range(sats.shape[0]):
        r, s = sats[i], suns[i]
        axis = (s - r) / np.linalg.norm(s - r)
        a = math.asin(r_sun / np.linalg.norm(s - r))
        # An orthonormal pair across the axis.
        helper = np.array([1.0, 0.0, 0.0]) if abs(axis[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = np.cross(axis, helper)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(axis, e1)
        # Equal solid angle in rings: 1 - cos(rho) uniform in (0, 1 - cos a).
        u = (np.arange(n_radial) + 0.5) / n_radial
        rho = np.arccos(1.0 - u * (1.0 - math.cos(a)))
        ang = 2.0 * math.pi * (np.arange(n_angular) + 0.5) / n_angular
        total = 0.0
        for rr in rho:
            d = math.cos(rr) * axis[None, :] + math.sin(rr) * (
                np.cos(ang)[:, None] * e1 + np.sin(ang)[:, None] * e2
            )
            along = d @ (-r)  # distance along the ray to the closest approach
            closest = np.where(
                along > 0,
                np.linalg.norm(r[None, :] + along[:, None] * d, axis=1),
                np.linalg.norm(r),
            )
            h = closest - r_e
            tau = (
                grazing_scale
                * tau0
                * np.sqrt(2 * math.pi * (r_e + h) / scale_h)
                * np.exp(-h / scale_h)
            )
            total += float(np.sum(np.where(h < h_atm_km, 0.0, np.exp(-tau))))
        out[i] = total / (n_radial * n_angular)
    return out.reshape(np.shape(sat_km)[:-1])


def earthshine_intensity(
    normals: ArrayLike,
    areas: ArrayLike,
    material_index: ArrayLike,
    materials: ArrayLike,
    position_km: ArrayLike,
    sun: ArrayLike,
    observer: ArrayLike,
    albedo: float,
    *,
    n_eta: int = 90,
    n_phi: int = 180,
) -> FloatArray:
    """Earthshine reflected toward the observer, m^2 sr^-1 per unit solar irradiance,
    by a fine discretisation of the Earth's visible cap: n_eta x n_phi directions
    (midpoints in the nadir angle eta and azimuth phi, solid angle sin(eta) deta dphi),
    each a source of irradiance (A / pi) max(cos zeta, 0) dOmega through the
    reference kernel; all vectors in one frame (the mesh frame)."""
    from rsolc.reference.lightcurve import reflected_intensity

    r_e = 6378.137
    pos = np.atleast_2d(np.asarray(position_km, dtype=np.float64))
    suns = np.atleast_2d(np.asarray(sun, dtype=np.float64))
    obs = np.atleast_2d(np.asarray(observer, dtype=np.float64))
    out = np.empty(pos.shape[0])
    for i in range(pos.shape[0]):
        r = pos[i]
        dist = float(np.linalg.norm(r))
        nadir = -r / dist
        helper = np.array([1.0, 0.0, 0.0]) if abs(nadir[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
        e1 = np.cross(nadir, helper)
        e1 /= np.linalg.norm(e1)
        e2 = np.cross(nadir, e1)
        b = math.asin(r_e / dist)
        eta = (np.arange(n_eta) + 0.5) * b / n_eta
        phi = (np.arange(n_phi) + 0.5) * 2.0 * math.pi / n_phi
        ee, pp = np.meshgrid(eta, phi, indexing="ij")
        d = (
            np.cos(ee)[..., None] * nadir
            + (np.sin(ee) * np.cos(pp))[..., None] * e1
            + (np.sin(ee) * np.sin(pp))[..., None] * e2
        ).reshape(-1, 3)
        along = d @ r  # r . d < 0 toward the Earth
        t = -along - np.sqrt(np.maximum(r_e**2 - (dist**2 - along**2), 0.0))
        hit = r[None, :] + t[:, None] * d
        cos_zeta = hit @ suns[i] / r_e
        weight = (
            albedo
            / math.pi
            * np.maximum(cos_zeta, 0.0)
            * np.sin(ee).ravel()
            * (b / n_eta)
            * (2.0 * math.pi / n_phi)
        )
        keep = weight > 0
        if not np.any(keep):
            out[i] = 0.0
            continue
        intensity, _, _ = reflected_intensity(
            normals,
            areas,
            material_index,
            materials,
            d[keep],
            np.broadcast_to(obs[i], (int(keep.sum()), 3)),
        )
        out[i] = float(np.sum(intensity * weight[keep]))
    return out


def saturated_transect(
    source_e: float,
    background_e: float,
    fwhm_px: float,
    trail_px: float,
    transect_px: int,
    full_well_e: float,
    onset: float,
    adc_full_scale_e: float,
    *,
    oversample: int = 16,
) -> tuple[float, float]:
    """The transect's summed electrons before and after per-pixel saturation, by
    brute force: the trail (a segment of trail_px along y, centred on a pixel, the
    source spread as a Gaussian of the given FWHM) is sampled on an oversampled
    grid, binned into pixels, each pixel passed through the soft full well and the
    ADC clip, and the transect's |x| <= transect_px // 2 columns summed."""
    sigma = fwhm_px / (2.0 * math.sqrt(2.0 * math.log(2.0)))
    half_y = math.ceil(0.5 * trail_px + 6.0 * sigma) + 1
    half_x = transect_px // 2
    sub = (np.arange(oversample) + 0.5) / oversample - 0.5
    total_lin = 0.0
    total_sat = 0.0
    n_seg = max(1, math.ceil(trail_px * 8))
    seg = (np.arange(n_seg) + 0.5) / n_seg * trail_px - 0.5 * trail_px if trail_px > 0 else [0.0]
    seg = np.asarray(seg, dtype=np.float64)
    for ix in range(-half_x, half_x + 1):
        xs = ix + sub
        fx = np.exp(-0.5 * (xs / sigma) ** 2).mean() / (sigma * math.sqrt(2.0 * math.pi))
        for iy in range(-half_y, half_y + 1):
            ys = iy + sub
            fy = np.mean(np.exp(-0.5 * ((ys[:, None] - seg[None, :]) / sigma) ** 2)) / (
                sigma * math.sqrt(2.0 * math.pi)
            )
            n = source_e * fx * fy + background_e
            n_on = onset * full_well_e
            span = full_well_e - n_on
            if n <= n_on:
                g = n
            elif span <= 0:
                g = min(n, full_well_e)
            else:
                g = n_on + span * (1.0 - math.exp(-(n - n_on) / span))
            total_lin += n
            total_sat += min(g, adc_full_scale_e)
    return total_lin, total_sat


def torque_free_rotation(
    inertia: ArrayLike,
    omega0_obs: ArrayLike,
    initial: ArrayLike,
    times_s: ArrayLike,
    *,
    step_s: float = 2e-3,
) -> FloatArray:
    """Mesh-to-observation rotations (T, 3, 3) of a torque-free rigid body, by
    classical RK4 on Euler's equations J w' = (J w) x w (body rates, mesh frame)
    and R' = R [w]x, from R(0) = initial and w(0) = initial^T omega0_obs, at
    increasing times >= 0 (steps of at most step_s)."""
    j = np.asarray(inertia, dtype=np.float64)
    j_inv = np.linalg.inv(j)
    rot = np.asarray(initial, dtype=np.float64).copy()
    w = rot.T @ np.asarray(omega0_obs, dtype=np.float64)

    def skew(v: FloatArray) -> FloatArray:
        return np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])

    def deriv(r: FloatArray, wb: FloatArray) -> tuple[FloatArray, FloatArray]:
        return r @ skew(wb), j_inv @ np.cross(j @ wb, wb)

    out = []
    now = 0.0
    for target in np.asarray(times_s, dtype=np.float64):
        n = max(1, math.ceil((target - now) / step_s)) if target > now else 0
        h = (target - now) / n if n else 0.0
        for _ in range(n):
            k1r, k1w = deriv(rot, w)
            k2r, k2w = deriv(rot + 0.5 * h * k1r, w + 0.5 * h * k1w)
            k3r, k3w = deriv(rot + 0.5 * h * k2r, w + 0.5 * h * k2w)
            k4r, k4w = deriv(rot + h * k3r, w + h * k3w)
            rot = rot + h / 6.0 * (k1r + 2 * k2r + 2 * k3r + k4r)
            w = w + h / 6.0 * (k1w + 2 * k2w + 2 * k3w + k4w)
        now = float(target)
        out.append(rot.copy())
    return np.asarray(out)


def self_shadowed_share(
    corners: ArrayLike,
    normals: ArrayLike,
    sun: ArrayLike,
    observer: ArrayLike,
    *,
    subdivisions: int = 6,
) -> FloatArray:
    """Share of each facet both lit and seen (F,), by brute-force ray casting: each
    triangle cut into subdivisions^2 congruent sub-triangles, whose centroids cast
    rays (Moller-Trumbore against every triangle of the mesh) toward the Sun and the
    observer; a point counts where neither ray is blocked and the facet faces both.
    One direction pair (mesh frame, unit)."""
    tri = np.asarray(corners, dtype=np.float64)
    nrm = np.asarray(normals, dtype=np.float64)
    s_dir = np.asarray(sun, dtype=np.float64)
    o_dir = np.asarray(observer, dtype=np.float64)
    n = subdivisions
    bary = []
    for i in range(n):
        for j in range(n - i):
            # Upright and inverted sub-triangles' centroids.
            bary.append(((i + 1 / 3) / n, (j + 1 / 3) / n))
            if i + j < n - 1:
                bary.append(((i + 2 / 3) / n, (j + 2 / 3) / n))
    bc = np.asarray(bary)
    v0, e1, e2 = tri[:, 0], tri[:, 1] - tri[:, 0], tri[:, 2] - tri[:, 0]
    extent = float(np.abs(tri).max())

    def blocked(points: FloatArray, direction: FloatArray) -> NDArray[np.bool_]:
        # Moller-Trumbore of every point's ray against every triangle.
        p = np.cross(direction, e2)  # (T, 3)
        det = np.einsum("ti,ti->t", e1, p)
        ok = np.abs(det) > 1e-14
        inv = np.where(ok, 1.0 / np.where(ok, det, 1.0), 0.0)
        tvec = points[:, None, :] - v0[None, :, :]  # (P, T, 3)
        u = np.einsum("pti,ti->pt", tvec, p) * inv
        q = np.cross(tvec, e1[None, :, :])
        v = np.einsum("pti,i->pt", q, direction) * inv
        t = np.einsum("pti,ti->pt", q, e2) * inv
        hit = ok & (u >= 0) & (v >= 0) & (u + v <= 1) & (t > 1e-9 * extent)
        return np.asarray(hit.any(axis=1), dtype=bool)

    out = np.zeros(tri.shape[0])
    for f in range(tri.shape[0]):
        if nrm[f] @ s_dir <= 0 or nrm[f] @ o_dir <= 0:
            continue
        pts = v0[f] + bc[:, :1] * e1[f] + bc[:, 1:] * e2[f] + 1e-7 * extent * nrm[f]
        free = ~blocked(pts, s_dir) & ~blocked(pts, o_dir)
        out[f] = free.mean()
    return out
