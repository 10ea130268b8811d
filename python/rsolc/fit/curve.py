"""Fit the simulation to one recorded light curve: attitude inversion (issue 12).

The model is the pipeline's expected counts (rsolc.pipeline.expected_curves)
for the recording's own geometry; the likelihood is Gaussian with the
engine's own noise model at the model (Eq. 26 variance, digitisation's 1/12
DN² included), gaps (NaN counts) skipped:

    −2 ln L = Σ_t [(c_t − g μ_t)² / V_t(g) + ln V_t(g)],
    V_t(g) = g² (2^b / N_well)² σ²_t + 1/12,  μ_t in DN,

with g a photometric gain. Free parameters: the initial orientation R0 (a
rotation vector), the rotation axis (cos of its polar angle and its azimuth),
the maneuver form's own parameters and g (profiled: for each trial attitude
the g that minimises the weighted squares is used, then refined with the
rest). The search: PySwarms' global-best swarm over the box, the whole swarm
evaluated in one batched pipeline call, then PRAXIS from the swarm's best;
several independent swarms (docs/physics.md §20).
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.attitude.maneuvers import KIND_CLASS, Maneuver
from rsolc.attitude.models import FixedAxisAttitude
from rsolc.errors import InputError
from rsolc.fit.defaults import CURVE_ITERATIONS, CURVE_PARTICLES, CURVE_SWARMS
from rsolc.fit.refine import RefineSettings, praxis_seed
from rsolc.fit.swarm import SwarmSettings, swarm_candidates
from rsolc.physics.registry import EffectSetting
from rsolc.pipeline import Geometry, expected_curves
from rsolc.radiometry.profiles import Site, Telescope
from rsolc.reflectance.satellite import SatelliteModel

F64 = NDArray[np.float64]

#: Fewest valid samples a fit accepts.
MIN_SAMPLES = 50
#: Gain searched within [1/GAIN_SPAN, GAIN_SPAN] (profiled in between).
GAIN_SPAN = 1.5
#: Eq. 27 floors the scaled signal, so a count's expectation is the signal in
#: DN less half a count (σ ≫ 1 DN).
FLOOR_OFFSET_DN = 0.5


@dataclass(frozen=True)
class Form:
    """One maneuver form and the box of its own parameters.

    ``names`` are Maneuver fields except ``t_stop_s`` (the constant forms'
    deceleration is α = ω0 / t_stop); ``log`` marks parameters searched in log10.
    """

    kind: str
    names: tuple[str, ...]
    lower: tuple[float, ...]
    upper: tuple[float, ...]
    log: tuple[bool, ...]

    def maneuver(self, values: Sequence[float], duration_s: float) -> Maneuver:
        """The Maneuver of these parameter values."""
        p = dict(zip(self.names, (float(v) for v in values), strict=True))
        if "t_stop_s" in p:
            t_stop = p.pop("t_stop_s")
            p["alpha_deg_s2"] = p["omega0_deg_s"] / t_stop
        return Maneuver(self.kind, duration_s=duration_s, **p)


#: The forms of each class (bounds: the dataset's ranges, docs/physics.md §10, widened).
FORMS: dict[str, tuple[Form, ...]] = {
    "inactive": (Form("inactive", (), (), (), ()),),
    "tumbling": (Form("tumbling", ("omega0_deg_s",), (0.0,), (40.0,), (False,)),),
    "stabilizing": (
        Form(
            "stabilizing_damped",
            ("omega0_deg_s", "half_life_s", "period_s"),
            (0.0, 1.0, 1.0),
            (40.0, 240.0, 120.0),
            (False, True, True),
        ),
        Form(
            "stabilizing_constant",
            ("omega0_deg_s", "t_stop_s"),
            (0.0, 10.0),
            (40.0, 480.0),
            (False, True),
        ),
    ),
    "accelerating": (
        Form(
            "accelerating_damped",
            ("omega0_deg_s", "half_life_s", "period_s"),
            (0.0, 1.0, 1.0),
            (40.0, 240.0, 120.0),
            (False, True, True),
        ),
        Form(
            "accelerating_constant",
            ("omega0_deg_s", "t_stop_s"),
            (0.0, 10.0),
            (40.0, 480.0),
            (False, True),
        ),
    ),
}

#: Attitude parameters common to every form: rotation vector of R0 (3), the
#: axis's cos(polar angle) and azimuth (2).
ATTITUDE_NAMES = ("r0_x", "r0_y", "r0_z", "axis_cos_theta", "axis_phi")
_ATT_LO = np.array([-math.pi, -math.pi, -math.pi, -1.0, -math.pi])
_ATT_HI = np.array([math.pi, math.pi, math.pi, 1.0, math.pi])


def rotation_matrix(rotvec: F64) -> F64:
    """Rotation matrix of a rotation vector (Rodrigues)."""
    v = np.asarray(rotvec, dtype=np.float64)
    angle = float(np.linalg.norm(v))
    if angle < 1e-12:
        return np.eye(3)
    k = v / angle
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    return np.asarray(np.eye(3) + math.sin(angle) * kx + (1.0 - math.cos(angle)) * (kx @ kx))


def axis_vector(cos_theta: float, phi: float) -> F64:
    """The unit axis of polar-angle cosine and azimuth."""
    s = math.sqrt(max(0.0, 1.0 - cos_theta * cos_theta))
    return np.array([s * math.cos(phi), s * math.sin(phi), cos_theta])


@dataclass(frozen=True)
class CurveData:
    """A recording reduced to what the fit needs: counts (NaN in gaps) at times."""

    time_s: F64
    counts: F64

    @property
    def valid(self) -> NDArray[np.bool_]:
        """Samples that hold a count."""
        return np.isfinite(self.counts)


@dataclass(frozen=True)
class CurveProblem:
    """The model of one recording: satellite, instrument, geometry (C = 1), effects."""

    model: SatelliteModel
    telescope: Telescope
    site: Site
    geometry: Geometry
    data: CurveData
    effects: tuple[EffectSetting, ...] = ()
    threads: int = 0
    #: Fewest valid samples accepted (the swarm's coarse copy takes any).
    min_samples: int = MIN_SAMPLES
    #: The duration model maneuvers are given (None: the recording's span); a
    #: recording's own maneuver keeps its duration (diagnose --attitude metadata).
    duration_s: float | None = None
    #: A factor (T,) on the object's expected light, sample by sample (diagnose's
    #: description of a localised mismatch that no effect explains); None: 1.
    modulation: F64 | None = None

    def __post_init__(self) -> None:
        n = int(np.count_nonzero(self.data.valid))
        if n < self.min_samples:
            raise InputError(f"the recording has {n} valid samples; a fit needs {MIN_SAMPLES}")

    def subsampled(self, stride: int) -> CurveProblem:
        """The same problem on every ``stride``-th sample (the swarm's coarse stage)."""
        if stride <= 1:
            return self
        g = self.geometry
        cut = {
            f: (v[:, ::stride] if isinstance(v, np.ndarray) and f != "times_s" else v)
            for f in Geometry.__dataclass_fields__
            for v in [getattr(g, f)]
        }
        cut["times_s"] = g.times_s[::stride]
        data = CurveData(self.data.time_s[::stride], self.data.counts[::stride])
        return CurveProblem(
            self.model,
            self.telescope,
            self.site,
            Geometry(**cut),
            data,
            self.effects,
            self.threads,
            min_samples=1,
            duration_s=self.duration_s,
            modulation=None if self.modulation is None else self.modulation[::stride],
        )

    @property
    def maneuver_duration_s(self) -> float:
        """The duration a model maneuver is given: ``duration_s``, else the
        recording's span (≥ 1 s)."""
        if self.duration_s is not None:
            return self.duration_s
        return max(float(self.data.time_s[-1] - self.data.time_s[0]) + 1e-9, 1.0)

    @property
    def full_scale_dn(self) -> float:
        """The ADC's largest count, 2^b − 1."""
        return float(2**self.telescope.adc_bits - 1)

    @property
    def dn_per_electron(self) -> float:
        """Eq. 27's gain, DN per electron."""
        return float(2.0**self.telescope.adc_bits / self.telescope.full_well_e)

    def expected(self, maneuvers: Sequence[Maneuver], axes: F64, initials: F64) -> tuple[F64, F64]:
        """Expected counts μ (DN) and their variance (DN², digitisation included) of P
        attitudes at unit gain, each (P, T): one batched pipeline call."""
        p = len(maneuvers)
        g = self.geometry
        rows = {
            f: (np.broadcast_to(v, (p, *v.shape[1:])) if isinstance(v, np.ndarray) else v)
            for f in Geometry.__dataclass_fields__
            if f != "times_s"
            for v in [getattr(g, f)]
        }
        batch = Geometry(times_s=g.times_s, **{k: v for k, v in rows.items()})
        attitudes = [FixedAxisAttitude(m, axes[i], initials[i]) for i, m in enumerate(maneuvers)]
        _, _, _, signal = expected_curves(
            self.model,
            self.telescope,
            self.site,
            batch,
            attitudes,
            effects=self.effects,
            threads=self.threads,
        )
        k = self.dn_per_electron
        mean, variance = signal.mean, signal.variance
        if self.modulation is not None:
            # The object's light times m: its shot noise scales with it, the
            # background's does not.
            m = self.modulation[None, :]
            variance = variance + (m - 1.0) * mean
            mean = mean * m
        return mean * k, variance * k * k + 1.0 / 12.0


def profiled_gain(counts: F64, mu: F64, var: F64) -> F64:
    """Per row, the gain minimising Σ (c − g μ)² / V over valid samples above zero
    (V at g = 1; clamped zeros carry little about the scale), clipped to
    [1/GAIN_SPAN, GAIN_SPAN]."""
    w = np.where(counts > 0, 1.0 / var, 0.0)
    num = np.nansum(w * (counts + FLOOR_OFFSET_DN) * mu, axis=-1)
    den = np.nansum(w * mu * mu, axis=-1)
    g = np.divide(num, den, out=np.ones_like(num), where=den > 0)
    return np.asarray(np.clip(g, 1.0 / GAIN_SPAN, GAIN_SPAN))


def _clamped_z2(a: F64) -> F64:
    """E[z² | z < a] of a standard normal z: 1 − a φ(a)/Φ(a) (φ/Φ through logs)."""
    from scipy.special import log_ndtr

    a = np.asarray(a, dtype=np.float64)
    ratio = np.exp(-0.5 * a * a - 0.5 * math.log(2.0 * math.pi) - log_ndtr(a))
    return np.asarray(1.0 - a * ratio)


def neg2_log_likelihood(
    counts: F64, mu: F64, var: F64, gain: F64, full_scale: float = math.inf
) -> tuple[F64, F64]:
    """(−2 ln L, χ²) per row at the given gains, gaps skipped.

    The model of a count is g μ − ½ (Eq. 27 floors). Counts at 0 or at the
    ADC's ``full_scale`` are censored (Eq. 27 clamps the
    draw): their likelihood is the probability of the clamp, Φ(a) with
    a = (½ − m)/σ or (m − full_scale + ½)/σ, m = g μ − ½, and their χ² term the expected
    z² of a clamped draw, E[z² | z < a] = 1 − a φ(a)/Φ(a), so that χ² per
    sample has mean 1 at the true model however many samples are clamped
    (a one-sided residual, 0 for most clamped samples, made χ²/dof about
    1 − the clamped share; docs/physics.md §20).
    """
    from scipy.special import log_ndtr

    g = np.asarray(gain, dtype=np.float64)[..., None]
    # Eq. 27 floors: a count c stands for a signal in [c, c + 1), E[c] = g mu - 1/2.
    model = g * mu - FLOOR_OFFSET_DN
    v = g * g * (var - 1.0 / 12.0) + 1.0 / 12.0
    sd = np.sqrt(v)
    valid = np.isfinite(counts)
    low = valid & (counts <= 0.0)
    high = valid & (counts >= full_scale)
    free = valid & ~low & ~high
    r2 = np.where(free, (counts - model) ** 2 / v, 0.0)
    z_low = (0.5 - model) / sd
    z_high = (model - full_scale + 0.5) / sd
    for clamped, z in ((low, z_low), (high, z_high)):
        if clamped.any():
            m = np.broadcast_to(clamped, r2.shape)
            r2[m] += _clamped_z2(np.broadcast_to(z, r2.shape)[m])
    chi2 = r2.sum(axis=-1)
    neg2 = np.where(free, (counts - model) ** 2 / v + np.log(v), 0.0)
    neg2 = neg2 - 2.0 * np.where(low, log_ndtr(z_low), 0.0)
    neg2 = neg2 - 2.0 * np.where(high, log_ndtr(z_high), 0.0)
    return neg2.sum(axis=-1), chi2


@dataclass
class FitResult:
    """The best fit of one form."""

    form: Form
    x: F64  # attitude (5) + form parameters + [log10 gain]
    neg2_log_l: float
    chi2: float
    n_samples: int
    n_parameters: int
    evaluations: int
    optima: list[tuple[float, F64]] = field(default_factory=list)

    @property
    def bic(self) -> float:
        """k ln N − 2 ln L."""
        return float(self.n_parameters * math.log(self.n_samples) + self.neg2_log_l)

    @property
    def chi2_dof(self) -> float:
        """χ² per degree of freedom."""
        return float(self.chi2 / max(self.n_samples - self.n_parameters, 1))


def _unpack(form: Form, u: F64) -> tuple[F64, F64, list[float]]:
    """Search vector → (R0, axis, form parameter values)."""
    r0 = rotation_matrix(u[:3])
    axis = axis_vector(float(u[3]), float(u[4]))
    own = u[5 : 5 + len(form.names)]
    values = [10.0**v if lg else v for v, lg in zip(own, form.log, strict=True)]
    return r0, axis, values


def _box(form: Form) -> tuple[F64, F64]:
    lo = [np.log10(v) if lg else v for v, lg in zip(form.lower, form.log, strict=True)]
    hi = [np.log10(v) if lg else v for v, lg in zip(form.upper, form.log, strict=True)]
    return np.concatenate([_ATT_LO, lo]), np.concatenate([_ATT_HI, hi])


def _costs(problem: CurveProblem, form: Form, us: F64, gains: F64 | None) -> F64:
    """−2 ln L of each search vector (rows); ``gains`` None: profiled."""
    mans, axes, initials = [], [], []
    for u in us:
        r0, axis, values = _unpack(form, u)
        mans.append(form.maneuver(values, problem.maneuver_duration_s))
        axes.append(axis)
        initials.append(r0)
    mu, var = problem.expected(mans, np.array(axes), np.array(initials))
    c = problem.data.counts[None, :]
    g = profiled_gain(c, mu, var) if gains is None else gains
    neg2, _ = neg2_log_likelihood(c, mu, var, g, problem.full_scale_dn)
    return np.asarray(np.where(np.isfinite(neg2), neg2, np.inf))


def rate_candidates(data: CurveData, n_peaks: int = 3) -> list[float]:
    """Spin rates (deg/s) a periodogram of the counts suggests: the strongest
    Lomb–Scargle peaks f (gaps skipped) as ω0 = 360 f / k for k = 1, 2, 4 (a
    body with two- or four-fold symmetry repeats its curve 2 or 4 times a turn)."""
    from astropy.timeseries import LombScargle  # type: ignore[import-untyped, unused-ignore]

    ok = data.valid
    t, c = data.time_s[ok], data.counts[ok]
    span = float(t[-1] - t[0])
    if span <= 0 or np.ptp(c) == 0:
        return []
    dt = float(np.median(np.diff(t)))
    freq = np.linspace(1.0 / span, 0.5 / dt, 4000)
    power = LombScargle(t, c).power(freq)
    peaks = np.flatnonzero((power[1:-1] > power[:-2]) & (power[1:-1] > power[2:])) + 1
    top = peaks[np.argsort(power[peaks])[::-1][:n_peaks]]
    return [float(360.0 * freq[i] / k) for i in top for k in (1, 2, 4)]


def _initial_positions(
    form: Form, lo: F64, hi: F64, particles: int, rates: Sequence[float], rng: Any, first: int
) -> F64 | None:
    """Uniform starts in the box; where the form has ω0, half the particles start
    at the periodogram's candidate rates (in turn). ``first``: the column of the
    form's first parameter."""
    if "omega0_deg_s" not in form.names or not rates:
        return None
    pos = rng.uniform(lo, hi, size=(particles, lo.size))
    col = first + form.names.index("omega0_deg_s")
    usable = [r for r in rates if lo[col] <= r <= hi[col]]
    for i in range(particles // 2):
        if usable:
            pos[i, col] = usable[i % len(usable)]
    return np.asarray(pos)


#: Phases about the axis scanned for each swarm particle (profiled, not searched).
N_PHASES = 24
#: The swarm stage works on about this many samples (every k-th).
COARSE_SAMPLES = 300
#: Distinct optima of each swarm screened by a short refinement (1: its best only).
CANDIDATES = 3
#: Evaluations of each screening refinement (on the coarse curve).
SCREEN_EVALUATIONS = 400


def _turn(axis: F64, angle: F64) -> F64:
    """Rotations (N, 3, 3) by ``angle`` (N,) about the unit ``axis``."""
    k = axis / np.linalg.norm(axis)
    kx = np.array([[0.0, -k[2], k[1]], [k[2], 0.0, -k[0]], [-k[1], k[0], 0.0]])
    a = np.asarray(angle)[:, None, None]
    return np.asarray(np.eye(3) + np.sin(a) * kx + (1.0 - np.cos(a)) * (kx @ kx))


def _aligning(k_body: F64, k_obs: F64) -> F64:
    """A rotation Q with Q k_body = k_obs (the shortest)."""
    v = np.cross(k_body, k_obs)
    c = float(k_body @ k_obs)
    if np.linalg.norm(v) < 1e-12:
        if c > 0:
            return np.eye(3)
        perp = np.cross(k_body, [1.0, 0.0, 0.0])
        if np.linalg.norm(perp) < 1e-6:
            perp = np.cross(k_body, [0.0, 1.0, 0.0])
        return np.asarray(_turn(perp, np.array([math.pi]))[0])
    vx = np.array([[0.0, -v[2], v[1]], [v[2], 0.0, -v[0]], [-v[1], v[0], 0.0]])
    return np.asarray(np.eye(3) + vx + vx @ vx / (1.0 + c))


def rotvec_of(r: F64) -> F64:
    """The rotation vector of a rotation matrix (angle in [0, π])."""
    angle = math.acos(max(-1.0, min(1.0, (float(np.trace(r)) - 1.0) / 2.0)))
    if angle < 1e-12:
        return np.zeros(3)
    if math.pi - angle < 1e-6:
        # Near a half turn: the axis from the symmetric part.
        m = (r + np.eye(3)) / 2.0
        axis = m[int(np.argmax(np.diag(m)))]
        return np.asarray(axis / np.linalg.norm(axis) * angle)
    w = np.array([r[2, 1] - r[1, 2], r[0, 2] - r[2, 0], r[1, 0] - r[0, 1]])
    return np.asarray(w / (2.0 * math.sin(angle)) * angle)


def _phase_costs(problem: CurveProblem, form: Form, us: F64) -> tuple[F64, NDArray[np.int64]]:
    """Swarm stage: each row (cosθ_obs, φ_obs, cosθ_body, φ_body, form params...)
    with R0 = R_k(ψ) Q, Q taking the body axis to the observation-frame axis,
    at N_PHASES phases ψ: the best −2 ln L of each row and its phase index."""
    psi = 2.0 * math.pi * np.arange(N_PHASES) / N_PHASES
    mans, axes, initials = [], [], []
    for u in us:
        k_obs = axis_vector(float(u[0]), float(u[1]))
        k_body = axis_vector(float(u[2]), float(u[3]))
        own = u[4 : 4 + len(form.names)]
        values = [10.0**v if lg else v for v, lg in zip(own, form.log, strict=True)]
        man = form.maneuver(values, problem.maneuver_duration_s)
        q = _aligning(k_body, k_obs)
        for r in _turn(k_obs, psi):
            mans.append(man)
            axes.append(k_obs)
            initials.append(r @ q)
    mu, var = problem.expected(mans, np.array(axes), np.array(initials))
    c = problem.data.counts[None, :]
    neg2, _ = neg2_log_likelihood(c, mu, var, profiled_gain(c, mu, var), problem.full_scale_dn)
    neg2 = np.where(np.isfinite(neg2), neg2, np.inf).reshape(len(us), N_PHASES)
    return np.asarray(neg2.min(axis=1)), np.asarray(neg2.argmin(axis=1))


def _phase_box(form: Form) -> tuple[F64, F64]:
    lo, hi = _box(form)
    return (
        np.concatenate([[-1.0, -math.pi, -1.0, -math.pi], lo[5:]]),
        np.concatenate([[1.0, math.pi, 1.0, math.pi], hi[5:]]),
    )


def _from_phase_space(form: Form, u: F64, phase: int) -> F64:
    """The search vector (rotation vector of R0, axis, form params) of a phase-space row."""
    k_obs = axis_vector(float(u[0]), float(u[1]))
    k_body = axis_vector(float(u[2]), float(u[3]))
    r0 = _turn(k_obs, np.array([2.0 * math.pi * phase / N_PHASES]))[0] @ _aligning(k_body, k_obs)
    return np.concatenate([rotvec_of(r0), [u[0], u[1]], u[4:]])


def _start(
    problem: CurveProblem, coarse: CurveProblem, form: Form, u: F64, lo_g: F64, hi_g: F64
) -> F64:
    """A refinement start (search vector and log10 gain) from a phase-space row:
    its best phase on the coarse curve, its profiled gain on the full one."""
    _, phase = _phase_costs(coarse, form, u[None, :])
    best = np.clip(_from_phase_space(form, u, int(phase[0])), lo_g[:-1], hi_g[:-1])
    mu, var = _model_at(problem, form, best)
    g0 = float(profiled_gain(problem.data.counts[None, :], mu, var)[0])
    return np.asarray(np.clip(np.concatenate([best, [math.log10(g0)]]), lo_g, hi_g))


def fit_form(
    problem: CurveProblem,
    form: Form,
    *,
    seed: int = 0,
    swarms: int = CURVE_SWARMS,
    swarm: SwarmSettings | None = None,
    refine: RefineSettings | None = None,
) -> FitResult:
    """The best fit of one maneuver form: ``swarms`` independent swarms, each
    refined by PRAXIS (attitude, form parameters and log10 gain together)."""
    from rsolc import _core

    settings = swarm or SwarmSettings(particles=CURVE_PARTICLES, iterations=CURVE_ITERATIONS)
    ref = refine or RefineSettings(max_evaluations=3000, xtol_rel=1e-8, ftol_rel=1e-12)
    from rsolc.rng import generator

    lo, hi = _box(form)
    plo, phi = _phase_box(form)
    optima: list[tuple[float, F64]] = []
    evaluations = 0
    rates = rate_candidates(problem.data)
    coarse = problem.subsampled(max(1, problem.data.time_s.size // COARSE_SAMPLES))
    for run in range(swarms):
        init = _initial_positions(
            form, plo, phi, settings.particles, rates, generator(seed, run, "curve-init"), 4
        )

        def objective(us: F64) -> F64:
            return _phase_costs(coarse, form, np.asarray(us))[0]

        _, candidates = swarm_candidates(
            objective,
            plo,
            phi,
            settings,
            seed=seed,
            run=run,
            stream=f"curve-{form.kind}",
            init_pos=init,
            count=CANDIDATES,
        )
        evaluations += settings.particles * settings.iterations * N_PHASES
        lo_g = np.concatenate([lo, [-math.log10(GAIN_SPAN)]])
        hi_g = np.concatenate([hi, [math.log10(GAIN_SPAN)]])
        starts = [_start(problem, coarse, form, u, lo_g, hi_g) for u in candidates]
        x0 = starts[0]
        if len(starts) > 1 and ref.enabled:
            # Screen the swarm's distinct optima by a short refinement on the
            # coarse curve; the best goes on to the full refinement.
            def coarse_one(x: F64) -> float:
                return float(_costs(coarse, form, x[None, :-1], np.array([10.0 ** x[-1]]))[0])

            screened = []
            for k, xs in enumerate(starts):
                r = _core.refine_praxis(
                    coarse_one,
                    xs,
                    lo_g,
                    hi_g,
                    1e-4,
                    1e-6,
                    SCREEN_EVALUATIONS,
                    praxis_seed(seed, run * CANDIDATES + k, f"curve-{form.kind}-screen"),
                )
                evaluations += int(r["evaluations"])
                screened.append((float(r["value"]), np.asarray(r["x"])))
            x0 = min(screened, key=lambda v: v[0])[1]

        def one(x: F64) -> float:
            return float(_costs(problem, form, x[None, :-1], np.array([10.0 ** x[-1]]))[0])

        if ref.enabled:
            r = _core.refine_praxis(
                one,
                np.clip(x0, lo_g, hi_g),
                lo_g,
                hi_g,
                ref.xtol_rel,
                ref.ftol_rel,
                ref.max_evaluations,
                praxis_seed(seed, run, f"curve-{form.kind}-praxis"),
            )
            x, value = np.asarray(r["x"]), float(r["value"])
            evaluations += int(r["evaluations"])
        else:
            x, value = x0, one(x0)
        optima.append((value, x))
    optima.sort(key=lambda o: o[0])
    value, x = optima[0]
    mu, var = _model_at(problem, form, x[:-1])
    _, chi2 = neg2_log_likelihood(
        problem.data.counts[None, :], mu, var, np.array([10.0 ** x[-1]]), problem.full_scale_dn
    )
    n = int(np.count_nonzero(problem.data.valid))
    return FitResult(
        form=form,
        x=x,
        neg2_log_l=value,
        chi2=float(chi2[0]),
        n_samples=n,
        n_parameters=x.size,
        evaluations=evaluations,
        optima=optima,
    )


def _model_at(problem: CurveProblem, form: Form, u: F64) -> tuple[F64, F64]:
    r0, axis, values = _unpack(form, u)
    return problem.expected(
        [form.maneuver(values, problem.maneuver_duration_s)], axis[None, :], r0[None, :, :]
    )


def curvature_uncertainties(problem: CurveProblem, result: FitResult) -> dict[str, float]:
    """1σ of each search parameter from the curvature of −2 ln L at the optimum:
    covariance = 2 H⁻¹, H by central differences (all stencil points in one
    batched evaluation). NaN where the curvature is not positive definite (a
    degenerate direction, e.g. the axis of a body spinning about it)."""
    form = result.form
    x = result.x
    d = x.size
    lo, hi = _box(form)
    span = np.concatenate([hi - lo, [2.0 * math.log10(GAIN_SPAN)]])
    h = 1e-3 * span
    points = [x]
    for i in range(d):
        for sign in (1.0, -1.0):
            e = x.copy()
            e[i] += sign * h[i]
            points.append(e)
    pairs = [(i, j) for i in range(d) for j in range(i + 1, d)]
    for i, j in pairs:
        for si, sj in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
            e = x.copy()
            e[i] += si * h[i]
            e[j] += sj * h[j]
            points.append(e)
    pts = np.array(points)
    f = _costs(problem, form, pts[:, :-1], 10.0 ** pts[:, -1])
    f0 = f[0]
    hess = np.empty((d, d))
    for i in range(d):
        hess[i, i] = (f[1 + 2 * i] + f[2 + 2 * i] - 2.0 * f0) / h[i] ** 2
    base = 1 + 2 * d
    for k, (i, j) in enumerate(pairs):
        pp, pm, mp, mm = f[base + 4 * k : base + 4 * k + 4]
        hess[i, j] = hess[j, i] = (pp - pm - mp + mm) / (4.0 * h[i] * h[j])
    names = [*ATTITUDE_NAMES, *form.names, "log10_gain"]
    try:
        cov = 2.0 * np.linalg.inv(hess)
        sigma = np.sqrt(np.where(np.diag(cov) > 0, np.diag(cov), np.nan))
        if (
            not np.all(np.isfinite(np.linalg.eigvalsh(hess)))
            or np.min(np.linalg.eigvalsh(hess)) <= 0
        ):
            sigma = np.where(np.diag(hess) > 0, sigma, np.nan)
    except np.linalg.LinAlgError:
        sigma = np.full(d, np.nan)
    out = {}
    for name, value, s_i, lg in zip(
        names, x, sigma, (False,) * 5 + form.log + (True,), strict=True
    ):
        if lg:  # searched in log10: the parameter's own 1 sigma
            key = name.removeprefix("log10_")
            out[key] = float(10.0**value * math.log(10.0) * s_i)
        else:
            out[name] = float(s_i)
    return out


def describe(result: FitResult, duration_s: float) -> dict[str, Any]:
    """The fit as JSON-ready values (the keys of docs/formats.md, "fit-curve JSON")."""
    form = result.form
    r0, axis, values = _unpack(form, result.x[:-1])
    maneuver = form.maneuver(values, duration_s)
    return {
        "class": maneuver.label,
        "maneuver": {
            "kind": maneuver.kind,
            "omega0_deg_s": maneuver.omega0_deg_s,
            "half_life_s": maneuver.half_life_s,
            "period_s": maneuver.period_s,
            "alpha_deg_s2": maneuver.alpha_deg_s2,
            "duration_s": maneuver.duration_s,
        },
        "axis": axis.tolist(),
        "initial_orientation": r0.tolist(),
        "gain": float(10.0 ** result.x[-1]),
        "chi2_dof": result.chi2_dof,
        "n_samples": result.n_samples,
        "bic": result.bic,
    }


def fit_curve(
    problem: CurveProblem,
    classes: Sequence[str],
    *,
    seed: int = 0,
    swarms: int = CURVE_SWARMS,
    swarm: SwarmSettings | None = None,
    refine: RefineSettings | None = None,
) -> tuple[dict[str, Any], FitResult]:
    """Fit every form of the classes named and rank by BIC; alternatives within
    ΔBIC 2 of the best are listed. Returns the report (docs/formats.md,
    "fit-curve JSON") and the best form's FitResult."""
    t0 = time.perf_counter()
    unknown = [c for c in classes if c not in FORMS]
    if unknown:
        raise InputError(
            f"unknown maneuver class {unknown[0]!r}; expected one of {', '.join(FORMS)}"
        )
    results = [
        fit_form(problem, form, seed=seed, swarms=swarms, swarm=swarm, refine=refine)
        for c in classes
        for form in FORMS[c]
    ]
    results.sort(key=lambda r: r.bic)
    duration = float(problem.data.time_s[-1] - problem.data.time_s[0])
    best = results[0]
    out = describe(best, max(duration, 1.0))
    out["uncertainties"] = {
        k: (v if math.isfinite(v) else None)
        for k, v in curvature_uncertainties(problem, best).items()
    }
    per_class: dict[str, float] = {}
    for r in results:
        label = KIND_CLASS[r.form.kind]
        per_class[label] = min(per_class.get(label, math.inf), r.bic)
    out["bic"] = per_class
    out["alternatives"] = [
        {**describe(r, max(duration, 1.0)), "delta_bic": r.bic - best.bic}
        for r in results[1:]
        if r.bic - best.bic <= 2.0
    ]
    out["effects"] = [e.as_dict() for e in problem.effects]
    out["elapsed_s"] = time.perf_counter() - t0
    return out, best


def summary_line(result: dict[str, Any]) -> str:
    """fit-curve's one-line summary of its report."""
    m = result["maneuver"]
    return (
        f"{result['class']} ({m['kind']}): omega0 = {m['omega0_deg_s']:.3f} deg/s, "
        f"gain {result['gain']:.3f}, chi2/dof {result['chi2_dof']:.3f} over "
        f"{result['n_samples']} samples, {len(result['alternatives'])} alternatives "
        f"within delta-BIC 2 ({result['elapsed_s']:.1f} s)"
    )


def best_model(problem: CurveProblem, result: FitResult) -> tuple[F64, F64]:
    """The best fit's expected counts g μ − ½ (DN, Eq. 27's floor) and their σ
    (DN), each (T,)."""
    mu, var = _model_at(problem, result.form, result.x[:-1])
    g = 10.0 ** float(result.x[-1])
    v = g * g * (var[0] - 1.0 / 12.0) + 1.0 / 12.0
    return np.asarray(g * mu[0] - FLOOR_OFFSET_DN), np.asarray(np.sqrt(v))
