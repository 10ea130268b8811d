"""A state refitted with a candidate: its parameters from a grid of starts,
the gain (and, with a fitted attitude, the attitude) free, by PRAXIS
(rsolc.fit.refine.praxis); their 1σ from the curvature of −2 ln L and, for a
round's winner, their 2σ intervals by a scan."""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rsolc.diagnosis.candidates import Candidate
from rsolc.diagnosis.state import State, neg2_at
from rsolc.errors import InputError
from rsolc.fit.curve import GAIN_SPAN, CurveProblem
from rsolc.fit.refine import RefineSettings, praxis, praxis_seed
from rsolc.parameters import Parameter

F64 = NDArray[np.float64]

#: Grid points per free parameter for a candidate's starts (2 parameters: the square).
GRID_POINTS = 7
#: Grid starts refined per candidate (fixed attitude; 1 with a fitted attitude).
STARTS = 2
#: PRAXIS evaluations per refinement: fixed attitude, fitted attitude.
EVALUATIONS = (400, 900)
#: PRAXIS's relative tolerances on the point and on −2 ln L.
XTOL_REL = 1e-6
FTOL_REL = 1e-10
#: Steps of the interval scan, as shares of a parameter's box.
SCAN_STEPS = (0.002, 0.005, 0.01, 0.02, 0.05, 0.1, 0.2, 0.35, 0.5, 0.75, 1.0)
#: The rise of −2 ln L that bounds a 2σ interval.
INTERVAL_RISE = 4.0


def refine_settings(evaluations: int) -> RefineSettings:
    """The refinement of a candidate: ``evaluations`` at most, XTOL_REL and FTOL_REL."""
    return RefineSettings(max_evaluations=evaluations, xtol_rel=XTOL_REL, ftol_rel=FTOL_REL)


@dataclass
class Refit:
    """A candidate's refit: the new state, its parameter values and their 1σ, and
    the search vector (parameters in search units, log10 gain, attitude where free)."""

    state: State
    values: dict[str, float]
    sigma: dict[str, float]
    x: F64
    #: Each parameter's 2σ interval, where scanned (the round's winners): Δ(−2 ln L) ≤ 4.
    interval: dict[str, list[float]] | None = None


def refit(
    state: State,
    candidate: Candidate | None,
    *,
    attitude_free: bool,
    seed: int,
    step: str = "baseline",
    start: F64 | None = None,
    evaluations: int | None = None,
) -> Refit:
    """The state refitted with a candidate added (None: the baseline alone):
    its parameters from a grid (the best STARTS refined; or from ``start``, a
    search vector), the gain and, where ``attitude_free``, the attitude too,
    by PRAXIS. The parameters' 1σ come from the curvature of −2 ln L.

    PRAXIS's random steps come from the named stream
    ``diagnose-{step}-{candidate}`` of the run's ``seed`` (rsolc.rng): each
    step of the diagnosis (``baseline``, ``round2``, ``round2-polish``,
    ``final``) and each candidate draws its own, whatever the seed."""
    knobs = candidate.parameters if candidate is not None else ()
    nk = len(knobs)
    lo_u, hi_u = state.model.box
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
        return neg2_at(prob, state.form, u, lg)

    # Starts: the grid at the current attitude, the gain profiled by a short
    # 1-D scan, best first.
    starts: list[tuple[float, F64]] = []
    if start is not None:
        starts = [(0.0, np.asarray(start, dtype=np.float64))]
    else:
        grid = [np.linspace(a, b, GRID_POINTS) for a, b in zip(k_lo, k_hi, strict=True)]
        points = list(itertools.product(*grid))
        if candidate is not None and candidate.typical_start and knobs:
            points.append(tuple(k.to_search(k.default) for k in knobs))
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
    settings = refine_settings(evaluations)
    stream = f"diagnose-{step}-{candidate.name if candidate else 'baseline'}"
    best: tuple[float, F64] | None = None
    for i, (_, v0) in enumerate(starts[: (1 if attitude_free else STARTS)]):
        r = praxis(cost, np.clip(v0, lo, hi), lo, hi, settings, seed=praxis_seed(seed, i, stream))
        if best is None or r.value < best[0]:
            best = (r.value, r.x)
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
    sigma = curvature_sigma(cost, x, knobs, lo, hi)
    interval = scan_intervals(cost, x, value, knobs, lo, hi) if start is not None else None
    return Refit(new, values, sigma, x, interval)


def scan_intervals(
    cost: Callable[[F64], float],
    x: F64,
    f0: float,
    knobs: Sequence[Parameter],
    lo: F64,
    hi: F64,
) -> dict[str, list[float]]:
    """Each parameter's 2σ interval: scanned out from the optimum, the others
    held, to where −2 ln L has risen by INTERVAL_RISE (or to the bound; linear
    between the last two steps). Unlike the curvature it holds for a flat or
    one-sided likelihood (an opaque layer anywhere below 20 km shading alike)."""
    out: dict[str, list[float]] = {}
    for i, k in enumerate(knobs):
        ends = []
        for sign in (-1.0, 1.0):
            bound = lo[i] if sign < 0 else hi[i]
            prev_step, prev_rise, end = 0.0, 0.0, bound
            for share in SCAN_STEPS:
                step = share * (hi[i] - lo[i])
                e = x.copy()
                e[i] = x[i] + sign * step
                if (e[i] - bound) * sign > 0:
                    break
                rise = cost(e) - f0
                if not math.isfinite(rise) or rise > INTERVAL_RISE:
                    frac = (
                        (INTERVAL_RISE - prev_rise) / (rise - prev_rise)
                        if math.isfinite(rise)
                        else 0.0
                    )
                    end = x[i] + sign * (prev_step + frac * (step - prev_step))
                    break
                prev_step, prev_rise = step, rise
            ends.append(k.from_search(float(end)))
        out[k.name] = sorted(ends)
    return out


def curvature_sigma(
    cost: Callable[[F64], float], x: F64, knobs: Sequence[Parameter], lo: F64, hi: F64
) -> dict[str, float]:
    """1σ of each parameter from the curvature of −2 ln L in the parameters and
    the gain (cov = 2 H⁻¹, central differences); NaN where not positive definite."""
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
