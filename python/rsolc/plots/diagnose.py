"""Figures of ``rsolc diagnose --plot`` and ``rsolc bench diagnose --plot``."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rsolc.fileio import check_plot_suffix
from rsolc.plots.common import _pyplot, save_figure

if TYPE_CHECKING:
    from rsolc.diagnosis import DiagnosisArrays, DiagnosisReport


def _shade(ax: Any, spans: list[list[float]], t0: float, color: str) -> None:
    for a, b in spans:
        ax.axvspan(t0 + a, t0 + b, color=color, alpha=0.18, lw=0)


def plot_diagnosis(report: DiagnosisReport, arrays: DiagnosisArrays, path: str | Path) -> Path:
    """Recording with the baseline and improved fits; residuals / σ before (the
    located intervals shaded) and after (what remains unexplained shaded); and
    the covariate relation that pointed to the first accepted candidate (else
    the strongest one).
    """
    check_plot_suffix(path)
    plt = _pyplot()
    fig, axes = plt.subplots(4, 1, figsize=(10, 11), height_ratios=[2, 1, 1, 1.3])
    t = np.asarray(arrays.time_s, dtype=np.float64)
    t0 = float(t[0])
    top, before, after, cov = axes
    top.plot(t, arrays.counts, ".", ms=2.0, color="C0", label="recording")
    top.plot(t, arrays.before, "-", lw=1.0, color="C7", label="baseline")
    top.plot(t, arrays.after, "-", lw=1.0, color="C3", label="with the accepted effects")
    top.set_ylabel("digital counts [ADU]")
    top.legend(loc="upper left", fontsize=8)
    for ax, z, spans, color, label in (
        (before, arrays.z_before, report.intervals, "C1", "before"),
        (after, arrays.z_after, report.unexplained_intervals, "C4", "after"),
    ):
        ax.plot(t, z, ".", ms=1.8, color="C2")
        ax.axhline(0.0, color="k", lw=0.8)
        for level in (-3.0, 3.0):
            ax.axhline(level, color="k", lw=0.6, ls=":")
        _shade(ax, spans, t0, color)
        ax.set_ylabel(f"residual / σ ({label})")
        ax.set_xlim(top.get_xlim())
    after.set_xlabel("time [s]")
    for ax in (top, before, after):
        ax.grid(alpha=0.3)
    chosen = [e.evidence for e in report.effects] + [c.evidence for c in report.parameter_changes]
    ev = chosen[0] if chosen else None
    shown = (ev.covariate, ev.statistic, ev.rho) if ev is not None else None
    rel = arrays.relations
    if shown is None and rel:
        name, stat = min(
            ((k, s) for k in rel for s in ("mean", "variance")),
            key=lambda ks: rel[ks[0]].of(ks[1]).p,
        )
        shown = (name, stat, rel[name].of(stat).rho)
    if shown is not None and shown[0] in rel:
        covariate, statistic, rho = shown
        bins = np.asarray(rel[covariate].bins)
        col = 1 if statistic == "mean" else 2
        cov.plot(bins[:, 0], bins[:, col], "o-", color="C5")
        cov.axhline(0.0 if col == 1 else 1.0, color="k", lw=0.8)
        cov.set_xlabel(covariate)
        cov.set_ylabel("mean residual / σ" if col == 1 else "mean (residual / σ)²")
        cov.set_title(
            f"baseline residuals against {covariate} (Spearman ρ = {rho:.2f})",
            fontsize=9,
        )
        cov.grid(alpha=0.3)
    else:
        cov.set_axis_off()
    names = [e.name for e in report.effects] + [c.name for c in report.parameter_changes]
    fig.suptitle(
        f"diagnose: {', '.join(names) or 'nothing accepted'}"
        f"{' + unexplained' if report.unexplained else ''}; χ²/dof "
        f"{report.chi2_dof_before:.3f} → {report.chi2_dof_after:.3f}",
        fontsize=10,
    )
    fig.tight_layout()
    return save_figure(fig, path)


def plot_diagnose_bench(result: dict[str, Any], path: str | Path) -> Path:
    """The confusion matrix (true case × diagnosis, concealed recordings) and
    identification against detectability (true Δ(−2 ln L))."""
    check_plot_suffix(path)
    plt = _pyplot()
    fig, (left, right) = plt.subplots(1, 2, figsize=(13, 5.5), width_ratios=[1.6, 1])
    rows = [r for r in result["rows"] if r["concealed"]]
    cases = result["cases"]
    found = sorted({r["diagnosed"] for r in rows} | {"none", "unexplained"})
    m = np.zeros((len(cases), len(found)), dtype=int)
    for r in rows:
        m[cases.index(r["case"]), found.index(r["diagnosed"])] += 1
    left.imshow(m, cmap="Blues", aspect="auto")
    for i in range(m.shape[0]):
        for j in range(m.shape[1]):
            if m[i, j]:
                left.text(j, i, str(m[i, j]), ha="center", va="center", fontsize=8)
    left.set_xticks(range(len(found)), found, rotation=60, ha="right", fontsize=7)
    left.set_yticks(range(len(cases)), cases, fontsize=8)
    left.set_xlabel("diagnosed")
    left.set_ylabel("true (concealed recordings)")
    cfg = result["config"]
    left.set_title(f"bench diagnose, seed {cfg['seed']}, attitude {cfg['attitude']}", fontsize=9)
    bins = [b for b in result["by_detectability"] if b["recordings"]]
    labels = [f"{b['delta_neg2_log_l'][0]}–{b['delta_neg2_log_l'][1] or '∞'}" for b in bins]
    right.bar(range(len(bins)), [b["accuracy"] for b in bins], color="C0")
    for i, b in enumerate(bins):
        right.text(i, b["accuracy"] + 0.02, f"n={b['recordings']}", ha="center", fontsize=8)
    right.set_xticks(range(len(bins)), labels)
    right.set_ylim(0, 1.1)
    right.set_xlabel("true model's Δ(−2 ln L) over the baseline")
    right.set_ylabel("share identified")
    right.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    return save_figure(fig, path)
