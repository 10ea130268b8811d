"""Turning recorded or simulated curves into network inputs.

The preprocessing travels with every model (its ``*.json`` sidecar), so
that ``classify`` prepares a recording exactly as training prepared the
dataset: resampling to the model's cadence and length, per-curve
normalisation, gaps (NaN samples, as when the SNR drops below 1) filled by
linear interpolation and, for networks that take it, flagged in a mask
channel. Training adds random gaps, so the networks have seen them.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import asdict, dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError

if TYPE_CHECKING:
    from rsolc.dataset.store import Dataset

F64 = NDArray[np.float64]

#: Input channels a network may take, and how each is scaled.
CHANNELS = ("counts", "mask", "elevation", "log_range", "phase_angle", "log_snr")
_SOURCES = {
    "elevation": "elevation_deg",
    "log_range": "range_km",
    "phase_angle": "phase_angle_deg",
    "log_snr": "snr",
}


@dataclass(frozen=True)
class Preprocessing:
    """How curves become an input array of shape (N, length, len(channels))."""

    length: int = 1200
    rate_hz: float = 10.0
    channels: tuple[str, ...] = ("counts",)
    gap_fraction_train: float = 0.2  # largest share of samples dropped in training gaps
    min_samples: int = 100  # fewer observed samples than this is refused

    def __post_init__(self) -> None:
        bad = [c for c in self.channels if c not in CHANNELS]
        if bad or not self.channels or self.channels[0] != "counts":
            raise InputError(
                f"channels must start with 'counts' and come from {CHANNELS}, got {self.channels}"
            )

    @property
    def ancillary(self) -> tuple[str, ...]:
        """Channels computed from the geometry (not counts or mask)."""
        return tuple(c for c in self.channels if c in _SOURCES)

    def dataset_series(
        self, data: Dataset, idx: NDArray[np.int64] | slice = slice(None)
    ) -> dict[str, F64]:
        """The per-sample series of curves ``idx`` of a dataset that the
        ancillary channels are computed from (``prepare``'s ``series``)."""
        return {
            _SOURCES[c]: np.asarray(data.series(_SOURCES[c])[idx], dtype=np.float64)
            for c in self.ancillary
        }

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        d = asdict(self)
        d["channels"] = list(self.channels)
        return d

    @classmethod
    def from_dict(cls, d: Mapping[str, Any]) -> Preprocessing:
        """Inverse of :meth:`as_dict`."""
        d = dict(d)
        d["channels"] = tuple(d["channels"])
        return cls(**d)


def _fill_gaps(x: F64) -> tuple[F64, F64]:
    """Linear interpolation over NaN runs of each row; returns (filled, mask)."""
    mask = np.isfinite(x).astype(np.float64)
    out = x.copy()
    idx = np.arange(x.shape[1])
    for i in range(x.shape[0]):
        ok = mask[i] > 0
        if ok.all():
            continue
        out[i, ~ok] = np.interp(idx[~ok], idx[ok], x[i, ok]) if ok.any() else 0.0
    return out, mask


def normalise_counts(counts: F64) -> F64:
    """Per-curve standardisation over the observed samples: (x - mean)/std,
    so a model sees the shape of a light curve, not its brightness."""
    mean = np.nanmean(counts, axis=1, keepdims=True)
    std = np.nanstd(counts, axis=1, keepdims=True)
    return np.asarray((counts - mean) / np.where(std > 0, std, 1.0), dtype=np.float64)


def _ancillary(name: str, values: F64) -> F64:
    if name == "elevation":
        return values / 90.0
    if name == "log_range":
        return np.log(np.maximum(values, 1.0) / 1000.0)
    if name == "phase_angle":
        return values / 180.0
    if name == "log_snr":
        return np.log1p(np.maximum(values, 0.0)) / 4.0
    raise InputError(f"unknown channel {name!r}")


def prepare(
    counts: F64,
    pre: Preprocessing,
    series: Mapping[str, F64] | None = None,
) -> NDArray[np.float32]:
    """Network input (N, length, C) from counts (N, length) with NaN gaps and,
    for ancillary channels, the per-sample series (same shape)."""
    counts = np.asarray(counts, dtype=np.float64)
    if counts.ndim != 2 or counts.shape[1] != pre.length:
        raise InputError(f"counts must have shape (N, {pre.length}), got {counts.shape}")
    observed = np.isfinite(counts).sum(axis=1)
    if np.any(observed < pre.min_samples):
        i = int(np.argmin(observed))
        raise InputError(
            f"curve {i} has {int(observed[i])} observed samples; the model "
            f"needs at least {pre.min_samples}"
        )
    z, mask = _fill_gaps(normalise_counts(counts))
    planes = [z]
    for name in pre.channels[1:]:
        if name == "mask":
            planes.append(mask)
            continue
        source = _SOURCES[name]
        if series is None or source not in series:
            raise InputError(
                f"the model needs the per-sample column {source!r} "
                "(an ECSV recording written by rsolc simulate has it)"
            )
        v, _ = _fill_gaps(np.asarray(series[source], dtype=np.float64).reshape(counts.shape))
        planes.append(_ancillary(name, v))
    return np.stack(planes, axis=-1).astype(np.float32)


def random_gaps(
    counts: F64, rng: np.random.Generator, max_fraction: float, *, exact: bool = False
) -> F64:
    """A copy of ``counts`` with random gaps: per curve, up to ``max_fraction``
    (exactly that share with ``exact``) of the samples removed in 1–5 runs at
    random places (set to NaN; runs may overlap, so "up to")."""
    out = np.array(counts, dtype=np.float64, copy=True)
    n, t = out.shape
    for i in range(n):
        total = int((max_fraction if exact else rng.uniform(0.0, max_fraction)) * t)
        runs = int(rng.integers(1, 6))
        cuts = np.sort(rng.integers(0, total + 1, runs - 1))
        for length in np.diff(np.concatenate([[0], cuts, [total]])):
            if length > 0:
                start = int(rng.integers(0, t - length + 1))
                out[i, start : start + length] = np.nan
    return out


#: Shortest recording a model classifies, seconds (shorter holds too little
#: of a slow rotation; the counts network is trained down to it).
MIN_WINDOW_S = 20.0


def cut_windows(values: F64, starts: NDArray[np.integer[Any]], keep: int) -> F64:
    """Rows cut to ``keep`` samples from ``starts`` (one per row), moved to the
    start; the rest a gap (NaN), as :func:`resample` leaves a short recording."""
    out = np.full(values.shape, np.nan)
    for i, s in enumerate(starts):
        out[i, :keep] = values[i, int(s) : int(s) + keep]
    return out


def random_crops(
    counts: F64,
    rng: np.random.Generator,
    rate_hz: float,
    series: Mapping[str, F64] | None = None,
    *,
    min_observed: int = 2,
) -> None:
    """Cut each curve (in place) to a random window of MIN_WINDOW_S to its full
    length (:func:`cut_windows`). ``series`` (same shape) are cut alike. A
    window holding fewer than ``min_observed`` observed samples is not cut."""
    n, t = counts.shape
    shortest = min(t, round(MIN_WINDOW_S * rate_hz))
    for i in range(n):
        keep = int(rng.integers(shortest, t + 1))
        start = np.array([int(rng.integers(0, t - keep + 1))])
        if np.isfinite(counts[i, start[0] : start[0] + keep]).sum() < min_observed:
            continue
        for a in (counts, *(series or {}).values()):
            a[i] = cut_windows(a[i : i + 1], start, keep)[0]


def resample(time_s: F64, values: F64, pre: Preprocessing, *, start: float | None = None) -> F64:
    """Values on the model's grid (length samples at rate_hz from ``start``,
    default the first sample), by linear interpolation (a recording with three
    or more samples per grid step: the mean of its samples in each grid cell,
    empty cells gaps). A grid point farther
    from the nearest observed sample than three quarters of the recording's
    cadence (at least half the model's step) is a gap (NaN): inside a
    recorded gap, between two samples of a hole in the times, or past the end.
    """
    t0 = float(time_s[0]) if start is None else float(start)
    grid = t0 + np.arange(pre.length) / pre.rate_hz
    ok = np.isfinite(values)
    if ok.sum() < 2:
        raise InputError("fewer than 2 observed samples")
    seen = time_s[ok]
    cadence = float(np.median(np.diff(time_s))) if time_s.size > 1 else 1.0 / pre.rate_hz
    if cadence <= (1.0 + 1e-6) / (3.0 * pre.rate_hz):
        # Three or more samples per grid step: the mean of the samples in each
        # grid cell (as a longer exposure would record), not one of them.
        edges = t0 + (np.arange(pre.length + 1) - 0.5) / pre.rate_hz
        cell = np.searchsorted(edges, seen, side="right") - 1
        inside = (cell >= 0) & (cell < pre.length)
        total = np.bincount(cell[inside], weights=values[ok][inside], minlength=pre.length)
        n = np.bincount(cell[inside], minlength=pre.length)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.asarray(np.where(n > 0, total / np.maximum(n, 1), np.nan), dtype=np.float64)
    out = np.interp(grid, seen, values[ok])
    reach = max(0.75 * cadence, 0.5 / pre.rate_hz) + 1e-9
    j = np.clip(np.searchsorted(seen, grid), 1, seen.size - 1)
    nearest = np.minimum(np.abs(grid - seen[j - 1]), np.abs(seen[j] - grid))
    out[nearest > reach] = np.nan
    return np.asarray(out, dtype=np.float64)


__all__ = [
    "CHANNELS",
    "MIN_WINDOW_S",
    "Preprocessing",
    "cut_windows",
    "normalise_counts",
    "prepare",
    "random_crops",
    "random_gaps",
    "resample",
]
