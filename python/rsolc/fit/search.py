"""fit-curve's search: the attitude inversion of one recording (docs/physics.md §20).

For each maneuver form: PySwarms' global-best swarm over the box — the phase
about the axis profiled (N_PHASES per particle) and half the particles seeded
at Lomb–Scargle spin rates, on about COARSE_SAMPLES samples, the whole swarm
evaluated in one batched pipeline call — then the swarm's distinct optima
screened by a short PRAXIS on the coarse curve and the best refined by PRAXIS
on every sample; several independent swarms. The forms of the classes asked
for are ranked by BIC (:func:`fit_curve`); uncertainties from the curvature
of −2 ln L. The model itself is rsolc.fit.curve.
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.attitude.maneuvers import KIND_CLASS
from rsolc.errors import InputError
from rsolc.fit.curve import (
    ATTITUDE_NAMES,
    FORMS,
    GAIN_SPAN,
    Alternative,
    CurveData,
    CurveProblem,
    FitCurveReport,
    FitResult,
    Form,
    axis_vector,
    describe,
    model_at,
    neg2_costs,
    neg2_log_likelihood,
    profiled_gain,
    rotvec_of,
    search_box,
)
from rsolc.fit.defaults import CURVE_ITERATIONS, CURVE_PARTICLES, CURVE_SWARMS
from rsolc.fit.refine import RefineSettings, praxis, praxis_seed
from rsolc.fit.swarm import SwarmSettings, swarm_candidates

F64 = NDArray[np.float64]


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
#: The screening refinement's stopping rules.
SCREEN_REFINE = RefineSettings(max_evaluations=SCREEN_EVALUATIONS, xtol_rel=1e-4, ftol_rel=1e-6)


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
    mu, var, full_scale = problem.expected_counts(mans, np.array(axes), np.array(initials))
    c = problem.data.counts[None, :]
    neg2, _ = neg2_log_likelihood(c, mu, var, profiled_gain(c, mu, var), full_scale)
    neg2 = np.where(np.isfinite(neg2), neg2, np.inf).reshape(len(us), N_PHASES)
    return np.asarray(neg2.min(axis=1)), np.asarray(neg2.argmin(axis=1))


def _phase_box(form: Form) -> tuple[F64, F64]:
    lo, hi = search_box(form)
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
    mu, var = model_at(problem, form, best)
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

    settings = swarm or SwarmSettings(particles=CURVE_PARTICLES, iterations=CURVE_ITERATIONS)
    ref = refine or RefineSettings(max_evaluations=3000, xtol_rel=1e-8, ftol_rel=1e-12)
    from rsolc.rng import generator

    lo, hi = search_box(form)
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
                return float(neg2_costs(coarse, form, x[None, :-1], np.array([10.0 ** x[-1]]))[0])

            screened = []
            for k, xs in enumerate(starts):
                r = praxis(
                    coarse_one,
                    xs,
                    lo_g,
                    hi_g,
                    SCREEN_REFINE,
                    seed=praxis_seed(seed, run * CANDIDATES + k, f"curve-{form.kind}-screen"),
                )
                evaluations += r.evaluations
                screened.append((r.value, r.x))
            x0 = min(screened, key=lambda v: v[0])[1]

        def one(x: F64) -> float:
            return float(neg2_costs(problem, form, x[None, :-1], np.array([10.0 ** x[-1]]))[0])

        if ref.enabled:
            r = praxis(
                one,
                np.clip(x0, lo_g, hi_g),
                lo_g,
                hi_g,
                ref,
                seed=praxis_seed(seed, run, f"curve-{form.kind}-praxis"),
            )
            x, value = r.x, r.value
            evaluations += r.evaluations
        else:
            x, value = x0, one(x0)
        optima.append((value, x))
    optima.sort(key=lambda o: o[0])
    value, x = optima[0]
    mu, var = model_at(problem, form, x[:-1])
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


def curvature_uncertainties(problem: CurveProblem, result: FitResult) -> dict[str, float]:
    """1σ of each search parameter from the curvature of −2 ln L at the optimum:
    covariance = 2 H⁻¹, H by central differences (all stencil points in one
    batched evaluation). NaN where the curvature is not positive definite (a
    degenerate direction, e.g. the axis of a body spinning about it)."""
    form = result.form
    x = result.x
    d = x.size
    lo, hi = search_box(form)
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
    f = neg2_costs(problem, form, pts[:, :-1], 10.0 ** pts[:, -1])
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


def fit_curve(
    problem: CurveProblem,
    classes: Sequence[str],
    *,
    seed: int = 0,
    swarms: int = CURVE_SWARMS,
    swarm: SwarmSettings | None = None,
    refine: RefineSettings | None = None,
) -> tuple[FitCurveReport, FitResult]:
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
    duration = max(float(problem.data.time_s[-1] - problem.data.time_s[0]), 1.0)
    best = results[0]
    per_class: dict[str, float] = {}
    for r in results:
        label = KIND_CLASS[r.form.kind]
        per_class[label] = min(per_class.get(label, math.inf), r.bic)
    fit = describe(best, duration)
    out = FitCurveReport(
        **{f.name: getattr(fit, f.name) for f in dataclasses.fields(fit) if f.name != "bic"},
        bic=per_class,
        uncertainties=curvature_uncertainties(problem, best),
        alternatives=[
            Alternative(
                **{f.name: getattr(a, f.name) for f in dataclasses.fields(a)},
                delta_bic=r.bic - best.bic,
            )
            for r in results[1:]
            if r.bic - best.bic <= 2.0
            for a in [describe(r, duration)]
        ],
        effects=[e.as_dict() for e in problem.effects],
    )
    out = dataclasses.replace(out, elapsed_s=time.perf_counter() - t0)
    return out, best
