"""The one place where the stages of a light curve are composed.

geometry → attitude → reflectance → radiometry → noise (docs/architecture.md):

1. **geometry** (:class:`Geometry`): per-sample Sun and observer directions
   in the observation frame, range, zenith angle, apparent rate and the
   solar-disc fraction, for a batch of C curves of T samples;
2. **attitude** (:class:`~rsolc.attitude.models.AttitudeModel`, one per
   curve): the directions in the mesh frame (:class:`BodyDirections`);
3. **reflectance** (Eq. 9, 12–14): intensity, visible-illuminated area per
   material, projected area (:class:`Reflection`);
4. **radiometry** (Eq. 15–24): the expected signal and its variance
   (:class:`Signal`);
5. **noise** (Eq. 25–27): the noisy draw and the digital counts.

Optional effects (rsolc.physics) act on one stage each: after the stage
computes its state, each effect named for that stage gets the state and a
:class:`StageContext` and returns the new state. With no effect on, the
chain is the paper's, bit for bit (tests/golden).

Everything that produces a light curve calls :func:`simulate_curves`
(``observe``, dataset simulation) or, to redraw only the noise of stored
expected signals (training's fresh noise), :func:`redraw_noise`.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc import _core
from rsolc.attitude.models import AttitudeModel, BodyFixed, FixedAxisAttitude
from rsolc.errors import InputError
from rsolc.noise.counts import digital_counts, readout_telescope
from rsolc.physics.registry import STAGES, Effect, EffectSetting, get_effect
from rsolc.radiometry.profiles import Site, Telescope
from rsolc.reflectance.satellite import SatelliteModel

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Geometry:
    """Per-sample geometry of C curves of T samples, observation frame.

    Attributes
    ----------
    times_s : ndarray (T,)
        Seconds since each curve starts.
    sun, observer : ndarray (C, T, 3)
        Unit vectors from the satellite to the Sun and to the observer.
    range_m : ndarray (C, T)
        Satellite–observer distance, m.
    zenith_rad : ndarray (C, T)
        Zenith angle of the satellite at the site.
    angular_rate_rad_s : ndarray (C, T)
        Apparent angular rate across the sky (streaking).
    illumination : ndarray (C, T)
        Fraction of the solar disc seen from the satellite, in [0, 1].
    sun_altitude_rad : ndarray (C, T) or None
        The Sun's altitude at the site, where known (passes); effects that
        need it (twilight_sky) refuse a geometry without it.
    position_m : ndarray (C, T, 3) or None
        The satellite's geocentric position in the observation frame, m,
        where known (passes; earth_shadow and earthshine need it).
    sun_distance_m : ndarray (C, T) or None
        Distance from the satellite to the Sun, m, where known.
    """

    times_s: F64
    sun: F64
    observer: F64
    range_m: F64
    zenith_rad: F64
    angular_rate_rad_s: F64
    illumination: F64
    sun_altitude_rad: F64 | None = None
    position_m: F64 | None = None
    sun_distance_m: F64 | None = None

    @property
    def shape(self) -> tuple[int, int]:
        """(C, T)."""
        return (int(self.range_m.shape[0]), int(self.range_m.shape[1]))


@dataclass(frozen=True)
class BodyDirections:
    """Sun and observer directions in the mesh frame, (C, T, 3) each."""

    sun: F64
    observer: F64


@dataclass(frozen=True)
class Reflection:
    """The kernel's output: intensity (C, T) m^2 sr^-1, area per material
    (C, T, M) m^2, projected area (C, T) m^2.

    ``secondary_intensity`` (C, T), where an effect sets it, is intensity from
    light other than the direct Sun (earthshine), in the same units: the
    Earth's shadow (``Geometry.illumination``) dims ``intensity`` only.
    """

    intensity: F64
    material_area: F64
    projected_area: F64
    secondary_intensity: F64 | None = None


@dataclass(frozen=True)
class Signal:
    """The expected signal chain (Eq. 15–26), each (C, T).

    ``q_so`` e-/s, ``q_sky`` e-/pixel/s, ``m0``, ``m``, ``m_dl`` pixels,
    ``fraction`` captured, ``mean`` mu e-, ``variance`` sigma^2 e-^2, ``snr``.

    ``readout_pixels`` (C, T), where an effect sets it (saturation), is the
    number of pixels the transect is read out as, each already clipped by
    that effect: the digitisation then keeps Eq. 27's gain but clamps the
    sum at that many pixels' full scale instead of one.
    """

    q_so: F64
    q_sky: F64
    m0: F64
    m: F64
    m_dl: F64
    fraction: F64
    mean: F64
    variance: F64
    snr: F64
    readout_pixels: F64 | None = None


@dataclass(frozen=True)
class StageContext:
    """What a stage hook may read besides the state it transforms.

    ``params`` holds the effect's parameter values; ``geometry`` is the
    (possibly effect-modified) geometry of the batch; ``attitudes`` its
    curves' attitude models (empty before the attitude stage); ``threads``
    the engine threads; ``body`` the mesh-frame directions (after the
    attitude stage).
    """

    model: SatelliteModel
    telescope: Telescope
    site: Site
    geometry: Geometry
    params: Mapping[str, float] = field(default_factory=dict)
    attitudes: tuple[AttitudeModel, ...] = ()
    threads: int = 0
    body: BodyDirections | None = None


@dataclass(frozen=True)
class LightCurves:
    """Everything the pipeline computed for a batch of C curves."""

    geometry: Geometry
    body: BodyDirections
    reflection: Reflection
    signal: Signal
    magnitude: F64
    signal_e: F64
    counts: NDArray[np.int64]
    effects: tuple[EffectSetting, ...] = ()


def _resolve(effects: Sequence[EffectSetting]) -> dict[str, list[tuple[Effect, EffectSetting]]]:
    by_stage: dict[str, list[tuple[Effect, EffectSetting]]] = {s: [] for s in STAGES}
    for setting in effects:
        if setting.draws:
            raise InputError(
                f"effect {setting.name}: parameters drawn per curve "
                f"({', '.join(k for k, _, _ in setting.draws)}) need a dataset "
                "(rsolc simulate); give values here"
            )
        effect = get_effect(setting.name)
        by_stage[effect.stage].append((effect, setting))
    return by_stage


def _apply(hooks: list[tuple[Effect, EffectSetting]], state: Any, ctx: StageContext) -> Any:
    for effect, setting in hooks:
        state = effect.hook(state, replace(ctx, params=setting.values))
    return state


def to_body_frame(geometry: Geometry, attitudes: Sequence[AttitudeModel]) -> BodyDirections:
    """The attitude stage: each curve's directions through its attitude model."""
    n_c, n_t = geometry.shape
    if len(attitudes) != n_c:
        raise InputError(f"need one attitude model per curve: {n_c} curves, {len(attitudes)}")
    if n_c > 1 and all(type(a) is FixedAxisAttitude for a in attitudes):
        # Many fixed-axis curves (a dataset block, a fit's swarm): one engine call,
        # each sample's matrix shared by the Sun and the observer; bit for bit the
        # per-curve result.
        fixed = [a for a in attitudes if isinstance(a, FixedAxisAttitude)]
        angles = np.stack([a.maneuver.rate_and_angle(geometry.times_s)[1] for a in fixed])
        sun_b, obs_b = _core.rotate_pairs_to_mesh_frame(
            np.ascontiguousarray([a.axis for a in fixed], dtype=np.float64),
            np.ascontiguousarray([a.initial for a in fixed], dtype=np.float64),
            np.ascontiguousarray(angles),
            np.ascontiguousarray(geometry.sun, dtype=np.float64),
            np.ascontiguousarray(geometry.observer, dtype=np.float64),
        )
        return BodyDirections(sun_b, obs_b)
    sun = np.empty((n_c, n_t, 3))
    obs = np.empty((n_c, n_t, 3))
    for c, att in enumerate(attitudes):
        sun[c], obs[c] = att.to_body(geometry.times_s, geometry.sun[c], geometry.observer[c])
    return BodyDirections(sun, obs)


#: The Signal fields the engine's radiometry returns.
_CHAIN_FIELDS = ("q_so", "q_sky", "m0", "m", "m_dl", "fraction", "mean", "variance", "snr")


def expected_signal(
    reflection: Reflection,
    geometry: Geometry,
    telescope: Telescope,
    site: Site,
    threads: int = 0,
) -> Signal:
    """The radiometry stage (Eq. 15–24) over a (C, T) batch."""
    shape = geometry.shape
    intensity, illumination = reflection.intensity, geometry.illumination
    if reflection.secondary_intensity is not None:
        # Light the Earth's shadow does not dim joins after the shadow's factor.
        intensity = intensity * illumination + reflection.secondary_intensity
        illumination = np.ones_like(illumination)
    chain = _core.expected_signal(
        np.ascontiguousarray(intensity).ravel(),
        geometry.range_m.ravel(),
        geometry.zenith_rad.ravel(),
        geometry.angular_rate_rad_s.ravel(),
        reflection.projected_area.ravel(),
        np.ascontiguousarray(illumination).ravel(),
        telescope.to_core(),
        site.atmosphere(),
        threads,
    )
    return Signal(**{k: chain[k].reshape(shape) for k in _CHAIN_FIELDS})


def expected_curves(
    model: SatelliteModel,
    telescope: Telescope,
    site: Site,
    geometry: Geometry,
    attitudes: Sequence[AttitudeModel],
    *,
    effects: Sequence[EffectSetting] = (),
    threads: int = 0,
) -> tuple[Geometry, BodyDirections, Reflection, Signal]:
    """Every stage but the noise draw: the expected signal and its variance
    (what a fit compares a recording with). Returns the (effect-modified)
    geometry, the body directions, the reflection and the signal; the signal
    is checked finite."""
    hooks = _resolve(effects)
    ctx = StageContext(model, telescope, site, geometry, threads=threads)
    geometry = _apply(hooks["geometry"], geometry, ctx)
    ctx = replace(ctx, geometry=geometry, attitudes=tuple(attitudes))
    body = _apply(hooks["attitude"], to_body_frame(geometry, attitudes), ctx)
    ctx = replace(ctx, body=body)
    reflection = _apply(
        hooks["reflectance"], Reflection(*model.reflect(body.sun, body.observer, threads)), ctx
    )
    signal = _apply(
        hooks["radiometry"], expected_signal(reflection, geometry, telescope, site, threads), ctx
    )
    # Noise effects change mu and sigma^2 before the draw; the stored variance
    # is then the variance the counts were drawn with (redraw_noise reuses it).
    signal = _apply(hooks["noise"], signal, ctx)
    check_finite_signal(reflection, signal, telescope, site, effects)
    return geometry, body, reflection, signal


def simulate_curves(
    model: SatelliteModel,
    telescope: Telescope,
    site: Site,
    geometry: Geometry,
    attitudes: Sequence[AttitudeModel],
    *,
    seed: int,
    first_curve_index: int = 0,
    effects: Sequence[EffectSetting] = (),
    threads: int = 0,
) -> LightCurves:
    """Light curves of C curves: the whole chain, with the effects named.

    Parameters
    ----------
    model, telescope, site
        The satellite and the instrument.
    geometry : Geometry
        The batch's geometry (C curves, T samples).
    attitudes : sequence of AttitudeModel
        One per curve.
    seed, first_curve_index : int
        The noise key of row 0; row c gets curve index ``first_curve_index + c``.
    effects : sequence of EffectSetting
        Optional physics (rsolc.physics), applied at their stages in this order.
    threads : int
        Engine threads; 0 = all cores (or RSOLC_NUM_THREADS).

    Returns
    -------
    LightCurves
    """
    geometry, body, reflection, signal = expected_curves(
        model, telescope, site, geometry, attitudes, effects=effects, threads=threads
    )
    signal_e, counts = digital_counts(
        signal.mean,
        signal.variance,
        readout_telescope(telescope, signal.readout_pixels),
        seed=seed,
        first_curve_index=first_curve_index,
        threads=threads,
    )
    shape = geometry.shape
    magnitude = _core.apparent_magnitude(
        reflection.intensity.ravel(), geometry.range_m.ravel()
    ).reshape(shape)
    return LightCurves(
        geometry, body, reflection, signal, magnitude, signal_e, counts, tuple(effects)
    )


def _row(value: Any, c: int) -> Any:
    return None if value is None else value[c : c + 1]


def geometry_row(geometry: Geometry, c: int) -> Geometry:
    """Curve ``c`` of a batch as a batch of one."""
    return Geometry(
        times_s=geometry.times_s,
        **{
            f: _row(getattr(geometry, f), c)
            for f in Geometry.__dataclass_fields__
            if f != "times_s"
        },
    )


def _stack(items: Sequence[Any]) -> Any:
    """Concatenate dataclasses of (1, ...) arrays along the curve axis (None stays None)."""
    first = items[0]
    values = {}
    for f in first.__dataclass_fields__:
        column = [getattr(x, f) for x in items]
        if f == "times_s" or f == "effects":
            values[f] = column[0]
        elif all(v is None for v in column):
            values[f] = None
        elif any(v is None for v in column):
            raise ValueError(f"cannot stack {f}: present in some curves only")
        else:
            values[f] = np.concatenate(column, axis=0)
    return type(first)(**values)


def stack_curves(parts: Sequence[LightCurves]) -> LightCurves:
    """Light curves of single-curve runs as one batch (effects: those of the first)."""
    return LightCurves(
        geometry=_stack([p.geometry for p in parts]),
        body=_stack([p.body for p in parts]),
        reflection=_stack([p.reflection for p in parts]),
        signal=_stack([p.signal for p in parts]),
        magnitude=np.concatenate([p.magnitude for p in parts]),
        signal_e=np.concatenate([p.signal_e for p in parts]),
        counts=np.concatenate([p.counts for p in parts]),
        effects=parts[0].effects,
    )


#: The quantities checked for NaN/inf before the noise draw, in chain order:
#: the first that is not finite names where the signal went wrong.
_CHAIN = (
    ("reflectance", "intensity"),
    ("reflectance", "projected_area"),
    ("radiometry", "q_so"),
    ("radiometry", "q_sky"),
    ("radiometry", "m0"),
    ("radiometry", "m"),
    ("radiometry", "m_dl"),
    ("radiometry", "fraction"),
    ("radiometry", "mean"),
    ("radiometry", "variance"),
)


def check_finite_signal(
    reflection: Reflection,
    signal: Signal,
    telescope: Telescope,
    site: Site,
    effects: Sequence[EffectSetting] = (),
) -> None:
    """Refuse an expected signal or variance that is NaN or infinite.

    Counts drawn from a non-finite signal would be a dataset of garbage; the
    error names the first quantity of the chain that is not finite, and the
    profiles (and effects) that made it.

    Raises
    ------
    InputError
        ``signal.mean`` or ``signal.variance`` holds NaN or inf.
    """
    if np.isfinite(signal.mean).all() and np.isfinite(signal.variance).all():
        return
    state = {"reflectance": reflection, "radiometry": signal}
    stage, name = next(
        ((st, n) for st, n in _CHAIN if not np.isfinite(getattr(state[st], n)).all()),
        ("radiometry", "mean"),
    )
    values = np.asarray(getattr(state[stage], name))
    bad = int(np.count_nonzero(~np.isfinite(values)))
    made_by = f"telescope {telescope.name!r}, site {site.name!r}"
    if effects:
        made_by += ", effects " + ", ".join(e.name for e in effects)
    raise InputError(
        f"the expected signal is not finite: {stage} {name} is NaN or inf in {bad} of "
        f"{values.size} samples ({made_by}); check these profiles' values"
    )


def redraw_noise(
    mean: ArrayLike,
    variance: ArrayLike,
    telescope: Telescope,
    *,
    seed: int,
    first_curve_index: int = 0,
    threads: int = 0,
) -> NDArray[np.int64]:
    """Counts for stored expected signals under a new noise key (the noise stage
    alone: the stored variance already holds every noise effect)."""
    _, counts = digital_counts(
        mean,
        variance,
        telescope,
        seed=seed,
        first_curve_index=first_curve_index,
        threads=threads,
    )
    return counts


# --------------------------------------------------------------------------- observe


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
    effects: Sequence[EffectSetting] = (),
    threads: int = 0,
) -> Observation:
    """Simulate what the telescope records for given mesh-frame geometry.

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
    effects : sequence of EffectSetting, optional
        Optional physics (rsolc.physics).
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

    geometry = Geometry(
        times_s=np.zeros(n),  # the directions are already in the mesh frame
        sun=sun[None],
        observer=obs[None],
        range_m=range_m[None],
        zenith_rad=zenith[None],
        angular_rate_rad_s=rate[None],
        illumination=illum[None],
    )
    lc = simulate_curves(
        model,
        telescope,
        site,
        geometry,
        [BodyFixed()],
        seed=seed,
        first_curve_index=curve_index,
        effects=effects,
        threads=threads,
    )
    s = lc.signal
    return Observation(
        intensity=lc.reflection.intensity[0],
        material_area=lc.reflection.material_area[0],
        projected_area=lc.reflection.projected_area[0],
        magnitude=lc.magnitude[0],
        q_so=s.q_so[0],
        q_sky=s.q_sky[0],
        m0=s.m0[0],
        m=s.m[0],
        m_dl=s.m_dl[0],
        fraction=s.fraction[0],
        electrons=s.mean[0],
        variance=s.variance[0],
        snr=s.snr[0],
        signal_e=lc.signal_e[0],
        counts=lc.counts[0],
        material_names=model.materials.names,
    )
