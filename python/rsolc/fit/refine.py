"""PRAXIS refinement settings shared by every fit (NLopt's LN_PRAXIS, in C++).

PRAXIS takes random steps when it stalls; its generator is seeded from the
fit's (seed, run, stream) key, so a refinement repeats exactly.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rsolc.rng import generator

F64 = NDArray[np.float64]


@dataclass(frozen=True)
class RefineSettings:
    """Stopping rules of a bounded PRAXIS refinement."""

    enabled: bool = True
    max_evaluations: int = 20000
    xtol_rel: float = 1e-10
    ftol_rel: float = 1e-14


def praxis_seed(seed: int, run: int, stream: str) -> int:
    """The seed of NLopt's generator for one refinement."""
    return int(generator(seed, run, stream).integers(2**32))


@dataclass(frozen=True)
class Refined:
    """The end of a refinement: the point, its objective value, the evaluations spent."""

    x: F64
    value: float
    evaluations: int


def praxis(
    cost: Callable[[F64], float],
    x0: F64,
    lower: F64,
    upper: F64,
    settings: RefineSettings,
    *,
    seed: int,
) -> Refined:
    """Bounded PRAXIS (NLopt's LN_PRAXIS, in C++) of ``cost`` from ``x0`` within
    [lower, upper] under ``settings``' stopping rules; ``seed`` seeds its random
    steps (:func:`praxis_seed`). The one way every fit refines."""
    from rsolc import _core

    r = _core.refine_praxis(
        cost,
        x0,
        lower,
        upper,
        xtol_rel=settings.xtol_rel,
        ftol_rel=settings.ftol_rel,
        max_evaluations=settings.max_evaluations,
        seed=seed,
    )
    return Refined(np.asarray(r["x"]), float(r["value"]), int(r["evaluations"]))


def to_search(x: F64, log_scale: tuple[bool, ...]) -> F64:
    """Parameters to the search space: log10 where ``log_scale``, else as they are."""
    log = np.array(log_scale)
    return np.where(log, np.log10(np.where(log, x, 1.0)), x)


def from_search(u: F64, log_scale: tuple[bool, ...]) -> F64:
    """Inverse of :func:`to_search`."""
    log = np.array(log_scale)
    return np.ascontiguousarray(np.where(log, 10.0**u, u))
