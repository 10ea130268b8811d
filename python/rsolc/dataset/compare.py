"""One dataset curve simulated with and without optional physics (``rsolc plot effect``)."""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.dataset.block import simulate_block
from rsolc.dataset.draws import SimulationConfig
from rsolc.errors import InputError
from rsolc.physics.registry import EffectSetting
from rsolc.vocabulary import CLASS_NAMES

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class EffectComparison:
    """Expected signal of one curve under two physics settings.

    Attributes
    ----------
    time_s : ndarray (T,)
    mean_without, mean_with : ndarray (T,)
        Expected electrons μ (Eq. 26) without and with the effects.
    sigma_without : ndarray (T,)
        Noise σ without them (what a fit without the effect would assume).
    counts_without, counts_with : ndarray (T,)
        The digital counts of each (the same noise key).
    meta : dict
        The curve's class, maneuver kind, ω0 and peak SNR (without the effects).
    effects : tuple of EffectSetting
        What was switched on.
    """

    time_s: F64
    mean_without: F64
    mean_with: F64
    sigma_without: F64
    counts_without: NDArray[np.int64]
    counts_with: NDArray[np.int64]
    meta: dict[str, Any]
    effects: tuple[EffectSetting, ...]

    @property
    def normalised_difference(self) -> F64:
        """(μ_with − μ_without)/σ_without per sample."""
        sigma = np.where(self.sigma_without > 0, self.sigma_without, np.nan)
        return np.asarray((self.mean_with - self.mean_without) / sigma)

    @property
    def max_abs_normalised_difference(self) -> float:
        """The largest |μ_with − μ_without|/σ_without."""
        d = self.normalised_difference
        return float(np.nanmax(np.abs(d))) if np.isfinite(d).any() else 0.0

    @property
    def delta_chi2(self) -> float:
        """Σ ((μ_with − μ_without)/σ)²: how far a fit without the effects would be off."""
        d = self.normalised_difference
        return float(np.nansum(d * d))


def compare_effects(
    index: int,
    cfg: SimulationConfig,
    state: dict[str, Any],
    effects: Sequence[EffectSetting],
) -> EffectComparison:
    """Curve ``index`` of the configuration ``cfg`` (the job ``state`` of
    rsolc.dataset.jobs) without and with ``effects`` added to ``cfg.effects``."""
    if not effects:
        raise InputError("name the effects to compare (e.g. --physics earthshine)")
    if any(e.draws for e in effects):
        raise InputError("give fixed values to compare (LO..HI draws are for datasets)")
    args = (state["catalog"], state["model"], state["telescope"], state["site"])
    plain = simulate_block(index, 1, cfg, *args)
    added = dataclasses.replace(cfg, effects=(*cfg.effects, *effects))
    with_fx = simulate_block(index, 1, added, *args)
    meta = {
        "class": CLASS_NAMES[int(plain["labels"][0])],
        "maneuver": {
            "kind": str(plain["meta/kind"][0]),
            "omega0_deg_s": float(plain["meta/omega0_deg_s"][0]),
        },
        "peak_snr": float(plain["meta/peak_snr"][0]),
        "curve_index": index,
    }
    return EffectComparison(
        time_s=np.arange(cfg.n_samples) / cfg.rate_hz,
        mean_without=plain["series/electrons"][0].astype(np.float64),
        mean_with=with_fx["series/electrons"][0].astype(np.float64),
        sigma_without=np.sqrt(plain["series/variance"][0].astype(np.float64)),
        counts_without=plain["counts"][0].astype(np.int64),
        counts_with=with_fx["counts"][0].astype(np.int64),
        meta=meta,
        effects=tuple(effects),
    )
