"""The public light-curve computation over the native engine.

:func:`observe` runs the whole chain for given body-frame directions:
reflection (Eq. 9, 10, 12–14), radiometry (Eq. 15–19), atmosphere and
sampling (Eq. 20–24) and noise (Eq. 25–27). docs/physics.md has each step.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc import _core
from rsolc.errors import InputError
from rsolc.model import SatelliteModel
from rsolc.profiles import Site, Telescope

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Observation:
    """One simulated light curve, per sample (arrays of shape (N,) unless noted).

    Attributes
    ----------
    intensity : sum_j A_j rho_j cos(theta_i) cos(theta_r), m^2 sr^-1
    material_area : visible-and-illuminated area per material (Eq. 9), (N, M), m^2
    projected_area : area projected toward the observer, m^2
    magnitude : apparent magnitude (Eq. 10); inf where nothing reflects
    q_so : signal rate at the focal plane (Eq. 16), e-/s
    q_sky : sky rate per pixel (Eq. 19), e-/pixel/s
    m0, m, m_dl : pixels at rest, occupied, and in the transect (Eq. 22–24)
    fraction : captured fraction of the signal
    electrons : expected signal mu (Eq. 26), e-
    variance : noise variance sigma^2 (Eq. 26), e-^2
    snr : instantaneous SNR (Eq. 25)
    signal_e : the noisy draw, e-
    counts : digital counts (Eq. 27), int64
    material_names : names of the columns of material_area
    """

    intensity: F64
    material_area: F64
    projected_area: F64
    magnitude: F64
    q_so: F64
    q_sky: F64
    m0: F64
    m: F64
    m_dl: F64
    fraction: F64
    electrons: F64
    variance: F64
    snr: F64
    signal_e: F64
    counts: NDArray[np.int64]
    material_names: tuple[str, ...]


def _unit_rows(v: ArrayLike, name: str) -> F64:
    a = np.ascontiguousarray(v, dtype=np.float64)
    if a.ndim != 2 or a.shape[1] != 3:
        raise InputError(f"{name} must have shape (N, 3), got {a.shape}")
    norm = np.linalg.norm(a, axis=1)
    if not np.all(np.isfinite(norm)) or np.any(norm == 0.0):
        raise InputError(f"{name} must hold finite non-zero vectors")
    return np.ascontiguousarray(a / norm[:, None])


def _per_sample(v: ArrayLike, n: int, name: str) -> F64:
    a = np.asarray(v, dtype=np.float64)
    if a.ndim == 0:
        return np.full(n, float(a))
    if a.shape != (n,):
        raise InputError(f"{name} must be a scalar or have shape ({n},), got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise InputError(f"{name} must be finite")
    return np.ascontiguousarray(a)


def observe(
    model: SatelliteModel,
    telescope: Telescope,
    site: Site,
    sun_body: ArrayLike,
    observer_body: ArrayLike,
    range_km: ArrayLike,
    zenith_deg: ArrayLike,
    *,
    angular_rate_deg_s: ArrayLike = 0.0,
    illumination: ArrayLike = 1.0,
    seed: int = 0,
    curve_index: int = 0,
    threads: int = 0,
) -> Observation:
    """Simulate what the telescope records for given geometry.

    Parameters
    ----------
    model : SatelliteModel
        Mesh and materials.
    telescope : Telescope
    site : Site
    sun_body, observer_body : array_like, shape (N, 3)
        Directions from the satellite to the Sun and to the observer in the
        mesh frame (normalised here).
    range_km : array_like, shape (N,) or scalar
        Satellite–observer distance.
    zenith_deg : array_like, shape (N,) or scalar
        Zenith angle of the satellite at the site.
    angular_rate_deg_s : array_like, optional
        Apparent angular rate of the satellite across the sky (streaking).
    illumination : array_like, optional
        Fraction of the solar disc the satellite sees (1 = full Sun).
    seed, curve_index : int
        The noise key: the same pair gives the same noise.
    threads : int
        Engine threads; 0 = all cores (or RSOLC_NUM_THREADS).

    Returns
    -------
    Observation
    """
    sun = _unit_rows(sun_body, "sun_body")
    obs = _unit_rows(observer_body, "observer_body")
    n = sun.shape[0]
    if obs.shape[0] != n:
        raise InputError(f"observer_body must have shape ({n}, 3) like sun_body, got {obs.shape}")
    range_m = _per_sample(range_km, n, "range_km") * 1e3
    zenith = np.radians(_per_sample(zenith_deg, n, "zenith_deg"))
    rate = np.radians(_per_sample(angular_rate_deg_s, n, "angular_rate_deg_s"))
    illum = _per_sample(illumination, n, "illumination")
    if np.any(range_m <= 0):
        raise InputError("range_km must be > 0")
    if np.any((zenith < 0) | (zenith >= math.pi / 2)):
        raise InputError("zenith_deg must be in [0, 90)")
    if np.any((illum < 0) | (illum > 1)):
        raise InputError("illumination must be in [0, 1]")

    intensity, material_area, projected = model.reflect(sun, obs, threads)
    chain = _core.expected_signal(
        intensity,
        range_m,
        zenith,
        rate,
        projected,
        illum,
        telescope.to_core(),
        site.atmosphere(),
        threads,
    )
    signal_e, counts = _core.digital_counts(
        chain["mean"],
        chain["variance"],
        seed,
        curve_index,
        telescope.full_well_e,
        telescope.adc_bits,
        threads,
    )
    return Observation(
        intensity=intensity,
        material_area=material_area,
        projected_area=projected,
        magnitude=_core.apparent_magnitude(intensity, range_m),
        q_so=chain["q_so"],
        q_sky=chain["q_sky"],
        m0=chain["m0"],
        m=chain["m"],
        m_dl=chain["m_dl"],
        fraction=chain["fraction"],
        electrons=chain["mean"],
        variance=chain["variance"],
        snr=chain["snr"],
        signal_e=signal_e,
        counts=counts,
        material_names=model.materials.names,
    )
