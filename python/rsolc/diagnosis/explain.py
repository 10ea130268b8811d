"""The explain step (docs/physics.md §22): rounds of refits of every
candidate, the winner accepted above ACCEPT_DELTA_BIC and the search
repeated on what remains."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from rsolc.diagnosis.candidates import Candidate, anomaly_candidate, candidates
from rsolc.diagnosis.evidence import CovariateRelation, evidence
from rsolc.diagnosis.locate import IntervalTest, largest_residuals, locate, residuals
from rsolc.diagnosis.refit import Refit, refit
from rsolc.diagnosis.report import (
    AcceptedEffect,
    Alternative,
    Anomaly,
    CandidateTrial,
    ParameterChange,
)
from rsolc.diagnosis.state import State
from rsolc.fit.curve import CurveProblem

#: A candidate is accepted above this ΔBIC.
ACCEPT_DELTA_BIC = 10.0
#: Rounds of the explain step (each may accept one candidate).
MAX_ROUNDS = 3
#: Evaluations of the polish of each round's winner.
POLISH_EVALUATIONS = 3000
#: Candidates within this ΔBIC of the winner are its alternatives.
ALTERNATIVE_DELTA_BIC = 2.0

#: A round's refits: (ΔBIC, candidate, refit).
Result = tuple[float, Candidate, Refit]


@dataclass
class Findings:
    """What the explain step found: the final state, the accepted effects and
    parameter changes, the anomalies (unexplained), every candidate tried."""

    state: State
    effects: list[AcceptedEffect]
    changes: list[ParameterChange]
    anomalies: list[Anomaly]
    tried: list[CandidateTrial]


def winner(results: list[Result]) -> Result:
    """The round's winner (``results`` best first): the best registered
    candidate unless the best anomaly beats it by more than ACCEPT_DELTA_BIC —
    known physics is preferred to "something unknown here" unless the data
    say very strongly otherwise (a 3-parameter bump also fits some noise)."""
    physics = [x for x in results if x[1].kind != "anomaly"]
    anomaly = [x for x in results if x[1].kind == "anomaly"]
    if physics and (not anomaly or physics[0][0] >= anomaly[0][0] - ACCEPT_DELTA_BIC):
        return physics[0]
    return anomaly[0] if anomaly else results[0]


def _trial(cand: Candidate, r: Refit, d_bic: float, rnd: int) -> CandidateTrial:
    return CandidateTrial(
        rnd, cand.name, cand.kind, r.values, dict(r.sigma), d_bic, r.state.chi2_dof()
    )


def _anomaly(r: Refit, d_bic: float, results: list[Result]) -> Anomaly:
    v = r.values
    half = 2.0 * v["width_s"]
    best = next((Alternative(c.name, b) for b, c, _ in results if c.kind != "anomaly"), None)
    return Anomaly(
        [max(0.0, v["centre_s"] - half), v["centre_s"] + half],
        v["amplitude"],
        v["centre_s"],
        v["width_s"],
        d_bic,
        best,
    )


def explain(
    base: State,
    problem: CurveProblem,
    intervals: list[IntervalTest],
    rel: dict[str, CovariateRelation],
    n: int,
    *,
    attitude_free: bool,
    seed: int,
    on_candidate: Callable[[CandidateTrial], None] | None,
) -> Findings:
    """Rounds of refits, the best accepted above ACCEPT_DELTA_BIC (the winner
    rule: :func:`winner`); ``on_candidate`` is told of each refit."""
    state = base
    found = Findings(base, [], [], [], [])
    pool = candidates(problem)
    current = intervals
    for rnd in range(1, MAX_ROUNDS + 1):
        results: list[Result] = []
        # Each located interval also gets a description that is no physics: a
        # Gaussian bump in the object's light. A registered candidate is only
        # accepted where it explains the data better than that.
        # Nothing located: about the windows of largest residuals instead.
        spots = [iv.t for iv in current] or largest_residuals(
            problem.data.time_s, *residuals(state), k=2
        )
        local = [
            anomaly_candidate(len(found.anomalies) + i, span, problem.data.time_s)
            for i, span in enumerate(spots)
        ]
        for cand in [*pool, *local]:
            r = refit(state, cand, attitude_free=attitude_free, seed=seed, step=f"round{rnd}")
            d_bic = state.bic(n) - r.state.bic(n)
            trial = _trial(cand, r, d_bic, rnd)
            found.tried.append(trial)
            if on_candidate:
                on_candidate(trial)
            results.append((d_bic, cand, r))
        if not results:
            break
        results.sort(key=lambda x: -x[0])
        d_bic, cand, r = winner(results)
        if not d_bic > ACCEPT_DELTA_BIC:
            break
        # The winner polished: a longer refinement from its optimum.
        polished = refit(
            state,
            cand,
            attitude_free=attitude_free,
            seed=seed,
            step=f"round{rnd}-polish",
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
            found.anomalies.append(_anomaly(r, d_bic, results))
            continue
        pool = [c for c in pool if c.name != cand.name]
        why = evidence(rel, cand.evidence)
        # Candidates this round that the data hardly tell from the winner.
        alternatives = [
            Alternative(c.name, b) for b, c, _ in results[1:] if b >= d_bic - ALTERNATIVE_DELTA_BIC
        ]
        if cand.kind == "effect":
            found.effects.append(
                AcceptedEffect(
                    cand.name,
                    r.values,
                    dict(r.sigma),
                    r.interval or {},
                    d_bic,
                    why,
                    alternatives,
                )
            )
        else:
            ((key, after),) = r.values.items()
            found.changes.append(
                ParameterChange(cand.name, cand.before[key], after, d_bic, why, alternatives)
            )
    found.state = state
    return found
