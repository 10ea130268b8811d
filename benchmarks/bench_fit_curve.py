"""fit-curve's objective and refinement against a NumPy objective with scipy's Powell.

One tumbling recording (curve 0 of ``rsolc simulate --seed 5 --classes
tumbling``). Two measurements, each side by side in one run:

1. the swarm stage's objective for a swarm of P particles × 24 phases on
   ~300 samples: rsolc's batched pipeline call against a loop over the
   attitudes through the NumPy reference (rsolc.reference: Rodrigues,
   kernel, signal chain — the same equations in plain NumPy);
2. the local refinement from the same start (the swarm's best of a short
   search): rsolc's PRAXIS (C++) on the batched objective against scipy's
   Powell on the NumPy objective, on all 1,200 samples, to the same −2 ln L
   tolerance; times and the −2 ln L each reaches.

Usage: .venv/bin/python benchmarks/bench_fit_curve.py [--particles 40] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import time
from typing import Any

import numpy as np

from rsolc import reference
from rsolc.dataset.block import _window, pass_geometry, simulate_block
from rsolc.dataset.draws import SimulationConfig, draw_curve, usable_passes
from rsolc.dataset.jobs import _load, prepare_job
from rsolc.fit import curve as fc
from rsolc.fit import search
from rsolc.fit.refine import RefineSettings, praxis
from rsolc.fit.swarm import SwarmSettings
from rsolc.noise.counts import unit_gain_counts
from timing import machine


def problem_of(index: int) -> fc.CurveProblem:
    state = _load(prepare_job())
    cfg = SimulationConfig(n_curves=1, seed=5, classes=("tumbling",))
    d = draw_curve(index, cfg, usable_passes(state["catalog"], cfg.duration_s))
    out = simulate_block(
        index, 1, cfg, state["catalog"], state["model"], state["telescope"], state["site"]
    )
    arrays = state["catalog"].pass_arrays(d.pass_id)
    times = np.arange(cfg.n_samples) / cfg.rate_hz
    w = _window(arrays, float(arrays["t_unix"][0]) + d.offset_s, times)
    geo = {k: w[k][None] for k in w if k not in ("sun", "observer", "position_km", "t_unix")}
    g = pass_geometry(times, w["sun"][None], w["observer"][None], w["position_km"][None], geo)
    data = fc.CurveData(times, out["counts"][0].astype(np.float64))
    return fc.CurveProblem(state["model"], state["telescope"], state["site"], g, data)


def _plain(obj: object) -> dict[str, float]:
    return {
        k: float(getattr(obj, k)) for k in dir(obj) if not k.startswith("_") and k != "validate"
    }


def numpy_neg2(problem: fc.CurveProblem, form: fc.Form, u: np.ndarray, gain: float) -> float:
    """−2 ln L of one search vector through the NumPy reference (no engine call)."""
    r0, axis, values = fc.unpack(form, u)
    man = form.maneuver(values, 119.9)
    g = problem.geometry
    _, angle = reference.angular_rate_and_angle(
        man.kind,
        g.times_s,
        math.radians(man.omega0_deg_s),
        man.half_life_s,
        man.period_s,
        math.radians(man.alpha_deg_s2),
        man.duration_s,
    )
    sun = reference.rotate_to_mesh_frame(axis, r0, angle, g.sun[0])
    obs = reference.rotate_to_mesh_frame(axis, r0, angle, g.observer[0])
    m = problem.model
    intensity, _, projected = reference.reflected_intensity(
        m.normals, m.areas, m.material_index, m.materials.parameters(), sun, obs
    )
    sig = reference.expected_signal(
        intensity,
        g.range_m[0],
        g.zenith_rad[0],
        g.angular_rate_rad_s[0],
        projected,
        g.illumination[0],
        _plain(problem.telescope.to_core()),
        _plain(problem.site.atmosphere()),
    )
    mu, var = unit_gain_counts(sig["mean"][None], sig["variance"][None], problem.telescope)
    neg2, _ = fc.neg2_log_likelihood(
        problem.data.counts[None], mu, var, np.array([gain]), problem.full_scale_dn
    )
    return float(neg2[0])


def main() -> None:
    from scipy.optimize import minimize

    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--particles", type=int, default=40)
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    problem = problem_of(0)
    form = fc.FORMS["tumbling"][0]
    coarse = problem.subsampled(problem.data.time_s.size // search.COARSE_SAMPLES)
    plo, phi = search._phase_box(form)
    rng = np.random.default_rng(0)
    swarm = rng.uniform(plo, phi, size=(args.particles, plo.size))
    # 1. one swarm iteration
    t0 = time.perf_counter()
    search._phase_costs(coarse, form, swarm)
    engine_iter = time.perf_counter() - t0
    t0 = time.perf_counter()
    for u in swarm:
        for phase in range(search.N_PHASES):
            numpy_neg2(coarse, form, search._from_phase_space(form, u, phase), 1.0)
    numpy_iter = time.perf_counter() - t0
    # 2. refinement from a short search's best
    start = search.fit_form(
        problem,
        form,
        seed=1,
        swarms=1,
        swarm=SwarmSettings(particles=20, iterations=10),
        refine=RefineSettings(enabled=False),
    ).x
    lo, hi = fc.search_box(form)
    lo_g = np.concatenate([lo, [-math.log10(fc.GAIN_SPAN)]])
    hi_g = np.concatenate([hi, [math.log10(fc.GAIN_SPAN)]])

    def engine_one(x: np.ndarray) -> float:
        return float(fc.neg2_costs(problem, form, x[None, :-1], np.array([10.0 ** x[-1]]))[0])

    t0 = time.perf_counter()
    r = praxis(
        engine_one,
        start,
        lo_g,
        hi_g,
        RefineSettings(max_evaluations=3000, xtol_rel=1e-8, ftol_rel=1e-12),
        seed=1,
    )
    praxis_s = time.perf_counter() - t0

    def numpy_one(x: np.ndarray) -> float:
        return numpy_neg2(
            problem,
            form,
            np.clip(x[:-1], lo, hi),
            10.0 ** float(np.clip(x[-1], lo_g[-1], hi_g[-1])),
        )

    t0 = time.perf_counter()
    p = minimize(
        numpy_one,
        start,
        method="Powell",
        bounds=list(zip(lo_g, hi_g, strict=True)),
        options={"xtol": 1e-8, "ftol": 1e-12, "maxfev": 3000},
    )
    powell_s = time.perf_counter() - t0
    out: dict[str, Any] = {
        "machine": machine(),
        "swarm_iteration": {
            "attitudes": args.particles * search.N_PHASES,
            "samples": int(coarse.data.time_s.size),
            "rsolc_s": engine_iter,
            "numpy_s": numpy_iter,
            "ratio": numpy_iter / engine_iter,
        },
        "refinement": {
            "rsolc_praxis_s": praxis_s,
            "rsolc_evaluations": r.evaluations,
            "rsolc_neg2_log_l": r.value,
            "numpy_powell_s": powell_s,
            "numpy_evaluations": int(p.nfev),
            "numpy_neg2_log_l": float(p.fun),
            "ratio": powell_s / praxis_s,
            "per_evaluation_ratio": (powell_s / max(int(p.nfev), 1))
            / (praxis_s / max(r.evaluations, 1)),
        },
    }
    if args.json:
        print(json.dumps(out, indent=2))
        return
    s, f = out["swarm_iteration"], out["refinement"]
    print(f"swarm iteration, {s['attitudes']} attitudes x {s['samples']} samples:")
    print(f"  rsolc (batched)  {s['rsolc_s']:.3f} s")
    print(f"  NumPy loop       {s['numpy_s']:.3f} s   ratio {s['ratio']:.1f}x")
    print("refinement from the same start, 1200 samples:")
    for label, key in (("rsolc PRAXIS  ", "rsolc"), ("NumPy + Powell", "numpy")):
        seconds = f["rsolc_praxis_s"] if key == "rsolc" else f["numpy_powell_s"]
        print(
            f"  {label}  {seconds:.2f} s, {f[key + '_evaluations']} evaluations, "
            f"-2lnL {f[key + '_neg2_log_l']:.2f}"
        )
    print(f"  ratio {f['ratio']:.1f}x in time, {f['per_evaluation_ratio']:.1f}x per evaluation")
    print(f"  ({out['machine']})")


if __name__ == "__main__":
    main()
