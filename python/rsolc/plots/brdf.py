"""BRDF figures: the Beard–Maxwell lobe over viewing directions (Fig. 6) and the
spread of repeated fits (Fig. 5)."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from rsolc.errors import InputError
from rsolc.plots.common import _pyplot, save_figure

if TYPE_CHECKING:
    from rsolc.fit.brdf import FitResult
    from rsolc.reflectance.materials import BeardMaxwell
    from rsolc.reflectance.measurements import BrdfMeasurements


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

    from rsolc.fit.brdf import best_run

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
