"""Diagnose a recording: locate where the model and the data disagree, name the
physics the model left out, model it, show the fit improve (issue 13;
docs/physics.md §22).

1. **Baseline** — the fit-curve model of the recording (its attitude fitted,
   or the one a simulated recording carries) with the gain refined.
2. **Locate** — residuals z = (c − g μ)/σ under the noise model; windows of
   1–32 s (octaves) and the whole curve are tested for a mean shift (Σz/√n) and
   for excess variance (Σz² against χ²ₙ), Bonferroni over every window and
   test at α = 0.01; flagged windows merge into intervals. Residuals and z²
   are ranked against covariates (airmass, the Sun's altitude, the distance
   from the Earth's shadow, brightness, phase angle, the model's slope, the
   spin phase, time).
3. **Explain** — each registered effect not in the baseline is refitted
   with its free parameters, the gain (and, with a fitted attitude, the
   attitude) free; so is each of the baseline's own uncertain parameters
   (the site's zenith transmittance, r0 and sky brightness, each material's
   BRDF scale). ΔBIC = BIC(baseline) − BIC(candidate); the best candidate is
   accepted when ΔBIC > 10 and the search repeats on what remains.
4. **Report** — located intervals, accepted effects and parameter changes,
   χ²/dof before and after, every candidate tried, and whether structure
   remains that nothing registered explains (located again on the final
   residuals).
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.attitude.maneuvers import Maneuver
from rsolc.errors import InputError
from rsolc.fit.curve import (
    FLOOR_OFFSET_DN,
    FORMS,
    GAIN_SPAN,
    CurveProblem,
    Form,
    _box,
    _costs,
    _model_at,
    _unpack,
    describe,
    fit_curve,
    rotvec_of,
)
from rsolc.physics.registry import get_effect, known_effects

F64 = NDArray[np.float64]

#: A candidate is accepted above this ΔBIC.
ACCEPT_DELTA_BIC = 10.0
#: Rounds of the explain step (each may accept one candidate).
MAX_ROUNDS = 3
#: Window lengths of the locate step, s (the whole curve is tested too).
LOCATE_SCALES_S = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0)
#: Family-wise false-alarm rate of the locate step.
LOCATE_ALPHA = 0.01
#: Fewest usable samples a locate window is tested on.
MIN_WINDOW_SAMPLES = 5
#: Grid points per free parameter for a candidate's starts (2 parameters: the square).
GRID_POINTS = 7
#: Grid starts refined per candidate (fixed attitude; 1 with a fitted attitude).
STARTS = 2
#: PRAXIS evaluations per refinement: fixed attitude, fitted attitude.
EVALUATIONS = (400, 900)
#: A fitted baseline above this χ²/dof draws a warning (fit-curve's search may
#: have missed the attitude's basin; docs/physics.md §20).
POOR_BASELINE_CHI2_DOF = 1.2
#: Evaluations of the polish of each round's winner.
POLISH_EVALUATIONS = 3000

#: Covariates that would point to each candidate (the effect's signature):
#: (covariate, "mean" or "variance").
EVIDENCE: dict[str, tuple[tuple[str, str], ...]] = {
    "scintillation": (("brightness", "variance"), ("airmass", "variance")),
    "time_offset": (("model_slope", "mean"),),
    "twilight_sky": (("sun_altitude_deg", "variance"), ("brightness", "variance")),
    "earth_shadow": (("shadow_distance_km", "mean"),),
    "earthshine": (("shadow_distance_km", "mean"), ("brightness", "mean")),
    "saturation": (("brightness", "mean"), ("brightness", "variance")),
    "npa_tumbling": (("time_s", "mean"), ("spin_phase_deg", "mean")),
    "self_shadowing": (("phase_angle_deg", "mean"), ("spin_phase_deg", "mean")),
    "zenith_transmittance": (("airmass", "mean"),),
    "r0_zenith_m": (("airmass", "mean"),),
    "sky_brightness_mag_arcsec2": (("brightness", "variance"),),
    "brdf_scale": (("phase_angle_deg", "mean"), ("brightness", "mean")),
}


@dataclass(frozen=True)
class Knob:
    """One free parameter of a candidate (searched in log10 where ``log``)."""

    name: str
    lower: float
    upper: float
    log: bool = False

    def to_search(self, value: float) -> float:
        return math.log10(value) if self.log else value

    def from_search(self, s: float) -> float:
        return float(10.0**s) if self.log else float(s)

    @property
    def search_box(self) -> tuple[float, float]:
        return self.to_search(self.lower), self.to_search(self.upper)


@dataclass(frozen=True)
class Candidate:
    """A way the model may be missing something: an effect, or a parameter of the
    baseline that may be mis-set. ``apply(problem, values)`` is the problem with
    it (``values`` by knob name)."""

    name: str
    kind: str  # "effect", "parameter" or "anomaly"
    knobs: tuple[Knob, ...]
    apply: Callable[[CurveProblem, dict[str, float]], CurveProblem]
    before: dict[str, float]
    evidence_key: str
    #: A start besides the grid (knob values; the effect's defaults, its typical values).
    typical: dict[str, float] | None = None


@dataclass
class State:
    """A model of the recording: the problem (effects, site, materials), the
    maneuver form, its attitude vector (rotation vector, axis, form parameters)
    and log10 gain, and its fit."""

    problem: CurveProblem
    form: Form
    u: F64
    log_gain: float
    neg2: float
    n_free: int

    def bic(self, n: int) -> float:
        return float(self.neg2 + self.n_free * math.log(n))


# --------------------------------------------------------------------------- candidates


def _effect_candidate(name: str) -> Candidate:
    effect = get_effect(name)
    knobs = tuple(
        Knob(
            p.name,
            p.lower,
            p.upper,
            log=p.lower > 0 and p.upper / p.lower >= 100.0,
        )
        for p in effect.parameters
        if p.free and p.upper > p.lower
    )
    fixed = {p.name: p.default for p in effect.parameters if not (p.free and p.upper > p.lower)}

    def apply(problem: CurveProblem, values: dict[str, float]) -> CurveProblem:
        setting = effect.setting(None, **fixed, **values)
        return replace(problem, effects=(*problem.effects, setting))

    typical = {p.name: p.default for p in effect.parameters if p.name in {k.name for k in knobs}}
    return Candidate(name, "effect", knobs, apply, {}, name, typical)


def _site_candidate(field: str, lower: float, upper: float, log: bool) -> Candidate:
    def apply(problem: CurveProblem, values: dict[str, float]) -> CurveProblem:
        site = replace(problem.site, **{field: values[field]})  # type: ignore[arg-type]
        return replace(problem, site=site)

    return Candidate(
        f"site.{field}", "parameter", (Knob(field, lower, upper, log),), apply, {}, field
    )


def _brdf_candidate(material: str) -> Candidate:
    from rsolc.reflectance.materials import MaterialTable

    def apply(problem: CurveProblem, values: dict[str, float]) -> CurveProblem:
        s = values["scale"]
        table = problem.model.materials
        i = table.index(material)
        m = table.materials[i]
        scaled = replace(m, B=m.B * s, rho_d=m.rho_d * s, rho_v=m.rho_v * s)
        mats = (*table.materials[:i], scaled, *table.materials[i + 1 :])
        new = MaterialTable(table.names, mats, table.sources, table.aliases, table.default_material)
        return replace(problem, model=replace(problem.model, materials=new))

    return Candidate(
        f"brdf_scale.{material}",
        "parameter",
        (Knob("scale", 0.5, 2.0, True),),
        apply,
        {},
        "brdf_scale",
    )


def candidates(problem: CurveProblem) -> list[Candidate]:
    """Every candidate for a problem: each registered effect not already on (and
    able to act on its satellite), the site's zenith transmittance, r0 and sky
    brightness, and each material's BRDF scale when there are several
    materials (one scale is the gain)."""
    from rsolc.physics.registry import check_applicable

    out: list[Candidate] = []
    on = {e.name for e in problem.effects}
    for name in known_effects():
        if name in on:
            continue
        try:
            check_applicable([get_effect(name).setting()], problem.model)
        except InputError:
            continue
        out.append(_effect_candidate(name))
    site = problem.site
    for field, lo, hi, log in (
        ("zenith_transmittance", 0.3, 0.99, False),
        ("r0_zenith_m", 0.01, 0.5, True),
        ("sky_brightness_mag_arcsec2", 15.0, 23.0, False),
    ):
        value = float(getattr(site, field))
        cand = _site_candidate(field, min(lo, value), max(hi, value), log)
        out.append(replace(cand, before={field: value}))
    used = np.unique(problem.model.material_index)
    if used.size > 1:
        for i in used:
            out.append(
                replace(
                    _brdf_candidate(problem.model.materials.names[int(i)]), before={"scale": 1.0}
                )
            )
    return out


# --------------------------------------------------------------------------- the model


def _neg2(problem: CurveProblem, form: Form, u: F64, log_gain: float) -> float:
    try:
        value = float(_costs(problem, form, u[None, :], np.array([10.0**log_gain]))[0])
    except InputError:  # a parameter set no body can have (npa_tumbling's tensor)
        return math.inf
    return value if math.isfinite(value) else math.inf


def model_and_sigma(state: State) -> tuple[F64, F64]:
    """The state's expected counts g μ − ½ (DN, Eq. 27's floor) and their σ (DN),
    each (T,)."""
    mu, var = _model_at(state.problem, state.form, state.u)
    g = 10.0**state.log_gain
    v = g * g * (var[0] - 1.0 / 12.0) + 1.0 / 12.0
    return np.asarray(g * mu[0] - FLOOR_OFFSET_DN), np.asarray(np.sqrt(v))


def chi2_dof(state: State) -> float:
    """χ²/dof of a state (clamped samples as in fit-curve)."""
    from rsolc.fit.curve import neg2_log_likelihood

    p = state.problem
    mu, var = _model_at(p, state.form, state.u)
    _, chi2 = neg2_log_likelihood(
        p.data.counts[None, :], mu, var, np.array([10.0**state.log_gain]), p.full_scale_dn
    )
    n = int(np.count_nonzero(p.data.valid))
    return float(chi2[0] / max(n - state.n_free, 1))


@dataclass
class Refit:
    """A candidate's refit: the new state, its knob values and their 1σ, and the
    search vector (knobs in search units, log10 gain, attitude where free)."""

    state: State
    values: dict[str, float]
    sigma: dict[str, float]
    x: F64
    #: Each knob's 2σ interval, where scanned (the round's winners): Δ(−2 ln L) ≤ 4.
    interval: dict[str, list[float]] | None = None


def refit(
    state: State,
    candidate: Candidate | None,
    *,
    attitude_free: bool,
    seed: int,
    start: F64 | None = None,
    evaluations: int | None = None,
) -> Refit:
    """The state refitted with a candidate added (None: the baseline alone):
    its knobs from a grid (the best STARTS refined; or from ``start``, a
    search vector), the gain and, where ``attitude_free``, the attitude too,
    by PRAXIS. The knobs' 1σ come from the curvature of −2 ln L."""
    from rsolc import _core
    from rsolc.fit.refine import praxis_seed

    knobs = candidate.knobs if candidate is not None else ()
    nk = len(knobs)
    lo_u, hi_u = _box(state.form)
    k_lo = np.array([k.search_box[0] for k in knobs])
    k_hi = np.array([k.search_box[1] for k in knobs])
    g_lo, g_hi = -math.log10(GAIN_SPAN), math.log10(GAIN_SPAN)

    def split(v: F64) -> tuple[dict[str, float], float, F64]:
        values = {k.name: k.from_search(float(s)) for k, s in zip(knobs, v[:nk], strict=True)}
        u = np.asarray(v[nk + 1 :]) if attitude_free else state.u
        return values, float(v[nk]), u

    def problem_of(values: dict[str, float]) -> CurveProblem:
        return candidate.apply(state.problem, values) if candidate is not None else state.problem

    def cost(v: F64) -> float:
        values, lg, u = split(np.asarray(v))
        try:
            prob = problem_of(values)
        except InputError:
            return math.inf
        return _neg2(prob, state.form, u, lg)

    # Starts: the knob grid at the current attitude, the gain profiled by a
    # short 1-D scan, best first.
    starts: list[tuple[float, F64]] = []
    if start is not None:
        starts = [(0.0, np.asarray(start, dtype=np.float64))]
    else:
        grid = [np.linspace(a, b, GRID_POINTS) for a, b in zip(k_lo, k_hi, strict=True)]
        points = list(itertools.product(*grid))
        if candidate is not None and candidate.typical:
            points.append(tuple(k.to_search(candidate.typical[k.name]) for k in knobs))
        for point in points:
            v = np.concatenate([np.asarray(point, dtype=np.float64), [state.log_gain]])
            if attitude_free:
                v = np.concatenate([v, state.u])
            starts.append((cost(v), v))
        starts.sort(key=lambda s: s[0])
    lo = np.concatenate([k_lo, [g_lo], lo_u if attitude_free else []])
    hi = np.concatenate([k_hi, [g_hi], hi_u if attitude_free else []])
    if evaluations is None:
        evaluations = EVALUATIONS[1] if attitude_free else EVALUATIONS[0]
    best: tuple[float, F64] | None = None
    for i, (_, v0) in enumerate(starts[: (1 if attitude_free else STARTS)]):
        r = _core.refine_praxis(
            cost,
            np.clip(v0, lo, hi),
            lo,
            hi,
            1e-6,
            1e-10,
            evaluations,
            praxis_seed(seed, i, f"diagnose-{candidate.name if candidate else 'baseline'}"),
        )
        value, x = float(r["value"]), np.asarray(r["x"])
        if best is None or value < best[0]:
            best = (value, x)
    assert best is not None
    value, x = best
    values, lg, u = split(x)
    new = State(
        problem=problem_of(values),
        form=state.form,
        u=np.asarray(u, dtype=np.float64),
        log_gain=lg,
        neg2=value,
        n_free=state.n_free + nk,
    )
    sigma = _knob_sigma(cost, x, knobs, lo, hi)
    interval = _knob_intervals(cost, x, value, knobs, lo, hi) if start is not None else None
    return Refit(new, values, sigma, x, interval)


#: Steps of the interval scan, as shares of a knob's box.
_SCAN_STEPS = (0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0)


def _knob_intervals(
    cost: Callable[[F64], float], x: F64, f0: float, knobs: Sequence[Knob], lo: F64, hi: F64
) -> dict[str, list[float]]:
    """Each knob's 2σ interval: scanned out from the optimum, the others held,
    to where −2 ln L has risen by 4 (or to the bound; linear between the last
    two steps). Unlike the curvature it holds for a flat or one-sided
    likelihood (an opaque layer anywhere below 20 km shading alike)."""
    out: dict[str, list[float]] = {}
    for i, k in enumerate(knobs):
        ends = []
        for sign in (-1.0, 1.0):
            bound = lo[i] if sign < 0 else hi[i]
            prev_step, prev_rise, end = 0.0, 0.0, bound
            for share in _SCAN_STEPS:
                step = share * (hi[i] - lo[i])
                e = x.copy()
                e[i] = x[i] + sign * step
                if (e[i] - bound) * sign > 0:
                    break
                rise = cost(e) - f0
                if not math.isfinite(rise) or rise > 4.0:
                    frac = (4.0 - prev_rise) / (rise - prev_rise) if math.isfinite(rise) else 0.0
                    end = x[i] + sign * (prev_step + frac * (step - prev_step))
                    break
                prev_step, prev_rise = step, rise
            ends.append(k.from_search(float(end)))
        out[k.name] = sorted(ends)
    return out


def _knob_sigma(
    cost: Callable[[F64], float], x: F64, knobs: Sequence[Knob], lo: F64, hi: F64
) -> dict[str, float]:
    """1σ of each knob from the curvature of −2 ln L in the knobs and the gain
    (cov = 2 H⁻¹, central differences); NaN where not positive definite."""
    d = len(knobs) + 1
    if len(knobs) == 0:
        return {}
    span = hi[:d] - lo[:d]
    h = np.maximum(1e-3 * span, 1e-9)
    f0 = cost(x)
    hess = np.empty((d, d))

    def at(*steps: tuple[int, float]) -> float:
        e = x.copy()
        for i, s in steps:
            e[i] += s * h[i]
        value = cost(e)
        # A step out of the model's domain: no curvature there (NaN below).
        return value if math.isfinite(value) else math.nan

    if not math.isfinite(f0):
        return {k.name: math.nan for k in knobs}
    for i in range(d):
        # Steps grow until −2 ln L changes by about one (the 1σ scale): a
        # smaller difference drowns in the model's own numerical noise (the
        # shadow's quadrature), a flat direction ends at a quarter of the box.
        while True:
            second = at((i, 1.0)) + at((i, -1.0)) - 2.0 * f0
            if not (abs(second) < 0.5 and h[i] < 0.25 * span[i]):
                break
            h[i] *= 4.0
        hess[i, i] = second / h[i] ** 2
        for j in range(i + 1, d):
            hess[i, j] = hess[j, i] = (
                at((i, 1), (j, 1))
                - at((i, 1), (j, -1))
                - at((i, -1), (j, 1))
                + at((i, -1), (j, -1))
            ) / (4.0 * h[i] * h[j])
    out: dict[str, float] = {}
    try:
        ok = bool(np.all(np.isfinite(hess)) and np.min(np.linalg.eigvalsh(hess)) > 0)
        cov = 2.0 * np.linalg.inv(hess) if ok else None
    except np.linalg.LinAlgError:
        cov = None
    for i, k in enumerate(knobs):
        s = math.sqrt(cov[i, i]) if cov is not None and cov[i, i] > 0 else math.nan
        value = k.from_search(float(x[i]))
        out[k.name] = value * math.log(10.0) * s if k.log else s
    return out


# --------------------------------------------------------------------------- locate


#: Samples whose model lies within this many σ of a clamp (0 or full scale) are
#: left out of the locate step: their clamped draws make the rest one-sided.
CLAMP_MARGIN_SIGMA = 3.0


def residuals(state: State) -> tuple[F64, NDArray[np.bool_]]:
    """Normalised residuals (c − g μ)/σ and the samples they are tested on: valid,
    with the model at least CLAMP_MARGIN_SIGMA from either clamp (chosen on the
    model, not the data, so that the kept residuals stay unbiased)."""
    model, sigma = model_and_sigma(state)
    c = state.problem.data.counts
    m = CLAMP_MARGIN_SIGMA * sigma
    usable = np.isfinite(c) & (model - m > 0.5) & (model + m < state.problem.full_scale_dn - 0.5)
    z = np.where(usable, (c - model) / sigma, np.nan)
    return np.asarray(z), np.asarray(usable)


def locate(time_s: F64, z: F64, usable: NDArray[np.bool_]) -> list[dict[str, Any]]:
    """Windows whose residuals depart from the noise model, merged into intervals.

    Windows of each length in LOCATE_SCALES_S (at quarter-window steps) and the whole
    curve; in each, the mean test p = 2 Φ(−|Σz|/√n) and the variance test
    p = P(χ²ₙ ≥ Σz²); a window is flagged when p < LOCATE_ALPHA / (number of
    tests). Returns intervals ``{"t": [start, end], "test": "mean"|"variance",
    "p": smallest p, "chi2_excess": Σz² − n}`` in time order, seconds from the
    first sample.
    """
    from scipy.stats import chi2, norm

    t = np.asarray(time_s, dtype=np.float64)
    ok = np.asarray(usable, dtype=bool) & np.isfinite(z)
    if np.count_nonzero(ok) < MIN_WINDOW_SAMPLES or t.size < 2:
        return []
    dt = float(np.median(np.diff(t)))
    windows: list[tuple[int, int]] = []
    for scale in LOCATE_SCALES_S:
        w = max(MIN_WINDOW_SAMPLES, round(scale / dt))
        if w >= t.size:
            continue
        step = max(1, w // 4)
        windows.extend((a, min(a + w, t.size)) for a in range(0, t.size - w // 2, step))
    windows.append((0, t.size))
    zs = np.where(ok, z, 0.0)
    count = np.concatenate([[0], np.cumsum(ok)])
    csum = np.concatenate([[0.0], np.cumsum(zs)])
    csq = np.concatenate([[0.0], np.cumsum(zs * zs)])
    # Windows in time; each tested on the usable samples it holds.
    tested = [(a, b) for a, b in windows if count[b] - count[a] >= MIN_WINDOW_SAMPLES]
    n_tests = 2 * max(len(tested), 1)
    flagged: list[tuple[int, int, str, float, float, float]] = []
    for a, b in tested:
        n = int(count[b] - count[a])
        s, q = csum[b] - csum[a], csq[b] - csq[a]
        p_mean = float(2.0 * norm.sf(abs(s) / math.sqrt(n)))
        p_var = float(chi2.sf(q, n))
        p = min(p_mean, p_var)
        if p < LOCATE_ALPHA / n_tests:
            test = "mean" if p_mean <= p_var else "variance"
            flagged.append((a, b, test, p, float(q - n), 1.0 if s >= 0 else -1.0))
    flagged.sort()
    merged: list[dict[str, Any]] = []
    for a, b, test, p, excess, sign in flagged:
        if merged and a <= merged[-1]["b"]:
            last = merged[-1]
            last["b"] = max(last["b"], b)
            if p < last["p"]:
                last.update(test=test, p=p, sign=sign)
            last["chi2_excess"] = max(last["chi2_excess"], excess)
        else:
            merged.append(
                {"a": a, "b": b, "test": test, "p": p, "chi2_excess": excess, "sign": sign}
            )
    t_first = float(t[0])
    out = []
    for m in merged:
        # The flagged windows overhang what departs (a 16-s window flags an 8-s
        # dip): the interval is the segment of largest standardised excess
        # inside them (of sign·z, or of z² − 1).
        a, b = m.pop("a"), m.pop("b")
        sign = m.pop("sign")
        y = sign * zs[a:b] if m["test"] == "mean" else np.where(ok[a:b], zs[a:b] ** 2 - 1.0, 0.0)
        lo, hi = _largest_segment(y, ok[a:b])
        out.append({"t": [float(t[a + lo]) - t_first, float(t[a + hi - 1]) - t_first], **m})
    return out


def _largest_segment(y: F64, counted: NDArray[np.bool_]) -> tuple[int, int]:
    """[lo, hi) of the segment maximising Σy / √n (n its counted samples): the
    likelihood-ratio estimate of where a shift of unknown size sits (a
    largest-sum segment would run on along the noise's random walk)."""
    c = np.concatenate([[0.0], np.cumsum(y)])
    k = np.concatenate([[0], np.cumsum(counted)])
    best, best_lo, best_hi = -math.inf, 0, len(y)
    for lo in range(len(y)):
        n = k[lo + 1 :] - k[lo]
        stat = np.where(n > 0, (c[lo + 1 :] - c[lo]) / np.sqrt(np.maximum(n, 1)), -math.inf)
        i = int(np.argmax(stat))
        if stat[i] > best:
            best, best_lo, best_hi = float(stat[i]), lo, lo + i + 1
    return best_lo, best_hi


def largest_residuals(
    time_s: F64, z: F64, usable: NDArray[np.bool_], k: int = 3
) -> list[list[float]]:
    """The k disjoint 4-s windows of largest Σz² − n over their usable samples
    (where the residuals are largest, flagged or not), [t_start, t_end] from
    the first sample."""
    t = np.asarray(time_s, dtype=np.float64)
    ok = np.asarray(usable, dtype=bool) & np.isfinite(z)
    if not ok.any() or t.size < 2:
        return []
    w = min(max(MIN_WINDOW_SAMPLES, round(4.0 / float(np.median(np.diff(t))))), t.size)
    q = np.convolve(np.where(ok, z * z - 1.0, 0.0), np.ones(w), mode="valid")
    out: list[int] = []
    for a in np.argsort(q)[::-1]:
        if all(abs(int(a) - b) >= w for b in out):
            out.append(int(a))
        if len(out) == k:
            break
    return [[float(t[a] - t[0]), float(t[a + w - 1] - t[0])] for a in out]


# --------------------------------------------------------------------------- covariates


def covariate_series(state: State) -> dict[str, F64]:
    """Per-sample covariates of the recording under a state's model."""
    from rsolc import _core

    g = state.problem.geometry
    model, _ = model_and_sigma(state)
    t = state.problem.data.time_s
    out: dict[str, F64] = {
        "time_s": t - t[0],
        "airmass": np.asarray(_core.air_mass(np.ascontiguousarray(g.zenith_rad[0]))),
        "brightness": model,
        "phase_angle_deg": np.degrees(
            np.arccos(np.clip(np.sum(g.sun[0] * g.observer[0], axis=-1), -1.0, 1.0))
        ),
        "model_slope": np.gradient(model, t),
    }
    if g.sun_altitude_rad is not None:
        out["sun_altitude_deg"] = np.degrees(g.sun_altitude_rad[0])
    if g.position_m is not None:
        out["shadow_distance_km"] = shadow_distance_km(g.position_m[0], g.sun[0])
    _, _, values = _unpack(state.form, state.u)
    man = state.form.maneuver(values, state.problem.maneuver_duration_s)
    out["spin_phase_deg"] = np.degrees(np.mod(man.rate_and_angle(g.times_s)[1], 2.0 * math.pi))
    return out


def shadow_distance_km(position_m: F64, sun: F64) -> F64:
    """Signed distance of the satellite from the Earth's cylindrical shadow's
    boundary, km (negative inside): behind the Earth the distance of the
    satellite from the cylinder's surface, on the day side from its rim (the
    terminator circle)."""
    from rsolc.constants import EARTH_RADIUS_KM

    earth_radius_m = EARTH_RADIUS_KM * 1e3

    r = np.asarray(position_m, dtype=np.float64)
    s = np.sum(r * sun, axis=-1)
    rho = np.linalg.norm(r - s[:, None] * sun, axis=-1)
    behind = s < 0
    d = np.where(behind, rho - earth_radius_m, np.hypot(rho - earth_radius_m, s))
    d = np.where(~behind & (rho < earth_radius_m), np.abs(s), d)
    return np.asarray(d / 1e3)


def relations(z: F64, usable: NDArray[np.bool_], series: dict[str, F64]) -> dict[str, Any]:
    """Spearman rank correlation of the residuals (mean) and of z² (variance)
    with each covariate: ``{name: {"mean": {"rho", "p"}, "variance": {...},
    "bins": [[x, mean z, mean z²], ...]}}`` (10 quantile bins)."""
    from scipy.stats import spearmanr

    out: dict[str, Any] = {}
    for name, x in series.items():
        ok = usable & np.isfinite(x)
        if np.count_nonzero(ok) < 10 or np.ptp(x[ok]) == 0:
            continue
        zz, xx = z[ok], x[ok]
        entry: dict[str, Any] = {}
        for stat, y in (("mean", zz), ("variance", zz * zz)):
            rho, p = spearmanr(xx, y)
            entry[stat] = {"rho": float(rho), "p": float(p)}
        edges = np.quantile(xx, np.linspace(0, 1, 11))
        which = np.clip(np.searchsorted(edges, xx, side="right") - 1, 0, 9)
        entry["bins"] = [
            [
                float(np.mean(xx[which == b])),
                float(np.mean(zz[which == b])),
                float(np.mean(zz[which == b] ** 2)),
            ]
            for b in range(10)
            if np.any(which == b)
        ]
        out[name] = entry
    return out


def evidence(rel: dict[str, Any], candidate: Candidate) -> dict[str, Any] | None:
    """The covariate relation that points to a candidate: of its signature's
    covariates (EVIDENCE), the most significant one in the baseline residuals."""
    best: dict[str, Any] | None = None
    for cov, stat in EVIDENCE.get(candidate.evidence_key, ()):
        if cov in rel:
            r = rel[cov][stat]
            if best is None or r["p"] < best["p"]:
                best = {"covariate": cov, "statistic": stat, "rho": r["rho"], "p": r["p"]}
    return best


# --------------------------------------------------------------------------- the diagnosis


def baseline_state(
    problem: CurveProblem,
    *,
    attitude: str,
    maneuver: Maneuver | None = None,
    axis: F64 | None = None,
    initial: F64 | None = None,
    classes: Sequence[str] = tuple(FORMS),
    seed: int = 0,
    fit_options: dict[str, Any] | None = None,
) -> tuple[State, dict[str, Any] | None]:
    """The baseline: with ``attitude="metadata"`` the given maneuver, axis and
    initial orientation (kept; the gain fitted); with ``"fit"`` fit-curve's best
    over ``classes``. Returns the state and fit-curve's report (None for metadata)."""
    if attitude == "metadata":
        if maneuver is None or axis is None or initial is None:
            raise InputError(
                "--attitude metadata: the recording carries no attitude (maneuver, axis, "
                "initial_orientation); use --attitude fit"
            )
        form = _metadata_form(maneuver)
        u = _metadata_vector(form, maneuver, np.asarray(axis), np.asarray(initial))
        problem = replace(problem, duration_s=float(maneuver.duration_s))
        state = State(problem, form, u, 0.0, _neg2(problem, form, u, 0.0), 1)
        return refit(state, None, attitude_free=False, seed=seed).state, None
    if attitude != "fit":
        raise InputError(f"--attitude {attitude!r}: expected fit or metadata")
    report, best = fit_curve(problem, classes, seed=seed, **(fit_options or {}))
    x = best.x
    state = State(problem, best.form, x[:-1].copy(), float(x[-1]), best.neg2_log_l, x.size)
    # The candidates' refinement, without a candidate: the same polish for all.
    return refit(state, None, attitude_free=True, seed=seed).state, report


def _metadata_form(m: Maneuver) -> Form:
    """A form whose search vector holds this maneuver's parameters exactly."""
    for forms in FORMS.values():
        for f in forms:
            if f.kind == m.kind:
                return f
    raise InputError(f"maneuver kind {m.kind!r} has no fit form")


def _metadata_vector(form: Form, m: Maneuver, axis: F64, initial: F64) -> F64:
    a = axis / np.linalg.norm(axis)
    own: list[float] = []
    for name, lg in zip(form.names, form.log, strict=True):
        if name == "t_stop_s":
            v = (
                m.omega0_deg_s / m.alpha_deg_s2
                if m.alpha_deg_s2 > 0
                else form.upper[form.names.index(name)]
            )
        else:
            v = float(getattr(m, name))
        own.append(math.log10(max(v, 1e-12)) if lg else v)
    vec = np.concatenate([rotvec_of(initial), [a[2], math.atan2(a[1], a[0])], own])
    return np.asarray(vec, dtype=np.float64)


#: Bounds of the anomaly description: amplitude (share of the light), width (s).
ANOMALY_AMPLITUDE = (-0.6, 0.6)
ANOMALY_WIDTH_S = (0.5, 60.0)


def _anomaly_candidate(index: int, interval: dict[str, Any], time_s: F64) -> Candidate:
    """A Gaussian bump 1 + a exp(−½((t − c)/w)²) on the object's light about a
    located interval: what a localised mismatch looks like, named by nothing."""
    t = np.asarray(time_s, dtype=np.float64) - float(time_s[0])
    a, b = interval["t"]
    span = float(t[-1])
    pad = max(0.25 * (b - a), 2.0)
    knobs = (
        Knob("amplitude", *ANOMALY_AMPLITUDE),
        Knob("centre_s", max(0.0, a - pad), min(span, b + pad)),
        Knob("width_s", *ANOMALY_WIDTH_S, log=True),
    )

    def apply(problem: CurveProblem, values: dict[str, float]) -> CurveProblem:
        x = (t - values["centre_s"]) / values["width_s"]
        m = 1.0 + values["amplitude"] * np.exp(-0.5 * x * x)
        if problem.modulation is not None:
            m = m * problem.modulation
        return replace(problem, modulation=np.asarray(m))

    return Candidate(f"anomaly.{index}", "anomaly", knobs, apply, {}, "anomaly")


def _winner(results: list[tuple[float, Candidate, Refit]]) -> tuple[float, Candidate, Refit]:
    """The round's winner (``results`` best first): the best registered
    candidate unless the best anomaly beats it by more than ACCEPT_DELTA_BIC —
    known physics is preferred to "something unknown here" unless the data
    say very strongly otherwise (a 3-parameter bump also fits some noise)."""
    physics = [x for x in results if x[1].kind != "anomaly"]
    anomaly = [x for x in results if x[1].kind == "anomaly"]
    if physics and (not anomaly or physics[0][0] >= anomaly[0][0] - ACCEPT_DELTA_BIC):
        return physics[0]
    return anomaly[0] if anomaly else results[0]


def _union(spans: list[list[float]]) -> list[list[float]]:
    """Overlapping [a, b] spans merged, in order."""
    out: list[list[float]] = []
    for a, b in sorted(spans):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


def _round_entry(cand: Candidate, r: Refit, d_bic: float, rnd: int) -> dict[str, Any]:
    return {
        "round": rnd,
        "name": cand.name,
        "kind": cand.kind,
        "params": r.values,
        "uncertainties": {k: (v if math.isfinite(v) else None) for k, v in r.sigma.items()},
        "delta_bic": d_bic,
        "chi2_dof": chi2_dof(r.state),
    }


@dataclass
class Findings:
    """What the explain step found: the final state, the accepted effects and
    parameter changes, the anomalies (unexplained), every candidate tried."""

    state: State
    effects: list[dict[str, Any]]
    changes: list[dict[str, Any]]
    anomalies: list[dict[str, Any]]
    tried: list[dict[str, Any]]


def _explain(
    base: State,
    problem: CurveProblem,
    intervals: list[dict[str, Any]],
    rel: dict[str, Any],
    n: int,
    *,
    attitude_free: bool,
    seed: int,
    on_candidate: Callable[[dict[str, Any]], None] | None,
) -> Findings:
    """The explain step (module docstring, 3): rounds of refits, the best
    accepted above ACCEPT_DELTA_BIC."""
    state = base
    accepted: list[dict[str, Any]] = []
    changes: list[dict[str, Any]] = []
    tried: list[dict[str, Any]] = []
    pool = candidates(problem)
    anomalies: list[dict[str, Any]] = []
    current = intervals
    for rnd in range(1, MAX_ROUNDS + 1):
        results: list[tuple[float, Candidate, Refit]] = []
        # Each located interval also gets a description that is no physics: a
        # Gaussian bump in the object's light. A registered candidate is only
        # accepted where it explains the data better than that.
        # Nothing located: about the windows of largest residuals instead.
        spots = current or [
            {"t": w} for w in largest_residuals(problem.data.time_s, *residuals(state), k=2)
        ]
        local = [
            _anomaly_candidate(len(anomalies) + i, iv, problem.data.time_s)
            for i, iv in enumerate(spots)
        ]
        for cand in [*pool, *local]:
            r = refit(state, cand, attitude_free=attitude_free, seed=seed + rnd)
            d_bic = state.bic(n) - r.state.bic(n)
            entry = _round_entry(cand, r, d_bic, rnd)
            tried.append(entry)
            if on_candidate:
                on_candidate(entry)
            results.append((d_bic, cand, r))
        if not results:
            break
        results.sort(key=lambda x: -x[0])
        d_bic, cand, r = _winner(results)
        if not d_bic > ACCEPT_DELTA_BIC:
            break
        # The winner polished: a longer refinement from its optimum.
        polished = refit(
            state,
            cand,
            attitude_free=attitude_free,
            seed=seed + rnd,
            start=r.x,
            evaluations=POLISH_EVALUATIONS,
        )
        if polished.state.neg2 <= r.state.neg2:
            r = polished
        d_bic = state.bic(n) - r.state.bic(n)
        state = r.state
        current = locate(problem.data.time_s, *residuals(state))
        if cand.kind == "anomaly":
            # Unexplained: kept in the model as a nuisance so that physics
            # elsewhere can still be found, reported as what it is.
            v = r.values
            half = 2.0 * v["width_s"]
            anomalies.append(
                {
                    "t": [max(0.0, v["centre_s"] - half), v["centre_s"] + half],
                    "amplitude": v["amplitude"],
                    "centre_s": v["centre_s"],
                    "width_s": v["width_s"],
                    "delta_bic": d_bic,
                    "best_registered": next(
                        (
                            {"name": c.name, "delta_bic": b}
                            for b, c, _ in results
                            if c.kind != "anomaly"
                        ),
                        None,
                    ),
                }
            )
            continue
        pool = [c for c in pool if c.name != cand.name]
        common = {
            "delta_bic": d_bic,
            "evidence": evidence(rel, cand),
            # Candidates this round that the data hardly tell from the winner.
            "alternatives": [
                {"name": c.name, "delta_bic": b} for b, c, _ in results[1:] if b >= d_bic - 2.0
            ],
        }
        if cand.kind == "effect":
            accepted.append(
                {
                    "name": cand.name,
                    "params": r.values,
                    "uncertainties": {
                        k: (v if math.isfinite(v) else None) for k, v in r.sigma.items()
                    },
                    "interval_2sigma": r.interval or {},
                    **common,
                }
            )
        else:
            ((key, after),) = r.values.items()
            changes.append(
                {"name": cand.name, "before": cand.before[key], "after": after, **common}
            )
    return Findings(state, accepted, changes, anomalies, tried)


def diagnose(
    problem: CurveProblem,
    *,
    attitude: str = "fit",
    maneuver: Maneuver | None = None,
    axis: F64 | None = None,
    initial: F64 | None = None,
    classes: Sequence[str] = tuple(FORMS),
    seed: int = 0,
    fit_options: dict[str, Any] | None = None,
    on_candidate: Callable[[dict[str, Any]], None] | None = None,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """Diagnose one recording (the module's steps 1–4).

    Returns the report (docs/formats.md, "diagnose JSON") and, for the plot,
    arrays: ``time_s``, ``counts``, ``before`` and ``after`` (model, DN),
    ``z_before``, ``z_after``, ``covariates`` (by name).
    """
    t_start = time.perf_counter()
    base, fit_report = baseline_state(
        problem,
        attitude=attitude,
        maneuver=maneuver,
        axis=axis,
        initial=initial,
        classes=classes,
        seed=seed,
        fit_options=fit_options,
    )
    attitude_free = attitude == "fit"
    n = int(np.count_nonzero(problem.data.valid))
    z0, usable = residuals(base)
    intervals = locate(problem.data.time_s, z0, usable)
    series = covariate_series(base)
    rel = relations(z0, usable, series)
    found = _explain(
        base,
        problem,
        intervals,
        rel,
        n,
        attitude_free=attitude_free,
        seed=seed,
        on_candidate=on_candidate,
    )
    state, accepted, changes, anomalies, tried = (
        found.state,
        found.effects,
        found.changes,
        found.anomalies,
        found.tried,
    )
    # "After" is the accepted physics alone (an anomaly's description is not);
    # a fitted attitude is refitted without it, since it was fitted beside it.
    if anomalies:
        state = replace(state, problem=replace(state.problem, modulation=None))
        state.n_free -= 3 * len(anomalies)
        state.neg2 = _neg2(state.problem, state.form, state.u, state.log_gain)
        if attitude_free:
            state = refit(state, None, attitude_free=True, seed=seed).state
    warnings = []
    if chi2_dof(base) > POOR_BASELINE_CHI2_DOF and attitude_free:
        warnings.append(
            f"the baseline fit is poor (chi2/dof {chi2_dof(base):.2f}): the attitude search may "
            "have missed the true basin, and a candidate may be filling that misfit"
        )
    z1, usable1 = residuals(state)
    remaining = locate(problem.data.time_s, z1, usable1)
    model_before, _ = model_and_sigma(base)
    model_after, _ = model_and_sigma(state)
    report: dict[str, Any] = {
        "attitude": attitude,
        "baseline": {
            **describe_state(base),
            "effects": [e.as_dict() for e in problem.effects],
            **(
                {"fit": {k: fit_report[k] for k in ("class", "bic", "alternatives")}}
                if fit_report
                else {}
            ),
        },
        "warnings": warnings,
        "chi2_dof_before": chi2_dof(base),
        "chi2_dof_after": chi2_dof(state),
        "n_samples": n,
        "intervals": [iv["t"] for iv in intervals],
        "interval_tests": intervals,
        "largest_residuals": largest_residuals(problem.data.time_s, z0, usable),
        "effects": accepted,
        "parameter_changes": changes,
        "unexplained": bool(remaining) or bool(anomalies),
        "unexplained_intervals": _union(
            [iv["t"] for iv in remaining] + [a["t"] for a in anomalies]
        ),
        "anomalies": anomalies,
        "gain_before": 10.0**base.log_gain,
        "gain_after": 10.0**state.log_gain,
        "candidates": tried,
        "covariates": {k: {s: v[s] for s in ("mean", "variance")} for k, v in rel.items()},
        "elapsed_s": time.perf_counter() - t_start,
    }
    arrays = {
        "time_s": problem.data.time_s,
        "counts": problem.data.counts,
        "before": model_before,
        "after": model_after,
        "z_before": z0,
        "z_after": z1,
        "covariates": series,
        "relations": rel,
    }
    return report, arrays


def describe_state(state: State) -> dict[str, Any]:
    """The state's maneuver, axis and orientation as fit-curve writes them."""
    from rsolc.fit.curve import FitResult

    result = FitResult(
        state.form,
        np.concatenate([state.u, [state.log_gain]]),
        state.neg2,
        math.nan,
        int(np.count_nonzero(state.problem.data.valid)),
        state.n_free,
        0,
    )
    out = describe(result, state.problem.maneuver_duration_s)
    for k in ("chi2_dof", "bic", "n_samples"):
        out.pop(k, None)
    return out


def summary_lines(report: dict[str, Any]) -> list[str]:
    """diagnose's readable summary, one finding a line."""
    out = [
        f"chi2/dof {report['chi2_dof_before']:.3f} -> {report['chi2_dof_after']:.3f} over "
        f"{report['n_samples']} samples ({report['elapsed_s']:.0f} s)"
    ]
    spans = ", ".join(f"{a:.1f}-{b:.1f} s" for a, b in report["intervals"]) or "none"
    out.append(f"intervals departing from the noise model: {spans}")
    for e in report["effects"]:
        params = ", ".join(f"{k} = {v:.4g}" for k, v in e["params"].items())
        ev = e.get("evidence")
        why = f"; pointed to by {ev['covariate']} ({ev['statistic']})" if ev else ""
        out.append(f"effect {e['name']}: {params} (delta-BIC {e['delta_bic']:.1f}{why})")
    for c in report["parameter_changes"]:
        out.append(
            f"parameter {c['name']}: {c['before']:.4g} -> {c['after']:.4g} "
            f"(delta-BIC {c['delta_bic']:.1f})"
        )
    if not report["effects"] and not report["parameter_changes"]:
        big = ", ".join(f"{a:.1f}-{b:.1f} s" for a, b in report["largest_residuals"])
        out.append(f"no candidate passes delta-BIC 10; largest residuals at {big}")
    for a in report["anomalies"]:
        best = a["best_registered"]
        beaten = f", better than {best['name']} ({best['delta_bic']:.1f})" if best else ""
        out.append(
            f"anomaly at {a['centre_s']:.1f} s: {a['amplitude']:+.1%} of the light over "
            f"~{a['width_s']:.1f} s (delta-BIC {a['delta_bic']:.1f}{beaten}); "
            "no registered effect explains it"
        )
    if report["unexplained"]:
        spans = ", ".join(f"{a:.1f}-{b:.1f} s" for a, b in report["unexplained_intervals"])
        out.append(f"unexplained: the residuals still depart from the noise model at {spans}")
    return out
