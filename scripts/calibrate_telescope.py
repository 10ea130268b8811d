"""How the default telescope's aperture was chosen (data/README.md).

Simulates the shipped CubeSat on random synthetic passes (500–750 km
circular orbits, culmination 30–89 deg, Sun 12–25 deg below the horizon,
random 120 s windows, inactive and tumbling curves) for several apertures at
f/4 and prints the fraction of curves in each Fig. 13a peak-SNR bin
(<15, 15–20, 20–25, 25–30, >=30). The shipped profile takes the aperture
whose distribution fills every bin.

Usage: .venv/bin/python scripts/calibrate_telescope.py [APERTURE_M ...]
"""

from __future__ import annotations

import dataclasses
import sys

import numpy as np

from rsolc.attitude.maneuvers import Maneuver, random_axis, random_rotation, to_mesh_frame
from rsolc.geometry.synthetic import overhead_pass
from rsolc.paths import DEFAULT_MATERIALS, DEFAULT_MESH, DEFAULT_SITE, DEFAULT_TELESCOPE, data_path
from rsolc.pipeline import observe
from rsolc.radiometry.profiles import load_site, load_telescope
from rsolc.reflectance.materials import load_material_table
from rsolc.reflectance.satellite import load_satellite

BINS = (0.0, 15.0, 20.0, 25.0, 30.0, np.inf)


def main(apertures: list[float]) -> None:
    model = load_satellite(
        data_path(DEFAULT_MESH), load_material_table(data_path(DEFAULT_MATERIALS))
    )
    base = load_telescope(data_path(DEFAULT_TELESCOPE))
    site = load_site(data_path(DEFAULT_SITE))
    rng = np.random.default_rng(5)
    cases = []
    for i in range(300):
        g = overhead_pass(
            altitude_km=rng.uniform(500, 750),
            max_elevation_deg=rng.uniform(30, 89),
            sun_altitude_deg=rng.uniform(-25, -12),
            sun_azimuth_deg=rng.uniform(0, 360),
            offset_s=rng.uniform(-150, 150),
        )
        if g.elevation_deg.min() < 20:
            continue
        m = Maneuver(("inactive", "tumbling")[i % 2], omega0_deg_s=rng.uniform(0, 30))
        cases.append((g, m, random_axis(rng), random_rotation(rng)))
    print("aperture_m  curves  median   <15  15-20 20-25 25-30  >=30")
    for d in apertures:
        tel = dataclasses.replace(base, aperture_m=d, focal_length_m=4 * d)
        peaks = []
        for g, m, axis, r0 in cases:
            s = to_mesh_frame(m, axis, r0, g.t_s, g.sun)
            o = to_mesh_frame(m, axis, r0, g.t_s, g.observer)
            r = observe(
                model,
                tel,
                site,
                s,
                o,
                g.range_km,
                90 - g.elevation_deg,
                angular_rate_deg_s=g.angular_rate_deg_s,
            )
            peaks.append(r.snr.max())
        p = np.array(peaks)
        frac = np.histogram(p, BINS)[0] / p.size
        print(
            f"{d:10.3f}  {p.size:6d}  {np.median(p):6.1f}  " + " ".join(f"{x:5.2f}" for x in frac)
        )


if __name__ == "__main__":
    main([float(a) for a in sys.argv[1:]] or [0.5, 0.35, 0.3, 0.25, 0.2])
