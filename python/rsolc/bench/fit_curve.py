"""``rsolc bench fit-curve``: blind fits of simulated recordings with known truth.

Curve i of ``SimulationConfig(n_curves=N, seed=S)`` (the default configuration:
noise on, the dataset's ranges, 120 s at 10 Hz) is simulated exactly as
``rsolc simulate`` draws it, fitted blind (its attitude is never shown to the
fit) and scored against its truth: ω0's relative error (and whether it sits at
a period alias, ω0 × 2^±k or × 3^±1), the class ``auto`` picks, χ²/dof and the
time per fit. The rows run through the one dispatcher (rsolc.bench.dispatch:
here, in local workers or on dask).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np

from rsolc.bench.dispatch import run_rows
from rsolc.fit.defaults import CURVE_ITERATIONS, CURVE_PARTICLES, CURVE_SWARMS
from rsolc.vocabulary import CLASS_NAMES

#: Ratios counted as a period alias of the true rate.
ALIASES = (0.25, 1 / 3, 0.5, 2.0, 3.0, 4.0)

_STATE: dict[str, Any] = {}


def _init(
    seed: int, classes: tuple[str, ...], swarms: int, particles: int, iterations: int
) -> None:
    from rsolc.dataset.draws import SimulationConfig, usable_passes
    from rsolc.dataset.jobs import _load, prepare_job

    state = _load(prepare_job())
    # Fitting one class: the curves are drawn from that class only.
    cfg = SimulationConfig(n_curves=1, seed=seed, classes=classes)
    _STATE.update(
        state=state,
        cfg=cfg,
        windows=usable_passes(state["catalog"], cfg.duration_s),
        classes=classes,
        search=(swarms, particles, iterations),
    )


def draw_geometry(catalog: Any, cfg: Any, draw: Any) -> tuple[Any, Any]:
    """The sample times and the one-curve Geometry of a curve draw (its pass
    window), exactly as ``rsolc simulate`` computes them."""
    from rsolc.dataset.block import _window, pass_geometry

    arrays = catalog.pass_arrays(draw.pass_id)
    times = np.arange(cfg.n_samples) / cfg.rate_hz
    w = _window(arrays, float(arrays["t_unix"][0]) + draw.offset_s, times)
    geo = {k: w[k][None] for k in w if k not in ("sun", "observer", "position_km", "t_unix")}
    return times, pass_geometry(
        times, w["sun"][None], w["observer"][None], w["position_km"][None], geo
    )


def _one(index: int) -> dict[str, Any]:
    """Simulate curve ``index``, fit it blind, score it."""
    from rsolc.dataset.block import simulate_block
    from rsolc.dataset.draws import draw_curve
    from rsolc.fit.curve import CurveData, CurveProblem
    from rsolc.fit.search import fit_curve
    from rsolc.fit.swarm import SwarmSettings

    st = _STATE["state"]
    cfg = _STATE["cfg"]
    d = draw_curve(index, cfg, _STATE["windows"])
    out = simulate_block(index, 1, cfg, st["catalog"], st["model"], st["telescope"], st["site"])
    times, geometry = draw_geometry(st["catalog"], cfg, d)
    problem = CurveProblem(
        st["model"],
        st["telescope"],
        st["site"],
        geometry,
        CurveData(times, out["counts"][0].astype(np.float64)),
    )
    cnn = _cnn_class(out)
    swarms, particles, iterations = _STATE["search"]
    t0 = time.perf_counter()
    report, _ = fit_curve(
        problem,
        list(_STATE["classes"]),
        seed=index,
        swarms=swarms,
        swarm=SwarmSettings(particles=particles, iterations=iterations),
    )
    elapsed = time.perf_counter() - t0
    true_w, fit_w = d.maneuver.omega0_deg_s, report.maneuver.omega0_deg_s
    rel = abs(fit_w - true_w) / true_w if true_w > 0 else math.nan
    alias = bool(
        true_w > 0 and any(abs(fit_w / true_w - a) < 0.05 * a for a in ALIASES) and rel > 0.05
    )
    return {
        "index": index,
        "true_class": CLASS_NAMES[d.label],
        "true_kind": d.maneuver.kind,
        "fit_class": report.class_,
        "fit_kind": report.maneuver.kind,
        "cnn_class": cnn,
        "true_omega0_deg_s": true_w,
        "fit_omega0_deg_s": fit_w,
        "omega0_rel_error": rel,
        "alias": alias,
        "chi2_dof": report.chi2_dof,
        "peak_snr": float(out["meta/peak_snr"][0]),
        "seconds": elapsed,
    }


def _cnn_class(block: dict[str, Any]) -> str:
    """The shipped CNN's class for a simulated curve (as ``classify`` on its ECSV)."""
    from rsolc.ml.classifier import candidate_classifiers
    from rsolc.ml.preprocess import _SOURCES, prepare

    clf = _STATE.get("cnn")
    if clf is None:
        clf = _STATE["cnn"] = candidate_classifiers()[0]
    pre = clf.preprocessing
    series = {
        _SOURCES[c]: np.asarray(block[f"series/{_SOURCES[c]}"], dtype=np.float64)
        for c in pre.ancillary
    }
    p = clf.probabilities(prepare(np.asarray(block["counts"], dtype=np.float64), pre, series))
    return clf.class_names[int(np.argmax(p[0]))]


def bench_fit_curve(
    n: int,
    seed: int,
    classes: Sequence[str],
    *,
    workers: int = 1,
    swarms: int = CURVE_SWARMS,
    particles: int = CURVE_PARTICLES,
    iterations: int = CURVE_ITERATIONS,
    scheduler: str | None = None,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Fit curves 0 … n−1 of ``seed`` blind with the classes given (all: ``auto``),
    the curves drawn from those classes in turn: here, in ``workers`` local
    processes, or on the dask.distributed ``scheduler`` (tcp://HOST:PORT).

    Returns per-curve rows and the summary figures of issue 12 (docs/formats.md,
    "bench fit-curve JSON").
    """
    args = (seed, tuple(classes), swarms, particles, iterations)
    rows = run_rows("fit-curve", args, n, workers=workers, scheduler=scheduler, on_result=on_result)
    return {"config": {"n": n, "seed": seed, "classes": list(classes)}, **summarise(rows)}


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The issue's figures from per-curve rows."""
    chi = np.array([r["chi2_dof"] for r in rows])
    rot = [r for r in rows if r["true_omega0_deg_s"] > 0 and r["true_class"] == "tumbling"]
    rel = np.array([r["omega0_rel_error"] for r in rot])
    bright = [r for r in rot if r["peak_snr"] >= 20]
    out: dict[str, Any] = {
        "rows": rows,
        "seconds_per_fit_median": float(np.median([r["seconds"] for r in rows])) if rows else None,
        "chi2_dof_median": float(np.median(chi)) if rows else None,
        "chi2_dof_within_0.9_1.1": float(np.mean((chi >= 0.9) & (chi <= 1.1))) if rows else None,
        "tumbling": {
            "curves": len(rot),
            "omega0_rel_error_median": float(np.median(rel)) if rot else None,
            "omega0_rel_error_p90": float(np.percentile(rel, 90)) if rot else None,
            "share_within_5pct": float(np.mean(rel <= 0.05)) if rot else None,
            "share_at_alias": float(np.mean([r["alias"] for r in rot])) if rot else None,
            "peak_snr_ge_20_curves": len(bright),
            "peak_snr_ge_20_share_within_5pct": (
                float(np.mean([r["omega0_rel_error"] <= 0.05 for r in bright])) if bright else None
            ),
        },
    }
    labels = list(CLASS_NAMES)
    confusion = np.zeros((len(labels), len(labels)), dtype=int)
    for r in rows:
        confusion[labels.index(r["true_class"]), labels.index(r["fit_class"])] += 1
    out["class_order"] = labels
    out["confusion"] = confusion.tolist()
    out["class_accuracy"] = float(np.trace(confusion) / max(confusion.sum(), 1))
    # The shipped CNN on the same curves, and where each is right and the other not.
    cnn = np.zeros_like(confusion)
    for r in rows:
        cnn[labels.index(r["true_class"]), labels.index(r["cnn_class"])] += 1
    out["cnn_confusion"] = cnn.tolist()
    out["cnn_class_accuracy"] = float(np.trace(cnn) / max(cnn.sum(), 1))
    fit_ok = [r["fit_class"] == r["true_class"] for r in rows]
    cnn_ok = [r["cnn_class"] == r["true_class"] for r in rows]
    pairs = list(zip(rows, fit_ok, cnn_ok, strict=True))
    out["fit_right_cnn_wrong"] = [r["index"] for r, a, b in pairs if a and not b]
    out["cnn_right_fit_wrong"] = [r["index"] for r, a, b in pairs if b and not a]
    snr20 = [(a, b) for r, a, b in pairs if r["peak_snr"] >= 20]
    out["class_accuracy_peak_snr_ge_20"] = float(np.mean([a for a, _ in snr20])) if snr20 else None
    out["cnn_class_accuracy_peak_snr_ge_20"] = (
        float(np.mean([b for _, b in snr20])) if snr20 else None
    )
    return out
