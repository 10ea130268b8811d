"""Probe, not rsolc's physics: simulate the default dataset with the rotation
angle read as theta(t) = omega(t) * t instead of the ERRATA's integral of omega,
on the paper's printed ranges (no minimum rotation).

This tests whether the paper's per-class results (inactive 60 %, tumbling
94 %) could come from that reading of Eq. 6; models/README.md has the answer
(they do not: inactive stays at 99 %).

Usage:
  .venv/bin/python scripts/probe_theta_reading.py theta.h5
  .venv/bin/rsolc train theta.h5 --arch paper -o theta_paper.keras --seed 1
  .venv/bin/rsolc evaluate theta_paper.keras theta.h5
"""

from __future__ import annotations

import argparse
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

import rsolc.attitude.maneuvers
from rsolc.dataset.draws import ManeuverRanges, SimulationConfig
from rsolc.dataset.jobs import prepare_job, simulate_dataset

_integral = rsolc.attitude.maneuvers.Maneuver.rate_and_angle


def _rate_times_t(self: Any, t_s: ArrayLike) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
    rate, _ = _integral(self, t_s)
    return rate, rate * np.ascontiguousarray(t_s, dtype=np.float64).reshape(-1)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("output")
    ap.add_argument("-n", "--curves", type=int, default=7500)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    args = ap.parse_args()
    # Replaced in this process only; worker processes are forked from it.
    rsolc.attitude.maneuvers.Maneuver.rate_and_angle = _rate_times_t  # type: ignore[method-assign]
    cfg = SimulationConfig(
        n_curves=args.curves, seed=args.seed, ranges=ManeuverRanges(min_rotation_deg=0.0)
    )
    simulate_dataset(cfg, prepare_job(), args.output, workers=args.workers)
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
