"""``rsolc bench diagnose``: diagnoses of recordings with one concealed effect.

Recording i carries truth ``CASES[i % len(CASES)]``: a registered effect, none,
or the foreign disturbance (a thin cloud: a smooth 5–20 % transmission dip of
10–40 s, outside the registry). Its pass, attitude and class are curve draws
of the default configuration (``rsolc simulate --seed S``), its strength a draw
from the effect's realistic range (STRENGTHS, docs/physics.md §22). A draw is
kept only when the effect is **concealed** — mean (Δμ/σ)² over the samples it
changes ≤ 1 (for an effect on the variance, mean σ²_with/σ²_without − 1 ≤ 1),
its largest |Δμ| below the curve's own modulation — and **detectable** — the
true model's −2 ln L on the noisy recording is at least 25 below the
baseline's (same attitude, gain refitted); otherwise the next draw is tried
(up to MAX_ATTEMPTS). The recording is then diagnosed blind: its metadata
never names the effect.
"""

from __future__ import annotations

import contextlib
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from rsolc.errors import InputError
from rsolc.physics.registry import Effect, EffectSetting, Parameter, get_effect, registered

#: Draws tried per recording before it is reported as not concealable.
MAX_ATTEMPTS = 200
#: Draws after which an effect that has changed no curve at all is given up.
NO_CHANGE_ATTEMPTS = 40
#: The true model must improve −2 ln L by at least this much.
MIN_DETECTABILITY = 25.0
#: The foreign disturbance's name (never registered outside a simulation).
FOREIGN = "thin_cloud"

#: Realistic strengths (uniform ranges) of each effect's parameters.
STRENGTHS: dict[str, dict[str, tuple[float, float]]] = {
    "scintillation": {"c_y": (1.0, 2.5)},
    "time_offset": {"offset_s": (-1.0, 1.0)},
    "twilight_sky": {"scale": (0.5, 2.0)},
    "earth_shadow": {"h_atm_km": (0.0, 30.0), "grazing_scale": (0.5, 2.0)},
    "earthshine": {"albedo": (0.2, 0.4)},
    "saturation": {"full_well_e": (5_000.0, 50_000.0), "onset_fraction": (0.2, 0.5)},
    "npa_tumbling": {"scale_y": (0.8, 1.25), "scale_z": (0.8, 1.25)},
    "self_shadowing": {},
    FOREIGN: {"depth": (0.05, 0.20), "duration_s": (10.0, 40.0), "centre_s": (0.0, 1.0)},
}


def cases() -> tuple[str, ...]:
    """Each registered effect, ``none`` and the foreign disturbance, in turn."""
    from rsolc.physics.registry import known_effects

    return (*known_effects(), "none", FOREIGN)


def _cloud_hook(reflection: Any, ctx: Any) -> Any:
    """A smooth transmission dip (raised cosine) on the object's light."""
    p = ctx.params
    t = ctx.geometry.times_s
    span = float(t[-1] - t[0])
    centre = float(t[0]) + p["centre_s"] * span
    x = np.clip((t - centre) / (0.5 * p["duration_s"]), -1.0, 1.0)
    transmission = 1.0 - p["depth"] * 0.5 * (1.0 + np.cos(math.pi * x))
    return replace(reflection, intensity=reflection.intensity * transmission[None, :])


CLOUD = Effect(
    name=FOREIGN,
    stage="reflectance",
    hook=_cloud_hook,
    parameters=(
        Parameter("depth", 0.1, 0.0, 1.0),
        Parameter("duration_s", 20.0, 1.0, 600.0, "s"),
        Parameter("centre_s", 0.5, 0.0, 1.0, doc="centre as a share of the curve's span"),
    ),
    doc="A thin cloud crossing the line of sight (bench only, never registered).",
)


@dataclass(frozen=True)
class Truth:
    """One bench recording: its truth and its counts."""

    case: str
    setting: EffectSetting | None
    counts: np.ndarray
    detectability: float
    concealment: float
    affected: np.ndarray
    attempts: int
    #: The samples holding 90 % of the effect's Σ(Δμ/σ)² (where it is; for IoU).
    core: np.ndarray | None = None


_STATE: dict[str, Any] = {}


def init(
    seed: int,
    attitude: str,
    search: tuple[int, int, int],
    mesh: str | None = None,
    materials: str | None = None,
    max_sun_altitude_deg: float = -12.0,
) -> None:
    """Per-process state: the pass catalogue, satellite and instrument (the
    shipped defaults unless a mesh, material table or Sun limit is given)."""
    from rsolc.dataset.draws import SimulationConfig, usable_passes
    from rsolc.dataset.jobs import _load, prepare_job

    state = _load(
        prepare_job(mesh=mesh, materials=materials, max_sun_altitude_deg=max_sun_altitude_deg)
    )
    cfg = SimulationConfig(n_curves=1, seed=seed)
    _STATE.update(
        state=state,
        cfg=cfg,
        windows=usable_passes(state["catalog"], cfg.duration_s),
        attitude=attitude,
        search=search,
        seed=seed,
    )


def _draw_setting(case: str, rng: np.random.Generator) -> EffectSetting | None:
    if case == "none":
        return None
    effect = CLOUD if case == FOREIGN else get_effect(case)
    values = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in STRENGTHS[case].items()}
    return effect.setting(None, **values)


def simulate_truth(index: int) -> tuple[Any, Any, Any, Truth]:
    """Recording ``index``: (draw, geometry, problem without effect, truth)."""
    from rsolc.attitude.models import FixedAxisAttitude
    from rsolc.bench.fit_curve import draw_geometry
    from rsolc.dataset.draws import draw_curve
    from rsolc.fit.curve import CurveData, CurveProblem
    from rsolc.pipeline import simulate_curves
    from rsolc.rng import generator

    st, cfg = _STATE["state"], _STATE["cfg"]
    all_cases = cases()
    case = all_cases[index % len(all_cases)]
    attempts = 1 if case == "none" else MAX_ATTEMPTS
    last: tuple[Any, Any, Any, Truth] | None = None
    for attempt in range(attempts):
        rng = generator(cfg.seed, index, f"diagnose-bench-{attempt}")
        d = draw_curve(index * MAX_ATTEMPTS + attempt, cfg, _STATE["windows"])
        times, geometry = draw_geometry(st["catalog"], cfg, d)
        setting = _draw_setting(case, rng)
        effects = () if setting is None else (setting,)
        att = [FixedAxisAttitude(d.maneuver, d.axis, d.initial)]
        try:
            with registered(CLOUD) if case == FOREIGN else contextlib.nullcontext():
                lc = simulate_curves(
                    st["model"],
                    st["telescope"],
                    st["site"],
                    geometry,
                    att,
                    seed=cfg.seed,
                    first_curve_index=index * MAX_ATTEMPTS + attempt,
                    effects=effects,
                )
        except InputError:  # a draw no body can have (npa_tumbling's tensor): the next
            continue
        counts = lc.counts[0].astype(np.float64)
        base = CurveProblem(
            st["model"], st["telescope"], st["site"], geometry, CurveData(times, counts)
        )
        truth = Truth(case, setting, counts, 0.0, 0.0, np.zeros(times.size, bool), attempt + 1)
        if setting is None:
            return d, geometry, base, truth
        truth, hidden = _measure(base, d, lc, truth)
        if not truth.affected.any():
            if last is None and attempt + 1 >= NO_CHANGE_ATTEMPTS:
                break
            continue
        last = (d, geometry, base, truth)
        if hidden and truth.detectability >= MIN_DETECTABILITY:
            return last
    if last is None:  # no draw changed the curve at all: reported as not concealable
        return d, geometry, base, replace(truth, attempts=-(attempt + 1))
    d, geometry, base, truth = last
    return d, geometry, base, replace(truth, attempts=-(attempt + 1))


def _measure(base: Any, d: Any, lc: Any, truth: Truth) -> tuple[Truth, bool]:
    """The effect's footprint on a draw: affected samples, concealment, core,
    detectability; and whether it is concealed (mean (Δμ/σ)² ≤ 1, or a mean
    relative variance excess ≤ 1, and its largest |Δμ| below the curve's own
    peak-to-peak)."""
    from rsolc.fit.curve import neg2_log_likelihood

    k = base.dn_per_electron
    mu_b, var_b = base.expected([d.maneuver], d.axis[None], d.initial[None])
    mu_t = lc.signal.mean * k
    var_t = lc.signal.variance * k * k + 1.0 / 12.0
    dmu2 = (mu_t[0] - mu_b[0]) ** 2 / var_t[0]
    dvar = var_t[0] / var_b[0] - 1.0
    affected = (dmu2 > 1e-4) | (np.abs(dvar) > 1e-3)
    if not affected.any():
        return replace(truth, affected=affected), False
    variance_only = float(np.max(dmu2)) < 1e-4
    concealment = float(np.mean((dvar if variance_only else dmu2)[affected]))
    c = base.data.counts[None, :]
    fs = base.full_scale_dn
    n2_t, _ = neg2_log_likelihood(c, mu_t, var_t, np.ones(1), fs)
    detect = _best_gain_neg2(c, mu_b, var_b, fs) - float(n2_t[0])
    truth = replace(
        truth,
        detectability=detect,
        concealment=concealment,
        affected=affected,
        core=_core_samples(dvar**2 if variance_only else dmu2),
    )
    small = float(np.max(np.abs(mu_t[0] - mu_b[0]))) < max(float(np.ptp(mu_b[0])), 1e-12)
    return truth, concealment <= 1.0 and small


def _core_samples(weight: np.ndarray, share: float = 0.9) -> np.ndarray:
    """The fewest samples holding ``share`` of the total weight."""
    order = np.argsort(weight)[::-1]
    total = float(np.sum(weight))
    out = np.zeros(weight.size, dtype=bool)
    if total <= 0:
        return out
    k = int(np.searchsorted(np.cumsum(weight[order]), share * total)) + 1
    out[order[:k]] = True
    return out


def _best_gain_neg2(c: np.ndarray, mu: np.ndarray, var: np.ndarray, full_scale: float) -> float:
    """−2 ln L of the baseline at its best gain (a bounded 1-D search in log10 g)."""
    from scipy.optimize import minimize_scalar

    from rsolc.fit.curve import GAIN_SPAN, neg2_log_likelihood

    def f(lg: float) -> float:
        return float(neg2_log_likelihood(c, mu, var, np.array([10.0**lg]), full_scale)[0][0])

    span = math.log10(GAIN_SPAN)
    r = minimize_scalar(f, bounds=(-span, span), method="bounded", options={"xatol": 1e-7})
    return float(min(r.fun, f(0.0)))


def one(index: int) -> dict[str, Any]:
    """Simulate recording ``index``, diagnose it blind, score it."""
    from rsolc.diagnosis.diagnose import diagnose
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
    names = [e["name"] for e in report["effects"]]
    if names:
        diagnosed = names[0] if len(names) == 1 else "+".join(names)
    elif report["parameter_changes"]:
        diagnosed = "parameter:" + report["parameter_changes"][0]["name"]
    elif report["unexplained"]:
        diagnosed = "unexplained"
    else:
        diagnosed = "none"
    true_name = truth.case
    if true_name == "none":
        correct = not names and not report["parameter_changes"]
    elif true_name == FOREIGN:
        correct = not names and report["unexplained"]
    else:
        correct = names == [true_name]
    recovered: dict[str, Any] = {}
    if truth.setting is not None and true_name in names:
        e = report["effects"][names.index(true_name)]
        for k, v in truth.setting.values.items():
            s = e["uncertainties"].get(k)
            lo, hi = e["interval_2sigma"].get(k, [math.nan, math.nan])
            recovered[k] = {
                "true": v,
                "fit": e["params"].get(k),
                "sigma": s,
                "interval_2sigma": [lo, hi],
                # Inside the scanned Δ(−2 ln L) ≤ 4 interval (the curvature's
                # ±2σ where no scan exists).
                "within_2sigma": bool(lo <= v <= hi)
                if math.isfinite(lo)
                else bool(s is not None and abs(e["params"][k] - v) <= 2 * s),
            }
    core = truth.core if truth.core is not None else truth.affected
    iou = _iou(report["intervals"], problem.data.time_s, core)
    true_chi2 = _true_chi2_dof(problem, d, truth)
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
        "chi2_dof_before": report["chi2_dof_before"],
        "chi2_dof_after": report["chi2_dof_after"],
        "chi2_dof_true": true_chi2,
        "unexplained": report["unexplained"],
        "class": d.maneuver.label,
        "seconds": elapsed,
        "candidates": [
            {k: c[k] for k in ("name", "round", "delta_bic")} for c in report["candidates"]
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


def _true_chi2_dof(problem: Any, d: Any, truth: Truth) -> float:
    """χ²/dof of the recording under the true model (its effect, true attitude, gain 1)."""
    from dataclasses import replace as dc_replace

    from rsolc.fit.curve import neg2_log_likelihood

    effects = () if truth.setting is None else (truth.setting,)
    with registered(CLOUD) if truth.case == FOREIGN else contextlib.nullcontext():
        p = dc_replace(problem, effects=effects)
        mu, var = p.expected([d.maneuver], d.axis[None], d.initial[None])
    _, chi2 = neg2_log_likelihood(p.data.counts[None, :], mu, var, np.ones(1), p.full_scale_dn)
    n = int(np.count_nonzero(p.data.valid))
    return float(chi2[0] / max(n - 1, 1))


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
    from rsolc.bench.fit_curve import run_rows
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
