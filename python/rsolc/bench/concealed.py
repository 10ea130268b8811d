"""The recordings of ``rsolc bench diagnose``: each with one concealed effect.

Recording i carries truth ``cases()[i % len(cases())]``: a registered effect,
none, or the foreign disturbance (:data:`CLOUD`, a thin cloud: a smooth 5–20 %
transmission dip of 10–40 s, outside the registry). Its pass, attitude and
class are curve draws of the default configuration (``rsolc simulate --seed
S``), its strength a uniform draw from the realistic ranges its Effect declares
(``Effect.strengths``, docs/physics.md §22). A draw is kept only when the
effect is **concealed** — mean (Δμ/σ)² over the samples it changes ≤ 1 (for an
effect on the variance, mean σ²_with/σ²_without − 1 ≤ 1), its largest |Δμ|
below the curve's own modulation — and **detectable** — the true model's
−2 ln L on the noisy recording is at least 25 below the baseline's (same
attitude, gain refitted); otherwise the next draw is tried (up to
MAX_ATTEMPTS). The counts' expectation is the noise stage's
(rsolc.noise.counts), the likelihood the fit's (rsolc.fit.curve).
"""

from __future__ import annotations

import contextlib
import math
from dataclasses import dataclass, replace
from typing import Any

import numpy as np

from rsolc.errors import InputError
from rsolc.physics.registry import (
    Effect,
    EffectSetting,
    Parameter,
    Strength,
    get_effect,
    registered,
)

#: Draws tried per recording before it is reported as not concealable.
MAX_ATTEMPTS = 200
#: Draws after which an effect that has changed no curve at all is given up.
NO_CHANGE_ATTEMPTS = 40
#: The true model must improve −2 ln L by at least this much.
MIN_DETECTABILITY = 25.0
#: The foreign disturbance's name (never registered outside a simulation).
FOREIGN = "thin_cloud"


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
    strengths=(
        Strength("depth", 0.05, 0.20, "thin cirrus: a 5–20 % dip of the transmission"),
        Strength("duration_s", 10.0, 40.0, "a cloud's edge crossing the line of sight"),
        Strength("centre_s", 0.0, 1.0, "anywhere in the window"),
    ),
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


def prepare(
    seed: int,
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
        state=state, cfg=cfg, windows=usable_passes(state["catalog"], cfg.duration_s), seed=seed
    )


def effect_of(case: str) -> Effect:
    """The Effect a case draws its strengths from (the cloud's own for the foreign case)."""
    return CLOUD if case == FOREIGN else get_effect(case)


def _draw_setting(case: str, rng: np.random.Generator) -> EffectSetting | None:
    """The case's setting: each declared strength drawn uniformly, in declared order."""
    if case == "none":
        return None
    effect = effect_of(case)
    if effect.strengths is None:
        raise InputError(f"effect {case}: declares no strengths for the diagnose bench to draw")
    values = {k: float(rng.uniform(lo, hi)) for k, (lo, hi) in effect.strength_ranges.items()}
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
    from rsolc.noise.counts import unit_gain_counts

    mu_b, var_b = base.expected([d.maneuver], d.axis[None], d.initial[None])
    # The true model's unit-gain μ and V, as the fit's expectation of the counts.
    mu_t, var_t = unit_gain_counts(lc.signal.mean, lc.signal.variance, base.telescope)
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


def true_chi2_dof(problem: Any, d: Any, truth: Truth) -> float:
    """χ²/dof of the recording under the true model (its effect, true attitude, gain 1)."""
    from rsolc.fit.curve import neg2_log_likelihood

    effects = () if truth.setting is None else (truth.setting,)
    with registered(CLOUD) if truth.case == FOREIGN else contextlib.nullcontext():
        p = replace(problem, effects=effects)
        mu, var = p.expected([d.maneuver], d.axis[None], d.initial[None])
        # Its full scale runs the pipeline with the effect (the readout's widening).
        full_scale = p.full_scale_dn
    _, chi2 = neg2_log_likelihood(p.data.counts[None, :], mu, var, np.ones(1), full_scale)
    n = int(np.count_nonzero(p.data.valid))
    return float(chi2[0] / max(n - 1, 1))
