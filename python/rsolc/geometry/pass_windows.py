"""Steps 1–2 of the pass search (rsolc.geometry.pass_search): candidate windows
from a coarse SGP4 scan bounded by the largest apparent angular rate, each cut
into segments with one frame rotation and a linearly interpolated Sun, and the
windows where the site is dark at some segment end."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.constants import (
    ERA_RATE_PER_DAY,
)
from rsolc.geometry.frames import (
    astropy_times,
    itrs_to_gcrs_matrices,
    rotate_z,
    sun_gcrs,
    teme_to_itrs,
    topocentric_altaz,
    ut1_jd,
)
from rsolc.geometry.propagation import Propagator
from rsolc.geometry.tle import nearest

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]
#: A progress callback: the share of the work done since the last call.
Progress = Callable[[float], None]

#: Longest segment of a window with one frame rotation and a linear Sun, s.
FRAME_STEP_S = 600.0
#: Longest candidate window, s (longer ones are cut).
MAX_WINDOW_S = 3600.0
#: Margin on the Sun's altitude for its curvature between segment ends, degrees.
DARK_MARGIN_DEG = 0.05
#: Coarse samples propagated per chunk.
COARSE_CHUNK = 1 << 17


@dataclass
class Windows:
    """Candidate windows: fine-grid sample index ranges and their TLE."""

    first: I64  # first fine-grid index (inclusive)
    last: I64  # last fine-grid index (inclusive)
    tle: I64


def coarse_windows(
    prop: Propagator,
    start: float,
    end: float,
    coarse_step: float,
    step: float,
    threshold_deg: float,
    site_xyz: F64,
    location: Any,
    progress: Progress | None,
    weight: float,
) -> Windows:
    # The grid runs to the first sample at or after ``end``, so that every
    # time in [start, end] is within half a step of a sample.
    n = math.ceil((end - start) / coarse_step - 1e-9) + 1
    flagged: list[I64] = []
    antipode = -site_xyz / np.linalg.norm(site_xyz) * 7000.0
    for a in range(0, n, COARSE_CHUNK):
        k = np.arange(a, min(a + COARSE_CHUNK, n), dtype=np.int64)
        t = np.asarray(start + k * coarse_step, dtype=np.float64)
        r, ok = prop.teme_nearest(t)
        r[~ok] = 0.0
        time = astropy_times(t)
        itrs = teme_to_itrs(r, time)
        itrs[~ok] = antipode  # far below the horizon
        alt, _ = topocentric_altaz(itrs - site_xyz, time, location)
        flagged.append(k[(alt > threshold_deg) & ok])
        if progress is not None:
            progress(weight * min(a + COARSE_CHUNK, n) / n)
    hits = np.concatenate(flagged) if flagged else np.zeros(0, dtype=np.int64)
    if hits.size == 0:
        empty = np.zeros(0, dtype=np.int64)
        return Windows(empty, empty, empty)
    # Windows: each flagged coarse sample ± one coarse step, overlaps merged.
    breaks = np.flatnonzero(np.diff(hits) > 2) + 1
    run_first = hits[np.concatenate([[0], breaks])]
    run_last = hits[np.concatenate([breaks - 1, [hits.size - 1]])]
    t_first = np.maximum(start + (run_first - 1) * coarse_step, start)
    t_last = np.minimum(start + (run_last + 1) * coarse_step, end)
    first = np.ceil((t_first - start) / step - 1e-9).astype(np.int64)
    last = np.floor((t_last - start) / step + 1e-9).astype(np.int64)
    # Split windows longer than MAX_WINDOW_S (not LEO) so each has one TLE.
    per = max(int(MAX_WINDOW_S // step), 1)
    f_out: list[int] = []
    l_out: list[int] = []
    for f, last_i in zip(first.tolist(), last.tolist(), strict=True):
        for s in range(f, last_i + 1, per):
            f_out.append(s)
            l_out.append(min(s + per - 1, last_i))
    f_arr = np.array(f_out, dtype=np.int64)
    l_arr = np.array(l_out, dtype=np.int64)
    mid = start + 0.5 * (f_arr + l_arr) * step
    tle_idx, _ = nearest(prop.epochs, mid)
    return Windows(f_arr, l_arr, tle_idx.astype(np.int64))


@dataclass
class Segments:
    """Per-window frame grid: segments of at most FRAME_STEP_S."""

    window_first_seg: I64  # (W + 1,) segment offsets per window
    t0: F64  # segment start time
    t1: F64  # segment end time
    matrix: F64  # (G, 3, 3) ITRS -> GCRS at the segment middle
    mid_ut1: tuple[F64, F64]
    sun0: F64  # Sun GCRS at t0
    sun1: F64  # Sun GCRS at t1


def segments(windows: Windows, start: float, step: float) -> Segments:
    t_first = start + windows.first * step
    t_last = start + windows.last * step
    length = t_last - t_first
    n_seg = np.maximum(np.ceil(length / FRAME_STEP_S - 1e-9), 1).astype(np.int64)
    offsets = np.concatenate([[0], np.cumsum(n_seg)]).astype(np.int64)
    w = np.repeat(np.arange(n_seg.size), n_seg)
    j = np.arange(offsets[-1]) - offsets[w]
    seg_len = length[w] / n_seg[w]
    t0 = t_first[w] + j * seg_len
    t1 = t0 + seg_len
    mid_time = astropy_times(0.5 * (t0 + t1))
    matrix = itrs_to_gcrs_matrices(mid_time) if t0.size else np.zeros((0, 3, 3))
    ends = astropy_times(np.concatenate([t0, t1]))
    sun = sun_gcrs(ends) if t0.size else np.zeros((0, 3))
    return Segments(
        window_first_seg=offsets,
        t0=t0,
        t1=t1,
        matrix=matrix,
        mid_ut1=ut1_jd(mid_time),
        sun0=sun[: t0.size],
        sun1=sun[t0.size :],
    )


def era_offset(time: Any, seg: I64, segs: Segments) -> F64:
    """Earth rotation angle of each time minus that of its segment's middle, rad."""
    jd1, jd2 = ut1_jd(time)
    days = (jd1 - segs.mid_ut1[0][seg]) + (jd2 - segs.mid_ut1[1][seg])
    return np.asarray(ERA_RATE_PER_DAY * days)


def sun_at(t: F64, seg: I64, segs: Segments) -> F64:
    span = segs.t1[seg] - segs.t0[seg]
    frac = np.where(span > 0, (t - segs.t0[seg]) / np.where(span > 0, span, 1.0), 0.5)
    return np.asarray(segs.sun0[seg] + frac[:, None] * (segs.sun1[seg] - segs.sun0[seg]))


def dark_windows(
    segs: Segments, site_xyz: F64, location: Any, max_sun_alt: float
) -> NDArray[np.bool_]:
    """Windows where the site may be dark (Sun altitude at segment ends)."""
    g = segs.t0.size
    if g == 0:
        return np.zeros(0, dtype=bool)
    seg = np.concatenate([np.arange(g), np.arange(g)])
    t = np.concatenate([segs.t0, segs.t1])
    sun = np.concatenate([segs.sun0, segs.sun1])
    time = astropy_times(t)
    dtheta = era_offset(time, seg, segs)
    sun_itrs = rotate_z(np.einsum("kji,kj->ki", segs.matrix[seg], sun), -dtheta)
    alt, _ = topocentric_altaz(sun_itrs - site_xyz, time, location)
    seg_min = np.minimum(alt[:g], alt[g:])
    off = segs.window_first_seg
    win_min = np.minimum.reduceat(seg_min, off[:-1]) if off.size > 1 else np.zeros(0)
    return np.asarray(win_min <= max_sun_alt + DARK_MARGIN_DEG)


def longest_run(mask: NDArray[np.bool_]) -> tuple[int, int] | None:
    """[start, stop) of the longest run of True (the first on a tie)."""
    if not mask.any():
        return None
    padded = np.concatenate([[False], mask, [False]])
    edges = np.flatnonzero(np.diff(padded.astype(np.int8)))
    starts, stops = edges[::2], edges[1::2]
    k = int(np.argmax(stops - starts))
    return int(starts[k]), int(stops[k])
