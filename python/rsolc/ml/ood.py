"""Is a recording like the curves a model was trained on? (out-of-distribution flags)

A network gives a class for anything; this module says when that class
deserves less trust. At training time (or later, from the training dataset)
:func:`reference_statistics` stores in the model's sidecar, under
``reference``, the range (0.5th to 99.5th percentile) of a few features of
the training split's curves, and the 1st percentile of the network's largest
class probability on them. :func:`flags` compares a recording with it:

``cadence``
    median sample interval more than a factor 2 from the model's;
``length``
    shorter than the shortest window the model was trained on (the model's
    length, or 20 s for a model trained on cropped curves);
``brightness``
    median magnitude (recordings that carry one) or median counts outside
    the training range (counts depend on the telescope: rsolc's default);
``variability``
    modulation depth, (p95 − p5) / median of the counts, outside the range;
``noise``
    share of the curve's spread that is sample-to-sample scatter,
    σ_white / σ with σ_white = median |Δcounts| / 0.954 (the Gaussian
    median of |Δ| is 0.954 σ), outside the range;
``score``
    the network's largest class probability (mean over windows) below the
    1st percentile of the training curves' — the calibrated score: a
    training curve is this unsure 1 % of the time.

Each flag carries a reason in words; classify prints them and writes them
to its JSON.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np
from numpy.typing import NDArray

F64 = NDArray[np.float64]

#: Percentiles of the training features taken as their range.
RANGE_PERCENTILES = (0.5, 99.5)
#: Percentile of the training curves' top probability below which a recording is flagged.
SCORE_PERCENTILE = 1.0
#: Cadence more than this factor from the model's is flagged.
CADENCE_FACTOR = 2.0
#: Median |Δ| of Gaussian noise in units of σ: √2 × 0.6745.
_MAD_DIFF = math.sqrt(2.0) * 0.6744897501960817


def curve_features(counts: F64, magnitude: F64 | None = None) -> dict[str, float]:
    """The features of one curve (NaN samples are gaps).

    Returns
    -------
    dict
        ``modulation`` ((p95 − p5) / median of the counts), ``noise_share``
        (σ_white / σ), ``median_counts`` and, with ``magnitude``,
        ``median_magnitude``.
    """
    c = np.asarray(counts, dtype=np.float64)
    c = c[np.isfinite(c)]
    out = {"modulation": math.nan, "noise_share": math.nan, "median_counts": math.nan}
    if c.size >= 3:
        med = float(np.median(c))
        p5, p95 = np.percentile(c, [5.0, 95.0])
        out["median_counts"] = med
        out["modulation"] = float((p95 - p5) / med) if med > 0 else math.nan
        sd = float(np.std(c))
        white = float(np.median(np.abs(np.diff(c)))) / _MAD_DIFF
        out["noise_share"] = min(white / sd, 2.0) if sd > 0 else math.nan
    if magnitude is not None:
        m = np.asarray(magnitude, dtype=np.float64)
        m = m[np.isfinite(m)]
        out["median_magnitude"] = float(np.median(m)) if m.size else math.nan
    return out


def reference_statistics(
    counts: F64,
    magnitude: F64 | None,
    top_probability: F64,
) -> dict[str, Any]:
    """The sidecar's ``reference`` from training curves (N, T) and the network's
    largest class probability on each (N,)."""
    feats = [
        curve_features(c, None if magnitude is None else magnitude[i])
        for i, c in enumerate(np.asarray(counts, dtype=np.float64))
    ]
    ranges: dict[str, list[float]] = {}
    for key in feats[0]:
        v = np.array([f[key] for f in feats], dtype=np.float64)
        v = v[np.isfinite(v)]
        if v.size:
            lo, hi = np.percentile(v, RANGE_PERCENTILES)
            ranges[key] = [float(lo), float(hi)]
    return {
        "curves": len(feats),
        "percentiles": list(RANGE_PERCENTILES),
        "ranges": ranges,
        "top_probability_p1": float(np.percentile(top_probability, SCORE_PERCENTILE)),
    }


def _outside(
    value: float, lo_hi: list[float], unit: str, what: str, words: tuple[str, str]
) -> str | None:
    lo, hi = lo_hi
    if not math.isfinite(value) or lo <= value <= hi:
        return None
    side = words[0] if value < lo else words[1]
    return f"{what} {value:.3g}{unit}: {side} 99 % of the training curves ({lo:.3g}–{hi:.3g}{unit})"


def flags(
    rec: Any,
    result: Mapping[str, Any],
    reference: Mapping[str, Any] | None,
    *,
    rate_hz: float,
    shortest_trained_s: float,
) -> list[dict[str, str]]:
    """Reasons a recording is unlike the model's training curves (empty: none).

    Parameters
    ----------
    rec : Recording
        The recording classified.
    result : mapping
        :meth:`rsolc.ml.classifier.Classifier.classify`'s result.
    reference : mapping or None
        The model sidecar's ``reference`` (None: only cadence and length are checked).
    rate_hz, shortest_trained_s : float
        The model's sampling rate and the shortest curve it was trained on.

    Returns
    -------
    list of dict
        ``{"flag": name, "reason": words}`` per flag, in the order of the module doc.
    """
    out: list[dict[str, str]] = []
    t = np.asarray(rec.time_s, dtype=np.float64)
    if t.size > 1:
        step = float(np.median(np.diff(t)))
        ratio = step * rate_hz
        if ratio > CADENCE_FACTOR or ratio < 1.0 / CADENCE_FACTOR:
            out.append(
                {
                    "flag": "cadence",
                    "reason": f"sampled every {step:.3g} s; the model was trained at "
                    f"{rate_hz:g} Hz ({1.0 / rate_hz:g} s)",
                }
            )
    span = float(result["span_s"])
    if span < shortest_trained_s - 0.5 / rate_hz:
        out.append(
            {
                "flag": "length",
                "reason": f"{span:.0f} s long; the model was trained on curves of "
                f"{shortest_trained_s:g} s or more",
            }
        )
    if not reference:
        return out
    ranges = reference.get("ranges", {})
    mag = rec.series.get("magnitude")
    feats = curve_features(rec.counts, mag)
    if mag is not None and "median_magnitude" in ranges:
        why = _outside(
            feats["median_magnitude"],
            ranges["median_magnitude"],
            " mag",
            "median magnitude",
            ("brighter than", "fainter than"),
        )
    elif mag is None and "median_counts" in ranges:
        why = _outside(
            feats["median_counts"],
            ranges["median_counts"],
            "",
            "median counts (ADU of rsolc's default telescope)",
            ("fainter than", "brighter than"),
        )
    else:
        why = None
    if why:
        out.append({"flag": "brightness", "reason": why})
    for key, flag, what in (
        ("modulation", "variability", "modulation depth (p95 − p5)/median"),
        ("noise_share", "noise", "sample-to-sample scatter share σ_white/σ"),
    ):
        if key in ranges:
            why = _outside(feats[key], ranges[key], "", what, ("below", "above"))
            if why:
                out.append({"flag": flag, "reason": why})
    p1 = reference.get("top_probability_p1")
    top = max(result["probabilities"].values())
    if isinstance(p1, (int, float)) and top < p1:
        out.append(
            {
                "flag": "score",
                "reason": f"the network is unsure: top probability {top:.2f}, below what "
                f"99 % of training curves get ({p1:.2f})",
            }
        )
    return out


def flagged_share(
    counts: F64, magnitude: F64 | None, probabilities: F64, reference: Mapping[str, Any]
) -> dict[str, float]:
    """Share of curves (N, T) of the training configuration that :func:`flags`
    would flag, per flag and ``any`` (the false-alarm rate on curves like the
    training ones; cadence and length are theirs, so never flagged)."""
    from types import SimpleNamespace

    n = len(counts)
    hits: dict[str, int] = {"any": 0}
    for i in range(n):
        series = {} if magnitude is None else {"magnitude": magnitude[i]}
        rec = SimpleNamespace(time_s=np.array([0.0]), counts=counts[i], series=series)
        names = {f"c{k}": float(v) for k, v in enumerate(probabilities[i])}
        found = flags(
            rec,
            {"probabilities": names, "span_s": math.inf},
            reference,
            rate_hz=1.0,
            shortest_trained_s=0.0,
        )
        for f in found:
            hits[f["flag"]] = hits.get(f["flag"], 0) + 1
        hits["any"] += bool(found)
    return {k: v / max(n, 1) for k, v in hits.items()}


__all__ = ["curve_features", "flagged_share", "flags", "reference_statistics"]
