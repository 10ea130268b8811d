"""NumPy twin of the random numbers, noise and digitisation (Eq. 25–27)."""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc.reference._common import (
    _SM_GAMMA,
    _SM_MUL1,
    _SM_MUL2,
    _U64_MAX,
    FloatArray,
)


# --------------------------------------------------------------------------
# 6. Random numbers and digitisation (Eq. 25-27).
# --------------------------------------------------------------------------
def _as_u64(value: int, name: str) -> NDArray[np.uint64]:
    """Return a Python int in [0, 2^64) as a shape-(1,) uint64 array."""
    v = int(value)
    if not 0 <= v <= _U64_MAX:
        msg = f"{name} must lie in [0, 2**64), got {v}"
        raise ValueError(msg)
    return np.array([v], dtype=np.uint64)


def splitmix64(x: ArrayLike) -> NDArray[np.uint64]:
    """Apply the SplitMix64 mixer elementwise, modulo 2^64.

    Parameters
    ----------
    x : array_like of int
        Values in [0, 2^64).

    Returns
    -------
    ndarray of uint64, same shape as ``x``
        x += 0x9E3779B97F4A7C15; z = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EB; z ^ (z >> 31).
    """
    arr = np.asarray(x, dtype=np.uint64)
    shape = arr.shape
    # Arithmetic on (at least 1-d) arrays wraps silently; on scalars it warns.
    z = arr.reshape(-1) + _SM_GAMMA
    z = (z ^ (z >> np.uint64(30))) * _SM_MUL1
    z = (z ^ (z >> np.uint64(27))) * _SM_MUL2
    z = z ^ (z >> np.uint64(31))
    out: NDArray[np.uint64] = z.reshape(shape)
    return out


def rng_key(seed: int, curve_index: int) -> int:
    """Key of the counter-based generator of one curve.

    Parameters
    ----------
    seed, curve_index : int
        Values in [0, 2^64).

    Returns
    -------
    int
        key = mix(mix(seed) ^ curve_index).
    """
    key = splitmix64(splitmix64(_as_u64(seed, "seed")) ^ _as_u64(curve_index, "curve_index"))
    return int(key[0])


def rng_bits(seed: int, curve_index: int, counters: ArrayLike) -> NDArray[np.uint64]:
    """Raw 64-bit outputs bits(i) = mix(key ^ mix(i)).

    Parameters
    ----------
    seed, curve_index : int
        Generator key inputs, in [0, 2^64).
    counters : array_like of int
        Counters i, in [0, 2^64).

    Returns
    -------
    ndarray of uint64, same shape as ``counters``
    """
    key = _as_u64(rng_key(seed, curve_index), "key")
    mixed = splitmix64(counters)
    shape = mixed.shape
    out: NDArray[np.uint64] = splitmix64(mixed.reshape(-1) ^ key).reshape(shape)
    return out


def rng_uniform(seed: int, curve_index: int, counters: ArrayLike) -> FloatArray:
    """Uniform numbers u(i) = ((bits(i) >> 11) + 0.5) 2^-53.

    Parameters
    ----------
    seed, curve_index : int
        Generator key inputs, in [0, 2^64).
    counters : array_like of int
        Counters i, in [0, 2^64).

    Returns
    -------
    ndarray, same shape as ``counters``
        Values in (0, 1] (the sum rounds to 1.0 only for the very top
        53-bit value).
    """
    bits = rng_bits(seed, curve_index, counters)
    mantissa = (bits >> np.uint64(11)).astype(np.float64)
    out: FloatArray = (mantissa + 0.5) * 2.0**-53
    return out


def standard_normal(seed: int, curve_index: int, n: int) -> FloatArray:
    """Draw the standard normal numbers z_j of one curve (Box-Muller).

    Parameters
    ----------
    seed, curve_index : int
        Generator key inputs, in [0, 2^64).
    n : int
        Number of values.

    Returns
    -------
    ndarray, shape (n,)
        z_j = sqrt(-2 ln u(2j)) cos(2 pi u(2j+1)), j = 0 .. n-1.
    """
    count = int(n)
    if count < 0:
        msg = f"n must be >= 0, got {count}"
        raise ValueError(msg)
    u = rng_uniform(seed, curve_index, np.arange(2 * count, dtype=np.uint64))
    out: FloatArray = np.sqrt(-2.0 * np.log(u[0::2])) * np.cos(2.0 * math.pi * u[1::2])
    return out


def digital_counts(
    mean: ArrayLike,
    variance: ArrayLike,
    seed: int,
    curve_index: int,
    full_well_e: float,
    adc_bits: int,
) -> tuple[FloatArray, NDArray[np.int64]]:
    """Noisy signal and digital counts of one curve (Eq. 26-27).

    Parameters
    ----------
    mean, variance : array_like, shape (N,)
        Expected signal mu (e-) and its variance sigma^2 (e-^2) per sample.
    seed, curve_index : int
        Generator key inputs; sample j uses z_j of :func:`standard_normal`.
    full_well_e : float
        Full-well capacity N_well, e-.
    adc_bits : int
        ADC resolution b, bits.

    Returns
    -------
    signal_e : ndarray, shape (N,)
        s = mu + sigma z, e-.
    counts : ndarray of int64, shape (N,)
        DC = clamp(floor(s 2^b / N_well), 0, 2^b - 1).
    """
    mu = np.asarray(mean, dtype=np.float64)
    var = np.asarray(variance, dtype=np.float64)
    mu, var = np.broadcast_arrays(mu, var)
    if mu.ndim != 1:
        msg = f"mean and variance must be 1-d, got shape {mu.shape}"
        raise ValueError(msg)
    bits = int(adc_bits)
    if not 1 <= bits <= 53:  # 2^b - 1 exact in double
        msg = f"adc_bits must lie in [1, 53], got {bits}"
        raise ValueError(msg)
    well = float(full_well_e)
    if not (well > 0.0 and math.isfinite(well)):
        msg = f"full_well_e must be finite and > 0, got {well}"
        raise ValueError(msg)
    z = standard_normal(seed, curve_index, mu.shape[0])
    signal: FloatArray = mu + np.sqrt(var) * z
    levels = 2.0**bits
    scaled = np.floor(signal * levels / well)
    counts: NDArray[np.int64] = np.clip(scaled, 0.0, levels - 1.0).astype(np.int64)
    return signal, counts
