"""``earthshine``: sunlight reflected by the Earth onto the satellite (reflectance stage).

The Earth is a Lambertian sphere of albedo A (radius R_E, WGS84 equatorial).
A surface element at solar zenith ζ has radiance L = A E_sun max(cos ζ, 0)/π,
the same in every direction. Seen from the satellite the Earth fills the cap
of directions within b = asin(R_E / |r|) of nadir; the earthshine a facet
reflects toward the observer is

    I_⊕ = Σ_j A_j ∫_cap ρ_j(ω, ω_o) cos θ_i(ω) cos θ_r (L(ω) / E_sun) dΩ,

in the kernel's units (m² sr⁻¹ per unit solar irradiance). It is not dimmed
by the Earth's shadow: a satellite in the umbra that still sees lit Earth is
faintly bright (docs/physics.md §16).

Quadrature: the cap is cut into N_RINGS rings of equal solid angle (uniform
in cos η, η the nadir angle) by N_SECTORS sectors of azimuth (measured from
the Sun's azimuth about nadir). Each block's irradiance vector
∫ (L/E_sun) ω dΩ is summed on a SUB × SUB sub-grid (where the terminator cuts
the cap the sub-grid resolves it); the block then acts as a point source in
the direction of that vector with its length as irradiance. A Lambertian
facet that sees a whole block gets exactly the block's irradiance; the
approximation is the BRDF's variation within a block and blocks cut by a
facet's horizon. The blocks depend only on the orbit geometry, so they are
computed once per geometry at ≤ 5 s steps, interpolated to the samples and
kept for the next call with the same geometry (a fit's swarm); the albedo
only scales them. Blocks a curve never sees lit are skipped.
"""

from __future__ import annotations

import dataclasses
import math
import threading
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc.constants import EARTH_RADIUS_KM
from rsolc.errors import InputError
from rsolc.physics.registry import Effect, Parameter, Signature, Strength, register

F64 = NDArray[np.float64]

#: Rings (equal solid angle) and azimuth sectors of the visible cap.
N_RINGS = 8
N_SECTORS = 16
#: Sub-grid per block, each way.
SUB = 3
#: Largest time step at which the blocks are computed (interpolated between), s:
#: the Earth seen from LEO turns by ~0.3 deg in 5 s, far below a block's size.
STEP_S = 5.0


def _perpendicular(nadir: F64, sun: F64) -> tuple[F64, F64]:
    """Unit vectors e1 (toward the Sun's azimuth about nadir) and e2 = nadir × e1."""
    e1 = sun - np.sum(sun * nadir, axis=-1, keepdims=True) * nadir
    norm = np.linalg.norm(e1, axis=-1, keepdims=True)
    # Sun at nadir or zenith: any perpendicular will do.
    helper = np.where(np.abs(nadir[..., :1]) < 0.9, [[1.0, 0.0, 0.0]], [[0.0, 1.0, 0.0]])
    fallback = np.cross(nadir, helper)
    fallback /= np.linalg.norm(fallback, axis=-1, keepdims=True)
    e1 = np.where(norm > 1e-9, e1 / np.maximum(norm, 1e-300), fallback)
    return e1, np.cross(nadir, e1)


#: Positions per chunk of :func:`earth_blocks` (bounds its sub-grid's memory).
CHUNK = 256


def earth_blocks(position_km: ArrayLike, sun: ArrayLike) -> tuple[F64, F64]:
    """The cap's blocks as point sources, for albedo 1.

    Parameters
    ----------
    position_km : array_like, shape (N, 3)
        Geocentric satellite positions.
    sun : array_like, shape (N, 3)
        Unit vectors toward the Sun (the same from the satellite and the Earth's
        centre to 1e-4 rad).

    Returns
    -------
    directions : ndarray, shape (N, K, 3)
        Unit vector of each block's irradiance (K = N_RINGS · N_SECTORS); a
        block with no lit Earth gets nadir.
    irradiance : ndarray, shape (N, K)
        Length of its irradiance vector relative to normal-incidence sunlight.
    """
    r = np.asarray(position_km, dtype=np.float64).reshape(-1, 3)
    s = np.asarray(sun, dtype=np.float64).reshape(-1, 3)
    if r.shape[0] > CHUNK:
        parts = [earth_blocks(r[i : i + CHUNK], s[i : i + CHUNK]) for i in range(0, len(r), CHUNK)]
        return np.concatenate([p[0] for p in parts]), np.concatenate([p[1] for p in parts])
    d_sat = np.linalg.norm(r, axis=-1)
    if np.any(d_sat <= EARTH_RADIUS_KM):
        raise InputError("effect earthshine: a satellite position is inside the Earth")
    nadir = -r / d_sat[:, None]
    e1, e2 = _perpendicular(nadir, s)
    cos_b = np.sqrt(1.0 - (EARTH_RADIUS_KM / d_sat) ** 2)  # cos of the cap's half-angle
    # Sub-grid midpoints: u = cos(eta) uniform on [cos b, 1], phi uniform on [0, 2 pi).
    nu, nphi = N_RINGS * SUB, N_SECTORS * SUB
    fu = (np.arange(nu) + 0.5) / nu
    u = cos_b[:, None] + (1.0 - cos_b[:, None]) * fu[None, :]  # (N, nu)
    phi = 2.0 * math.pi * (np.arange(nphi) + 0.5) / nphi
    sin_eta = np.sqrt(np.maximum(1.0 - u * u, 0.0))
    d_omega = (1.0 - cos_b) * 2.0 * math.pi / (nu * nphi)  # (N,)
    # Directions (N, nu, nphi, 3).
    d = (
        u[:, :, None, None] * nadir[:, None, None, :]
        + (sin_eta[:, :, None] * np.cos(phi)[None, None, :])[..., None] * e1[:, None, None, :]
        + (sin_eta[:, :, None] * np.sin(phi)[None, None, :])[..., None] * e2[:, None, None, :]
    )
    # Distance to the Earth's surface along d, the point hit and its solar zenith.
    disc = np.maximum(EARTH_RADIUS_KM**2 - (d_sat[:, None] ** 2) * (1.0 - u * u), 0.0)
    t = d_sat[:, None] * u - np.sqrt(disc)  # (N, nu)
    hit = r[:, None, None, :] + t[:, :, None, None] * d
    cos_zeta = np.einsum("nijk,nk->nij", hit, s) / EARTH_RADIUS_KM
    radiance = np.maximum(cos_zeta, 0.0) / math.pi  # L / E_sun for A = 1
    vec = (radiance[..., None] * d) * d_omega[:, None, None, None]
    # Sum each block's sub-grid.
    n = r.shape[0]
    vec = vec.reshape(n, N_RINGS, SUB, N_SECTORS, SUB, 3).sum(axis=(2, 4)).reshape(n, -1, 3)
    irr = np.linalg.norm(vec, axis=-1)
    directions = np.where(
        irr[..., None] > 0, vec / np.maximum(irr, 1e-300)[..., None], nadir[:, None, :]
    )
    return directions, irr


def plate_irradiance(position_km: ArrayLike, sun: ArrayLike, normal: ArrayLike) -> F64:
    """Earthshine irradiance on a flat plate of the given normal, relative to
    normal-incidence sunlight, albedo 1 (the blocks' irradiance ∑ max(0, n·d) E)."""
    directions, irr = earth_blocks(position_km, sun)
    n = np.asarray(normal, dtype=np.float64)
    cos = np.einsum("nkj,nj->nk", directions, np.broadcast_to(n, (directions.shape[0], 3)))
    return np.asarray(np.sum(irr * np.maximum(cos, 0.0), axis=1))


def _coarse_indices(times_s: F64) -> F64:
    """Sample positions (fractional indices) at which the blocks are computed."""
    n = times_s.size
    if n < 2:
        return np.zeros(1)
    span = float(times_s[-1] - times_s[0])
    steps = max(1, math.ceil(span / STEP_S))
    return np.linspace(0.0, n - 1.0, min(steps + 1, n))


@dataclass(frozen=True)
class _Coarse:
    """The blocks at the coarse instants, (C, A, K, 3) and (C, A, K), and how every
    sample interpolates between them."""

    directions: F64
    irradiance: F64
    left: NDArray[np.int64]  # (T,) coarse instant before each sample
    weight: F64  # (T,) weight of the next one

    def curve(self, c: int) -> tuple[F64, F64, NDArray[np.int64]]:
        """Curve c's blocks at every sample, only those that are ever lit:
        directions (T, K', 3), irradiance (T, K') and the blocks kept (K',)."""
        e = self.irradiance[c]
        active = np.flatnonzero(e.max(axis=0) > 0.0)
        d = self.directions[c][:, active]
        e = e[:, active]
        j, w = self.left, self.weight[:, None]
        if e.shape[0] == 1:
            return np.repeat(d, w.shape[0], axis=0), np.repeat(e, w.shape[0], axis=0), active
        irr = e[j] * (1 - w) + e[j + 1] * w
        # Interpolate the irradiance vectors (direction x length), then split again.
        vec = d[j] * (e[j] * (1 - w))[..., None] + d[j + 1] * (e[j + 1] * w)[..., None]
        norm = np.linalg.norm(vec, axis=-1, keepdims=True)
        directions = np.where(norm > 0, vec / np.maximum(norm, 1e-300), d[j])
        return directions, irr, active


def _blocks_for(geometry: Any) -> _Coarse:
    """The blocks of every curve at the coarse instants (albedo 1)."""
    n_c, n_t = geometry.shape
    at = _coarse_indices(geometry.times_s)
    lo = np.minimum(np.floor(at).astype(np.int64), n_t - 1)
    pos_km = geometry.position_m / 1e3
    # Positions interpolated linearly to the coarse instants (exact at integer ones).
    frac = (at - lo)[None, :, None]
    hi = np.minimum(lo + 1, n_t - 1)
    p = pos_km[:, lo] * (1 - frac) + pos_km[:, hi] * frac
    s = geometry.sun[:, lo] * (1 - frac) + geometry.sun[:, hi] * frac
    s /= np.linalg.norm(s, axis=-1, keepdims=True)
    k = N_RINGS * N_SECTORS
    d_c, e_c = earth_blocks(p.reshape(-1, 3), s.reshape(-1, 3))
    idx = np.arange(n_t, dtype=np.float64)
    if at.size == 1:
        left, weight = np.zeros(n_t, dtype=np.int64), np.zeros(n_t)
    else:
        left = np.clip(np.searchsorted(at, idx, side="right") - 1, 0, at.size - 2)
        weight = (idx - at[left]) / (at[left + 1] - at[left])
    return _Coarse(d_c.reshape(n_c, at.size, k, 3), e_c.reshape(n_c, at.size, k), left, weight)


class _LastBlocks:
    """The blocks of the last geometry seen (a fit calls again with the same one)."""

    def __init__(self) -> None:
        self._lock = threading.Lock()
        self._key: tuple[int, ...] | None = None
        self._keep: tuple[Any, ...] = ()
        self._value: _Coarse | None = None

    def get(self, geometry: Any) -> _Coarse:
        arrays = (geometry.position_m, geometry.sun, geometry.times_s)
        key = tuple(id(a) for a in arrays)
        with self._lock:
            if self._key == key and self._value is not None:
                return self._value
        value = _blocks_for(geometry)
        with self._lock:
            # Holding the arrays keeps their ids from being reused by others.
            self._key, self._keep, self._value = key, arrays, value
        return value


_LAST = _LastBlocks()


def _hook(reflection: object, ctx: object) -> object:
    from rsolc.pipeline import Reflection, StageContext

    assert isinstance(reflection, Reflection) and isinstance(ctx, StageContext)
    geometry = ctx.geometry
    if geometry.position_m is None:
        raise InputError(
            "effect earthshine needs the satellite's geocentric position per sample "
            "(simulated passes have it; rsolc.observe does not)"
        )
    albedo = ctx.params["albedo"]
    n_c, n_t = geometry.shape
    if albedo == 0.0:
        return dataclasses.replace(reflection, secondary_intensity=np.zeros((n_c, n_t)))
    coarse = _LAST.get(geometry)
    body = ctx.body
    extra = np.zeros((n_c, n_t))
    for c, att in enumerate(ctx.attitudes):
        directions, irr, active = coarse.curve(c)
        k = active.size
        if k == 0:
            continue  # the satellite sees no lit Earth in this curve
        flat = np.ascontiguousarray(directions.reshape(-1, 3))
        d_body, _ = att.to_body(np.repeat(geometry.times_s, k), flat, flat)
        # The observer's mesh-frame direction is the attitude stage's own.
        observer = (
            body.observer[c]
            if body is not None
            else att.to_body(geometry.times_s, geometry.observer[c], geometry.observer[c])[0]
        )
        o_body = np.ascontiguousarray(np.repeat(observer, k, axis=0))
        intensity, _, _ = ctx.model.reflect(np.ascontiguousarray(d_body), o_body, ctx.threads)
        extra[c] = np.sum(intensity.reshape(n_t, k) * irr, axis=1)
    previous = reflection.secondary_intensity
    total = albedo * extra if previous is None else previous + albedo * extra
    return dataclasses.replace(reflection, secondary_intensity=total)


EARTHSHINE = register(
    Effect(
        name="earthshine",
        stage="reflectance",
        hook=_hook,
        parameters=(
            Parameter(
                "albedo",
                default=0.3,
                lower=0.0,
                upper=1.0,
                unit="",
                free=True,
                doc="Bond albedo of the Lambertian Earth (planetary mean 0.30)",
            ),
        ),
        doc=(
            "Sunlight reflected by the Earth (Lambertian sphere of albedo A over the lit cap "
            "seen from the satellite) onto the facets, through their BRDF; not dimmed by "
            "the Earth's shadow."
        ),
        signature=Signature(
            "a smooth excess where the direct signal is faint, strongest near the "
            "terminator and in the umbra; grows with the satellite's view of lit Earth",
            (("shadow_distance_km", "mean"), ("brightness", "mean")),
        ),
        strengths=(Strength("albedo", 0.2, 0.4, "Earth's Bond albedo 0.30 ± cloud cover"),),
    )
)
