"""Labelled light-curve datasets (paper Sect. 4 and 6.2; `rsolc simulate`).

Each curve draws, from its own key (seed, curve index): a visible pass and a
120 s window in it, an initial orientation uniform on SO(3), a rotation axis
uniform on the sphere, a class (balanced: curve i has class i mod 4, in the
Fig. 12 order) and that class's maneuver parameters. The engine then gives
the expected signal, its variance and the digital counts. Nothing depends on
how the curves are split between workers.
"""

from __future__ import annotations

import contextlib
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

    def __post_init__(self) -> None:
        for name, (lo, hi, open_lo) in _RANGE_BOUNDS.items():
            _check_number(f"ranges.{name}", getattr(self, name), lo, hi, open_lo=open_lo)
        if self.t_stop_max_s < self.t_stop_min_s:
            raise InputError(
                f"ranges.t_stop_max_s = {self.t_stop_max_s:g} is below "
                f"ranges.t_stop_min_s = {self.t_stop_min_s:g}"
            )


def _check_number(
    name: str,
    value: Any,
    lo: float,
    hi: float,
    *,
    open_lo: bool = False,
    open_hi: bool = False,
    unit: str = "",
) -> None:
    """A real, finite number in [lo, hi] (ends excluded on request), else an InputError."""
    number = math.nan
    if isinstance(value, int | float | np.integer | np.floating) and not isinstance(value, bool):
        with contextlib.suppress(OverflowError):
            number = float(value)
    above = number > lo if open_lo else number >= lo
    below = number < hi if open_hi else number <= hi
    if not (math.isfinite(number) and above and below):
        where = f"{'(' if open_lo else '['}{lo:g}, {hi:g}{')' if open_hi else ']'}"
        raise InputError(
            f"{name} = {value!r}: expected a finite number in {where}"
            + (f" {unit}" if unit else "")
        )


def _check_int(name: str, value: Any, lo: int, hi: int) -> None:
    is_int = isinstance(value, int | np.integer) and not isinstance(value, bool)
    if not (is_int and lo <= value <= hi):
        raise InputError(f"{name} = {value!r}: expected an integer in [{lo}, {hi}]")


#: Bounds of the maneuver ranges: (lowest, highest, lowest excluded).
_RANGE_BOUNDS: dict[str, tuple[float, float, bool]] = {
    "omega0_max_deg_s": (0.0, 3600.0, False),
    "half_life_max_s": (0.0, 1e6, True),
    "period_max_s": (0.0, 1e6, True),
    "t_stop_min_s": (0.0, 1e6, True),
    "t_stop_max_s": (0.0, 1e6, True),
    "damped_fraction": (0.0, 1.0, False),
    "min_rotation_deg": (0.0, 1e7, False),
}

#: Upper bounds of a simulation (docs/formats.md): far above the paper's
#: 7500 curves of 1200 samples, low enough that no run asks for absurd memory.
MAX_CURVES = 1_000_000
MAX_DURATION_S = 3600.0
MAX_RATE_HZ = 1000.0
MAX_SAMPLES = 36_000
MAX_TOTAL_SAMPLES = 2_000_000_000
MAX_SEED = 2**63 - 1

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
        self._check_sizes()
        if not isinstance(self.ranges, ManeuverRanges):
            raise InputError(f"ranges must be ManeuverRanges, got {type(self.ranges).__name__}")
        _check_number("test_fraction", self.test_fraction, 0.0, 1.0, open_lo=True, open_hi=True)
        reach = self.ranges.omega0_max_deg_s * self.duration_s
        if self.ranges.min_rotation_deg > reach:
            raise InputError(
                f"min_rotation_deg = {self.ranges.min_rotation_deg:g} is out of reach: at most "
                f"omega0_max x duration = {reach:g} deg; lower it or lengthen the window"
            )

    def _check_sizes(self) -> None:
        """Curves, seed, duration and rate: finite, in range, a sensible size in all."""
        if isinstance(self.n_curves, int | np.integer) and self.n_curves < 1:
            raise InputError(f"need at least 1 curve, got {self.n_curves}")
        _check_int("n_curves", self.n_curves, 1, MAX_CURVES)
        _check_int("seed", self.seed, 0, MAX_SEED)
        _check_number("duration_s", self.duration_s, 0.0, MAX_DURATION_S, open_lo=True, unit="s")
        _check_number("rate_hz", self.rate_hz, 0.0, MAX_RATE_HZ, open_lo=True, unit="Hz")
        n = self.n_samples
        if not 2 <= n <= MAX_SAMPLES:
            raise InputError(
                f"duration_s x rate_hz = {self.duration_s:g} s x {self.rate_hz:g} Hz gives "
                f"{n} samples per curve; expected 2 to {MAX_SAMPLES}"
            )
        if self.n_curves * n > MAX_TOTAL_SAMPLES:
            raise InputError(
                f"{self.n_curves} curves x {n} samples is more than {MAX_TOTAL_SAMPLES:.0e} "
                "samples in all; simulate fewer or shorter curves"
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
        """Inverse of :meth:`to_json`.

        Raises
        ------
        InputError
            Not JSON, not an object, unknown or missing keys, values of the
            wrong type or out of range.
        """
        try:
            d = json.loads(text)
            if not isinstance(d, dict) or not isinstance(d.get("ranges", {}), dict):
                raise TypeError("expected a JSON object with an object 'ranges'")
            # Datasets written before min_rotation_deg existed had no minimum.
            d["ranges"] = ManeuverRanges(**{"min_rotation_deg": 0.0, **d.get("ranges", {})})
            classes = d.get("classes", CLASS_NAMES)
            if not isinstance(classes, list | tuple) or not all(
                isinstance(c, str) for c in classes
            ):
                raise TypeError("classes must be a list of names")
            d["classes"] = tuple(classes)
            d["effects"] = effects_from_json(d.get("effects"), where="config.effects")
            return cls(**d)
        except InputError as exc:
            if str(exc).startswith("config"):
                raise
            raise InputError(f"config: {exc}") from None
        except (TypeError, ValueError, RecursionError) as exc:
            raise InputError(f"config: not a simulation configuration ({exc})") from None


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
