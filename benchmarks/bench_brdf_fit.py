"""Beard–Maxwell fit: the engine's batched objective and PRAXIS against
PySwarms with a NumPy objective followed by scipy's Powell.

Both sides run the same PySwarms GlobalBestPSO (1000 particles, 100
iterations, the paper's c1, c2, w), in the same search space and bounds,
from the same seed; the engine side evaluates the swarm with one C++ call
per iteration and refines with NLopt's LN_PRAXIS, the baseline evaluates
with ``rsolc.reference.brdf_residual`` and refines with
``scipy.optimize.minimize(method="Powell")``. Prints both wall times, the
ratio and both final RMSEs.

Usage: .venv/bin/python benchmarks/bench_brdf_fit.py [MEASUREMENTS.csv] [--space log] [--json]
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc import reference
from rsolc.fit.brdf import DEFAULT_BOUNDS, FitSettings, fit_beard_maxwell, rmse
from rsolc.fit.refine import from_search, to_search
from rsolc.fit.swarm import import_pyswarms
from rsolc.paths import data_path
from rsolc.reflectance.measurements import BrdfMeasurements, read_measurements
from rsolc.rng import seeded_global_numpy
from timing import machine


def baseline(
    meas: BrdfMeasurements, settings: FitSettings, seed: int
) -> tuple[NDArray[np.float64], float, int]:
    """PySwarms over the NumPy objective (rsolc.reference) then scipy's Powell, in
    the fit's search space and box: (parameters, seconds, Powell's evaluations)."""
    from scipy.optimize import minimize

    pyswarms: Any = import_pyswarms()
    bounds = settings.bounds
    sun, obs = meas.directions()
    log_space = settings.space == "log"
    lo = to_search(np.array(bounds.lower), bounds.log_scale)
    hi = to_search(np.array(bounds.upper), bounds.log_scale)

    def swarm_cost(u: NDArray[np.float64]) -> NDArray[np.float64]:
        return np.asarray(
            reference.brdf_residual(
                from_search(u, bounds.log_scale), sun, obs, meas.brdf, meas.weight, log_space
            )
        )

    t0 = time.perf_counter()
    with seeded_global_numpy(seed, 0, "brdf-pso"):
        opt = pyswarms.single.GlobalBestPSO(
            n_particles=settings.particles,
            dimensions=8,
            options={"c1": settings.c1, "c2": settings.c2, "w": settings.w},
            bounds=(lo, hi),
        )
        _, best = opt.optimize(swarm_cost, iters=settings.iterations, verbose=False)

    def cost(u: NDArray[np.float64]) -> float:
        return float(swarm_cost(u[None, :])[0])

    res = minimize(
        cost,
        best,
        method="Powell",
        bounds=list(zip(lo, hi, strict=True)),
        options={"xtol": 1e-10, "ftol": 1e-14, "maxfev": settings.max_evaluations},
    )
    elapsed = time.perf_counter() - t0
    return from_search(res.x, bounds.log_scale), elapsed, int(res.nfev)


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument(
        "measurements", nargs="?", default=str(data_path("brdf", "synthetic_aluminum.csv"))
    )
    ap.add_argument("--space", choices=["log", "linear"], default="log")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    meas = read_measurements(args.measurements, drop_bad=True)
    settings = FitSettings(space=args.space, bounds=DEFAULT_BOUNDS)
    # Imports (PySwarms, SciPy: ~0.3 s) happen before either side is timed.
    import scipy.optimize  # noqa: F401

    import_pyswarms()

    t0 = time.perf_counter()
    fit = fit_beard_maxwell(meas, settings, seed=args.seed)
    t_engine = time.perf_counter() - t0
    base_params, t_base, nfev = baseline(meas, settings, args.seed)
    out = {
        "measurements": args.measurements,
        "rows": len(meas),
        "space": args.space,
        "particles": settings.particles,
        "iterations": settings.iterations,
        "engine_s": t_engine,
        "baseline_s": t_base,
        "ratio": t_base / t_engine,
        "engine_rmse_linear": fit.rmse_powell,
        "baseline_rmse_linear": rmse(base_params, meas),
        "engine_rmse_" + args.space: rmse(fit.material, meas, args.space),
        "baseline_rmse_" + args.space: rmse(base_params, meas, args.space),
        "engine_refine_evaluations": fit.evaluations,
        "baseline_powell_evaluations": nfev,
        "machine": machine(),
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return
    print(
        f"{Path(args.measurements).name}: {len(meas)} rows, {args.space} space, "
        f"{settings.particles} particles x {settings.iterations} iterations + refinement"
    )
    print(
        f"  engine  (C++ swarm objective + PRAXIS)      {t_engine:8.2f} s   "
        f"RMSE {out['engine_rmse_' + args.space]:.4g} ({args.space})"
    )
    print(
        f"  baseline (NumPy objective + scipy Powell)   {t_base:8.2f} s   "
        f"RMSE {out['baseline_rmse_' + args.space]:.4g} ({args.space})"
    )
    print(f"  ratio {out['ratio']:.1f}x   ({out['machine']})")


if __name__ == "__main__":
    main()
