"""The same curve with and without optional physics (``rsolc plot effect``)."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rsolc.fileio import check_plot_suffix
from rsolc.plots.common import _pyplot, save_figure

if TYPE_CHECKING:
    from rsolc.dataset.compare import EffectComparison


def plot_effect_comparison(cmp: EffectComparison, path: str | Path) -> Path:
    """Three panels sharing time: the expected signal μ without and with the
    effects (and the noisy counts' signal behind them), the difference
    normalised by the noise σ without them, and its running χ² contribution.

    Parameters
    ----------
    cmp : EffectComparison
        From :func:`rsolc.dataset.compare.compare_effects`.
    path : str or Path
        Output, ``.png`` or ``.pdf``.

    Returns
    -------
    Path
    """
    check_plot_suffix(path)
    plt = _pyplot()
    t = cmp.time_s
    fig, (top, mid, low) = plt.subplots(
        3, 1, figsize=(10, 8.5), sharex=True, height_ratios=[2, 1.3, 1]
    )
    names = ", ".join(str(e) for e in cmp.effects)
    top.plot(t, cmp.mean_without, "-", color="C0", lw=1.2, label="paper's physics")
    top.plot(t, cmp.mean_with, "-", color="C3", lw=1.2, label=f"with {names}")
    top.fill_between(
        t,
        cmp.mean_without - cmp.sigma_without,
        cmp.mean_without + cmp.sigma_without,
        color="C0",
        alpha=0.15,
        lw=0,
        label=r"$\pm 1\sigma$ noise (paper's physics)",
    )
    top.set_ylabel(r"expected signal $\mu$ [e$^-$]")
    top.grid(alpha=0.3)
    top.legend(loc="upper left", fontsize=8, framealpha=0.85)
    d = cmp.normalised_difference
    mid.plot(t, d, "-", color="C3", lw=1.0)
    mid.axhline(0.0, color="k", lw=0.8)
    for level in (-1.0, 1.0):
        mid.axhline(level, color="k", lw=0.6, ls=":")
    mid.set_ylabel(r"$(\mu_{\rm with} - \mu)/\sigma$")
    mid.grid(alpha=0.3)
    low.plot(t, np.nancumsum(d * d), "-", color="C2", lw=1.2)
    low.set_ylabel(r"cumulative $\Delta\chi^2$")
    low.set_xlabel("time [s]")
    low.grid(alpha=0.3)
    m = cmp.meta
    maneuver = m.get("maneuver", {})
    fig.suptitle(
        f"curve {m.get('curve_index')} · class {m.get('class')} · {maneuver.get('kind')}"
        f" · ω0 = {maneuver.get('omega0_deg_s', float('nan')):.2f} deg/s"
        f" · peak SNR {m.get('peak_snr', float('nan')):.1f}\n"
        f"effect: {names} · Δχ² = {cmp.delta_chi2:.1f} over {t.size} samples",
        fontsize=10,
    )
    fig.tight_layout()
    return save_figure(fig, path)
