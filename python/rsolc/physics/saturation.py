"""``saturation``: per-pixel full well, non-linearity and ADC clipping (noise stage).

The paper's Eq. 27 clamps the whole streak's signal at the ADC's full scale.
Physically the brightest pixel of the image saturates first. The image is a
Gaussian seeing spot (FWHM = the engine's spot width √m0, px) smeared along
a trail of L = (m − m0)/√m0 px (Eq. 22–23), centred on a pixel; a pixel at
(x, y) from the centre (x across, y along the trail) expects

    N(x, y) = S P_x(x) P_y(y) + B,
    P_x(x) = Φ((x + ½)/σ) − Φ((x − ½)/σ),
    P_y(y) = (1/L) ∫_{−L/2}^{L/2} [Φ((y + ½ − s)/σ) − Φ((y − ½ − s)/σ)] ds,

with S = q_so t the source's electrons and B the sky and dark electrons per
pixel. Each pixel responds g(N): linear up to the onset N_on = f N_well, then
compressed smoothly toward the full well,

    g(N) = N_on + (N_well − N_on) (1 − exp(−(N − N_on)/(N_well − N_on))),

(value and slope continuous; f = 1 is a hard clip), and its ADC clips at
full scale. The transect's mean loses Σ (N − g(N)) over its pixels and its
variance the shot noise the compressed pixels no longer show,
Σ (1 − g'(N)²) N. The transect is then read out pixel by pixel: the sum is
no longer clamped at one pixel's full scale (Eq. 27's clamp is replaced),
docs/physics.md §17.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
from numpy.typing import ArrayLike, NDArray
from scipy.special import erf

from rsolc.physics.registry import Effect, Parameter, Signature, Strength, register

F64 = NDArray[np.float64]

#: FWHM of a Gaussian in units of its sigma.
FWHM_PER_SIGMA = 2.0 * math.sqrt(2.0 * math.log(2.0))
#: Pixels beyond this many sigma from the trail hold nothing worth counting.
REACH_SIGMA = 5.0
#: Longest stretch of trail pixels evaluated one by one (beyond: a plateau).
MAX_ALONG = 128


def _phi(u: F64) -> F64:
    return np.asarray(0.5 * (1.0 + erf(u / math.sqrt(2.0))))


def _int_phi(u: F64) -> F64:
    """∫ Φ(u) du = u Φ(u) + φ(u)."""
    return np.asarray(u * _phi(u) + np.exp(-0.5 * u * u) / math.sqrt(2.0 * math.pi))


def pixel_fraction_across(x: ArrayLike, sigma: ArrayLike) -> F64:
    """P_x: share of a Gaussian line spread of width sigma (px) in the pixel at x."""
    xa, s = np.asarray(x, dtype=np.float64), np.asarray(sigma, dtype=np.float64)
    return np.asarray(_phi((xa + 0.5) / s) - _phi((xa - 0.5) / s))


def pixel_fraction_along(y: ArrayLike, sigma: ArrayLike, trail_px: ArrayLike) -> F64:
    """P_y: share of a trail of length L (px), smeared by sigma, in the pixel at y."""
    ya, s = np.asarray(y, dtype=np.float64), np.asarray(sigma, dtype=np.float64)
    length = np.asarray(trail_px, dtype=np.float64)
    short = length < 1e-6 * s
    safe = np.where(short, 1.0, length)

    def box(edge: F64) -> F64:  # (1/L) ∫ Φ((edge - s')/σ) ds' over the trail
        return np.asarray(
            s * (_int_phi((edge + 0.5 * safe) / s) - _int_phi((edge - 0.5 * safe) / s)) / safe
        )

    trail = box(ya + 0.5) - box(ya - 0.5)
    return np.asarray(np.where(short, pixel_fraction_across(ya, s), trail))


def peak_pixel_fraction(fwhm_px: ArrayLike, trail_px: ArrayLike = 0.0) -> F64:
    """Share of the source's electrons in the brightest (centre) pixel."""
    sigma = np.asarray(fwhm_px, dtype=np.float64) / FWHM_PER_SIGMA
    return np.asarray(
        pixel_fraction_across(0.0, sigma) * pixel_fraction_along(0.0, sigma, trail_px)
    )


def pixel_response(electrons: ArrayLike, full_well_e: float, onset: float) -> tuple[F64, F64]:
    """g(N) and g'(N) of the non-linear, saturating pixel (before the ADC)."""
    n = np.asarray(electrons, dtype=np.float64)
    n_on = onset * full_well_e
    span = full_well_e - n_on
    if span <= 0.0:
        return np.minimum(n, full_well_e), (n < full_well_e).astype(np.float64)
    excess = np.maximum(n - n_on, 0.0)
    decay = np.exp(-excess / span)
    g = np.where(n > n_on, n_on + span * (1.0 - decay), n)
    slope = np.where(n > n_on, decay, 1.0)
    return np.asarray(g), np.asarray(slope)


def transect_loss(
    source_e: F64,
    background_e: F64,
    fwhm_px: F64,
    trail_px: F64,
    transect_px: float,
    full_well_e: float,
    onset: float,
    adc_full_scale_e: float,
) -> tuple[F64, F64]:
    """Electrons lost from the transect's mean, and shot-noise variance lost, per sample
    (1-D arrays of the samples whose peak pixel passes the onset)."""
    sigma = fwhm_px / FWHM_PER_SIGMA
    half = math.floor(0.5 * transect_px)
    xs = np.arange(-half, half + 1, dtype=np.float64)  # the transect's columns
    p_x = pixel_fraction_across(xs[None, :], sigma[:, None])  # (n, X)
    # Along the trail: pixels one by one near the centre, the rest a plateau.
    reach = np.ceil(0.5 * trail_px + REACH_SIGMA * sigma + 1.0)
    k_max = int(min(max(float(reach.max()), 1.0), MAX_ALONG))
    ys = np.arange(-k_max, k_max + 1, dtype=np.float64)
    p_y = pixel_fraction_along(ys[None, :], sigma[:, None], trail_px[:, None])  # (n, Y)
    inside = np.abs(ys)[None, :] <= reach[:, None]
    # Pixels of a long trail beyond the window: each like the window's
    # outermost ones (the trail's plateau; its tapered ends are left out).
    extra = np.maximum(np.floor(0.5 * trail_px) - k_max, 0.0)
    n_pix = (
        source_e[:, None, None] * p_x[:, :, None] * p_y[:, None, :] + background_e[:, None, None]
    )
    g, slope = pixel_response(n_pix, full_well_e, onset)
    g = np.minimum(g, adc_full_scale_e)
    slope = np.where(g >= adc_full_scale_e, 0.0, slope)
    lost = np.where(inside[:, None, :], n_pix - g, 0.0)
    lost_var = np.where(inside[:, None, :], (1.0 - slope**2) * n_pix, 0.0)
    edge = (lost[:, :, 0] + lost[:, :, -1]) * 0.5
    edge_var = (lost_var[:, :, 0] + lost_var[:, :, -1]) * 0.5
    loss = lost.sum(axis=(1, 2)) + extra * 2.0 * edge.sum(axis=1)
    loss_var = lost_var.sum(axis=(1, 2)) + extra * 2.0 * edge_var.sum(axis=1)
    return loss, loss_var


def _hook(signal: object, ctx: object) -> object:
    from rsolc.pipeline import Signal, StageContext

    assert isinstance(signal, Signal) and isinstance(ctx, StageContext)
    tel = ctx.telescope
    full_well, onset = ctx.params["full_well_e"], ctx.params["onset_fraction"]
    t = tel.integration_time_s
    width = np.sqrt(signal.m0)  # the engine's spot width, px (Eq. 22)
    trail = (signal.m - signal.m0) / np.where(width > 0, width, 1.0)
    source = signal.q_so * t
    background = (signal.q_sky + tel.dark_current_e_s) * t
    adc_scale = tel.full_well_e * (2.0**tel.adc_bits - 1.0) / 2.0**tel.adc_bits
    peak = source * peak_pixel_fraction(width, trail) + background
    hot = (peak > min(onset * full_well, adc_scale)) & (width > 0)
    mean, variance = signal.mean.copy(), signal.variance.copy()
    if np.any(hot):
        loss, loss_var = transect_loss(
            source[hot],
            background[hot],
            width[hot],
            trail[hot],
            tel.transect_width_px,
            full_well,
            onset,
            adc_scale,
        )
        mean[hot] = np.maximum(mean[hot] - loss, 0.0)
        variance[hot] = np.maximum(variance[hot] - loss_var, 0.0)
    return dataclasses.replace(
        signal, mean=mean, variance=variance, readout_pixels=np.maximum(signal.m_dl, 1.0)
    )


SATURATION = register(
    Effect(
        name="saturation",
        stage="noise",
        hook=_hook,
        parameters=(
            Parameter(
                "full_well_e",
                default=30000.0,
                lower=1000.0,
                upper=1.0e6,
                unit="e-",
                free=True,
                doc="full-well depth of one pixel",
            ),
            Parameter(
                "onset_fraction",
                default=0.33,
                lower=0.05,
                upper=1.0,
                unit="",
                free=True,
                doc="share of the full well where the pixel turns non-linear (1 = hard clip)",
            ),
        ),
        doc=(
            "Per-pixel full well: the brightest pixels of the seeing- and motion-spread "
            "image turn non-linear and saturate first; the transect is read out pixel by "
            "pixel (replaces Eq. 27's clamp on the whole streak)."
        ),
        signature=Signature(
            "flattened peaks: the brightest samples fall short, variance shrinks there",
            (("brightness", "mean"), ("brightness", "variance")),
        ),
        strengths=(
            Strength("full_well_e", 5_000.0, 50_000.0, "CMOS/CCD pixel full wells"),
            Strength("onset_fraction", 0.2, 0.5, "non-linearity onset of CMOS/CCD pixels"),
        ),
    )
)
