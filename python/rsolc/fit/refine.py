"""PRAXIS refinement settings shared by every fit (NLopt's LN_PRAXIS, in C++).

PRAXIS takes random steps when it stalls; its generator is seeded from the
fit's (seed, run, stream) key, so a refinement repeats exactly.
"""

from __future__ import annotations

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


def to_search(x: F64, log_scale: tuple[bool, ...]) -> F64:
    """Parameters to the search space: log10 where ``log_scale``, else as they are."""
    log = np.array(log_scale)
    return np.where(log, np.log10(np.where(log, x, 1.0)), x)


def from_search(u: F64, log_scale: tuple[bool, ...]) -> F64:
    """Inverse of :func:`to_search`."""
    log = np.array(log_scale)
    return np.ascontiguousarray(np.where(log, 10.0**u, u))
