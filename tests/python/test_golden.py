"""Golden reference curves: the shipped CubeSat on a fixed synthetic pass.

The files in tests/golden hold the noise-free electrons, the SNR and the
counts of two curves (a 12 deg/s tumble and an inactive satellite). Any
change to the physics, the shipped data or the random numbers shows up
here. After a deliberate change, regenerate them with
``RSOLC_UPDATE_GOLDEN=1 .venv/bin/python -m pytest tests/python/test_golden.py``
and say why in the commit message.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

from rsolc import load_material_table, load_satellite, load_site, load_telescope, observe
from rsolc.attitude.maneuvers import Maneuver, to_mesh_frame
from rsolc.geometry.synthetic import overhead_pass
from rsolc.paths import DEFAULT_MATERIALS, DEFAULT_MESH, DEFAULT_SITE, DEFAULT_TELESCOPE, data_path

GOLDEN = Path(__file__).resolve().parents[1] / "golden"
CASES = {
    "tumbling_12deg_s": Maneuver("tumbling", omega0_deg_s=12.0),
    "inactive": Maneuver("inactive"),
}


def simulate(maneuver: Maneuver) -> dict[str, np.ndarray]:
    model = load_satellite(
        data_path(DEFAULT_MESH), load_material_table(data_path(DEFAULT_MATERIALS))
    )
    g = overhead_pass(altitude_km=600.0, max_elevation_deg=65.0, sun_azimuth_deg=250.0)
    axis = np.array([0.0, 1.0, 0.0])
    r0 = np.array([[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]])
    sun = to_mesh_frame(maneuver, axis, r0, g.t_s, g.sun)
    obs = to_mesh_frame(maneuver, axis, r0, g.t_s, g.observer)
    res = observe(
        model,
        load_telescope(data_path(DEFAULT_TELESCOPE)),
        load_site(data_path(DEFAULT_SITE)),
        sun,
        obs,
        g.range_km,
        90.0 - g.elevation_deg,
        angular_rate_deg_s=g.angular_rate_deg_s,
        seed=2024,
        curve_index=0,
    )
    return {"t_s": g.t_s, "electrons": res.electrons, "snr": res.snr, "counts": res.counts}


@pytest.mark.parametrize("name", sorted(CASES))
def test_golden_curve(name: str) -> None:
    got = simulate(CASES[name])
    path = GOLDEN / f"{name}.csv"
    if os.environ.get("RSOLC_UPDATE_GOLDEN") == "1":
        table = np.column_stack([got["t_s"], got["electrons"], got["snr"], got["counts"]])
        np.savetxt(
            path,
            table,
            delimiter=",",
            fmt=["%.1f", "%.17g", "%.17g", "%d"],
            header="t_s,electrons,snr,counts",
            comments="",
        )
    want = np.loadtxt(path, delimiter=",", skiprows=1)
    np.testing.assert_allclose(got["electrons"], want[:, 1], rtol=1e-10, atol=0)
    np.testing.assert_allclose(got["snr"], want[:, 2], rtol=1e-10, atol=0)
    # Counts are a floor of a noisy value: a last-digit libm difference on
    # another machine may move one across an integer, never further.
    diff = np.abs(got["counts"] - want[:, 3].astype(np.int64))
    assert diff.max() <= 1
    assert np.count_nonzero(diff) <= 2
