"""Dataset overview: class balance, peak SNR with the Fig. 13a bins, pass geometry (Fig. 4)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rsolc.errors import InputError
from rsolc.fileio import check_plot_suffix
from rsolc.plots.common import _pyplot, save_figure
from rsolc.vocabulary import SNR_BINS, SNR_TITLES

if TYPE_CHECKING:
    pass

# --------------------------------------------------------------------------- datasets

#: The peak-SNR bins of the paper's Fig. 13a: (label, lower, upper). SNR >= 0.
_SNR_ROWS: tuple[tuple[str, float, float], ...] = tuple(
    zip(SNR_TITLES, (-np.inf, *SNR_BINS[1:-1]), SNR_BINS[1:], strict=True)
)


def _class_names(data: Mapping[str, Any], n_labels: int) -> tuple[str, ...]:
    names = data.get("class_names")
    if names is None:
        raw = data.get("attrs", {}).get("class_names")
        names = (
            tuple(s.decode() if isinstance(s, bytes) else str(s) for s in raw)
            if raw is not None
            else ("accelerating", "inactive", "stabilizing", "tumbling")
        )
    names = tuple(names)
    if len(names) < n_labels:
        names += tuple(str(i) for i in range(len(names), n_labels))
    return names


def _heat_map(
    fig: Any, ax: Any, x: np.ndarray, y: np.ndarray, xlabel: str, title: str, bins: int = 45
) -> None:
    """A 2-D histogram normalised to the fraction of samples (empty bins blank)."""
    ok = np.isfinite(x) & np.isfinite(y)
    x, y = x[ok], y[ok]
    if x.size == 0:
        ax.text(0.5, 0.5, "no samples", ha="center", va="center", transform=ax.transAxes)
        ax.set_title(title, fontsize=10)
        return
    xr = (float(x.min()), float(x.max()) if x.max() > x.min() else float(x.min()) + 1.0)
    yr = (float(y.min()), float(y.max()) if y.max() > y.min() else float(y.min()) + 1.0)
    hist, xe, ye = np.histogram2d(x, y, bins=bins, range=(xr, yr))
    frac = np.ma.masked_equal(hist / x.size, 0.0)
    mesh = ax.pcolormesh(xe, ye, frac.T, cmap="viridis", shading="flat", vmin=0.0)
    fig.colorbar(mesh, ax=ax, label="fraction of samples", pad=0.02)
    ax.set_xlabel(xlabel)
    ax.set_ylabel("solar phase angle [deg]")
    ax.set_title(title, fontsize=10)


def plot_dataset(data: Mapping[str, Any], path: str | Path, *, stride: int = 10) -> Path:
    """Overview of a simulated dataset (class balance, peak SNR, Fig. 4 geometry).

    Parameters
    ----------
    data : mapping
        :func:`rsolc.dataset.jobs.read_dataset`'s dict: ``labels``, ``split``
        (optional), ``meta/peak_snr`` and the ``series/phase_angle_deg``,
        ``series/elevation_deg`` and ``series/range_km`` arrays (N, T).
    path : str or Path
        Output, ``.png`` or ``.pdf``.
    stride : int
        The heat maps use every ``stride``-th sample of every curve.

    Returns
    -------
    Path
        ``path``.

    Notes
    -----
    A 2×2 figure: (a) curves per class, train and test stacked; (b) the
    histogram of the curves' peak SNR, coloured by the bins of the paper's
    Fig. 13a (< 15, 15–20, 20–25, 25–30, ≥ 30) with their counts in the
    legend; (c, d) the paper's Fig. 4: 2-D histograms, normalised to the
    fraction of samples, of the phase angle against the satellite's altitude
    above the horizon and against its range.
    """
    check_plot_suffix(path)
    if stride < 1:
        raise InputError(f"stride must be >= 1, got {stride}")
    plt = _pyplot()
    labels = np.asarray(data["labels"]).astype(np.int64)
    n = labels.size
    names = _class_names(data, int(labels.max()) + 1 if n else 0)
    split = np.asarray(data["split"]) if "split" in data else np.zeros(n, dtype=np.uint8)
    fig, axes = plt.subplots(2, 2, figsize=(13, 9.5))
    _class_balance_panel(axes[0, 0], labels, split, names, has_split="split" in data)
    peak = np.asarray(data.get("meta/peak_snr", np.full(n, np.nan)), dtype=np.float64)
    _peak_snr_panel(axes[0, 1], peak[np.isfinite(peak)])
    _geometry_panels(fig, axes, data, stride)
    config = data.get("config")
    heading = f"rsolc dataset: {n} curves"
    if config is not None and hasattr(config, "n_samples"):
        heading += f" × {config.n_samples} samples, seed {getattr(config, 'seed', '?')}"
    fig.suptitle(heading, fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)


def _class_balance_panel(
    ax: Any,
    labels: np.ndarray,
    split: np.ndarray,
    names: tuple[str, ...],
    *,
    has_split: bool,
) -> None:
    """(a) curves per class, train and test stacked."""
    from matplotlib.ticker import MaxNLocator

    x = np.arange(len(names))
    train = np.array([np.sum((labels == c) & (split == 0)) for c in range(len(names))])
    test = np.array([np.sum((labels == c) & (split == 1)) for c in range(len(names))])
    if has_split:
        ax.bar(x, train, color="C0", label=f"train ({int(train.sum())})")
        ax.bar(x, test, bottom=train, color="C1", label=f"test ({int(test.sum())})")
    else:
        ax.bar(x, train, color="C0", label="no train/test split")
    for xi, a, b in zip(x, train, test, strict=True):
        ax.text(xi, a + b, f"{a + b}", ha="center", va="bottom", fontsize=9)
    ax.set_xticks(x, names)
    ax.set_ylabel("curves")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylim(0, max(1.0, float((train + test).max())) * 1.15)
    ax.set_title(f"(a) class balance: {labels.size} curves", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")


def _peak_snr_panel(ax: Any, peak: np.ndarray) -> None:
    """(b) the histogram of the curves' (finite) peak SNR in the Fig. 13a bins."""
    from matplotlib.ticker import MaxNLocator

    if peak.size:
        top = max(35.0, float(peak.max()))
        width = 2.5 if top <= 150 else 5.0 * np.ceil(top / 300.0)
        edges = width * np.arange(np.floor(top / width) + 2.0)  # the largest inside
        counts, _ = np.histogram(np.clip(peak, 0.0, None), bins=edges)
        colors = ("C3", "C1", "C8", "C2", "C0")
        for k, (label, lo, hi) in enumerate(_SNR_ROWS):
            sel = (edges[:-1] >= lo) & (edges[:-1] < hi)
            share = np.sum((peak >= lo) & (peak < hi))
            ax.bar(
                edges[:-1][sel],
                counts[sel],
                width=width,
                align="edge",
                color=colors[k],
                edgecolor="white",
                linewidth=0.4,
                label=f"{label}: {share} ({100.0 * share / peak.size:.0f} %)",
            )
        for edge in (15.0, 20.0, 25.0, 30.0):
            ax.axvline(edge, color="0.3", ls=":", lw=0.9)
        ax.set_xlim(0.0, edges[-1] + width)
        ax.legend(title="Fig. 13a bins", fontsize=8, title_fontsize=8, loc="best")
        ax.set_title(f"(b) peak SNR per curve (median {np.median(peak):.1f})", fontsize=10)
    else:
        ax.text(0.5, 0.5, "no peak SNR", ha="center", va="center", transform=ax.transAxes)
        ax.set_title("(b) peak SNR per curve", fontsize=10)
    ax.set_xlabel("peak SNR")
    ax.set_ylabel("curves")
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))


def _every_sample(data: Mapping[str, Any], name: str, stride: int) -> np.ndarray:
    """Every ``stride``-th sample of every curve of ``series/<name>``, flat (empty if absent)."""
    key = f"series/{name}"
    if key not in data:
        return np.empty(0)
    return np.asarray(data[key], dtype=np.float64)[:, ::stride].ravel()


def _geometry_panels(fig: Any, axes: Any, data: Mapping[str, Any], stride: int) -> None:
    """(c, d) the paper's Fig. 4: phase angle against altitude and against range."""
    phase = _every_sample(data, "phase_angle_deg", stride)
    every = f"every {stride}th sample" if stride > 1 else "all samples"
    for ax, name, xlabel, what in (
        (axes[1, 0], "elevation_deg", "satellite altitude above horizon [deg]", "altitude"),
        (axes[1, 1], "range_km", "range [km]", "range"),
    ):
        other = _every_sample(data, name, stride)
        letter = "c" if name == "elevation_deg" else "d"
        title = f"({letter}) phase angle vs {what} ({every}: {min(phase.size, other.size):,})"
        if phase.size and phase.size == other.size:
            _heat_map(fig, ax, other, phase, xlabel, title)
        else:
            _heat_map(fig, ax, np.empty(0), np.empty(0), xlabel, title)
