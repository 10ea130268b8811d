"""The fit of one light curve (``rsolc fit-curve --plot``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rsolc.fileio import check_plot_suffix
from rsolc.plots.common import _pyplot, save_figure

if TYPE_CHECKING:
    from rsolc.fit.curve import FitCurveReport


def plot_curve_fit(
    time_s: NDArray[np.float64],
    counts: NDArray[np.float64],
    model: NDArray[np.float64],
    sigma: NDArray[np.float64],
    report: FitCurveReport,
    path: str | Path,
) -> Path:
    """Recording (points), best fit (line) and the residuals normalised by σ.

    Parameters
    ----------
    time_s, counts : ndarray (T,)
        The recording (NaN counts: gaps).
    model, sigma : ndarray (T,)
        The best fit's expected counts and their noise σ, DN.
    report : FitCurveReport
        fit-curve's result (class, maneuver, χ²/dof, gain) for the title.
    path : str or Path
        Output, ``.png`` or ``.pdf``.
    """
    check_plot_suffix(path)
    plt = _pyplot()
    fig, (top, low) = plt.subplots(2, 1, figsize=(10, 6.5), sharex=True, height_ratios=[2, 1])
    top.plot(time_s, counts, ".", ms=2.5, color="C0", label="recording")
    top.plot(time_s, model, "-", lw=1.2, color="C3", label="best fit")
    top.fill_between(time_s, model - sigma, model + sigma, color="C3", alpha=0.15, lw=0)
    top.set_ylabel("digital counts [ADU]")
    top.grid(alpha=0.3)
    top.legend(loc="upper left", fontsize=8)
    r = (counts - model) / sigma
    low.plot(time_s, r, ".", ms=2.0, color="C2")
    low.axhline(0.0, color="k", lw=0.8)
    for level in (-3.0, 3.0):
        low.axhline(level, color="k", lw=0.6, ls=":")
    low.set_ylabel(r"(recording $-$ fit)/$\sigma$")
    low.set_xlabel("time [s]")
    low.grid(alpha=0.3)
    m = report.maneuver
    fig.suptitle(
        f"fit: {report.class_} ({m.kind}), ω0 = {m.omega0_deg_s:.3f} deg/s, "
        f"gain {report.gain:.3f}, χ²/dof {report.chi2_dof:.3f}",
        fontsize=10,
    )
    fig.tight_layout()
    return save_figure(fig, path)


def plot_fit_bench(result: dict[str, Any], path: str | Path) -> Path:
    """``rsolc bench fit-curve``'s figure: ω0's relative error against peak SNR
    (tumbling curves) and the χ²/dof of every fit."""
    check_plot_suffix(path)
    plt = _pyplot()
    rows = result["rows"]
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.2))
    tumbling = [r for r in rows if r["true_class"] == "tumbling" and r["true_omega0_deg_s"] > 0]
    if tumbling:
        left.scatter(
            [r["peak_snr"] for r in tumbling],
            [max(r["omega0_rel_error"], 1e-5) for r in tumbling],
            c=["C3" if r["alias"] else "C0" for r in tumbling],
            s=14,
        )
        left.set_yscale("log")
        left.axhline(0.05, color="k", ls=":", lw=0.8)
    left.set_xlabel("peak SNR")
    left.set_ylabel("|ω0 fit − truth| / truth (red: alias)")
    left.grid(alpha=0.3)
    chi = [r["chi2_dof"] for r in rows]
    right.hist(chi, bins=30, color="C2")
    for x in (0.9, 1.1):
        right.axvline(x, color="k", ls=":", lw=0.8)
    right.set_xlabel("χ²/dof of the best fit")
    right.set_ylabel("fits")
    fig.suptitle(
        f"bench fit-curve: {len(rows)} fits, class accuracy {result['class_accuracy']:.0%} "
        f"(shipped CNN on the same curves: {result.get('cnn_class_accuracy', float('nan')):.0%})",
        fontsize=10,
    )
    fig.tight_layout()
    return save_figure(fig, path)
