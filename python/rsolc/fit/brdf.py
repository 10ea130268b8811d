"""Beard–Maxwell inversion: particle swarm, then PRAXIS (paper Sect. 5.3).

Stage 1 runs PySwarms' GlobalBestPSO with the paper's settings (1000
particles, c1 = 0.5, c2 = 0.3, w = 0.9); the Eq. 8 objective of the whole
swarm is one call to the C++ engine per iteration. Stage 2 refines the
swarm's best with NLopt's LN_PRAXIS inside the same bounds, in C++.
docs/physics.md §9 gives the bounds and the search space.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc import _core
from rsolc.errors import InputError
from rsolc.fit.refine import RefineSettings, from_search, praxis_seed, to_search
from rsolc.fit.swarm import SwarmSettings, run_swarm
from rsolc.parameters import Parameter, ParameterBox
from rsolc.reflectance.baselines import fit_metrics
from rsolc.reflectance.materials import PARAMETER_NAMES, BeardMaxwell
from rsolc.reflectance.measurements import BrdfMeasurements

F64 = NDArray[np.float64]

#: Relative tolerance on the objective that stops PRAXIS.
REFINE_FTOL_REL = RefineSettings().ftol_rel


@dataclass(frozen=True)
class FitBounds(ParameterBox):
    """Box of the search: one bounded parameter per Beard–Maxwell parameter
    (order of PARAMETER_NAMES); a log-scaled one is searched in log10 (it spans
    decades; its lower bound must be > 0). Build it with :meth:`of`."""

    parameters: tuple[Parameter, ...]

    @classmethod
    def of(
        cls, lower: tuple[float, ...], upper: tuple[float, ...], log_scale: tuple[bool, ...]
    ) -> FitBounds:
        """The box of these bounds (InputError naming a parameter whose bounds are unusable)."""
        params = []
        for name, lo, hi, log in zip(PARAMETER_NAMES, lower, upper, log_scale, strict=True):
            if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
                raise InputError(f"bounds of {name}: need finite lower < upper, got [{lo}, {hi}]")
            if log and lo <= 0:
                raise InputError(f"bounds of {name}: a log-scaled parameter needs lower > 0")
            params.append(Parameter(name, lo, lo, hi, log=log))
        return cls(tuple(params))

    @property
    def log_scale(self) -> tuple[bool, ...]:
        """Which parameters are searched in log10 (:attr:`log`)."""
        return self.log

    def with_bound(self, name: str, lower: float, upper: float) -> FitBounds:
        """A copy with one parameter's bounds replaced."""
        i = PARAMETER_NAMES.index(name)
        lo, hi = list(self.lower), list(self.upper)
        lo[i], hi[i] = lower, upper
        return FitBounds.of(tuple(lo), tuple(hi), self.log_scale)

    def as_dict(self) -> dict[str, list[float | bool]]:
        """JSON-ready form: name -> [lower, upper, log]."""
        return {p.name: [p.lower, p.upper, p.log] for p in self.parameters}


#: The paper's box (Sect. 6.1 / the issue): holds Table 2, too narrow for
#: glossy real surfaces.
PAPER_BOUNDS = FitBounds.of(
    lower=(1.0, 0.0, 0.01, 0.001, 0.001, 0.0, 0.0, 0.0),
    upper=(5.0, 6.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0),
    log_scale=(False,) * 8,
)

#: rsolc's default box: the paper's for n, k, rho_d, rho_v; sigma down to
#: 1e-3 (specular peaks of 1e3–5e4 sr^-1 need sigma ~ 1e-3), B up to 100,
#: and sigma, psi, Omega, B searched in log10 because they span decades.
DEFAULT_BOUNDS = FitBounds.of(
    lower=(1.0, 0.0, 1e-3, 1e-3, 1e-3, 1e-5, 0.0, 0.0),
    upper=(5.0, 6.0, 1.0, 1.0, 1.0, 100.0, 1.0, 1.0),
    log_scale=(False, False, True, True, True, True, False, False),
)


@dataclass(frozen=True)
class FitSettings:
    """Everything that determines a fit (with the data and the seed)."""

    particles: int = 1000
    iterations: int = 100
    c1: float = 0.5
    c2: float = 0.3
    w: float = 0.9
    space: str = "log"
    bounds: FitBounds = DEFAULT_BOUNDS
    refine: bool = True
    max_evaluations: int = 20000
    xtol_rel: float = 1e-10
    threads: int = 0

    def __post_init__(self) -> None:
        if self.space not in ("linear", "log"):
            raise InputError(f"space must be 'linear' or 'log', got {self.space!r}")
        self.swarm  # noqa: B018 - validates the swarm settings

    @property
    def swarm(self) -> SwarmSettings:
        """The swarm part of the settings."""
        return SwarmSettings(self.particles, self.iterations, self.c1, self.c2, self.w)

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        d = asdict(self)
        d["bounds"] = self.bounds.as_dict()
        return d


@dataclass(frozen=True)
class FitResult:
    """One fit: the material, its errors, and how it was made."""

    material: BeardMaxwell
    rmse_pso: float
    rmse_powell: float
    metrics: dict[str, dict[str, float]]
    n_measurements: int
    seed: int
    run: int
    settings: FitSettings
    pso_params: BeardMaxwell
    evaluations: int
    elapsed_s: float
    source: str = ""
    extra: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        """The material file: the eight parameters and rmse_pso, rmse_powell,
        n_measurements at the top, then everything else under other keys."""
        out: dict[str, Any] = dict(asdict(self.material))
        out.update(
            rmse_pso=self.rmse_pso,
            rmse_powell=self.rmse_powell,
            n_measurements=self.n_measurements,
        )
        out["seed"] = self.seed
        out["run"] = self.run
        out["settings"] = self.settings.as_dict()
        out["metrics"] = self.metrics
        out["pso"] = asdict(self.pso_params)
        out["source"] = self.source
        out["refine_evaluations"] = self.evaluations
        out["elapsed_s"] = self.elapsed_s
        out.update(self.extra)
        return out


def evaluate(params: BeardMaxwell | F64, meas: BrdfMeasurements) -> F64:
    """Beard–Maxwell at the measured geometries (engine), sr^-1."""
    p = params.to_array() if isinstance(params, BeardMaxwell) else np.asarray(params, np.float64)
    sun, obs = meas.directions()
    return _core.beard_maxwell(np.ascontiguousarray(p), np.array([0.0, 0.0, 1.0]), sun, obs)


def rmse(params: BeardMaxwell | F64, meas: BrdfMeasurements, space: str = "linear") -> float:
    """sqrt(Eq. 8 / sum of weights) in the given space (the paper's RMSE in linear)."""
    return fit_metrics(evaluate(params, meas), meas)["rmse_" + space]


def metrics(params: BeardMaxwell | F64, meas: BrdfMeasurements) -> dict[str, float]:
    """RMSE in both spaces and the median relative error."""
    return fit_metrics(evaluate(params, meas), meas)


def fit_beard_maxwell(
    meas: BrdfMeasurements,
    settings: FitSettings = FitSettings(),
    *,
    seed: int = 0,
    run: int = 0,
) -> FitResult:
    """Fit the eight Beard–Maxwell parameters to measurements.

    Parameters
    ----------
    meas : BrdfMeasurements
    settings : FitSettings
    seed, run : int
        The swarm's random numbers are keyed by (seed, run): the same pair
        repeats the fit exactly; ``run`` numbers repeated fits (Fig. 5).

    Returns
    -------
    FitResult
    """
    if len(meas) < 8:
        raise InputError(f"need at least 8 measurements to fit 8 parameters, got {len(meas)}")
    if not float(np.sum(meas.weight)) > 0.0:
        raise InputError("the weights sum to zero: nothing to fit", path=meas.source or None)
    start = time.perf_counter()
    bounds = settings.bounds
    sun, obs = meas.directions()
    measured = np.ascontiguousarray(meas.brdf)
    weights = np.ascontiguousarray(meas.weight)
    log_space = settings.space == "log"
    lo = to_search(np.array(bounds.lower), bounds.log_scale)
    hi = to_search(np.array(bounds.upper), bounds.log_scale)

    def objective(u: F64) -> F64:
        params = from_search(u, bounds.log_scale)
        return _core.brdf_residual(params, sun, obs, measured, weights, log_space, settings.threads)

    _, best_u = run_swarm(objective, lo, hi, settings.swarm, seed=seed, run=run, stream="brdf-pso")
    pso = from_search(best_u, bounds.log_scale)
    pso = np.clip(pso, bounds.lower, bounds.upper)
    best = pso
    evaluations = 0
    if settings.refine:
        refined = _core.refine_beard_maxwell(
            np.ascontiguousarray(pso),
            np.array(bounds.lower),
            np.array(bounds.upper),
            sun,
            obs,
            measured,
            weights,
            log_space,
            settings.xtol_rel,
            REFINE_FTOL_REL,
            settings.max_evaluations,
            list(bounds.log_scale),
            praxis_seed(seed, run, "brdf-praxis"),
        )
        best = np.asarray(refined["x"], dtype=np.float64)
        evaluations = int(refined["evaluations"])
    material = BeardMaxwell(*(float(v) for v in best))
    pso_material = BeardMaxwell(*(float(v) for v in pso))
    return FitResult(
        material=material,
        rmse_pso=rmse(pso, meas),
        rmse_powell=rmse(best, meas),
        metrics={"pso": metrics(pso, meas), "powell": metrics(best, meas)},
        n_measurements=len(meas),
        seed=seed,
        run=run,
        settings=settings,
        pso_params=pso_material,
        evaluations=evaluations,
        elapsed_s=time.perf_counter() - start,
        source=meas.source,
    )


def fit_runs(
    meas: BrdfMeasurements,
    settings: FitSettings,
    runs: int,
    *,
    seed: int = 0,
    on_run: Callable[[FitResult], None] | None = None,
) -> list[FitResult]:
    """``runs`` fits from independent swarms keyed (seed, 0..runs-1) (paper Fig. 5).

    ``on_run`` is called after each run (for a progress bar); :func:`best_run`
    picks the best.
    """
    results = []
    for r in range(runs):
        results.append(fit_beard_maxwell(meas, settings, seed=seed, run=r))
        if on_run is not None:
            on_run(results[-1])
    return results


def best_run(results: list[FitResult]) -> FitResult:
    """The run with the lowest final residual in its fitted space."""
    if not results:
        raise InputError("no fits to choose from")
    space = results[0].settings.space
    return min(results, key=lambda r: r.metrics["powell"]["rmse_" + space])
