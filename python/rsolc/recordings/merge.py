"""A track's rows become recordings: its cameras' samples merged by epoch.

MMT observes with nine cameras whose zero points differ by up to a few tenths
of a magnitude; where two record the same epoch (at a hand-over the satellite
is in both fields, the stamps 1 ms or so apart), samples closer than a
quarter of the track's cadence (the median step within one camera) are one
epoch. Each camera's offset from the best-sampled one is the median
difference over the epochs both recorded (:func:`channel_offsets`; a camera
sharing fewer than MIN_SHARED_EPOCHS keeps its own zero point) and is
removed; then an epoch's samples are merged: the mean time, the mean flux,
the mean range and phase. ``channel=N`` keeps one camera instead.

One camera records one sample per epoch: where a camera has several at one
epoch (a row repeated in the file), they must agree — the same magnitude, or
a gap — and all but one are dropped (counted in ``meta["duplicate_rows"]``);
different magnitudes are refused (:func:`one_per_camera`), as the track's
error.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.recordings.layout import F64
from rsolc.recordings.model import Recording, TrackError
from rsolc.recordings.photometry import MAG_ZERO_POINT, counts_to_magnitude, magnitude_to_counts
from rsolc.recordings.tracks import TrackRows

#: Samples of different channels closer than this share of the cadence are one epoch.
MERGE_FRACTION = 0.25
#: Shared epochs a channel needs with a calibrated one for its offset to be estimated.
MIN_SHARED_EPOCHS = 5
#: Most cameras (channels) of one track that are merged (MMT has nine).
MAX_CAMERAS = 32


def _cadence(t: F64, channel: F64) -> float:
    """The track's cadence: the median step between one camera's own samples
    (steps between cameras, a few ms at a hand-over, would bias it); 0 if unknown."""
    order = np.lexsort((t, channel))
    same = channel[order][1:] == channel[order][:-1]
    within = np.diff(t[order])[same]
    within = within[within > 0]
    if within.size == 0:
        step = np.diff(t)
        within = step[step > 0]
    return float(np.median(within)) if within.size else 0.0


def channel_offsets(group: NDArray[np.int64], channel: F64, mag: F64) -> dict[int, float]:
    """Each camera's magnitude offset from the best-sampled one, from the epochs
    both recorded: off_c = median(m_c − (m_r − off_r)) over epochs shared with an
    already calibrated camera r (at least MIN_SHARED_EPOCHS); cameras sharing too
    few epochs are left out (offset unknown, taken as 0).

    Cameras are tried in order of their number, again while one more gets
    calibrated; a camera is tried again only when a camera it shares an epoch
    with was calibrated since (nothing else could change its result). Expects
    one sample per camera and epoch (:func:`one_per_camera`). Cost: O(samples ×
    cameras) per try, at most MIN_SHARED_EPOCHS + 1 tries per camera.
    """
    chans = np.unique(channel)
    ref = _reference(channel)
    ok = np.isfinite(mag)
    g, c, m = group[ok], channel[ok], mag[ok]
    # The epochs two or more cameras recorded: only they are shared.
    _, index, counts = np.unique(g, return_inverse=True, return_counts=True)
    multi = counts[index] > 1
    if not multi.any():
        return {}
    _, row = np.unique(g[multi], return_inverse=True)
    col = np.searchsorted(chans, c[multi])
    grid = np.full((int(row.max()) + 1, chans.size), np.nan)
    grid[row, col] = m[multi]
    seen = np.isfinite(grid)
    neighbours = (seen.T.astype(np.int64) @ seen.astype(np.int64)) > 0
    offsets = np.full(chans.size, np.nan)
    offsets[int(np.searchsorted(chans, ref))] = 0.0
    stale = np.ones(chans.size, dtype=bool)
    order: list[int] = []  # calibrated, in turn
    progress = True
    while progress:
        progress = False
        for k in range(chans.size):
            if not np.isnan(offsets[k]) or not stale[k]:
                continue
            stale[k] = False
            rows = seen[:, k]
            calibrated = ~np.isnan(offsets)
            others = grid[rows][:, calibrated] - offsets[calibrated]
            diffs = (grid[rows, k][:, None] - others)[np.isfinite(others)]
            if diffs.size >= MIN_SHARED_EPOCHS:
                offsets[k] = float(np.median(diffs))
                order.append(k)
                stale |= neighbours[k]
                progress = True
    return {int(chans[k]): float(offsets[k]) for k in order}


def one_per_camera(
    path: Path, tr: TrackRows, group: NDArray[np.int64], cols: dict[str, F64]
) -> NDArray[np.bool_] | None:
    """The samples to keep (None: all) where a camera has several at one epoch
    (``group``): they must have one magnitude (or be gaps); the first with a
    magnitude is kept. Different magnitudes are an InputError naming both lines."""
    ch, mag = cols["channel"], cols["magnitude"]
    # Sorted by epoch, camera, and the samples with a magnitude first.
    order = np.lexsort((np.isnan(mag), ch, group))
    g, c = group[order], ch[order]
    repeat = (g[1:] == g[:-1]) & (c[1:] == c[:-1])
    if not repeat.any():
        return None
    first = np.flatnonzero(np.concatenate([[True], ~repeat]))
    m = mag[order]
    lo, hi = np.fmin.reduceat(m, first), np.fmax.reduceat(m, first)
    conflict = np.flatnonzero(hi > lo)
    if conflict.size:
        k = int(conflict[0])
        rows = order[first[k] : (first[k + 1] if k + 1 < first.size else order.size)]
        a = int(rows[np.nanargmin(mag[rows])])
        b = int(rows[np.nanargmax(mag[rows])])
        a, b = sorted((a, b), key=lambda i: cols["line"][i])
        line_a, line_b = int(cols["line"][a]), int(cols["line"][b])
        raise InputError(
            f"camera (channel) {int(ch[a])} has two samples at one epoch with different "
            f"magnitudes: {mag[a]:g} on line {line_a} and {mag[b]:g} on line {line_b} "
            f"({tr.stamps[tr.lines.index(line_a)]}); a camera records one sample per epoch",
            path=path,
            line=line_b,
        )
    keep = np.ones(order.size, dtype=bool)
    keep[order[np.flatnonzero(repeat) + 1]] = False
    return keep


def _merge(path: Path, tr: TrackRows, channel: int | None) -> tuple[dict[str, F64], dict[str, Any]]:
    """One track's samples sorted by time, one channel kept or the channels merged
    (each camera's zero-point offset removed first), and what was done (meta)."""
    t = np.asarray(tr.t_unix)
    cols = {
        "channel": np.asarray(tr.channel, dtype=np.float64),
        "magnitude": np.asarray(tr.mag),
        "std_magnitude": np.asarray(tr.std_mag),
        "range_km": np.asarray(tr.range_km),
        "phase_angle_deg": np.asarray(tr.phase_deg),
        "penumbra": np.asarray(tr.penumbra),
        "line": np.asarray(tr.lines, dtype=np.float64),
    }
    keep = np.ones(t.size, dtype=bool) if channel is None else cols["channel"] == channel
    order = np.argsort(t[keep], kind="stable")
    t = t[keep][order]
    cols = {k: v[keep][order] for k, v in cols.items()}
    info: dict[str, Any] = {}
    if t.size < 2:
        return {"t_unix": t, **cols}, info
    cadence = _cadence(t, cols["channel"])
    # A new epoch starts where the step reaches a quarter of the cadence.
    tolerance = MERGE_FRACTION * cadence if cadence > 0 else 0.01
    starts = np.concatenate([[True], np.diff(t) >= tolerance])
    if starts.all():
        return {"t_unix": t, **cols}, info
    cameras = np.unique(cols["channel"]).size
    if cameras > MAX_CAMERAS:
        raise InputError(
            f"{cameras} cameras (channels) in one track; at most {MAX_CAMERAS} are merged "
            "(MMT has 9): pass --channel N to read one",
            path=path,
        )
    group = np.cumsum(starts) - 1
    single = one_per_camera(path, tr, group, cols)
    if single is not None:
        info["duplicate_rows"] = int(single.size - single.sum())
        t, group = t[single], group[single]
        cols = {k: v[single] for k, v in cols.items()}
        starts = np.concatenate([[True], group[1:] != group[:-1]])
    n = int(group[-1]) + 1
    offsets = channel_offsets(group, cols["channel"], cols["magnitude"])
    if offsets:
        shift = np.array([offsets.get(int(c), 0.0) for c in cols["channel"]])
        cols["magnitude"] = cols["magnitude"] - shift
        cols["std_magnitude"] = cols["std_magnitude"] - shift
        info["channel_offsets_mag"] = {str(c): round(v, 4) for c, v in offsets.items()}
    uncalibrated = sorted(
        {int(c) for c in cols["channel"]} - set(offsets) - {int(_reference(cols["channel"]))}
    )
    if uncalibrated:
        info["channels_uncalibrated"] = uncalibrated

    def mean(v: F64) -> F64:
        ok = np.isfinite(v)
        s = np.bincount(group, weights=np.where(ok, v, 0.0), minlength=n)
        c = np.bincount(group, weights=ok.astype(np.float64), minlength=n)
        with np.errstate(invalid="ignore", divide="ignore"):
            return np.where(c > 0, s / np.where(c > 0, c, 1.0), np.nan)

    first = np.flatnonzero(starts)
    # One sample per camera and epoch (one_per_camera): an epoch's cameras are its samples.
    distinct = np.bincount(group, minlength=n).astype(np.float64)
    out = {
        "t_unix": mean(t),
        "magnitude": counts_to_magnitude(mean(magnitude_to_counts(cols["magnitude"]))),
        "std_magnitude": counts_to_magnitude(mean(magnitude_to_counts(cols["std_magnitude"]))),
        "range_km": mean(cols["range_km"]),
        "phase_angle_deg": mean(cols["phase_angle_deg"]),
        "penumbra": np.fmax.reduceat(cols["penumbra"], first),
        "channel": cols["channel"][first],
        "line": cols["line"][first],
        "n_channels": distinct,
    }
    return out, info


def _reference(channel: F64) -> float:
    """The best-sampled camera (the zero point the others are moved to)."""
    chans, counts = np.unique(channel, return_counts=True)
    return float(chans[np.argmax(counts)])


def track_recordings(
    path: Path,
    tracks: list[TrackRows],
    *,
    track: str | None = None,
    channel: int | None = None,
) -> list[tuple[Recording, list[int]] | TrackError]:
    """Recordings of the tracks (``track``: that one only), channels merged or one
    kept, each with the line of each of its samples (the first merged row's), or
    the track's error where its samples cannot be merged."""
    if track is not None:
        chosen = [tr for tr in tracks if tr.track == str(track)]
        if not chosen:
            known = ", ".join(tr.track for tr in tracks[:20])
            more = f" and {len(tracks) - 20} more" if len(tracks) > 20 else ""
            raise InputError(f"no track {track!r}; the file holds {known}{more}", path=path)
        tracks = chosen
    if channel is not None and not any(channel in tr.channel for tr in tracks):
        seen = sorted({c for tr in tracks for c in tr.channel})
        raise InputError(
            f"no samples from channel {channel} (channels {', '.join(map(str, seen))})",
            path=path,
        )
    out: list[tuple[Recording, list[int]] | TrackError] = []
    for tr in tracks:
        try:
            cols, info = _merge(path, tr, channel)
        except InputError as exc:
            out.append(TrackError.of(exc, tr.track))
            continue
        if cols["t_unix"].size == 0:
            continue  # the other tracks have that channel
        t = cols.pop("t_unix")
        lines = [int(v) for v in cols.pop("line")]
        meta = dict(tr.meta)
        meta.update(
            t0_unix=float(t[0]),
            track=tr.track,
            counts_from="magnitude",
            mag_zero_point=MAG_ZERO_POINT,
            channels=sorted(set(tr.channel)) if channel is None else [channel],
            **info,
        )
        series = {k: v for k, v in cols.items() if np.isfinite(v).any()}
        rec = Recording(
            time_s=t - t[0],
            counts=magnitude_to_counts(cols["magnitude"]),
            series=series,
            meta=meta,
            source=path,
            units={"time_s": "s", "magnitude": "mag", "std_magnitude": "mag", "range_km": "km"},
        )
        out.append((rec, lines))
    return out


__all__ = [
    "MAX_CAMERAS",
    "MERGE_FRACTION",
    "MIN_SHARED_EPOCHS",
    "channel_offsets",
    "one_per_camera",
    "track_recordings",
]
