"""The noise stage: a noisy draw of the signal and its digitisation (Eq. 25–27).

The draw is keyed by (seed, curve index) and the sample's position
(docs/physics.md §6), so the same key gives the same counts whatever the
batching; ``first_curve_index`` is the key of row 0 of a (C, T) batch.
"""

from __future__ import annotations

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
