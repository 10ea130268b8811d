"""The locate step (docs/physics.md §22): normalised residuals under the noise
model, the windows whose residuals depart from it merged into intervals, and
the windows of largest residuals."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rsolc.diagnosis.state import State

F64 = NDArray[np.float64]

#: Window lengths of the locate step, s (the whole curve is tested too).
LOCATE_SCALES_S = (1.0, 2.0, 4.0, 8.0, 16.0, 32.0)
#: Family-wise false-alarm rate of the locate step.
LOCATE_ALPHA = 0.01
#: Fewest usable samples a locate window is tested on.
MIN_WINDOW_SAMPLES = 5
#: Samples whose model lies within this many σ of a clamp (0 or full scale) are
#: left out of the locate step: their clamped draws make the rest one-sided.
CLAMP_MARGIN_SIGMA = 3.0


@dataclass(frozen=True)
class IntervalTest:
    """A located interval: where the residuals depart from the noise model.

    Attributes
    ----------
    t : list of float
        [start, end], s from the first sample.
    test : str
        The test of the smallest p: "mean" or "variance".
    p : float
        The smallest p of its flagged windows.
    chi2_excess : float
        The largest Σz² − n of its flagged windows.
    """

    t: list[float]
    test: str
    p: float
    chi2_excess: float


@dataclass
class _Flagged:
    """Flagged windows merged so far: samples [a, b), the test and sign of the
    smallest p, the largest Σz² − n."""

    a: int
    b: int
    test: str
    p: float
    chi2_excess: float
    sign: float


def residuals(state: State) -> tuple[F64, NDArray[np.bool_]]:
    """Normalised residuals (c − g μ)/σ and the samples they are tested on: valid,
    with the model at least CLAMP_MARGIN_SIGMA from either clamp (chosen on the
    model, not the data, so that the kept residuals stay unbiased)."""
    model, sigma = state.counts()
    c = state.problem.data.counts
    m = CLAMP_MARGIN_SIGMA * sigma
    usable = np.isfinite(c) & (model - m > 0.5) & (model + m < state.problem.full_scale_dn - 0.5)
    z = np.where(usable, (c - model) / sigma, np.nan)
    return np.asarray(z), np.asarray(usable)


def _windows(t: F64) -> list[tuple[int, int]]:
    """[a, b) of every window of LOCATE_SCALES_S (quarter-window steps) and the whole curve."""
    dt = float(np.median(np.diff(t)))
    windows: list[tuple[int, int]] = []
    for scale in LOCATE_SCALES_S:
        w = max(MIN_WINDOW_SAMPLES, round(scale / dt))
        if w >= t.size:
            continue
        step = max(1, w // 4)
        windows.extend((a, min(a + w, t.size)) for a in range(0, t.size - w // 2, step))
    windows.append((0, t.size))
    return windows


def locate(time_s: F64, z: F64, usable: NDArray[np.bool_]) -> list[IntervalTest]:
    """Windows whose residuals depart from the noise model, merged into intervals.

    Windows of each length in LOCATE_SCALES_S (at quarter-window steps) and the whole
    curve; in each, the mean test p = 2 Φ(−|Σz|/√n) and the variance test
    p = P(χ²ₙ ≥ Σz²); a window is flagged when p < LOCATE_ALPHA / (number of
    tests). Returns the intervals in time order, seconds from the first sample.
    """
    from scipy.stats import chi2, norm

    t = np.asarray(time_s, dtype=np.float64)
    ok = np.asarray(usable, dtype=bool) & np.isfinite(z)
    if np.count_nonzero(ok) < MIN_WINDOW_SAMPLES or t.size < 2:
        return []
    windows = _windows(t)
    zs = np.where(ok, z, 0.0)
    count = np.concatenate([[0], np.cumsum(ok)])
    csum = np.concatenate([[0.0], np.cumsum(zs)])
    csq = np.concatenate([[0.0], np.cumsum(zs * zs)])
    # Windows in time; each tested on the usable samples it holds.
    tested = [(a, b) for a, b in windows if count[b] - count[a] >= MIN_WINDOW_SAMPLES]
    n_tests = 2 * max(len(tested), 1)
    flagged: list[tuple[int, int, str, float, float, float]] = []
    for a, b in tested:
        n = int(count[b] - count[a])
        s, q = csum[b] - csum[a], csq[b] - csq[a]
        p_mean = float(2.0 * norm.sf(abs(s) / math.sqrt(n)))
        p_var = float(chi2.sf(q, n))
        p = min(p_mean, p_var)
        if p < LOCATE_ALPHA / n_tests:
            test = "mean" if p_mean <= p_var else "variance"
            flagged.append((a, b, test, p, float(q - n), 1.0 if s >= 0 else -1.0))
    flagged.sort()
    merged: list[_Flagged] = []
    for a, b, test, p, excess, sign in flagged:
        if merged and a <= merged[-1].b:
            last = merged[-1]
            last.b = max(last.b, b)
            if p < last.p:
                last.test, last.p, last.sign = test, p, sign
            last.chi2_excess = max(last.chi2_excess, excess)
        else:
            merged.append(_Flagged(a, b, test, p, excess, sign))
    t_first = float(t[0])
    out = []
    for m in merged:
        # The flagged windows overhang what departs (a 16-s window flags an 8-s
        # dip): the interval is the segment of largest standardised excess
        # inside them (of sign·z, or of z² − 1).
        a, b = m.a, m.b
        y = m.sign * zs[a:b] if m.test == "mean" else np.where(ok[a:b], zs[a:b] ** 2 - 1.0, 0.0)
        lo, hi = _largest_segment(y, ok[a:b])
        span = [float(t[a + lo]) - t_first, float(t[a + hi - 1]) - t_first]
        out.append(IntervalTest(span, m.test, m.p, m.chi2_excess))
    return out


def _largest_segment(y: F64, counted: NDArray[np.bool_]) -> tuple[int, int]:
    """[lo, hi) of the segment maximising Σy / √n (n its counted samples): the
    likelihood-ratio estimate of where a shift of unknown size sits (a
    largest-sum segment would run on along the noise's random walk)."""
    c = np.concatenate([[0.0], np.cumsum(y)])
    k = np.concatenate([[0], np.cumsum(counted)])
    best, best_lo, best_hi = -math.inf, 0, len(y)
    for lo in range(len(y)):
        n = k[lo + 1 :] - k[lo]
        stat = np.where(n > 0, (c[lo + 1 :] - c[lo]) / np.sqrt(np.maximum(n, 1)), -math.inf)
        i = int(np.argmax(stat))
        if stat[i] > best:
            best, best_lo, best_hi = float(stat[i]), lo, lo + i + 1
    return best_lo, best_hi


def largest_residuals(
    time_s: F64, z: F64, usable: NDArray[np.bool_], k: int = 3
) -> list[list[float]]:
    """The k disjoint 4-s windows of largest Σz² − n over their usable samples
    (where the residuals are largest, flagged or not), [t_start, t_end] from
    the first sample."""
    t = np.asarray(time_s, dtype=np.float64)
    ok = np.asarray(usable, dtype=bool) & np.isfinite(z)
    if not ok.any() or t.size < 2:
        return []
    w = min(max(MIN_WINDOW_SAMPLES, round(4.0 / float(np.median(np.diff(t))))), t.size)
    q = np.convolve(np.where(ok, z * z - 1.0, 0.0), np.ones(w), mode="valid")
    out: list[int] = []
    for a in np.argsort(q)[::-1]:
        if all(abs(int(a) - b) >= w for b in out):
            out.append(int(a))
        if len(out) == k:
            break
    return [[float(t[a] - t[0]), float(t[a + w - 1] - t[0])] for a in out]
