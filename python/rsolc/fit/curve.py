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

import functools
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import NDArray

from rsolc.attitude.maneuvers import Maneuver
from rsolc.attitude.models import FixedAxisAttitude
from rsolc.errors import InputError
from rsolc.noise.counts import (
    FLOOR_OFFSET_DN,
    counts_expectation,
    dn_per_electron,
    full_scale_dn,
    readout_telescope,
    unit_gain_counts,
)
from rsolc.parameters import Parameter, ParameterBox
from rsolc.physics.registry import EffectSetting
from rsolc.pipeline import Geometry, Signal, expected_curves
from rsolc.radiometry.profiles import Site, Telescope
from rsolc.reflectance.satellite import SatelliteModel

F64 = NDArray[np.float64]

#: Fewest valid samples a fit accepts.
MIN_SAMPLES = 50
#: Gain searched within [1/GAIN_SPAN, GAIN_SPAN] (profiled in between).
GAIN_SPAN = 1.5


@dataclass(frozen=True)
class Form(ParameterBox):
    """One maneuver form and the box of its own parameters.

    Its parameters are Maneuver fields except ``t_stop_s`` (the constant forms'
    deceleration is α = ω0 / t_stop); a log-scaled one is searched in log10.
    """

    kind: str
    parameters: tuple[Parameter, ...] = ()

    def maneuver(self, values: Sequence[float], duration_s: float) -> Maneuver:
        """The Maneuver of these parameter values."""
        p = dict(zip(self.names, (float(v) for v in values), strict=True))
        if "t_stop_s" in p:
            t_stop = p.pop("t_stop_s")
            p["alpha_deg_s2"] = p["omega0_deg_s"] / t_stop
        return Maneuver(self.kind, duration_s=duration_s, **p)


# The forms' parameters (bounds: the dataset's ranges, docs/physics.md §10,
# widened; defaults: typical values, never used as starts).
_OMEGA0 = Parameter("omega0_deg_s", 5.0, 0.0, 40.0, "deg/s", doc="initial spin rate")
_HALF_LIFE = Parameter("half_life_s", 30.0, 1.0, 240.0, "s", doc="damping half-life", log=True)
_PERIOD = Parameter("period_s", 30.0, 1.0, 120.0, "s", doc="oscillation period", log=True)
_T_STOP = Parameter("t_stop_s", 60.0, 10.0, 480.0, "s", doc="time to stop, ω0/α", log=True)

#: The forms of each class.
FORMS: dict[str, tuple[Form, ...]] = {
    "inactive": (Form("inactive"),),
    "tumbling": (Form("tumbling", (_OMEGA0,)),),
    "stabilizing": (
        Form("stabilizing_damped", (_OMEGA0, _HALF_LIFE, _PERIOD)),
        Form("stabilizing_constant", (_OMEGA0, _T_STOP)),
    ),
    "accelerating": (
        Form("accelerating_damped", (_OMEGA0, _HALF_LIFE, _PERIOD)),
        Form("accelerating_constant", (_OMEGA0, _T_STOP)),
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


@dataclass(frozen=True)
class CurveData:
    """A recording reduced to what the fit needs: counts (NaN in gaps) at times."""

    time_s: F64
    counts: F64

    @property
    def valid(self) -> NDArray[np.bool_]:
        """Samples that hold a count."""
        return np.isfinite(self.counts)


class CountsExpectation(NamedTuple):
    """Unit-gain counts μ (DN) and variance (DN²), each (P, T), and the full scale (DN)."""

    mu_dn: F64
    var_dn: F64
    full_scale_dn: float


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

    @functools.cached_property
    def full_scale_dn(self) -> float:
        """The recording's largest count: the ADC's 2^b − 1, widened as the
        pipeline widens it where an effect reads the transect's pixels out one
        by one (saturation; rsolc.noise.counts.readout_telescope). It depends on
        the geometry and the seeing, not on the attitude."""
        if not self.effects:
            return full_scale_dn(self.telescope)
        return self.expected_counts(
            [Maneuver("inactive")], np.array([[0.0, 0.0, 1.0]]), np.eye(3)[None]
        ).full_scale_dn

    @property
    def dn_per_electron(self) -> float:
        """Eq. 27's gain, DN per electron."""
        return dn_per_electron(self.telescope)

    def expected(self, maneuvers: Sequence[Maneuver], axes: F64, initials: F64) -> tuple[F64, F64]:
        """Expected counts μ (DN) and their variance (DN², digitisation included) of P
        attitudes at unit gain, each (P, T): one batched pipeline call, the
        noise stage's expectation (rsolc.noise.counts.unit_gain_counts)."""
        e = self.expected_counts(maneuvers, axes, initials)
        return e.mu_dn, e.var_dn

    def expected_counts(
        self, maneuvers: Sequence[Maneuver], axes: F64, initials: F64
    ) -> CountsExpectation:
        """:meth:`expected` and the full scale of the same pipeline call."""
        signal = self._signal(maneuvers, axes, initials)
        mean, variance = signal.mean, signal.variance
        if self.modulation is not None:
            # The object's light times m: its shot noise scales with it, the
            # background's does not.
            m = self.modulation[None, :]
            variance = variance + (m - 1.0) * mean
            mean = mean * m
        mu, var = unit_gain_counts(mean, variance, self.telescope)
        scale = full_scale_dn(readout_telescope(self.telescope, signal.readout_pixels))
        return CountsExpectation(mu, var, scale)

    def _signal(self, maneuvers: Sequence[Maneuver], axes: F64, initials: F64) -> Signal:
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
        return signal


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
    model, v = counts_expectation(mu, var, g)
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


@dataclass(frozen=True)
class CurveModel:
    """One recording's model under one maneuver form, as fits and diagnose use it.

    A search vector ``u`` holds the attitude (:data:`ATTITUDE_NAMES`: the rotation
    vector of R0, the axis's cos θ and φ) then the form's own parameters (log10
    where log-scaled); a photometric gain g is given as log10 g.
    """

    problem: CurveProblem
    form: Form

    @property
    def box(self) -> tuple[F64, F64]:
        """Bounds of the search vector."""
        return search_box(self.form)

    def unpack(self, u: F64) -> tuple[F64, F64, list[float]]:
        """(R0, axis, the form's parameter values) of a search vector."""
        return unpack(self.form, u)

    def maneuver(self, u: F64) -> Maneuver:
        """The maneuver of a search vector (the problem's duration)."""
        _, _, values = unpack(self.form, u)
        return self.form.maneuver(values, self.problem.maneuver_duration_s)

    def expected(self, u: F64) -> tuple[F64, F64]:
        """Unit-gain μ (DN) and variance (DN²) of one search vector, each (1, T)."""
        return model_at(self.problem, self.form, u)

    def counts(self, u: F64, log_gain: float) -> tuple[F64, F64]:
        """The expected counts g μ − ½ (DN, Eq. 27's floor) and their σ (DN), each (T,)."""
        mu, var = self.expected(u)
        model, v = counts_expectation(mu[0], var[0], 10.0**log_gain)
        return np.asarray(model), np.asarray(np.sqrt(v))

    def neg2(self, us: F64, gains: F64 | None) -> F64:
        """−2 ln L of each row of ``us`` at ``gains`` (None: profiled); inf where not finite."""
        return neg2_costs(self.problem, self.form, us, gains)

    def chi2(self, u: F64, log_gain: float) -> float:
        """χ² of one search vector at gain 10^log_gain (clamped samples as in the fit)."""
        mu, var = self.expected(u)
        p = self.problem
        _, chi2 = neg2_log_likelihood(
            p.data.counts[None, :], mu, var, np.array([10.0**log_gain]), p.full_scale_dn
        )
        return float(chi2[0])


def unpack(form: Form, u: F64) -> tuple[F64, F64, list[float]]:
    """Search vector → (R0, axis, form parameter values)."""
    r0 = rotation_matrix(u[:3])
    axis = axis_vector(float(u[3]), float(u[4]))
    own = u[5 : 5 + len(form.names)]
    values = [10.0**v if lg else v for v, lg in zip(own, form.log, strict=True)]
    return r0, axis, values


def search_box(form: Form) -> tuple[F64, F64]:
    lo = [np.log10(v) if lg else v for v, lg in zip(form.lower, form.log, strict=True)]
    hi = [np.log10(v) if lg else v for v, lg in zip(form.upper, form.log, strict=True)]
    return np.concatenate([_ATT_LO, lo]), np.concatenate([_ATT_HI, hi])


def neg2_costs(problem: CurveProblem, form: Form, us: F64, gains: F64 | None) -> F64:
    """−2 ln L of each search vector (rows); ``gains`` None: profiled."""
    mans, axes, initials = [], [], []
    for u in us:
        r0, axis, values = unpack(form, u)
        mans.append(form.maneuver(values, problem.maneuver_duration_s))
        axes.append(axis)
        initials.append(r0)
    mu, var, full_scale = problem.expected_counts(mans, np.array(axes), np.array(initials))
    c = problem.data.counts[None, :]
    g = profiled_gain(c, mu, var) if gains is None else gains
    neg2, _ = neg2_log_likelihood(c, mu, var, g, full_scale)
    return np.asarray(np.where(np.isfinite(neg2), neg2, np.inf))


def model_at(problem: CurveProblem, form: Form, u: F64) -> tuple[F64, F64]:
    r0, axis, values = unpack(form, u)
    return problem.expected(
        [form.maneuver(values, problem.maneuver_duration_s)], axis[None, :], r0[None, :, :]
    )


@dataclass(frozen=True)
class ManeuverFit:
    """A fitted maneuver, as recordings and reports write it."""

    kind: str
    omega0_deg_s: float
    half_life_s: float
    period_s: float
    alpha_deg_s2: float
    duration_s: float


#: The field of a report whose JSON key is ``class`` (a Python keyword).
CLASS_FIELD = field(metadata={"json_name": "class"})


@dataclass(frozen=True)
class FormFit:
    """One form's fit (docs/formats.md, "fit-curve JSON"): its class, maneuver,
    axis, initial orientation, gain, χ²/dof, samples and BIC."""

    class_: str = CLASS_FIELD
    maneuver: ManeuverFit = field(default_factory=lambda: ManeuverFit("inactive", 0, 0, 0, 0, 0))
    axis: list[float] = field(default_factory=list)
    initial_orientation: list[list[float]] = field(default_factory=list)
    gain: float = 1.0
    chi2_dof: float = math.nan
    n_samples: int = 0
    bic: float = math.nan


@dataclass(frozen=True)
class Alternative(FormFit):
    """A form within ΔBIC 2 of the best, with its ``delta_bic``."""

    delta_bic: float = 0.0


@dataclass(frozen=True)
class FitCurveReport:
    """fit-curve's report (docs/formats.md, "fit-curve JSON"; the fields in that
    order): the best form's fit, ``bic`` the best BIC of each class tried, the
    best fit's 1σ ``uncertainties`` (NaN, JSON null, where the curvature is not
    positive), the ``alternatives`` within ΔBIC 2, the ``effects`` on, the time."""

    class_: str = CLASS_FIELD
    maneuver: ManeuverFit = field(default_factory=lambda: ManeuverFit("inactive", 0, 0, 0, 0, 0))
    axis: list[float] = field(default_factory=list)
    initial_orientation: list[list[float]] = field(default_factory=list)
    gain: float = 1.0
    chi2_dof: float = math.nan
    n_samples: int = 0
    bic: dict[str, float] = field(default_factory=dict)
    uncertainties: dict[str, float] = field(default_factory=dict)
    alternatives: list[Alternative] = field(default_factory=list)
    effects: list[dict[str, Any]] = field(default_factory=list)
    elapsed_s: float = 0.0


def describe(result: FitResult, duration_s: float) -> FormFit:
    """One form's fit as a report records it."""
    form = result.form
    r0, axis, values = unpack(form, result.x[:-1])
    maneuver = form.maneuver(values, duration_s)
    return FormFit(
        class_=maneuver.label,
        maneuver=ManeuverFit(
            maneuver.kind,
            maneuver.omega0_deg_s,
            maneuver.half_life_s,
            maneuver.period_s,
            maneuver.alpha_deg_s2,
            maneuver.duration_s,
        ),
        axis=axis.tolist(),
        initial_orientation=r0.tolist(),
        gain=float(10.0 ** result.x[-1]),
        chi2_dof=result.chi2_dof,
        n_samples=result.n_samples,
        bic=result.bic,
    )


def summary_line(result: FitCurveReport) -> str:
    """fit-curve's one-line summary of its report."""
    m = result.maneuver
    return (
        f"{result.class_} ({m.kind}): omega0 = {m.omega0_deg_s:.3f} deg/s, "
        f"gain {result.gain:.3f}, chi2/dof {result.chi2_dof:.3f} over "
        f"{result.n_samples} samples, {len(result.alternatives)} alternatives "
        f"within delta-BIC 2 ({result.elapsed_s:.1f} s)"
    )


def best_model(problem: CurveProblem, result: FitResult) -> tuple[F64, F64]:
    """The best fit's expected counts g μ − ½ (DN, Eq. 27's floor) and their σ
    (DN), each (T,)."""
    return CurveModel(problem, result.form).counts(result.x[:-1], float(result.x[-1]))
