"""The main job until TLE passes exist: a few curves of the shipped CubeSat.

One curve per class on synthetic overhead passes, with the shipped
telescope and site, summarised per curve.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from rsolc.attitude import Maneuver, random_axis, random_rotation, to_mesh_frame
from rsolc.engine import observe
from rsolc.materials import load_material_table
from rsolc.model import load_satellite
from rsolc.paths import (
    DEFAULT_MATERIALS,
    DEFAULT_MESH,
    DEFAULT_SITE,
    DEFAULT_TELESCOPE,
    data_path,
)
from rsolc.profiles import load_site, load_telescope
from rsolc.random import generator
from rsolc.synthetic import overhead_pass

#: Example maneuvers, one per class, in the paper's parameter ranges.
_EXAMPLES = (
    Maneuver("tumbling", omega0_deg_s=12.0),
    Maneuver("stabilizing_damped", omega0_deg_s=10.0, half_life_s=45.0, period_s=48.0),
    Maneuver("accelerating_constant", omega0_deg_s=10.0, alpha_deg_s2=0.067),
    Maneuver("inactive"),
)


@dataclass(frozen=True)
class CurveSummary:
    """One row of the demo's table."""

    index: int
    label: str
    kind: str
    omega0_deg_s: float
    max_elevation_deg: float
    peak_snr: float
    median_counts: float
    brightest_mag: float
    faintest_mag: float

    def as_dict(self) -> dict[str, Any]:
        """JSON-ready form."""
        return dict(self.__dict__)


def run_demo(n_curves: int = 4, seed: int = 0) -> list[CurveSummary]:
    """Simulate ``n_curves`` curves cycling through the four classes.

    Parameters
    ----------
    n_curves : int
        How many curves.
    seed : int
        Seed of the run; curve i's draws are keyed by (seed, i).

    Returns
    -------
    list of CurveSummary
    """
    table = load_material_table(data_path(DEFAULT_MATERIALS))
    model = load_satellite(data_path(DEFAULT_MESH), table)
    telescope = load_telescope(data_path(DEFAULT_TELESCOPE))
    site = load_site(data_path(DEFAULT_SITE))
    rows = []
    for i in range(n_curves):
        rng = generator(seed, i, "demo")
        maneuver = _EXAMPLES[i % len(_EXAMPLES)]
        geometry = overhead_pass(max_elevation_deg=float(rng.uniform(35.0, 88.0)))
        axis, initial = random_axis(rng), random_rotation(rng)
        sun = to_mesh_frame(maneuver, axis, initial, geometry.t_s, geometry.sun)
        obs = to_mesh_frame(maneuver, axis, initial, geometry.t_s, geometry.observer)
        result = observe(
            model,
            telescope,
            site,
            sun,
            obs,
            geometry.range_km,
            90.0 - geometry.elevation_deg,
            angular_rate_deg_s=geometry.angular_rate_deg_s,
            seed=seed,
            curve_index=i,
        )
        finite = result.magnitude[np.isfinite(result.magnitude)]
        rows.append(
            CurveSummary(
                index=i,
                label=maneuver.label,
                kind=maneuver.kind,
                omega0_deg_s=maneuver.omega0_deg_s,
                max_elevation_deg=float(geometry.elevation_deg.max()),
                peak_snr=float(result.snr.max()),
                median_counts=float(np.median(result.counts)),
                brightest_mag=float(finite.min()) if finite.size else float("inf"),
                faintest_mag=float(finite.max()) if finite.size else float("inf"),
            )
        )
    return rows
