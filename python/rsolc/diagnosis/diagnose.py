"""Diagnose a recording: locate where the model and the data disagree, name the
physics the model left out, model it, show the fit improve (issue 13;
docs/physics.md §22).

1. **Baseline** (:mod:`~rsolc.diagnosis.baseline`) — the fit-curve model of
   the recording (its attitude fitted, or the one a simulated recording
   carries) with the gain refined.
2. **Locate** (:mod:`~rsolc.diagnosis.locate`, :mod:`~rsolc.diagnosis.evidence`)
   — residuals z = (c − g μ)/σ under the noise model; windows of 1–32 s
   (octaves) and the whole curve are tested for a mean shift (Σz/√n) and for
   excess variance (Σz² against χ²ₙ), Bonferroni over every window and test
   at α = 0.01; flagged windows merge into intervals. Residuals and z² are
   ranked against covariates (airmass, the Sun's altitude, the distance from
   the Earth's shadow, brightness, phase angle, the model's slope, the spin
   phase, time).
3. **Explain** (:mod:`~rsolc.diagnosis.explain`, with
   :mod:`~rsolc.diagnosis.candidates` and :mod:`~rsolc.diagnosis.refit`) —
   each registered effect not in the baseline is refitted with its free
   parameters, the gain (and, with a fitted attitude, the attitude) free; so
   is each of the baseline's own uncertain parameters (the site's zenith
   transmittance, r0 and sky brightness, each material's BRDF scale).
   ΔBIC = BIC(baseline) − BIC(candidate); the best candidate is accepted when
   ΔBIC > 10 and the search repeats on what remains.
4. **Report** (:mod:`~rsolc.diagnosis.report`) — located intervals, accepted
   effects and parameter changes, χ²/dof before and after, every candidate
   tried, and whether structure remains that nothing registered explains
   (located again on the final residuals).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.attitude.maneuvers import Maneuver
from rsolc.diagnosis.baseline import baseline_state, describe_state
from rsolc.diagnosis.candidates import ANOMALY_PARAMETERS
from rsolc.diagnosis.evidence import covariate_series, relations
from rsolc.diagnosis.explain import explain
from rsolc.diagnosis.locate import largest_residuals, locate, residuals
from rsolc.diagnosis.refit import refit
from rsolc.diagnosis.report import CandidateTrial, DiagnosisArrays, DiagnosisReport
from rsolc.diagnosis.state import neg2_at
from rsolc.fit.curve import FORMS, CurveProblem
from rsolc.reports import jsonable

F64 = NDArray[np.float64]

#: A fitted baseline above this χ²/dof draws a warning (fit-curve's search may
#: have missed the attitude's basin; docs/physics.md §20).
POOR_BASELINE_CHI2_DOF = 1.2


def _union(spans: list[list[float]]) -> list[list[float]]:
    """Overlapping [a, b] spans merged, in order."""
    out: list[list[float]] = []
    for a, b in sorted(spans):
        if out and a <= out[-1][1]:
            out[-1][1] = max(out[-1][1], b)
        else:
            out.append([a, b])
    return out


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
    on_candidate: Callable[[CandidateTrial], None] | None = None,
) -> tuple[DiagnosisReport, DiagnosisArrays]:
    """Diagnose one recording (the module's steps 1–4).

    Returns the report (its JSON: docs/formats.md, "diagnose JSON") and the
    arrays its figure draws; ``on_candidate`` is told of each refit as it ends.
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
    found = explain(
        base,
        problem,
        intervals,
        rel,
        n,
        attitude_free=attitude_free,
        seed=seed,
        on_candidate=on_candidate,
    )
    state, anomalies = found.state, found.anomalies
    # "After" is the accepted physics alone (an anomaly's description is not);
    # a fitted attitude is refitted without it, since it was fitted beside it.
    if anomalies:
        plain = replace(state.problem, modulation=None)
        state = replace(
            state,
            problem=plain,
            n_free=state.n_free - ANOMALY_PARAMETERS * len(anomalies),
            neg2=neg2_at(plain, state.form, state.u, state.log_gain),
        )
        if attitude_free:
            state = refit(state, None, attitude_free=True, seed=seed, step="final").state
    warnings = []
    if base.chi2_dof() > POOR_BASELINE_CHI2_DOF and attitude_free:
        warnings.append(
            f"the baseline fit is poor (chi2/dof {base.chi2_dof():.2f}): the attitude search "
            "may have missed the true basin, and a candidate may be filling that misfit"
        )
    z1, usable1 = residuals(state)
    remaining = locate(problem.data.time_s, z1, usable1)
    model_before, _ = base.counts()
    model_after, _ = state.counts()
    baseline: dict[str, Any] = {
        **describe_state(base),
        "effects": [e.as_dict() for e in problem.effects],
    }
    if fit_report:
        fit_doc = jsonable(fit_report)
        baseline["fit"] = {k: fit_doc[k] for k in ("class", "bic", "alternatives")}
    report = DiagnosisReport(
        attitude=attitude,
        baseline=baseline,
        warnings=warnings,
        chi2_dof_before=base.chi2_dof(),
        chi2_dof_after=state.chi2_dof(),
        n_samples=n,
        intervals=[iv.t for iv in intervals],
        interval_tests=intervals,
        largest_residuals=largest_residuals(problem.data.time_s, z0, usable),
        effects=found.effects,
        parameter_changes=found.changes,
        unexplained=bool(remaining) or bool(anomalies),
        unexplained_intervals=_union([iv.t for iv in remaining] + [a.t for a in anomalies]),
        anomalies=anomalies,
        gain_before=10.0**base.log_gain,
        gain_after=10.0**state.log_gain,
        candidates=found.tried,
        covariates=rel,
        elapsed_s=time.perf_counter() - t_start,
    )
    arrays = DiagnosisArrays(
        time_s=problem.data.time_s,
        counts=problem.data.counts,
        before=model_before,
        after=model_after,
        z_before=z0,
        z_after=z1,
        covariates=series,
        relations=rel,
    )
    return report, arrays
