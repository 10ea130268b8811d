"""The fit-brdf results reported in docs/brdf_results.md.

For the three synthetic sets (Table 2 truth): RMSE after PSO and after
PRAXIS (linear space, the paper's Eq. 8 and Table 2 metric) next to the
paper's, and the fitted BRDF at 300 held-out geometries against the
noise-free truth (median relative error). For the three real scans:
Beard–Maxwell in both spaces next to ABg and Phong fits of the same data.

Usage: .venv/bin/python scripts/brdf_results.py [--runs 20] > docs/brdf_results.md
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np

from rsolc import reference
from rsolc.fit.brdf import FitSettings, best_run, evaluate, fit_runs
from rsolc.paths import DEFAULT_MATERIALS, data_path
from rsolc.reflectance.baselines import evaluate_fit, fit_abg, fit_metrics, fit_phong
from rsolc.reflectance.materials import BeardMaxwell, load_material_table
from rsolc.reflectance.measurements import BrdfMeasurements, read_standard_csv
from rsolc.rng import generator

# Paper Table 2: RMSE after PSO and after Powell.
PAPER = {"white_paint": (0.016, 0.01), "aluminum": (0.007, 0.001), "solar_panel": (0.05, 0.004)}
REAL = ("starlink_v15_chassis", "starlink_v15_solar_array", "merl_aluminum_inplane")


def held_out(name: str, fitted: BeardMaxwell) -> float:
    """Median relative error of the fit against the noise-free truth at 300
    geometries drawn uniformly over the hemisphere (zenith <= 80 deg)."""
    table = load_material_table(data_path(DEFAULT_MATERIALS))
    truth = table.materials[table.index(name)].to_array()
    rng = generator(2026, 0, f"held-out-{name}")
    n = 300
    mu_i, mu_r = rng.uniform(np.cos(np.radians(80)), 1.0, (2, n))
    geom = BrdfMeasurements(
        theta_i=np.degrees(np.arccos(mu_i)),
        phi_i=rng.uniform(0, 360, n),
        theta_r=np.degrees(np.arccos(mu_r)),
        phi_r=rng.uniform(0, 360, n),
        brdf=np.ones(n),
        weight=np.ones(n),
    )
    sun, obs = geom.directions()
    want = reference.beard_maxwell(truth, np.array([0.0, 0.0, 1.0]), sun, obs)
    got = evaluate(fitted, geom)
    return float(np.median(np.abs(got - want) / want))


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--runs", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    args = ap.parse_args()
    t0 = time.perf_counter()
    print("# fit-brdf results\n")
    print(
        f"Made by `.venv/bin/python scripts/brdf_results.py --runs {args.runs} --seed "
        f"{args.seed}` on {platform.machine()} ({platform.platform()}); every fit is "
        f"{args.runs} independent swarms of 1000 particles x 100 iterations (c1 = 0.5, "
        f"c2 = 0.3, w = 0.9, rsolc's default bounds) and PRAXIS, best run kept; the "
        "same fits come from `rsolc fit-brdf FILE --space SPACE --runs N --seed S`.\n"
    )
    print("## Synthetic sets from Table 2 (linear space, the paper's Eq. 8)\n")
    print(
        "| set | rows | RMSE after PSO | after PRAXIS | paper after PSO | paper after "
        "Powell | held-out median rel. error vs truth |"
    )
    print("|---|---|---|---|---|---|---|")
    for name in ("white_paint", "aluminum", "solar_panel"):
        meas = read_standard_csv(data_path("brdf", f"synthetic_{name}.csv"))
        best = best_run(fit_runs(meas, FitSettings(space="linear"), args.runs, seed=args.seed))
        ho = held_out(name, best.material)
        print(
            f"| synthetic_{name} | {len(meas)} | {best.rmse_pso:.3g} | {best.rmse_powell:.3g} "
            f"| {PAPER[name][0]} | {PAPER[name][1]} | {ho:.4f} |"
        )
    print(
        "\nThe synthetic sets carry 3 % multiplicative and 1e-4 sr^-1 additive noise "
        "(data/brdf/README.md), so an RMSE at the noise level is the floor.\n"
    )
    print("## Real scans: Beard–Maxwell against ABg and Phong\n")
    print("| scan | rows | model | fitted in | RMSE (sr^-1) | log RMSE | median rel. error |")
    print("|---|---|---|---|---|---|---|")
    for name in REAL:
        meas = read_standard_csv(data_path("brdf", f"{name}.csv"))
        sun, obs = meas.directions()
        for space in ("log", "linear"):
            best = best_run(fit_runs(meas, FitSettings(space=space), args.runs, seed=args.seed))
            m = best.metrics["powell"]
            print(
                f"| {name} | {len(meas)} | Beard–Maxwell | {space} | {m['rmse_linear']:.4g} | "
                f"{m['rmse_log']:.3f} | {m['median_relative_error']:.3f} |"
            )
        for label, fitter in (("ABg", fit_abg), ("Phong", fit_phong)):
            for space in ("log", "linear"):
                fit = fitter(meas, space=space)
                m = fit_metrics(evaluate_fit(fit, sun, obs), meas)
                print(
                    f"| {name} | {len(meas)} | {label} | {space} | {m['rmse_linear']:.4g} | "
                    f"{m['rmse_log']:.3f} | {m['median_relative_error']:.3f} |"
                )
    print(f"\n(total {time.perf_counter() - t0:.0f} s)")


if __name__ == "__main__":
    main()
