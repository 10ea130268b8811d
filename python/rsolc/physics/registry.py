"""The registry of optional physical effects (docs/architecture.md, "Where an effect plugs in").

An :class:`Effect` declares its name, the pipeline stage it acts on, its
parameters (default, bounds, unit, whether a fit may free it) and the hook it
provides to that stage. :func:`rsolc.pipeline.simulate_curves` applies the
effects a configuration names, in the order given, each at its stage. With no
effect switched on the pipeline is the paper's physics, bit for bit.

A configuration names effects as :class:`EffectSetting` values, written on the
command line (``--physics``) as a comma-separated list of effects, each
optionally followed by ``:name=value`` parameter settings::

    scintillation,time_offset:offset_s=0.1
    earth_shadow:h_atm_km=40:grazing_scale=2
    scintillation:c_y=1..2.5

Parameters not given take their defaults. ``LO..HI`` draws the parameter per
curve, uniformly in [LO, HI] (datasets only: ``rsolc simulate``; each curve's
draw comes from its own key and is stored with it). Settings are stored as JSON (key
``effects``) in dataset attributes, ECSV metadata and the simulation config:
``[{"name": ..., "params": {...}}, ...]`` with every parameter written out
(and ``"draws": {param: [lo, hi]}`` where parameters are drawn per curve).
"""

from __future__ import annotations

import contextlib
import math
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from rsolc.errors import InputError
from rsolc.parameters import Parameter

__all__ = [
    "COVARIATES",
    "STAGES",
    "STATISTICS",
    "Effect",
    "EffectSetting",
    "Hook",
    "Parameter",
    "Signature",
    "Strength",
]

#: The pipeline's stages, in the order they run (rsolc.pipeline).
STAGES: tuple[str, ...] = ("geometry", "attitude", "reflectance", "radiometry", "noise")

#: A stage hook: takes the stage's typed state and the context, returns the new state.
Hook = Callable[[Any, Any], Any]

#: Per-sample covariates the residuals of a fit are ranked against
#: (rsolc.diagnosis computes each); an effect's signature names some of them.
COVARIATES: tuple[str, ...] = (
    "time_s",
    "airmass",
    "brightness",
    "phase_angle_deg",
    "model_slope",
    "sun_altitude_deg",
    "shadow_distance_km",
    "spin_phase_deg",
)
#: What of the residuals a covariate relation is about: their mean (a shift of
#: the light) or their variance (z², an excess of noise).
STATISTICS: tuple[str, ...] = ("mean", "variance")


@dataclass(frozen=True)
class Signature:
    """How an effect shows in the residuals of a fit that leaves it out.

    Attributes
    ----------
    text : str
        One line for humans.
    covariates : tuple of (covariate, statistic)
        The covariates (:data:`COVARIATES`) whose relation with the residuals'
        mean or variance (:data:`STATISTICS`) points to the effect: diagnose
        reports the most significant of them as the effect's evidence.
    """

    text: str
    covariates: tuple[tuple[str, str], ...]

    def __post_init__(self) -> None:
        for covariate, statistic in self.covariates:
            if covariate not in COVARIATES or statistic not in STATISTICS:
                raise ValueError(
                    f"signature covariate ({covariate!r}, {statistic!r}): expected one of "
                    f"{COVARIATES} with one of {STATISTICS}"
                )


@dataclass(frozen=True)
class Strength:
    """A realistic range of one parameter (what the diagnose bench draws, uniformly)
    and where the range comes from."""

    parameter: str
    lower: float
    upper: float
    source: str


@dataclass(frozen=True)
class Effect:
    """An optional physical effect: where it acts and how.

    Attributes
    ----------
    name : str
        Registry name (lower case, underscores).
    stage : str
        One of :data:`STAGES`.
    hook : callable
        ``hook(state, context) -> state`` for its stage; ``context.params``
        holds the effect's parameter values (see rsolc.pipeline.StageContext
        and the stage state types there).
    parameters : tuple of Parameter
    doc : str
        What the effect models (one paragraph; docs/physics.md has the equation).
    signature : Signature, optional
        How the effect shows in the residuals of a fit without it: the
        covariates diagnose reads as its evidence.
    strengths : tuple of Strength, optional
        Realistic ranges of its free parameters, with their sources (the
        diagnose bench draws from them). ``()`` for an effect without free
        parameters; ``None``: not declared (the registry's contract test fails).
    applies : callable, optional
        ``applies(model)`` raises an InputError when the effect cannot act on
        this satellite model (self_shadowing on an open mesh); checked before
        any work (:func:`check_applicable`).
    """

    name: str
    stage: str
    hook: Hook
    parameters: tuple[Parameter, ...] = ()
    doc: str = ""
    signature: Signature | None = None
    strengths: tuple[Strength, ...] | None = None
    applies: Callable[[Any], None] | None = None

    def __post_init__(self) -> None:
        if self.stage not in STAGES:
            raise ValueError(f"effect {self.name}: stage {self.stage!r} is not one of {STAGES}")
        names = [p.name for p in self.parameters]
        if len(set(names)) != len(names):
            raise ValueError(f"effect {self.name}: duplicate parameter names {names}")
        for s in self.strengths or ():
            p = self.parameter(s.parameter)
            if not (p.lower <= s.lower <= s.upper <= p.upper):
                raise ValueError(
                    f"effect {self.name}: strength of {s.parameter} [{s.lower}, {s.upper}] "
                    f"outside its bounds [{p.lower}, {p.upper}]"
                )

    @property
    def evidence(self) -> tuple[tuple[str, str], ...]:
        """The signature's (covariate, statistic) pairs (none when undeclared)."""
        return self.signature.covariates if self.signature is not None else ()

    @property
    def strength_ranges(self) -> dict[str, tuple[float, float]]:
        """The realistic ranges by parameter name (empty when undeclared)."""
        return {s.parameter: (s.lower, s.upper) for s in self.strengths or ()}

    def parameter(self, name: str) -> Parameter:
        """The parameter called ``name`` (InputError listing the known ones)."""
        for p in self.parameters:
            if p.name == name:
                return p
        known = ", ".join(p.name for p in self.parameters) or "none"
        raise InputError(f"effect {self.name}: unknown parameter {name!r}; its parameters: {known}")

    def _value(self, key: str, raw: Any) -> float:
        p = self.parameter(key)
        try:
            value = float(raw)
        except (TypeError, ValueError):
            raise InputError(f"effect {self.name}: {key} = {raw!r} is not a number") from None
        if not (math.isfinite(value) and p.lower <= value <= p.upper):
            raise InputError(
                f"effect {self.name}: {key} = {raw!r} is outside "
                f"[{p.lower:g}, {p.upper:g}]{' ' + p.unit if p.unit else ''}"
            )
        return value

    def setting(
        self, draws: Mapping[str, Sequence[Any]] | None = None, **values: float
    ) -> EffectSetting:
        """A validated setting of this effect (defaults for what is not given).

        ``draws`` maps parameters drawn per curve to their ``(lo, hi)`` range;
        such a parameter's fixed value is the range's middle.
        """
        params: dict[str, float] = {p.name: p.default for p in self.parameters}
        for key, raw in values.items():
            params[key] = self._value(key, raw)
        ranges: list[tuple[str, float, float]] = []
        for key, pair in (draws or {}).items():
            if isinstance(pair, (str, bytes)) or not isinstance(pair, Sequence) or len(pair) != 2:
                raise InputError(
                    f"effect {self.name}: draw of {key} must be [lo, hi], got {pair!r}"
                )
            lo, hi = self._value(key, pair[0]), self._value(key, pair[1])
            if lo > hi:
                raise InputError(f"effect {self.name}: draw of {key}: {lo:g}..{hi:g} is empty")
            ranges.append((key, lo, hi))
            params[key] = 0.5 * (lo + hi)
        return EffectSetting(self.name, tuple(params.items()), tuple(ranges))


@dataclass(frozen=True)
class EffectSetting:
    """An effect switched on, with every parameter's value (hashable, frozen)."""

    name: str
    params: tuple[tuple[str, float], ...] = field(default=())
    #: Parameters drawn per curve: (name, lo, hi).
    draws: tuple[tuple[str, float, float], ...] = field(default=())

    @property
    def values(self) -> dict[str, float]:
        """The parameter values by name."""
        return dict(self.params)

    def as_dict(self) -> dict[str, Any]:
        """``{"name": ..., "params": {...}}`` (the stored form), with ``"draws"``
        where parameters are drawn per curve."""
        out: dict[str, Any] = {"name": self.name, "params": self.values}
        if self.draws:
            out["draws"] = {k: [lo, hi] for k, lo, hi in self.draws}
        return out

    def drawn(self, rng: Any) -> EffectSetting:
        """A setting with each drawn parameter replaced by one uniform draw from ``rng``
        (a numpy Generator; parameters in the order they were declared)."""
        if not self.draws:
            return self
        values = self.values
        for key, lo, hi in self.draws:
            values[key] = float(rng.uniform(lo, hi)) if hi > lo else lo
        return EffectSetting(self.name, tuple(values.items()))

    def __str__(self) -> str:
        # repr of a float is the shortest text that reads back to the same value.
        ranges = {k: (lo, hi) for k, lo, hi in self.draws}
        return ":".join(
            [
                self.name,
                *(
                    f"{k}={float(ranges[k][0])!r}..{float(ranges[k][1])!r}"
                    if k in ranges
                    else f"{k}={float(v)!r}"
                    for k, v in self.params
                ),
            ]
        )


_REGISTRY: dict[str, Effect] = {}


def _load_effects() -> None:
    # The effect modules register themselves on import (rsolc.physics imports them).
    import rsolc.physics  # noqa: F401


def register(effect: Effect) -> Effect:
    """Add an effect to the registry (a name may be registered once)."""
    if effect.name in _REGISTRY:
        raise ValueError(f"effect {effect.name!r} is already registered")
    _REGISTRY[effect.name] = effect
    return effect


@contextlib.contextmanager
def registered(effect: Effect) -> Iterator[Effect]:
    """Register ``effect`` for the duration of a block (tests, experiments)."""
    register(effect)
    try:
        yield effect
    finally:
        _REGISTRY.pop(effect.name, None)


def known_effects() -> dict[str, Effect]:
    """Every registered effect by name, in registration order."""
    _load_effects()
    return dict(_REGISTRY)


def get_effect(name: str) -> Effect:
    """The effect called ``name``; an unknown name is an InputError listing the known ones."""
    known = known_effects()
    if name not in known:
        listed = ", ".join(known) if known else "none are registered yet"
        raise InputError(f"unknown effect {name!r}; known effects: {listed}")
    return known[name]


def parse_effects(text: str | None) -> tuple[EffectSetting, ...]:
    """Settings from the command-line syntax ``name[:param=value...][,name...]``.

    An empty or missing text is no effect. Each effect may be named once, and
    each of its parameters set once (``c_y=1:c_y=2`` is an InputError, not the
    last one winning).
    """
    if text is None or not text.strip():
        return ()
    out: list[EffectSetting] = []
    for item in text.split(","):
        name, *assignments = (part.strip() for part in item.strip().split(":"))
        if not name:
            raise InputError(f"--physics {text!r}: empty effect name")
        values: dict[str, str] = {}
        draws: dict[str, list[str]] = {}
        for a in assignments:
            key, sep, value = a.partition("=")
            key = key.strip()
            if not sep or not key:
                raise InputError(
                    f"--physics {text!r}: {a!r} is not PARAMETER=VALUE or PARAMETER=LO..HI "
                    "(syntax: name[:param=value...][,name...])"
                )
            if key in values or key in draws:
                raise InputError(
                    f"--physics {text!r}: parameter {key} of {name} is set more than once "
                    "(give each parameter one value or one LO..HI range)"
                )
            lo, dots, hi = value.strip().partition("..")
            if dots:
                draws[key] = [lo.strip(), hi.strip()]
            else:
                values[key] = value.strip()
        out.append(get_effect(name).setting(draws, **values))  # type: ignore[arg-type]
    return check_unique(out)


def check_applicable(settings: Sequence[EffectSetting], model: Any) -> None:
    """Each effect's ``applies`` check on the satellite model (an InputError names
    the first that cannot act on it)."""
    for setting in settings:
        effect = get_effect(setting.name)
        if effect.applies is not None:
            effect.applies(model)


def check_unique(settings: Sequence[EffectSetting]) -> tuple[EffectSetting, ...]:
    """The settings as a tuple; an effect named twice is an InputError."""
    names = [s.name for s in settings]
    twice = sorted({n for n in names if names.count(n) > 1})
    if twice:
        raise InputError(f"effect {', '.join(twice)} is switched on more than once")
    return tuple(settings)


def effects_to_json(settings: Sequence[EffectSetting]) -> list[dict[str, Any]]:
    """The stored form: a list of ``{"name", "params"}``."""
    return [s.as_dict() for s in settings]


#: The keys of one stored effect (:meth:`EffectSetting.as_dict`).
_ENTRY_KEYS = frozenset({"name", "params", "draws"})


def effects_from_json(items: Any, *, where: str = "effects") -> tuple[EffectSetting, ...]:
    """Inverse of :func:`effects_to_json`, validated against the registry.

    Each entry holds ``name`` and optionally ``params`` and ``draws`` (any
    other key is refused: a misspelt ``"parms"`` would otherwise switch the
    effect on with its defaults), parameter names are text, and an effect
    appears once. A key given twice in one JSON object cannot be seen here
    (the parser keeps the last): the JSON readers of rsolc refuse it
    (:func:`rsolc.hdf5.parse_json`).
    """
    if items is None:
        return ()
    if not isinstance(items, Sequence) or isinstance(items, (str, bytes)):
        raise InputError(f"{where}: expected a list of {{name, params}}, got {items!r}")
    out: list[EffectSetting] = []
    for item in items:
        if not isinstance(item, Mapping) or not isinstance(item.get("name"), str):
            raise InputError(f"{where}: each effect needs a name, got {item!r}")
        extra = sorted(map(str, set(item) - _ENTRY_KEYS))
        if extra:
            raise InputError(
                f"{where}: effect {item['name']!r} has unknown key(s) {', '.join(extra)}; "
                "expected name, params, draws"
            )
        params = item.get("params", {})
        draws = item.get("draws", {})
        if not isinstance(params, Mapping) or not isinstance(draws, Mapping):
            raise InputError(f"{where}: params and draws of {item['name']!r} must be mappings")
        for key in (*params, *draws):
            if not isinstance(key, str):
                raise InputError(
                    f"{where}: effect {item['name']!r}: parameter name {key!r} is not text"
                )
        fixed = {k: v for k, v in params.items() if k not in draws}
        out.append(get_effect(item["name"]).setting(draws, **fixed))
    return check_unique(out)
