"""The noise stage: a noisy draw of the signal and its digitisation (Eq. 25–27),
and what every fit compares a recording with — the counts' expectation,
variance and full scale under that digitisation.

The draw is keyed by (seed, curve index) and the sample's position
(docs/physics.md §6), so the same key gives the same counts whatever the
batching; ``first_curve_index`` is the key of row 0 of a (C, T) batch.

The expectation (docs/physics.md §20): Eq. 27 scales the signal by the gain
k = 2^b / N_well DN per electron and floors it, so a count stands for a signal
in [c, c + 1): at a photometric gain g its expectation is g μ − ½ (μ the
signal in DN) and its variance g² σ² + 1/12 (σ² the signal's in DN², the
1/12 DN² the floor's own); counts are clamped to [0, 2^b − 1].
"""

from __future__ import annotations

import math
from dataclasses import replace

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc import _core
from rsolc.radiometry.profiles import Telescope


def digital_counts(
    mean: ArrayLike,
    variance: ArrayLike,
    telescope: Telescope,
    *,
    seed: int,
    first_curve_index: int = 0,
    threads: int = 0,
) -> tuple[NDArray[np.float64], NDArray[np.int64]]:
    """Noisy signal (e-) and digital counts for expected electrons and variance.

    Parameters
    ----------
    mean, variance : array_like, shape (T,) or (C, T)
        Expected signal mu and noise variance sigma^2 (Eq. 26), e- and e-^2.
    telescope : Telescope
        Full well and ADC depth (Eq. 27).
    seed, first_curve_index : int
        The noise key of the first row.
    threads : int
        Engine threads; 0 = all cores (or RSOLC_NUM_THREADS).
    """
    return _core.digital_counts(
        np.ascontiguousarray(mean, dtype=np.float64),
        np.ascontiguousarray(variance, dtype=np.float64),
        seed,
        first_curve_index,
        telescope.full_well_e,
        telescope.adc_bits,
        threads,
    )


#: Eq. 27 floors the scaled signal, so a count's expectation is the signal in
#: DN less half a count (σ ≫ 1 DN).
FLOOR_OFFSET_DN = 0.5
#: The variance the floor adds, DN² (a uniform rounding error).
QUANTISATION_VARIANCE_DN2 = 1.0 / 12.0


def dn_per_electron(telescope: Telescope) -> float:
    """Eq. 27's gain, DN per electron."""
    return float(2.0**telescope.adc_bits / telescope.full_well_e)


def full_scale_dn(telescope: Telescope) -> float:
    """The ADC's largest count, 2^b − 1."""
    return float(2**telescope.adc_bits - 1)


def readout_telescope(
    telescope: Telescope, readout_pixels: NDArray[np.float64] | None
) -> Telescope:
    """The ADC as Eq. 27 (same gain) with its clamp widened to the transect's
    pixels where an effect reads them out one by one (``readout_pixels``, the
    saturation effect's): b + k bits and 2^k full wells, k = ⌈log₂ max pixels⌉."""
    if readout_pixels is None:
        return telescope
    k = max(0, math.ceil(math.log2(max(float(np.max(readout_pixels)), 1.0))))
    k = min(k, 32 - telescope.adc_bits)
    return replace(
        telescope, full_well_e=telescope.full_well_e * 2.0**k, adc_bits=telescope.adc_bits + k
    )


def unit_gain_counts(
    mean_e: NDArray[np.float64], variance_e: NDArray[np.float64], telescope: Telescope
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """The signal μ in DN and the count's variance in DN² (the floor's 1/12
    included) at unit photometric gain, from the signal and its variance in e⁻."""
    k = dn_per_electron(telescope)
    return mean_e * k, variance_e * k * k + QUANTISATION_VARIANCE_DN2


def counts_expectation(
    mu_dn: NDArray[np.float64], var_dn: NDArray[np.float64], gain: NDArray[np.float64] | float
) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    """A count's expectation g μ − ½ (DN) and variance g² (V − 1/12) + 1/12 (DN²) at
    photometric gain ``gain``, from the unit-gain μ and V of :func:`unit_gain_counts`
    (the floor's 1/12 does not scale with the gain)."""
    model = gain * mu_dn - FLOOR_OFFSET_DN
    variance = gain * gain * (var_dn - QUANTISATION_VARIANCE_DN2) + QUANTISATION_VARIANCE_DN2
    return model, variance
