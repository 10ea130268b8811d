"""``time_offset``: a constant offset between the recorded time tags and the true times
(geometry stage).

A sample tagged t was taken at the true time t - offset_s (tags late by
offset_s). Geometry and attitude are evaluated at the true times: every
per-sample geometry series is interpolated to them (linearly, extended
linearly past the window's ends; unit vectors renormalised) and the attitude
stage gets the true times (docs/physics.md §13).
"""

from __future__ import annotations

import dataclasses

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.physics.registry import Effect, Parameter, Signature, Strength, register

F64 = NDArray[np.float64]


def shift_series(times_s: F64, values: F64, true_times_s: F64) -> F64:
    """``values`` (C, T) or (C, T, 3) sampled at ``times_s`` (T,), at ``true_times_s``
    (T,): linear interpolation, linear extension past either end."""
    t = np.asarray(times_s, dtype=np.float64)
    at = np.asarray(true_times_s, dtype=np.float64)
    # Index of the left neighbour of each new time, clipped so that the ends
    # extend the first and last intervals.
    k = np.clip(np.searchsorted(t, at, side="right") - 1, 0, t.size - 2)
    w = (at - t[k]) / (t[k + 1] - t[k])
    v = np.asarray(values, dtype=np.float64)
    if v.ndim == 3:
        w = w[:, None]
    # (1 - w) a + w b reproduces the samples exactly at w = 0 and w = 1.
    return np.ascontiguousarray(v[:, k] * (1.0 - w) + v[:, k + 1] * w)


def _unit(v: F64) -> F64:
    return np.ascontiguousarray(v / np.linalg.norm(v, axis=-1, keepdims=True))


def _hook(geometry: object, ctx: object) -> object:
    from rsolc.pipeline import Geometry, StageContext

    assert isinstance(geometry, Geometry) and isinstance(ctx, StageContext)
    offset = ctx.params["offset_s"]
    t = geometry.times_s
    if t.size < 2 or not np.all(np.diff(t) > 0):
        raise InputError(
            "effect time_offset needs increasing sample times (a curve of at least 2 samples)"
        )
    if offset == 0.0:
        return geometry
    true_t = t - offset

    def at(values: F64) -> F64:
        return shift_series(t, values, true_t)

    def maybe(values: F64 | None) -> F64 | None:
        return None if values is None else at(values)

    return dataclasses.replace(
        geometry,
        times_s=np.ascontiguousarray(true_t),
        sun=_unit(at(geometry.sun)),
        observer=_unit(at(geometry.observer)),
        range_m=at(geometry.range_m),
        zenith_rad=at(geometry.zenith_rad),
        angular_rate_rad_s=np.maximum(at(geometry.angular_rate_rad_s), 0.0),
        illumination=np.clip(at(geometry.illumination), 0.0, 1.0),
        sun_altitude_rad=maybe(geometry.sun_altitude_rad),
        position_m=maybe(geometry.position_m),
        sun_distance_m=maybe(geometry.sun_distance_m),
    )


TIME_OFFSET = register(
    Effect(
        name="time_offset",
        stage="geometry",
        hook=_hook,
        parameters=(
            Parameter(
                "offset_s",
                default=0.0,
                lower=-5.0,
                upper=5.0,
                unit="s",
                free=True,
                doc="recorded time tag minus true time",
            ),
        ),
        doc=(
            "A constant clock offset: geometry and attitude evaluated at the true times "
            "t_tag - offset_s."
        ),
        signature=Signature(
            "residual ~ -offset_s dF/dt; visible at shadow entry/exit and glints",
            (("model_slope", "mean"),),
        ),
        strengths=(
            Strength(
                "offset_s",
                -1.0,
                1.0,
                "NTP-synchronised PCs and shutter latencies: tens of ms to ~1 s",
            ),
        ),
    )
)
