"""A model of the recording as the diagnosis carries it from step to step: the
problem (effects, site, materials), the maneuver form, its search vector and
log10 gain, and its fit. What it predicts comes from rsolc.fit.curve.CurveModel
(the counts' expectation and σ, −2 ln L and χ² are that model's)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.fit.curve import CurveModel, CurveProblem, Form

F64 = NDArray[np.float64]


def neg2_at(problem: CurveProblem, form: Form, u: F64, log_gain: float) -> float:
    """−2 ln L of one search vector ``u`` at gain 10^log_gain; inf where the model
    is not finite or no body can have the parameters (npa_tumbling's tensor)."""
    try:
        value = float(CurveModel(problem, form).neg2(u[None, :], np.array([10.0**log_gain]))[0])
    except InputError:
        return math.inf
    return value if math.isfinite(value) else math.inf


@dataclass(frozen=True)
class State:
    """A model of the recording and its fit.

    Attributes
    ----------
    problem : CurveProblem
        The recording's model: effects, site, materials (and a candidate's changes).
    form : Form
        The maneuver form.
    u : ndarray
        Its search vector (rotation vector, axis, form parameters).
    log_gain : float
        log10 of the photometric gain.
    neg2 : float
        −2 ln L of the fit.
    n_free : int
        Free parameters of the fit (BIC's k).
    """

    problem: CurveProblem
    form: Form
    u: F64
    log_gain: float
    neg2: float
    n_free: int

    @property
    def model(self) -> CurveModel:
        """The state's curve model (its problem under its form)."""
        return CurveModel(self.problem, self.form)

    @property
    def n_samples(self) -> int:
        """Valid samples of the recording."""
        return int(np.count_nonzero(self.problem.data.valid))

    def counts(self) -> tuple[F64, F64]:
        """The expected counts g μ − ½ (DN, Eq. 27's floor) and their σ (DN), each (T,)."""
        return self.model.counts(self.u, self.log_gain)

    def chi2_dof(self) -> float:
        """χ²/dof (clamped samples as in fit-curve)."""
        chi2 = self.model.chi2(self.u, self.log_gain)
        return float(chi2 / max(self.n_samples - self.n_free, 1))

    def bic(self, n: int) -> float:
        """k ln n − 2 ln L."""
        return float(self.neg2 + self.n_free * math.log(n))
