"""The baseline (docs/physics.md §22): the recording's fit-curve model with
the attitude fitted, or the attitude the recording carries kept, the gain
refined either way; and the state described as fit-curve writes a fit."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.attitude.maneuvers import Maneuver
from rsolc.diagnosis.refit import refit
from rsolc.diagnosis.state import State, neg2_at
from rsolc.errors import InputError
from rsolc.fit.curve import (
    FORMS,
    CurveProblem,
    FitCurveReport,
    FitResult,
    Form,
    describe,
    rotvec_of,
)
from rsolc.fit.search import fit_curve
from rsolc.reports import jsonable

F64 = NDArray[np.float64]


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
) -> tuple[State, FitCurveReport | None]:
    """The baseline: with ``attitude="metadata"`` the given maneuver, axis and
    initial orientation (kept; the gain fitted); with ``"fit"`` fit-curve's best
    over ``classes``. Returns the state and fit-curve's report (None for metadata)."""
    if attitude == "metadata":
        if maneuver is None or axis is None or initial is None:
            raise InputError(
                "--attitude metadata: the recording carries no attitude (maneuver, axis, "
                "initial_orientation); use --attitude fit"
            )
        form = metadata_form(maneuver)
        u = metadata_vector(form, maneuver, np.asarray(axis), np.asarray(initial))
        problem = replace(problem, duration_s=float(maneuver.duration_s))
        state = State(problem, form, u, 0.0, neg2_at(problem, form, u, 0.0), 1)
        return refit(state, None, attitude_free=False, seed=seed).state, None
    if attitude != "fit":
        raise InputError(f"--attitude {attitude!r}: expected fit or metadata")
    report, best = fit_curve(problem, classes, seed=seed, **(fit_options or {}))
    x = best.x
    state = State(problem, best.form, x[:-1].copy(), float(x[-1]), best.neg2_log_l, x.size)
    # The candidates' refinement, without a candidate: the same polish for all.
    return refit(state, None, attitude_free=True, seed=seed).state, report


def metadata_form(m: Maneuver) -> Form:
    """A form whose search vector holds this maneuver's parameters exactly."""
    for forms in FORMS.values():
        for f in forms:
            if f.kind == m.kind:
                return f
    raise InputError(f"maneuver kind {m.kind!r} has no fit form")


def metadata_vector(form: Form, m: Maneuver, axis: F64, initial: F64) -> F64:
    """The search vector of a maneuver, axis and initial orientation under ``form``."""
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


def describe_state(state: State) -> dict[str, Any]:
    """The state's class, maneuver, axis, orientation and gain as fit-curve writes them."""
    result = FitResult(
        state.form,
        np.concatenate([state.u, [state.log_gain]]),
        state.neg2,
        math.nan,
        state.n_samples,
        state.n_free,
        0,
    )
    out: dict[str, Any] = jsonable(describe(result, state.problem.maneuver_duration_s))
    for k in ("chi2_dof", "bic", "n_samples"):
        out.pop(k, None)
    return out
