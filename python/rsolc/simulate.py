"""Labelled light-curve datasets (paper Sect. 4 and 6.2; `rsolc simulate`).

Each curve draws, from its own key (seed, curve index): a visible pass and a
120 s window in it, an initial orientation uniform on SO(3), a rotation axis
uniform on the sphere, a class (balanced: curve i has class i mod 4, in the
Fig. 12 order) and that class's maneuver parameters. The engine then gives
the expected signal, its variance and the digital counts. Nothing depends on
how the curves are split between workers.
"""

from __future__ import annotations

import dataclasses
import json
import math
from collections.abc import Sequence
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from rsolc import _core
from rsolc.attitude import CLASS_NAMES, Maneuver, random_axis, random_rotation
from rsolc.errors import InputError
from rsolc.model import SatelliteModel
from rsolc.profiles import Site, Telescope
from rsolc.random import generator
from rsolc.vocabulary import GEOMETRY_SERIES
from rsolc.vocabulary import SERIES as SERIES  # re-exported

F64 = NDArray[np.float64]


class PassSource(Protocol):
    """What the simulator needs from a pass catalogue (rsolc.passes.PassCatalog)."""

    @property
    def n_passes(self) -> int: ...

    def pass_arrays(self, i: int) -> dict[str, Any]: ...


@dataclass(frozen=True)
class ManeuverRanges:
    """Parameter ranges of the maneuver draws (paper Sect. 4.1; docs/physics.md §10).

    omega0 is uniform in [0, omega0_max]; the half-life gamma and period T
    uniform in (0, max] (the paper's ranges with the open lower bounds of
    ERRATA); the constant-rate forms stop after t_stop uniform in
    [t_stop_min, t_stop_max] seconds, alpha = omega0 / t_stop.

    A rotating class's parameters are redrawn until the body turns through at
    least ``min_rotation_deg`` (max theta - min theta) within the window: a
    satellite that turns less than a quarter turn shows no face change and
    cannot be told from an inactive one (docs/physics.md §10). 0 keeps the
    paper's ranges as printed.
    """

    omega0_max_deg_s: float = 30.0
    half_life_max_s: float = 120.0
    period_max_s: float = 60.0
    t_stop_min_s: float = 30.0
    t_stop_max_s: float = 240.0
    damped_fraction: float = 0.5  # share of damped (Eq. 4) among stabilizing / accelerating
    min_rotation_deg: float = 90.0


#: Redraws allowed before min_rotation_deg is declared out of reach of the ranges.
MAX_REDRAWS = 1000


@dataclass(frozen=True)
class SimulationConfig:
    """Everything that, with the pass catalogue and the profiles, fixes a dataset."""

    n_curves: int
    seed: int = 0
    duration_s: float = 120.0
    rate_hz: float = 10.0
    ranges: ManeuverRanges = field(default_factory=ManeuverRanges)
    test_fraction: float = 0.2
    classes: tuple[str, ...] = CLASS_NAMES  # drawn in turn: curve i gets classes[i % len]

    def __post_init__(self) -> None:
        unknown = [c for c in self.classes if c not in CLASS_NAMES]
        if unknown or not self.classes:
            raise InputError(
                f"unknown class {', '.join(map(repr, unknown)) or '(none given)'}; "
                f"expected some of {', '.join(CLASS_NAMES)}"
            )
        if self.n_curves < 1:
            raise InputError(f"need at least 1 curve, got {self.n_curves}")
        if not (self.duration_s > 0 and self.rate_hz > 0):
            raise InputError("duration_s and rate_hz must be > 0")
        if not 0.0 < self.test_fraction < 1.0:
            raise InputError("test_fraction must be in (0, 1)")
        reach = self.ranges.omega0_max_deg_s * self.duration_s
        if self.ranges.min_rotation_deg > reach:
            raise InputError(
                f"min_rotation_deg = {self.ranges.min_rotation_deg:g} is out of reach: at most "
                f"omega0_max x duration = {reach:g} deg; lower it or lengthen the window"
            )

    @property
    def n_samples(self) -> int:
        """Samples per curve."""
        return round(self.duration_s * self.rate_hz)

    def to_json(self) -> str:
        """The configuration as JSON (stored in every dataset)."""
        return json.dumps(asdict(self), sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> SimulationConfig:
        """Inverse of :meth:`to_json`."""
        d = json.loads(text)
        # Datasets written before min_rotation_deg existed had no minimum.
        d["ranges"] = ManeuverRanges(**{"min_rotation_deg": 0.0, **d["ranges"]})
        d["classes"] = tuple(d.get("classes", CLASS_NAMES))
        return cls(**d)


@dataclass(frozen=True)
class CurveDraw:
    """The random choices of one curve."""

    index: int
    label: int
    maneuver: Maneuver
    axis: F64
    initial: F64
    pass_id: int
    offset_s: float
    tle_epoch_unix: float = float("nan")  # epoch of the TLE set the pass came from


def rotation_range_deg(maneuver: Maneuver, cfg: SimulationConfig) -> float:
    """How far the body turns within the window: max theta - min theta (deg)."""
    times = np.arange(cfg.n_samples, dtype=np.float64) / cfg.rate_hz
    _, angle = maneuver.rate_and_angle(times)
    return float(np.degrees(angle.max() - angle.min()))


def draw_maneuver(label: str, rng: np.random.Generator, cfg: SimulationConfig) -> Maneuver:
    """A maneuver of the given class with parameters drawn from ``cfg.ranges``.

    The form (damped or constant) is drawn once; omega0 and the form's
    parameters are redrawn until the body turns through ``min_rotation_deg``,
    so the damped share stays ``damped_fraction``.
    """
    r = cfg.ranges
    if label == "inactive":
        return Maneuver("inactive", duration_s=cfg.duration_s)
    omega0 = float(rng.uniform(0.0, r.omega0_max_deg_s))
    if label == "tumbling":
        form = "tumbling"
    else:
        prefix = "stabilizing" if label == "stabilizing" else "accelerating"
        form = f"{prefix}_damped" if rng.uniform() < r.damped_fraction else f"{prefix}_constant"
    for _ in range(MAX_REDRAWS):
        maneuver = _with_parameters(form, omega0, rng, cfg)
        if r.min_rotation_deg <= 0.0 or rotation_range_deg(maneuver, cfg) >= r.min_rotation_deg:
            return maneuver
        omega0 = float(rng.uniform(0.0, r.omega0_max_deg_s))
    raise InputError(
        f"no {form} maneuver in {MAX_REDRAWS} draws turns the body through "
        f"min_rotation_deg = {r.min_rotation_deg:g}; widen the ranges or lower it"
    )


def _with_parameters(
    form: str, omega0: float, rng: np.random.Generator, cfg: SimulationConfig
) -> Maneuver:
    r = cfg.ranges
    if form == "tumbling":
        return Maneuver(form, omega0_deg_s=omega0, duration_s=cfg.duration_s)
    if form.endswith("_damped"):
        # (0, max]: 1 - U[0, 1) never gives 0.
        half_life = r.half_life_max_s * (1.0 - float(rng.uniform()))
        period = r.period_max_s * (1.0 - float(rng.uniform()))
        return Maneuver(
            form,
            omega0_deg_s=omega0,
            half_life_s=half_life,
            period_s=period,
            duration_s=cfg.duration_s,
        )
    t_stop = float(rng.uniform(r.t_stop_min_s, r.t_stop_max_s))
    return Maneuver(
        form, omega0_deg_s=omega0, alpha_deg_s2=omega0 / t_stop, duration_s=cfg.duration_s
    )


#: A window must be sunlit (solar-disc fraction >= 0.5) for this share of it:
#: a curve spent in the Earth's shadow carries no signal, but entering or
#: leaving the shadow within a window is kept, as real tracks show it.
MIN_SUNLIT_FRACTION = 0.8


@dataclass(frozen=True)
class Windows:
    """Where curve windows may start: for each usable pass, the admissible
    start offsets (seconds after the pass starts, on the catalogue's grid)."""

    pass_ids: NDArray[np.int64]
    starts: tuple[F64, ...]
    step_s: tuple[float, ...]


def draw_curve(index: int, cfg: SimulationConfig, windows: Windows) -> CurveDraw:
    """The draws of curve ``index`` (keyed by (cfg.seed, index) only)."""
    rng = generator(cfg.seed, index, "curve")
    label = CLASS_NAMES.index(cfg.classes[index % len(cfg.classes)])
    k = int(rng.integers(windows.pass_ids.size))
    starts = windows.starts[k]
    # A grid start plus a jitter within one step, so starts are continuous.
    offset = float(starts[rng.integers(starts.size)] + rng.uniform(0.0, windows.step_s[k]))
    offset = min(offset, float(starts.max()))
    axis = random_axis(rng)
    initial = random_rotation(rng)
    maneuver = draw_maneuver(CLASS_NAMES[label], rng, cfg)
    return CurveDraw(index, label, maneuver, axis, initial, int(windows.pass_ids[k]), offset)


def usable_passes(catalog: PassSource, duration_s: float) -> Windows:
    """The passes that hold a window of ``duration_s`` sunlit enough, and
    where in them windows may start."""
    ids, starts, steps = [], [], []
    longest = 0.0
    for i in range(catalog.n_passes):
        arrays = catalog.pass_arrays(i)
        t = np.asarray(arrays["t_unix"], dtype=np.float64)
        if t.size < 2:
            continue
        longest = max(longest, float(t[-1] - t[0]))
        step = float(np.median(np.diff(t)))
        n_win = round(duration_s / step) + 1
        if n_win > t.size:
            continue
        lit = (np.asarray(arrays["illumination"], dtype=np.float64) >= 0.5).astype(np.int64)
        sums = np.concatenate([[0], np.cumsum(lit)])
        share = (sums[n_win:] - sums[: t.size - n_win + 1]) / n_win
        ok = np.flatnonzero(share >= MIN_SUNLIT_FRACTION)
        if ok.size:
            ids.append(i)
            starts.append(t[ok] - t[0])
            steps.append(step)
    if not ids:
        raise InputError(
            f"no pass holds a {duration_s:g} s window sunlit for "
            f"{MIN_SUNLIT_FRACTION:.0%} of it (longest pass: {longest:.0f} s); "
            "shorten --duration, lower --min-elevation or widen --start/--end"
        )
    return Windows(np.array(ids, dtype=np.int64), tuple(starts), tuple(steps))


def _window(arrays: dict[str, Any], t0: float, times: F64) -> dict[str, F64]:
    """Pass geometry interpolated to the curve's sample times (1 Hz -> 10 Hz)."""
    t = np.asarray(arrays["t_unix"], dtype=np.float64)
    at = t0 + times
    out: dict[str, F64] = {}
    for key in ("sun", "observer"):
        v = np.asarray(arrays[key], dtype=np.float64)
        w = np.column_stack([np.interp(at, t, v[:, c]) for c in range(3)])
        out[key] = np.ascontiguousarray(w / np.linalg.norm(w, axis=1)[:, None])
    for key in GEOMETRY_SERIES:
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
    geo: dict[str, F64] = {k: np.empty((count, n_t)) for k in (*GEOMETRY_SERIES, "t_unix")}
    epochs = getattr(catalog, "tle_epoch_unix", None)
    if epochs is not None:
        draws = [dataclasses.replace(d, tle_epoch_unix=float(epochs[d.pass_id])) for d in draws]
    for c, d in enumerate(draws):
        arrays = catalog.pass_arrays(d.pass_id)
        w = _window(arrays, float(arrays["t_unix"][0]) + d.offset_s, times)
        _, angle = d.maneuver.rate_and_angle(times)
        sun[c] = _core.rotate_to_mesh_frame(d.axis, d.initial, angle, w["sun"])
        obs[c] = _core.rotate_to_mesh_frame(d.axis, d.initial, angle, w["observer"])
        for k in geo:
            geo[k][c] = w[k]
    intensity, material_area, projected = model.reflect(sun, obs, threads)
    range_m = (geo["range_km"] * 1e3).ravel()
    chain = _core.expected_signal(
        intensity.ravel(),
        range_m,
        np.radians(90.0 - geo["elevation_deg"]).ravel(),
        np.radians(geo["angular_rate_deg_s"]).ravel(),
        projected.ravel(),
        np.clip(geo["illumination"], 0.0, 1.0).ravel(),
        telescope.to_core(),
        site.atmosphere(),
        threads,
    )
    mean = chain["mean"].reshape(count, n_t)
    variance = chain["variance"].reshape(count, n_t)
    _, counts = _core.digital_counts(
        mean, variance, cfg.seed, first, telescope.full_well_e, telescope.adc_bits, threads
    )
    magnitude = _core.apparent_magnitude(intensity.ravel(), range_m).reshape(count, n_t)
    snr = chain["snr"].reshape(count, n_t)
    out: dict[str, Any] = {
        "counts": counts.astype(np.int32),
        "labels": np.array([d.label for d in draws], dtype=np.int8),
        "series/electrons": mean,
        "series/variance": variance,
        "series/snr": snr,
        "series/magnitude": magnitude,
    }
    for k in GEOMETRY_SERIES:
        out[f"series/{k}"] = geo[k]
    for m_i, name in enumerate(model.materials.names):
        out[f"series/area_{name}"] = material_area[:, :, m_i]
    for k in list(out):
        if k.startswith("series/"):
            out[k] = out[k].astype(np.float32)
    out.update(_metadata(draws, geo, snr, magnitude))
    return out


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


def stratified_split(
    labels: NDArray[np.int8], seed: int, test_fraction: float
) -> NDArray[np.uint8]:
    """1 for the test split, 0 for training: ``test_fraction`` of each class,
    chosen by the seed's "split" stream."""
    rng = generator(seed, 0, "split")
    split = np.zeros(labels.size, dtype=np.uint8)
    for c in np.unique(labels):
        idx = np.flatnonzero(labels == c)
        n_test = math.floor(test_fraction * idx.size + 0.5)
        split[rng.permutation(idx)[:n_test]] = 1
    return split
