"""``rsolc bench diagnose``: diagnoses of recordings with one concealed effect.

The recordings (rsolc.bench.concealed): recording i carries truth
``cases()[i % len(cases())]`` — a registered effect at a strength drawn from its
registry entry, none, or the foreign thin cloud — kept only where the effect is
concealed and detectable. Each is diagnosed blind (its metadata never names the
effect) and scored against its truth: the rows and their summary
(docs/formats.md, "bench diagnose JSON"). The rows run through the one
dispatcher (rsolc.bench.dispatch).
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from rsolc.bench.concealed import (
    CLOUD,
    FOREIGN,
    MAX_ATTEMPTS,
    MIN_DETECTABILITY,
    NO_CHANGE_ATTEMPTS,
    Truth,
    cases,
    prepare,
    simulate_truth,
    true_chi2_dof,
)

__all__ = [
    "CLOUD",
    "FOREIGN",
    "MAX_ATTEMPTS",
    "MIN_DETECTABILITY",
    "NO_CHANGE_ATTEMPTS",
    "Truth",
    "bench_diagnose",
    "cases",
    "init",
    "one",
    "simulate_truth",
    "summarise",
]

_STATE: dict[str, Any] = {}


def init(
    seed: int,
    attitude: str,
    search: tuple[int, int, int],
    mesh: str | None = None,
    materials: str | None = None,
    max_sun_altitude_deg: float = -12.0,
) -> None:
    """Per-process state: the recordings' (rsolc.bench.concealed.prepare: the
    shipped satellite and instrument unless a mesh, material table or Sun limit
    is given) and the diagnosis's attitude mode and search."""
    prepare(seed, mesh, materials, max_sun_altitude_deg)
    _STATE.update(attitude=attitude, search=search)


def one(index: int) -> dict[str, Any]:
    """Simulate recording ``index``, diagnose it blind, score it."""
    from rsolc.diagnosis import diagnose
    from rsolc.fit.swarm import SwarmSettings

    d, _, problem, truth = simulate_truth(index)
    if truth.attempts < 0:
        return _not_concealed_row(index, d, truth)
    swarms, particles, iterations = _STATE["search"]
    t0 = time.perf_counter()
    report, _ = diagnose(
        problem,
        attitude=_STATE["attitude"],
        maneuver=d.maneuver,
        axis=d.axis,
        initial=d.initial,
        classes=[d.maneuver.label] if _STATE["attitude"] == "fit" else (),
        seed=index,
        fit_options={
            "swarms": swarms,
            "swarm": SwarmSettings(particles=particles, iterations=iterations),
        },
    )
    elapsed = time.perf_counter() - t0
    names = [e.name for e in report.effects]
    if names:
        diagnosed = names[0] if len(names) == 1 else "+".join(names)
    elif report.parameter_changes:
        diagnosed = "parameter:" + report.parameter_changes[0].name
    elif report.unexplained:
        diagnosed = "unexplained"
    else:
        diagnosed = "none"
    true_name = truth.case
    if true_name == "none":
        correct = not names and not report.parameter_changes
    elif true_name == FOREIGN:
        correct = not names and report.unexplained
    else:
        correct = names == [true_name]
    recovered: dict[str, Any] = {}
    if truth.setting is not None and true_name in names:
        e = report.effects[names.index(true_name)]
        for k, v in truth.setting.values.items():
            s = e.uncertainties.get(k, math.nan)
            lo, hi = e.interval_2sigma.get(k, [math.nan, math.nan])
            recovered[k] = {
                "true": v,
                "fit": e.params.get(k),
                "sigma": s if math.isfinite(s) else None,
                "interval_2sigma": [lo, hi],
                # Inside the scanned Δ(−2 ln L) ≤ 4 interval (the curvature's
                # ±2σ where no scan exists).
                "within_2sigma": bool(lo <= v <= hi)
                if math.isfinite(lo)
                else bool(math.isfinite(s) and abs(e.params[k] - v) <= 2 * s),
            }
    core = truth.core if truth.core is not None else truth.affected
    iou = _iou(report.intervals, problem.data.time_s, core)
    true_chi2 = true_chi2_dof(problem, d, truth)
    return {
        "index": index,
        "case": true_name,
        "diagnosed": diagnosed,
        "correct": bool(correct),
        "params_true": truth.setting.values if truth.setting else {},
        "recovery": recovered,
        "detectability": truth.detectability,
        "concealment": truth.concealment,
        "attempts": truth.attempts,
        "concealed": truth.attempts > 0,
        "affected_share": float(np.mean(truth.affected)),
        "core_share": float(np.mean(core)),
        "iou": iou,
        "chi2_dof_before": report.chi2_dof_before,
        "chi2_dof_after": report.chi2_dof_after,
        "chi2_dof_true": true_chi2,
        "unexplained": report.unexplained,
        "class": d.maneuver.label,
        "seconds": elapsed,
        "candidates": [
            {"name": c.name, "round": c.round, "delta_bic": c.delta_bic} for c in report.candidates
        ],
    }


def _not_concealed_row(index: int, d: Any, truth: Truth) -> dict[str, Any]:
    """The row of a recording whose effect no draw concealed: not diagnosed."""
    return {
        "index": index,
        "case": truth.case,
        "diagnosed": "not diagnosed",
        "correct": False,
        "params_true": truth.setting.values if truth.setting else {},
        "recovery": {},
        "detectability": truth.detectability,
        "concealment": truth.concealment,
        "attempts": truth.attempts,
        "concealed": False,
        "affected_share": float(np.mean(truth.affected)),
        "core_share": None,
        "iou": None,
        "chi2_dof_before": None,
        "chi2_dof_after": None,
        "chi2_dof_true": None,
        "unexplained": None,
        "class": d.maneuver.label,
        "seconds": 0.0,
        "candidates": [],
    }


def _iou(intervals: list[list[float]], time_s: np.ndarray, affected: np.ndarray) -> float | None:
    if not affected.any():
        return None
    t = time_s - time_s[0]
    located = np.zeros(t.size, bool)
    for a, b in intervals:
        located |= (t >= a) & (t <= b)
    union = np.count_nonzero(located | affected)
    return float(np.count_nonzero(located & affected) / union) if union else None


def bench_diagnose(
    n: int,
    seed: int,
    *,
    attitude: str = "metadata",
    workers: int = 1,
    scheduler: str | None = None,
    search: tuple[int, int, int] | None = None,
    mesh: str | None = None,
    materials: str | None = None,
    max_sun_altitude_deg: float = -12.0,
    on_result: Callable[[dict[str, Any]], None] | None = None,
) -> dict[str, Any]:
    """Diagnose recordings 0 … n−1 of ``seed`` (cases in turn) and summarise
    (docs/formats.md, "bench diagnose JSON")."""
    from rsolc.bench.dispatch import run_rows
    from rsolc.fit.defaults import CURVE_ITERATIONS, CURVE_PARTICLES, CURVE_SWARMS

    args = (
        seed,
        attitude,
        search or (CURVE_SWARMS, CURVE_PARTICLES, CURVE_ITERATIONS),
        mesh,
        materials,
        max_sun_altitude_deg,
    )
    rows = run_rows("diagnose", args, n, workers=workers, scheduler=scheduler, on_result=on_result)
    config = {
        "n": n,
        "seed": seed,
        "attitude": attitude,
        "mesh": mesh,
        "materials": materials,
        "max_sun_altitude_deg": max_sun_altitude_deg,
    }
    return {"config": config, **summarise(rows)}


def _wilson(k: int, n: int) -> list[float] | None:
    """95 % Wilson score interval of k successes in n."""
    if n == 0:
        return None
    z = 1.959963984540054
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / (1 + z * z / n)
    return [max(0.0, centre - half), min(1.0, centre + half)]


def summarise(rows: list[dict[str, Any]]) -> dict[str, Any]:
    """The issue's figures from per-recording rows."""
    labels = list(cases())
    diagnosed_labels = sorted({r["diagnosed"] for r in rows} | set(labels) | {"unexplained"})
    confusion = {t: {dl: 0 for dl in diagnosed_labels} for t in labels}
    for r in rows:
        confusion[r["case"]][r["diagnosed"]] += 1
    per_case: dict[str, Any] = {}
    for c in labels:
        mine = [r for r in rows if r["case"] == c]
        kept = [r for r in mine if r["concealed"]]
        rec = [v for r in kept for v in r["recovery"].values()]
        ious = [r["iou"] for r in kept if r["iou"] is not None and r["core_share"] < 0.5]
        per_case[c] = {
            "recordings": len(mine),
            "concealed": len(kept),
            "correct": sum(r["correct"] for r in kept),
            "accuracy": float(np.mean([r["correct"] for r in kept])) if kept else None,
            # The foreign case strictly: not even a parameter change accepted.
            "accuracy_strict": (
                float(
                    np.mean(
                        [r["correct"] and not r["diagnosed"].startswith("parameter:") for r in kept]
                    )
                )
                if kept
                else None
            ),
            "within_2sigma": float(np.mean([v["within_2sigma"] for v in rec])) if rec else None,
            "iou_median": float(np.median(ious)) if ious else None,
        }
    none = [r for r in rows if r["case"] == "none"]
    alarms = sum(not r["correct"] for r in none)
    ratio = [
        r["chi2_dof_after"] / r["chi2_dof_true"]
        for r in rows
        if r["concealed"] and r["case"] != FOREIGN and r["chi2_dof_true"] > 0
    ]
    bins = [(25, 50), (50, 100), (100, 400), (400, math.inf)]
    by_detect = []
    for lo, hi in bins:
        sel = [
            r
            for r in rows
            if r["concealed"]
            and r["case"] not in ("none", FOREIGN)
            and lo <= r["detectability"] < hi
        ]
        by_detect.append(
            {
                "delta_neg2_log_l": [lo, hi if math.isfinite(hi) else None],
                "recordings": len(sel),
                "accuracy": float(np.mean([r["correct"] for r in sel])) if sel else None,
            }
        )
    return {
        "rows": rows,
        "cases": labels,
        "confusion": confusion,
        "per_case": per_case,
        "false_alarm_rate_none": alarms / len(none) if none else None,
        "false_alarm_rate_none_95": _wilson(alarms, len(none)),
        "chi2_dof_after_over_true_median": float(np.median(ratio)) if ratio else None,
        "chi2_dof_after_within_10pct_of_true": (
            float(np.mean([abs(x - 1.0) <= 0.1 for x in ratio])) if ratio else None
        ),
        "by_detectability": by_detect,
        "seconds_per_diagnosis_median": (
            float(np.median([r["seconds"] for r in rows if r["concealed"]]))
            if any(r["concealed"] for r in rows)
            else None
        ),
    }
