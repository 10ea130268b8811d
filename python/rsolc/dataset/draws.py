"""Labelled light-curve datasets (paper Sect. 4 and 6.2; `rsolc simulate`).

Each curve draws, from its own key (seed, curve index): a visible pass and a
120 s window in it, an initial orientation uniform on SO(3), a rotation axis
uniform on the sphere, a class (balanced: curve i has class i mod 4, in the
Fig. 12 order) and that class's maneuver parameters. The engine then gives
the expected signal, its variance and the digital counts. Nothing depends on
how the curves are split between workers.
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any, Protocol

import numpy as np
from numpy.typing import NDArray

from rsolc.attitude.maneuvers import CLASS_NAMES, Maneuver, random_axis, random_rotation
from rsolc.errors import InputError
from rsolc.physics.registry import EffectSetting, effects_from_json, effects_to_json
from rsolc.rng import generator
from rsolc.vocabulary import SERIES as SERIES  # re-exported

F64 = NDArray[np.float64]


class PassSource(Protocol):
    """What the simulator needs from a pass catalogue (rsolc.geometry.catalog.PassCatalog)."""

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
    effects: tuple[EffectSetting, ...] = ()  # optional physics (rsolc.physics), in order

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
        d = asdict(self)
        d["effects"] = effects_to_json(self.effects)
        return json.dumps(d, sort_keys=True)

    @classmethod
    def from_json(cls, text: str) -> SimulationConfig:
        """Inverse of :meth:`to_json`."""
        d = json.loads(text)
        # Datasets written before min_rotation_deg existed had no minimum.
        d["ranges"] = ManeuverRanges(**{"min_rotation_deg": 0.0, **d["ranges"]})
        d["classes"] = tuple(d.get("classes", CLASS_NAMES))
        d["effects"] = effects_from_json(d.get("effects"), where="config.effects")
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
