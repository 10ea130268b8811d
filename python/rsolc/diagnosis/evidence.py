"""The covariates of a recording (rsolc.physics.registry.COVARIATES), the
rank correlation of the baseline residuals with each, and the evidence for a
candidate: the most significant relation among its signature's covariates."""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from rsolc.diagnosis.state import State

F64 = NDArray[np.float64]

#: The covariates :func:`covariate_series` can produce (a recording's geometry
#: may lack the Sun's altitude or the satellite's position).
_COVARIATE_NAMES = (
    "time_s",
    "airmass",
    "brightness",
    "phase_angle_deg",
    "model_slope",
    "sun_altitude_deg",
    "shadow_distance_km",
    "spin_phase_deg",
)


def covariate_names() -> tuple[str, ...]:
    """The names :func:`covariate_series` can produce (the registry's COVARIATES)."""
    return _COVARIATE_NAMES


@dataclass(frozen=True)
class Correlation:
    """Spearman's rank correlation ``rho`` and its ``p``."""

    rho: float
    p: float


@dataclass(frozen=True)
class CovariateRelation:
    """The residuals (``mean``) and their squares (``variance``) against one
    covariate; ``bins``: [x, mean z, mean z²] in 10 quantile bins (for the plot,
    not in the JSON)."""

    mean: Correlation
    variance: Correlation
    bins: list[list[float]] = field(default_factory=list, metadata={"json": False})

    def of(self, statistic: str) -> Correlation:
        """The correlation of ``statistic`` ("mean" or "variance")."""
        return self.mean if statistic == "mean" else self.variance


@dataclass(frozen=True)
class Evidence:
    """The covariate relation that points to a candidate."""

    covariate: str
    statistic: str
    rho: float
    p: float


def covariate_series(state: State) -> dict[str, F64]:
    """Per-sample covariates of the recording under a state's model."""
    from rsolc import _core

    g = state.problem.geometry
    model, _ = state.counts()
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
    man = state.model.maneuver(state.u)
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


def relations(
    z: F64, usable: NDArray[np.bool_], series: dict[str, F64]
) -> dict[str, CovariateRelation]:
    """Spearman rank correlation of the residuals (mean) and of z² (variance)
    with each covariate that varies over at least 10 usable samples, with 10
    quantile bins of each."""
    from scipy.stats import spearmanr

    out: dict[str, CovariateRelation] = {}
    for name, x in series.items():
        ok = usable & np.isfinite(x)
        if np.count_nonzero(ok) < 10 or np.ptp(x[ok]) == 0:
            continue
        zz, xx = z[ok], x[ok]
        stats = []
        for y in (zz, zz * zz):
            rho, p = spearmanr(xx, y)
            stats.append(Correlation(float(rho), float(p)))
        edges = np.quantile(xx, np.linspace(0, 1, 11))
        which = np.clip(np.searchsorted(edges, xx, side="right") - 1, 0, 9)
        bins = [
            [
                float(np.mean(xx[which == b])),
                float(np.mean(zz[which == b])),
                float(np.mean(zz[which == b] ** 2)),
            ]
            for b in range(10)
            if np.any(which == b)
        ]
        out[name] = CovariateRelation(stats[0], stats[1], bins)
    return out


def evidence(
    rel: dict[str, CovariateRelation], signature: Sequence[tuple[str, str]]
) -> Evidence | None:
    """The covariate relation that points to a candidate: of its signature's
    (covariate, statistic) pairs, the most significant one in the baseline
    residuals (None if the recording has none of them)."""
    best: Evidence | None = None
    for cov, stat in signature:
        if cov in rel:
            r = rel[cov].of(stat)
            if best is None or r.p < best.p:
                best = Evidence(cov, stat, r.rho, r.p)
    return best
