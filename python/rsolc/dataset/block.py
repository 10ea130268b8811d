"""One block of a dataset: curves ``first .. first + count - 1`` through the pipeline.

The draws of each curve (rsolc.dataset.draws) give its pass window and
attitude; the pass catalogue gives the geometry, interpolated to the curve's
sample times; rsolc.pipeline composes the stages; this module lays the result
out as the dataset's arrays (docs/formats.md).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.attitude.models import FixedAxisAttitude
from rsolc.dataset.draws import (
    CurveDraw,
    PassSource,
    SimulationConfig,
    Windows,
    draw_curve,
    usable_passes,
)
from rsolc.geometry.frames import unit_rows
from rsolc.geometry.track import pass_geometry as pass_geometry  # re-exported (bench)
from rsolc.pipeline import Geometry, LightCurves, geometry_row, simulate_curves, stack_curves
from rsolc.radiometry.profiles import Site, Telescope
from rsolc.reflectance.satellite import SatelliteModel
from rsolc.rng import generator
from rsolc.vocabulary import GEOMETRY_SERIES

F64 = NDArray[np.float64]


def _window(arrays: dict[str, Any], t0: float, times: F64) -> dict[str, F64]:
    """Pass geometry interpolated to the curve's sample times (1 Hz -> 10 Hz)."""
    t = np.asarray(arrays["t_unix"], dtype=np.float64)
    at = t0 + times
    out: dict[str, F64] = {}
    for key in ("sun", "observer", "position_km"):
        v = np.asarray(arrays[key], dtype=np.float64)
        w = np.column_stack([np.interp(at, t, v[:, c]) for c in range(3)])
        # Linear between 1 Hz samples: <= 1 m off the orbit's arc in LEO.
        out[key] = w if key == "position_km" else unit_rows(w)
    for key in (*GEOMETRY_SERIES, "sun_distance_km"):
        out[key] = np.interp(at, t, np.asarray(arrays[key], dtype=np.float64))
    out["t_unix"] = at
    return out


def count_magnitude_peaks(magnitude: F64, prominence_mag: float = 0.5) -> int:
    """Brightness peaks (minima of the magnitude) standing out by at least
    ``prominence_mag`` magnitudes: Fig. 13b's "number of peaks"."""
    from scipy.signal import find_peaks

    finite = np.isfinite(magnitude)
    if not finite.any():
        return 0
    # Samples that reflect nothing count as the faintest seen.
    m = np.where(finite, magnitude, magnitude[finite].max())
    peaks, _ = find_peaks(-m, prominence=prominence_mag)
    return int(peaks.size)


def simulate_block(
    first: int,
    count: int,
    cfg: SimulationConfig,
    catalog: PassSource,
    model: SatelliteModel,
    telescope: Telescope,
    site: Site,
    *,
    threads: int = 0,
    usable: Windows | None = None,
) -> dict[str, Any]:
    """Curves ``first .. first + count - 1``: counts, labels, metadata, series.

    Returns a dict of arrays with a leading curve axis: ``counts`` (C, T)
    int32, ``labels`` (C,), ``meta/*`` (C,) or (C, 3) / (C, 3, 3), and
    ``series/*`` (C, T) float32 (plus ``series/area_<material>``).
    """
    windows = usable if usable is not None else usable_passes(catalog, cfg.duration_s)
    n_t = cfg.n_samples
    times = np.arange(n_t, dtype=np.float64) / cfg.rate_hz
    draws = [draw_curve(first + c, cfg, windows) for c in range(count)]
    sun = np.empty((count, n_t, 3))
    obs = np.empty((count, n_t, 3))
    pos = np.empty((count, n_t, 3))
    geo: dict[str, F64] = {
        k: np.empty((count, n_t)) for k in (*GEOMETRY_SERIES, "sun_distance_km", "t_unix")
    }
    epochs = getattr(catalog, "tle_epoch_unix", None)
    if epochs is not None:
        draws = [dataclasses.replace(d, tle_epoch_unix=float(epochs[d.pass_id])) for d in draws]
    for c, d in enumerate(draws):
        arrays = catalog.pass_arrays(d.pass_id)
        w = _window(arrays, float(arrays["t_unix"][0]) + d.offset_s, times)
        sun[c], obs[c], pos[c] = w["sun"], w["observer"], w["position_km"]
        for k in geo:
            geo[k][c] = w[k]
    geometry = pass_geometry(times, sun, obs, pos, geo)
    attitudes = [FixedAxisAttitude(d.maneuver, d.axis, d.initial) for d in draws]
    lc, drawn = _run_pipeline(cfg, model, telescope, site, geometry, attitudes, first, threads)
    out: dict[str, Any] = {
        "counts": lc.counts.astype(np.int32),
        "labels": np.array([d.label for d in draws], dtype=np.int8),
        "series/electrons": lc.signal.mean,
        "series/variance": lc.signal.variance,
        "series/snr": lc.signal.snr,
        "series/magnitude": lc.magnitude,
    }
    for k in GEOMETRY_SERIES:
        out[f"series/{k}"] = geo[k]
    for m_i, name in enumerate(model.materials.names):
        out[f"series/area_{name}"] = lc.reflection.material_area[:, :, m_i]
    for k in list(out):
        if k.startswith("series/"):
            out[k] = out[k].astype(np.float32)
    out.update(_metadata(draws, geo, lc.signal.snr, lc.magnitude))
    out.update(drawn)
    return out


def _run_pipeline(
    cfg: SimulationConfig,
    model: SatelliteModel,
    telescope: Telescope,
    site: Site,
    geometry: Geometry,
    attitudes: list[FixedAxisAttitude],
    first: int,
    threads: int,
) -> tuple[LightCurves, dict[str, F64]]:
    """The pipeline over the block; effects with parameters drawn per curve run
    curve by curve, each with its own draw (returned as ``meta/effect_*``)."""
    if not any(e.draws for e in cfg.effects):
        lc = simulate_curves(
            model,
            telescope,
            site,
            geometry,
            attitudes,
            seed=cfg.seed,
            first_curve_index=first,
            effects=cfg.effects,
            threads=threads,
        )
        return lc, {}
    n_c = geometry.shape[0]
    drawn = {f"meta/effect_{e.name}_{k}": np.empty(n_c) for e in cfg.effects for k, _, _ in e.draws}
    parts: list[LightCurves] = []
    for c in range(n_c):
        rng = generator(cfg.seed, first + c, "effects")
        settings = tuple(e.drawn(rng) for e in cfg.effects)
        for e, s in zip(cfg.effects, settings, strict=True):
            for k, _, _ in e.draws:
                drawn[f"meta/effect_{e.name}_{k}"][c] = s.values[k]
        parts.append(
            simulate_curves(
                model,
                telescope,
                site,
                geometry_row(geometry, c),
                [attitudes[c]],
                seed=cfg.seed,
                first_curve_index=first + c,
                effects=settings,
                threads=threads,
            )
        )
    return stack_curves(parts), drawn


def _metadata(
    draws: Sequence[CurveDraw], geo: dict[str, F64], snr: F64, magnitude: F64
) -> dict[str, Any]:
    m = [d.maneuver for d in draws]
    return {
        "meta/curve_index": np.array([d.index for d in draws], dtype=np.int64),
        "meta/kind": np.array([x.kind for x in m], dtype=object),
        "meta/omega0_deg_s": np.array([x.omega0_deg_s for x in m]),
        "meta/half_life_s": np.array([x.half_life_s for x in m]),
        "meta/period_s": np.array([x.period_s for x in m]),
        "meta/alpha_deg_s2": np.array([x.alpha_deg_s2 for x in m]),
        "meta/axis": np.stack([d.axis for d in draws]),
        "meta/initial_orientation": np.stack([d.initial for d in draws]),
        "meta/pass_id": np.array([d.pass_id for d in draws], dtype=np.int64),
        "meta/window_offset_s": np.array([d.offset_s for d in draws]),
        "meta/t0_unix": geo["t_unix"][:, 0].copy(),
        "meta/tle_epoch_unix": np.array([d.tle_epoch_unix for d in draws]),
        "meta/peak_snr": snr.max(axis=1),
        "meta/n_magnitude_peaks": np.array(
            [count_magnitude_peaks(row) for row in magnitude], dtype=np.int32
        ),
        "meta/min_elevation_deg": geo["elevation_deg"].min(axis=1),
        "meta/max_elevation_deg": geo["elevation_deg"].max(axis=1),
    }
