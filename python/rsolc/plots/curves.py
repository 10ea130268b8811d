"""Light-curve figures: one recording or dataset curve (Figs. 7–10)."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from rsolc.fileio import check_plot_suffix
from rsolc.plots.common import _pyplot, save_figure

if TYPE_CHECKING:
    from rsolc.recordings.model import Recording

# --------------------------------------------------------------------------- light curves


def _finite_or_nan(values: np.ndarray) -> np.ndarray:
    v = np.asarray(values, dtype=np.float64)
    return np.where(np.isfinite(v), v, np.nan)


def _curve_title(rec: Recording, title: str) -> str:
    """The given title and a line with class, maneuver kind, omega0, peak SNR and
    the optional physics the curve was simulated with."""
    meta = rec.meta
    parts: list[str] = []
    if meta.get("track") is not None:
        who = meta.get("satellite") or (
            f"MMT satellite {meta['mmt_sat_id']}" if meta.get("mmt_sat_id") else ""
        )
        parts.append(f"{who} track {meta['track']}".strip())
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
    effects = meta.get("effects")
    if isinstance(effects, list) and effects:
        names = [str(e.get("name")) for e in effects if isinstance(e, Mapping)]
        parts.append(f"physics: {', '.join(names)}")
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
        A :class:`~rsolc.recordings.Recording` (from ``read_recording`` or
        ``dataset_curve``) or a mapping with ``time_s``, ``counts``, the
        series and ``meta`` (see :func:`rsolc.recordings.as_recording`).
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
    from rsolc.recordings.model import as_recording

    check_plot_suffix(path)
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
    from_mag = rec.meta.get("counts_from") == "magnitude"
    what = "relative flux, 10^(−0.4 (m − 25))" if from_mag else "digital counts [ADU]"
    handles = top.plot(
        t, rec.counts, ".", ms=2.5, color="C0", label=what.split(" [")[0], linestyle="none"
    )
    top.set_ylabel(what)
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
        bottom.grid(alpha=0.3)
        if areas:
            bottom.set_ylabel("visible-illuminated area [m$^2$]")
            bottom.set_ylim(bottom=0.0)
        if has_mag and mag is not None:
            twin = bottom.twinx() if areas else bottom  # observed: no areas to share with
            kind = "observed" if from_mag else "apparent"
            handles += twin.plot(t, mag, "--", color="red", lw=1.3, label=f"{kind} magnitude")
            lo, hi = float(np.nanmin(mag)), float(np.nanmax(mag))
            pad = max(0.05 * (hi - lo), 0.1)
            twin.set_ylim(hi + pad, lo - pad)  # inverted: brighter up
            twin.set_ylabel(f"{kind} magnitude (brighter up)", color="red")
            twin.tick_params(axis="y", colors="red")
        bottom.legend(handles=handles, loc="upper left", fontsize=8, framealpha=0.85)
    axes[-1, 0].set_xlabel(_time_label(rec))
    axes[-1, 0].set_xlim(float(t[0]), float(t[-1]) if t.size > 1 else float(t[0]) + 1.0)
    heading = _curve_title(rec, title)
    if heading:
        top.set_title(heading, fontsize=10)
    fig.tight_layout()
    return save_figure(fig, path)
