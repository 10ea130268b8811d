"""Figures. matplotlib is imported inside each function (Agg backend), and
every figure is written atomically, PNG or PDF by the output's suffix."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rsolc.errors import InputError
from rsolc.fileio import atomic_output

if TYPE_CHECKING:
    from rsolc.brdf_data import BrdfMeasurements
    from rsolc.brdf_fit import FitResult
    from rsolc.materials import BeardMaxwell
    from rsolc.recording import Recording

_SUFFIXES = (".png", ".pdf")


def _pyplot() -> Any:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    return plt


def save_figure(fig: Any, path: str | Path) -> Path:
    """Write a figure by its suffix (.png or .pdf), atomically, and close it."""
    p = Path(path)
    if p.suffix.lower() not in _SUFFIXES:
        raise InputError(
            f"plot output must end in .png or .pdf, got {p.suffix or 'no suffix'!r}", path=p
        )
    plt = _pyplot()
    with atomic_output(p) as tmp:
        fig.savefig(tmp, format=p.suffix.lower()[1:], dpi=150, bbox_inches="tight")
    plt.close(fig)
    return p


def _direction(theta_deg: np.ndarray, phi_deg: np.ndarray) -> np.ndarray:
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)], axis=-1)


def plot_brdf(
    material: BeardMaxwell,
    theta_i_deg: Sequence[float],
    path: str | Path,
    *,
    data: BrdfMeasurements | None = None,
    title: str = "",
) -> Path:
    """The BRDF over viewing directions for given incidences (paper Fig. 6).

    One row per incidence angle (phi_i = 0): left, log10 rho over the
    outgoing hemisphere (polar: radius theta_r, angle phi_r); right, the cut
    in the plane of incidence (negative theta_r on the source's side), with
    the measurements taken within 1 deg of that incidence overlaid.
    """
    from rsolc import _core

    plt = _pyplot()
    rows = len(theta_i_deg)
    if rows == 0:
        raise InputError("give at least one --theta-i")
    fig = plt.figure(figsize=(10, 4.2 * rows))
    tr = np.linspace(0.0, 89.0, 90)
    pr = np.linspace(0.0, 360.0, 181)
    tt, pp = np.meshgrid(tr, pr, indexing="ij")
    params = material.to_array()
    up = np.array([0.0, 0.0, 1.0])
    for row, ti in enumerate(theta_i_deg):
        if not 0.0 <= ti < 90.0:
            raise InputError(f"--theta-i must be in [0, 90), got {ti:g}")
        obs = _direction(tt.ravel(), pp.ravel())
        sun = np.tile(_direction(np.array(ti), np.array(0.0)), (obs.shape[0], 1))
        rho = _core.beard_maxwell(params, up, sun, np.ascontiguousarray(obs)).reshape(tt.shape)
        ax = fig.add_subplot(rows, 2, 2 * row + 1, projection="polar")
        mesh = ax.pcolormesh(
            np.radians(pp), tt, np.log10(np.maximum(rho, 1e-6)), shading="auto", cmap="viridis"
        )
        ax.set_title(f"log10 BRDF [sr$^{{-1}}$], θi = {ti:g}°, φi = 0°", fontsize=10)
        ax.set_rlim(0, 90)
        ax.set_rticks([30, 60, 90])
        ax.set_rlabel_position(112.5)
        ax.tick_params(labelsize=7)
        fig.colorbar(mesh, ax=ax, pad=0.12, shrink=0.8)
        # In-plane cut: theta_r < 0 on the source's side (phi_r = 0), > 0 forward.
        cut = np.linspace(-89.0, 89.0, 713)
        phi_cut = np.where(cut < 0, 0.0, 180.0)
        obs_cut = np.ascontiguousarray(_direction(np.abs(cut), phi_cut))
        sun_cut = np.tile(_direction(np.array(ti), np.array(0.0)), (cut.size, 1))
        rho_cut = _core.beard_maxwell(params, up, sun_cut, obs_cut)
        ax2 = fig.add_subplot(rows, 2, 2 * row + 2)
        ax2.semilogy(cut, np.maximum(rho_cut, 1e-6), color="C0", label="Beard–Maxwell")
        if data is not None:
            near = np.abs(data.theta_i - ti) < 1.0
            if np.any(near):
                d = data.subset(near)
                # Signed outgoing angle: backscatter side (phi_r = phi_i) negative.
                dphi = np.mod(d.phi_r - d.phi_i, 360.0)
                back = (dphi < 90.0) | (dphi > 270.0)
                signed = np.where(back, -d.theta_r, d.theta_r)
                ax2.semilogy(
                    signed,
                    np.maximum(d.brdf, 1e-6),
                    ".",
                    color="C3",
                    ms=3,
                    label=f"measured (θi = {ti:g}±1°)",
                )
        ax2.axvline(ti, color="0.6", lw=0.8, ls=":")
        ax2.set_xlabel("θr in the plane of incidence [deg] (negative: source side)")
        ax2.set_ylabel("BRDF [sr$^{-1}$]")
        ax2.legend(fontsize=8)
    if title:
        fig.suptitle(title)
    return save_figure(fig, path)


def plot_fit_runs(results: Sequence[FitResult], path: str | Path, title: str = "") -> Path:
    """Kernel density estimates of n and k over repeated fits (paper Fig. 5)."""
    from scipy.stats import gaussian_kde

    from rsolc.brdf_fit import best_run

    plt = _pyplot()
    best = best_run(list(results))
    fig, axes = plt.subplots(2, 1, figsize=(6, 6))
    for ax, name in zip(axes, ("n", "k"), strict=True):
        values = np.array([getattr(r.material, name) for r in results])
        lo, hi = values.min(), values.max()
        pad = max(0.05 * (hi - lo), 1e-3 * max(1.0, abs(hi)))
        grid = np.linspace(lo - pad, hi + pad, 400)
        if values.size > 1 and np.ptp(values) > 0:
            ax.plot(grid, gaussian_kde(values)(grid), color="C0")
            ax.fill_between(grid, gaussian_kde(values)(grid), alpha=0.2, color="C0")
        ax.plot(values, np.zeros_like(values), "|", color="k", ms=12)
        ax.axvline(
            getattr(best.material, name),
            color="red",
            ls="--",
            label=f"best run: {getattr(best.material, name):.3g}",
        )
        ax.set_xlabel(name)
        ax.set_ylabel("density")
        ax.legend(fontsize=8)
    axes[0].set_title(title or f"{len(results)} runs")
    fig.tight_layout()
    return save_figure(fig, path)


# --------------------------------------------------------------------------- light curves


def _check_suffix(path: str | Path) -> None:
    """Refuse a wrong output suffix before any drawing (save_figure checks again)."""
    p = Path(path)
    if p.suffix.lower() not in _SUFFIXES:
        raise InputError(
            f"plot output must end in .png or .pdf, got {p.suffix or 'no suffix'!r}", path=p
        )


def _finite_or_nan(values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    return np.where(np.isfinite(v), v, np.nan)


def _curve_title(rec: Recording, title: str) -> str:
    """The given title and a line with class, maneuver kind, omega0 and peak SNR."""
    meta = rec.meta
    parts: list[str] = []
    if meta.get("class"):
        parts.append(f"class: {meta['class']}")
    maneuver = meta.get("maneuver")
    if isinstance(maneuver, Mapping):
        if maneuver.get("kind"):
            parts.append(f"maneuver: {maneuver['kind']}")
        omega0 = maneuver.get("omega0_deg_s")
        if isinstance(omega0, (int, float)):
            parts.append(rf"$\omega_0$ = {omega0:.2f} deg/s")
    peak = meta.get("peak_snr")
    if not isinstance(peak, (int, float)) and "snr" in rec.series:
        snr = rec.series["snr"]
        peak = float(np.nanmax(snr)) if np.isfinite(snr).any() else None
    if isinstance(peak, (int, float)):
        parts.append(f"peak SNR = {peak:.1f}")
    lines = [title] if title else []
    if parts:
        lines.append("   ·   ".join(parts))
    if not lines and rec.source is not None:
        lines.append(rec.source.name)
    return "\n".join(lines)


def _time_label(rec: Recording) -> str:
    t0 = rec.meta.get("t0_unix")
    if isinstance(t0, (int, float)) and np.isfinite(t0):
        stamp = np.datetime_as_string(np.datetime64(round(t0 * 1e3), "ms"), unit="s")
        return f"time since {stamp.replace('T', ' ')} UTC [s]"
    return "time [s]"


def plot_curve(curve: Recording | Mapping[str, Any], path: str | Path, *, title: str = "") -> Path:
    """One light curve in the layout of the paper's Figs. 7–10.

    Parameters
    ----------
    curve : Recording or mapping
        A :class:`~rsolc.recording.Recording` (from ``read_recording`` or
        ``dataset_curve``) or a mapping with ``time_s``, ``counts``, the
        series and ``meta`` (see :func:`rsolc.recording.as_recording`).
    path : str or Path
        Output, ``.png`` or ``.pdf``.
    title : str
        First title line; a second names the class, the maneuver kind,
        omega0 and the peak SNR where the metadata (or the ``snr`` series)
        has them.

    Returns
    -------
    Path
        ``path``.

    Notes
    -----
    Above: the digital counts as points, with the satellite's altitude above
    the horizon (``elevation_deg``) on a second axis as a red dashed line.
    Below: the visible-illuminated area of each material (the ``area_*``
    series) as solid lines, with the apparent magnitude on a second,
    inverted axis (brighter up) as a red dashed line. A curve without those
    series (a plain CSV) gets the upper panel only.
    """
    from rsolc.recording import as_recording

    _check_suffix(path)
    rec = as_recording(curve)
    plt = _pyplot()
    t = rec.time_s
    areas = {k[len("area_") :]: v for k, v in rec.series.items() if k.startswith("area_")}
    magnitude = rec.series.get("magnitude")
    mag = None if magnitude is None else _finite_or_nan(magnitude)
    has_mag = mag is not None and bool(np.isfinite(mag).any())
    lower = bool(areas) or has_mag
    fig, axes = plt.subplots(
        2 if lower else 1,
        1,
        figsize=(10, 7.5 if lower else 4.2),
        sharex=True,
        squeeze=False,
        height_ratios=[1, 1] if lower else [1],
    )
    top = axes[0, 0]
    handles = top.plot(
        t, rec.counts, ".", ms=2.5, color="C0", label="digital counts", linestyle="none"
    )
    top.set_ylabel("digital counts [ADU]")
    top.grid(alpha=0.3)
    elevation = rec.series.get("elevation_deg")
    if elevation is not None and np.isfinite(elevation).any():
        twin = top.twinx()
        handles += twin.plot(
            t, _finite_or_nan(elevation), "--", color="red", lw=1.3, label="altitude"
        )
        twin.set_ylabel("satellite altitude above horizon [deg]", color="red")
        twin.tick_params(axis="y", colors="red")
    top.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.85)
    if lower:
        bottom = axes[1, 0]
        handles = []
        for i, (name, area) in enumerate(areas.items()):
            handles += bottom.plot(
                t, _finite_or_nan(area), "-", lw=1.3, color=f"C{i}", label=name.replace("_", " ")
            )
        bottom.set_ylabel("visible-illuminated area [m$^2$]")
        bottom.set_ylim(bottom=0.0)
        bottom.grid(alpha=0.3)
        if has_mag and mag is not None:
            twin = bottom.twinx()
            handles += twin.plot(t, mag, "--", color="red", lw=1.3, label="apparent magnitude")
            lo, hi = float(np.nanmin(mag)), float(np.nanmax(mag))
            pad = max(0.05 * (hi - lo), 0.1)
            twin.set_ylim(hi + pad, lo - pad)  # inverted: brighter up
            twin.set_ylabel("apparent magnitude (brighter up)", color="red")
            twin.tick_params(axis="y", colors="red")
        bottom.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.85)
    axes[-1, 0].set_xlabel(_time_label(rec))
    axes[-1, 0].set_xlim(float(t[0]), float(t[-1]) if t.size > 1 else float(t[0]) + 1.0)
    heading = _curve_title(rec, title)
    if heading:
        top.set_title(heading, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)


# --------------------------------------------------------------------------- datasets

#: The peak-SNR bins of the paper's Fig. 13a: (label, lower, upper).
SNR_BINS: tuple[tuple[str, float, float], ...] = (
    ("< 15", -np.inf, 15.0),
    ("15–20", 15.0, 20.0),
    ("20–25", 20.0, 25.0),
    ("25–30", 25.0, 30.0),
    ("≥ 30", 30.0, np.inf),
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
        :func:`rsolc.dataset.read_dataset`'s dict: ``labels``, ``split``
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
    from matplotlib.ticker import MaxNLocator

    _check_suffix(path)
    if stride < 1:
        raise InputError(f"stride must be >= 1, got {stride}")
    plt = _pyplot()
    labels = np.asarray(data["labels"]).astype(np.int64)
    n = labels.size
    names = _class_names(data, int(labels.max()) + 1 if n else 0)
    split = np.asarray(data["split"]) if "split" in data else np.zeros(n, dtype=np.uint8)
    fig, axes = plt.subplots(2, 2, figsize=(13, 9.5))

    # (a) class balance.
    ax = axes[0, 0]
    x = np.arange(len(names))
    train = np.array([np.sum((labels == c) & (split == 0)) for c in range(len(names))])
    test = np.array([np.sum((labels == c) & (split == 1)) for c in range(len(names))])
    if "split" in data:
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
    ax.set_title(f"(a) class balance: {n} curves", fontsize=10)
    ax.legend(fontsize=8, loc="lower right")

    # (b) peak SNR with the Fig. 13a bins.
    ax = axes[0, 1]
    peak = np.asarray(data.get("meta/peak_snr", np.full(n, np.nan)), dtype=np.float64)
    peak = peak[np.isfinite(peak)]
    if peak.size:
        top = max(35.0, float(peak.max()))
        width = 2.5 if top <= 150 else 5.0 * np.ceil(top / 300.0)
        edges = width * np.arange(np.floor(top / width) + 2.0)  # the largest inside
        counts, _ = np.histogram(np.clip(peak, 0.0, None), bins=edges)
        colors = ("C3", "C1", "C8", "C2", "C0")
        for k, (label, lo, hi) in enumerate(SNR_BINS):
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

    # (c, d) Fig. 4: pass geometry over all samples.
    def samples(name: str) -> np.ndarray:
        key = f"series/{name}"
        if key not in data:
            return np.empty(0)
        return np.asarray(data[key], dtype=np.float64)[:, ::stride].ravel()

    phase = samples("phase_angle_deg")
    every = f"every {stride}th sample" if stride > 1 else "all samples"
    for ax, name, xlabel, what in (
        (axes[1, 0], "elevation_deg", "satellite altitude above horizon [deg]", "altitude"),
        (axes[1, 1], "range_km", "range [km]", "range"),
    ):
        other = samples(name)
        letter = "c" if name == "elevation_deg" else "d"
        title = f"({letter}) phase angle vs {what} ({every}: {min(phase.size, other.size):,})"
        if phase.size and phase.size == other.size:
            _heat_map(fig, ax, other, phase, xlabel, title)
        else:
            _heat_map(fig, ax, np.empty(0), np.empty(0), xlabel, title)
    config = data.get("config")
    heading = f"rsolc dataset: {n} curves"
    if config is not None and hasattr(config, "n_samples"):
        heading += f" × {config.n_samples} samples, seed {getattr(config, 'seed', '?')}"
    fig.suptitle(heading, fontsize=11)
    fig.tight_layout()
    return save_figure(fig, path)
