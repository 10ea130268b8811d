"""The one bounded-parameter type: a named value with a default, a box and a
unit, searched linearly or in log10. Effects declare their parameters with it
(rsolc.physics), fit-curve its maneuver forms, fit-brdf its search box and
diagnose its candidates' free knobs."""

from __future__ import annotations

import math
from dataclasses import dataclass


@dataclass(frozen=True)
class Parameter:
    """One bounded parameter.

    Attributes
    ----------
    name : str
        Name with its unit where it could be doubted (``offset_s``, ``h_atm_km``).
    default : float
        Value when nothing else gives one (an effect's default; a fit's typical start).
    lower, upper : float
        Bounds (inclusive), also the box a fit searches.
    unit : str
        Unit for humans ("" for dimensionless).
    free : bool
        Whether a fit (fit-curve, diagnose) may free it.
    doc : str
        One line: what it is.
    log : bool
        Searched in log10 (it spans decades; ``lower`` > 0).
    """

    name: str
    default: float
    lower: float
    upper: float
    unit: str = ""
    free: bool = True
    doc: str = ""
    log: bool = False

    def __post_init__(self) -> None:
        if not (self.lower <= self.default <= self.upper):
            raise ValueError(
                f"parameter {self.name}: default {self.default} "
                f"outside [{self.lower}, {self.upper}]"
            )
        if self.log and not self.lower > 0:
            raise ValueError(f"parameter {self.name}: a log-scaled parameter needs lower > 0")

    def to_search(self, value: float) -> float:
        """A value in search units (log10 where ``log``)."""
        return math.log10(value) if self.log else value

    def from_search(self, s: float) -> float:
        """Inverse of :meth:`to_search`."""
        return float(10.0**s) if self.log else float(s)

    @property
    def search_box(self) -> tuple[float, float]:
        """The bounds in search units."""
        return self.to_search(self.lower), self.to_search(self.upper)


class ParameterBox:
    """What a fit's box of :class:`Parameter` s (its ``parameters``) gives as
    tuples: names, bounds and which are searched in log10."""

    parameters: tuple[Parameter, ...]

    @property
    def names(self) -> tuple[str, ...]:
        return tuple(p.name for p in self.parameters)

    @property
    def lower(self) -> tuple[float, ...]:
        return tuple(p.lower for p in self.parameters)

    @property
    def upper(self) -> tuple[float, ...]:
        return tuple(p.upper for p in self.parameters)

    @property
    def log(self) -> tuple[bool, ...]:
        return tuple(p.log for p in self.parameters)
