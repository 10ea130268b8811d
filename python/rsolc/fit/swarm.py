"""Particle-swarm seeding (PySwarms' GlobalBestPSO) shared by every fit.

The objective takes the whole swarm, shape (P, D), and returns (P,) costs, so
a fit evaluates every particle in one engine call per iteration. The swarm's
random numbers are keyed by (seed, run, stream) through rsolc.rng.
"""

from __future__ import annotations

import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.rng import seeded_global_numpy

F64 = NDArray[np.float64]

#: PySwarms sets the root logger to INFO and writes report.log unless LOG_CFG
#: names a logging configuration before it is imported.
_LOG_CFG = Path(__file__).resolve().parents[1] / "pyswarms_logging.yaml"


@dataclass(frozen=True)
class SwarmSettings:
    """The swarm: size, iterations and the PSO coefficients (paper Sect. 5.3)."""

    particles: int = 1000
    iterations: int = 100
    c1: float = 0.5
    c2: float = 0.3
    w: float = 0.9

    def __post_init__(self) -> None:
        if self.particles < 2 or self.iterations < 1:
            raise InputError("need at least 2 particles and 1 iteration")


def import_pyswarms() -> object:
    """PySwarms, imported quietly (no root-logger change, no report.log)."""
    os.environ.setdefault("LOG_CFG", str(_LOG_CFG))
    import pyswarms

    return pyswarms


def run_swarm(
    objective: Callable[[F64], F64],
    lower: F64,
    upper: F64,
    settings: SwarmSettings,
    *,
    seed: int,
    run: int,
    stream: str,
    init_pos: F64 | None = None,
) -> tuple[float, F64]:
    """Minimise ``objective`` over the box [lower, upper] with a global-best swarm.

    Parameters
    ----------
    objective : callable
        Costs of a whole swarm: (P, D) -> (P,).
    lower, upper : ndarray (D,)
        The box, in the search space the objective takes.
    settings : SwarmSettings
    seed, run : int
        The random-number key; ``stream`` names the fit (e.g. ``"brdf-pso"``).
    init_pos : ndarray (particles, D), optional
        The particles' starting positions (default: uniform in the box).

    Returns
    -------
    (float, ndarray)
        The best cost and the best position.
    """
    costs, positions = swarm_candidates(
        objective,
        lower,
        upper,
        settings,
        seed=seed,
        run=run,
        stream=stream,
        init_pos=init_pos,
        count=1,
    )
    return float(costs[0]), positions[0]


def swarm_candidates(
    objective: Callable[[F64], F64],
    lower: F64,
    upper: F64,
    settings: SwarmSettings,
    *,
    seed: int,
    run: int,
    stream: str,
    init_pos: F64 | None = None,
    count: int = 1,
    min_separation: float = 0.05,
) -> tuple[F64, F64]:
    """:func:`run_swarm`, returning up to ``count`` distinct optima, best first:
    the global best, then the particles' personal bests in order of cost, each
    kept only if it lies at least ``min_separation`` of the box's size (per
    coordinate, max norm) from every one kept before — starts for local
    refinement in other basins. Costs (k,) and positions (k, D)."""
    pyswarms: object = import_pyswarms()
    lo, hi = np.asarray(lower, dtype=np.float64), np.asarray(upper, dtype=np.float64)
    with seeded_global_numpy(seed, run, stream):
        optimizer = pyswarms.single.GlobalBestPSO(  # type: ignore[attr-defined]
            n_particles=settings.particles,
            dimensions=int(lo.size),
            options={"c1": settings.c1, "c2": settings.c2, "w": settings.w},
            bounds=(lo, hi),
            init_pos=init_pos,
        )
        cost, best = optimizer.optimize(objective, iters=settings.iterations, verbose=False)
    costs = [float(cost)]
    kept = [np.asarray(best, dtype=np.float64)]
    if count > 1:
        scale = np.where(hi > lo, hi - lo, 1.0)
        pc = np.asarray(optimizer.swarm.pbest_cost, dtype=np.float64)
        pp = np.asarray(optimizer.swarm.pbest_pos, dtype=np.float64)
        for i in np.argsort(pc, kind="stable"):
            if len(kept) >= count:
                break
            if all(np.max(np.abs(pp[i] - k) / scale) >= min_separation for k in kept):
                costs.append(float(pc[i]))
                kept.append(pp[i])
    return np.asarray(costs), np.asarray(kept)
