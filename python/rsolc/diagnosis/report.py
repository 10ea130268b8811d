"""What a diagnosis reports: the typed report (its JSON through
rsolc.reports is docs/formats.md, "diagnose JSON"), the arrays its figure
draws, and its readable summary."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.diagnosis.evidence import CovariateRelation, Evidence
from rsolc.diagnosis.locate import IntervalTest

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class Alternative:
    """A candidate by name and its ΔBIC (BIC before − after)."""

    name: str
    delta_bic: float


@dataclass(frozen=True)
class AcceptedEffect:
    """An accepted effect: its fitted ``params``, their 1σ ``uncertainties`` (NaN,
    JSON null, where the curvature is not positive) and 2σ intervals (the
    Δ(−2 ln L) ≤ 4 scan), its ``delta_bic``, the ``evidence`` that points to it
    and the ``alternatives`` of its round within ΔBIC 2."""

    name: str
    params: dict[str, float]
    uncertainties: dict[str, float]
    interval_2sigma: dict[str, list[float]]
    delta_bic: float
    evidence: Evidence | None
    alternatives: list[Alternative]


@dataclass(frozen=True)
class ParameterChange:
    """An accepted change of one of the baseline's own parameters."""

    name: str
    before: float
    after: float
    delta_bic: float
    evidence: Evidence | None
    alternatives: list[Alternative]


@dataclass(frozen=True)
class Anomaly:
    """A localised mismatch a Gaussian bump on the object's light explained better
    than any registered candidate: ``t`` (centre ± 2 widths, s), ``amplitude``
    (share of the light), ``centre_s``, ``width_s``, ``delta_bic`` and the best
    registered candidate of its round."""

    t: list[float]
    amplitude: float
    centre_s: float
    width_s: float
    delta_bic: float
    best_registered: Alternative | None


@dataclass(frozen=True)
class CandidateTrial:
    """One refit of one round: the candidate, its fitted ``params`` and 1σ
    ``uncertainties`` (NaN where unknown), ``delta_bic`` and the refit's χ²/dof."""

    round: int
    name: str
    kind: str
    params: dict[str, float]
    uncertainties: dict[str, float]
    delta_bic: float
    chi2_dof: float


@dataclass(frozen=True)
class DiagnosisReport:
    """A diagnosis (docs/formats.md, "diagnose JSON": the fields in that order).

    ``baseline`` is fit-curve's description of the baseline (its class,
    maneuver, axis, initial orientation, gain), its ``effects`` and, with a
    fitted attitude, ``fit`` (fit-curve's class, BIC and alternatives).
    Times are seconds from the first sample.
    """

    attitude: str
    baseline: dict[str, Any]
    warnings: list[str]
    chi2_dof_before: float
    chi2_dof_after: float
    n_samples: int
    intervals: list[list[float]]
    interval_tests: list[IntervalTest]
    largest_residuals: list[list[float]]
    effects: list[AcceptedEffect]
    parameter_changes: list[ParameterChange]
    unexplained: bool
    unexplained_intervals: list[list[float]]
    anomalies: list[Anomaly]
    gain_before: float
    gain_after: float
    candidates: list[CandidateTrial]
    covariates: dict[str, CovariateRelation]
    elapsed_s: float

    def to_dict(self) -> dict[str, Any]:
        """The report's JSON values (rsolc.reports.jsonable)."""
        from rsolc.reports import jsonable

        out: dict[str, Any] = jsonable(self)
        return out


@dataclass(frozen=True)
class DiagnosisArrays:
    """What the figure draws, each (T,) where an array: the recording's
    ``time_s`` and ``counts``, the models ``before`` and ``after`` (DN), the
    normalised residuals ``z_before`` and ``z_after`` (NaN where not tested),
    the baseline's ``covariates`` by name and their ``relations``."""

    time_s: F64
    counts: F64
    before: F64
    after: F64
    z_before: F64
    z_after: F64
    covariates: dict[str, F64]
    relations: dict[str, CovariateRelation]


def _spans(spans: list[list[float]]) -> str:
    return ", ".join(f"{a:.1f}-{b:.1f} s" for a, b in spans)


def summary_lines(report: DiagnosisReport) -> list[str]:
    """diagnose's readable summary, one finding a line."""
    out = [
        f"chi2/dof {report.chi2_dof_before:.3f} -> {report.chi2_dof_after:.3f} over "
        f"{report.n_samples} samples ({report.elapsed_s:.0f} s)"
    ]
    out.append(f"intervals departing from the noise model: {_spans(report.intervals) or 'none'}")
    for e in report.effects:
        params = ", ".join(f"{k} = {v:.4g}" for k, v in e.params.items())
        ev = e.evidence
        why = f"; pointed to by {ev.covariate} ({ev.statistic})" if ev else ""
        out.append(f"effect {e.name}: {params} (delta-BIC {e.delta_bic:.1f}{why})")
    for c in report.parameter_changes:
        out.append(
            f"parameter {c.name}: {c.before:.4g} -> {c.after:.4g} (delta-BIC {c.delta_bic:.1f})"
        )
    if not report.effects and not report.parameter_changes:
        out.append(
            "no candidate passes delta-BIC 10; largest residuals at "
            f"{_spans(report.largest_residuals)}"
        )
    for a in report.anomalies:
        best = a.best_registered
        beaten = f", better than {best.name} ({best.delta_bic:.1f})" if best else ""
        out.append(
            f"anomaly at {a.centre_s:.1f} s: {a.amplitude:+.1%} of the light over "
            f"~{a.width_s:.1f} s (delta-BIC {a.delta_bic:.1f}{beaten}); "
            "no registered effect explains it"
        )
    if report.unexplained:
        out.append(
            "unexplained: the residuals still depart from the noise model at "
            f"{_spans(report.unexplained_intervals)}"
        )
    return out
