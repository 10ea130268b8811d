"""Track geometry at given times (rsolc.geometry.track) against the pass catalogue."""

from __future__ import annotations

import numpy as np
import pytest

from rsolc.dataset.jobs import JobInputs
from rsolc.errors import InputError
from rsolc.geometry.catalog import PassCatalog
from rsolc.geometry.tle import read_tles
from rsolc.geometry.track import track_fields
from rsolc.radiometry.profiles import load_site

from .test_simulate import job  # noqa: F401 - session fixture

#: What the catalogue's frame segments and 1 s steps allow (pass_search tests use the same).
TOLERANCE = {
    "sun": 1e-6,
    "observer": 1e-6,
    "range_km": 1e-3,
    "elevation_deg": 1e-4,
    "azimuth_deg": 1e-3,
    "sun_altitude_deg": 0.01,
    "illumination": 1e-3,
    "phase_angle_deg": 1e-4,
    "position_km": 1e-3,
}


def test_track_fields_equal_the_catalogues_at_its_sample_times(
    job: JobInputs,  # noqa: F811
) -> None:
    catalog = PassCatalog.load(job.passes)
    tles = sorted(read_tles(job.tle), key=lambda t: t.epoch_unix)
    site = load_site(job.site)
    for i in (0, catalog.n_passes - 1):
        a = catalog.pass_arrays(i)
        got = track_fields([tles[int(catalog.tle_index[i])]], site, a["t_unix"])
        for name, tol in TOLERANCE.items():
            np.testing.assert_allclose(got[name], a[name], rtol=0, atol=tol, err_msg=name)
        np.testing.assert_allclose(got["sun_distance_km"], a["sun_distance_km"], rtol=1e-7)
        # The apparent rate: central differences of the same directions.
        np.testing.assert_allclose(got["angular_rate_deg_s"], a["angular_rate_deg_s"], rtol=1e-3)


def test_track_refuses_what_it_cannot_compute(job: JobInputs) -> None:  # noqa: F811
    catalog = PassCatalog.load(job.passes)
    tles = read_tles(job.tle)
    site = load_site(job.site)
    t = catalog.pass_arrays(0)["t_unix"]
    with pytest.raises(InputError, match="below the horizon at sample 0"):
        track_fields(tles, site, t - 3 * 3600.0)
    with pytest.raises(InputError, match="increasing sample times"):
        track_fields(tles, site, t[::-1])
