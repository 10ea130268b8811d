"""The optional physics effects, each against its limit cases, its reference
values (shared/reference/PHYSICS-EXTRAS.md) and its NumPy twin
(rsolc.reference.effects). The registry-wide checks (effects off = golden,
round trips, bad names) are in test_physics_registry.py."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rsolc import load_material_table, load_satellite, load_site, load_telescope, observe, reference
from rsolc.dataset.block import simulate_block
from rsolc.dataset.draws import SimulationConfig
from rsolc.errors import InputError
from rsolc.paths import DEFAULT_MATERIALS, DEFAULT_MESH, DEFAULT_SITE, DEFAULT_TELESCOPE, data_path
from rsolc.physics import get_effect, parse_effects
from rsolc.physics.scintillation import scintillation_variance_fraction
from rsolc.physics.time_offset import shift_series

from .test_golden import CASES
from .test_golden import simulate as golden_curve
from .test_simulate import Engine, engine, job  # noqa: F401 - session fixtures

# --------------------------------------------------------------------------- scintillation


@pytest.mark.parametrize(("airmass", "sigma"), [(1.0, 0.024), (1.5, 0.045), (2.0, 0.069)])
def test_scintillation_matches_the_reference_values(airmass: float, sigma: float) -> None:
    # PHYSICS-EXTRAS.md: D = 0.25 m, t = 0.1 s, h = 300 m, C_Y = 1 (Young).
    got = float(np.sqrt(scintillation_variance_fraction(0.25, 0.1, airmass, 300.0, 1.0)))
    assert got == pytest.approx(sigma, abs=5e-4)


def test_scintillation_scales_as_young_says() -> None:
    base = scintillation_variance_fraction(0.25, 0.1, 1.0, 0.0, 1.0)
    assert scintillation_variance_fraction(0.5, 0.1, 1.0, 0.0, 1.0) == pytest.approx(
        base * 2.0 ** (-4.0 / 3.0), rel=1e-14
    )
    assert scintillation_variance_fraction(0.25, 0.2, 1.0, 0.0, 1.0) == pytest.approx(base / 2)
    assert scintillation_variance_fraction(0.25, 0.1, 1.0, 0.0, 1.5) == pytest.approx(base * 2.25)


def _observe_synthetic(physics: str) -> object:
    from rsolc.attitude.maneuvers import Maneuver, to_mesh_frame
    from rsolc.geometry.synthetic import overhead_pass

    model = load_satellite(
        data_path(DEFAULT_MESH), load_material_table(data_path(DEFAULT_MATERIALS))
    )
    g = overhead_pass(altitude_km=600.0, max_elevation_deg=40.0)
    axis, r0 = np.array([0.0, 1.0, 0.0]), np.eye(3)
    m = Maneuver("tumbling", omega0_deg_s=12.0)
    return observe(
        model,
        load_telescope(data_path(DEFAULT_TELESCOPE)),
        load_site(data_path(DEFAULT_SITE)),
        to_mesh_frame(m, axis, r0, g.t_s, g.sun),
        to_mesh_frame(m, axis, r0, g.t_s, g.observer),
        g.range_km,
        90.0 - g.elevation_deg,
        angular_rate_deg_s=g.angular_rate_deg_s,
        seed=7,
        effects=parse_effects(physics),
    ), g


def test_scintillation_adds_mu2_sigma2_as_the_twin_computes() -> None:
    off, g = _observe_synthetic("")
    on, _ = _observe_synthetic("scintillation:c_y=1.5")
    telescope = load_telescope(data_path(DEFAULT_TELESCOPE))
    site = load_site(data_path(DEFAULT_SITE))
    extra = reference.scintillation_variance(
        off.electrons,
        np.radians(90.0 - g.elevation_deg),
        telescope.aperture_m,
        telescope.integration_time_s,
        site.height_m,
        1.5,
    )
    np.testing.assert_array_equal(on.electrons, off.electrons)  # the mean is untouched
    np.testing.assert_allclose(on.variance - off.variance, extra, rtol=1e-9, atol=1e-9)
    assert np.all(extra > 0)
    # Eq. 25's SNR gains the same term: 1/SNR'^2 = 1/SNR^2 + sigma_I^2.
    frac = extra / off.electrons**2
    np.testing.assert_allclose(1 / on.snr**2, 1 / off.snr**2 + frac, rtol=1e-12)
    assert not np.array_equal(on.counts, off.counts)


def test_scintillation_with_c_y_zero_changes_nothing() -> None:
    off, _ = _observe_synthetic("")
    zero, _ = _observe_synthetic("scintillation:c_y=0")
    for field in ("electrons", "variance", "snr", "counts"):
        np.testing.assert_array_equal(getattr(zero, field), getattr(off, field))


# --------------------------------------------------------------------------- time_offset


def test_shift_series_against_its_twin() -> None:
    rng = np.random.default_rng(3)
    t = np.arange(50) / 10.0
    v = rng.normal(size=(2, 50))
    for offset in (-0.37, 0.0, 0.1, 0.25, 1.3):
        at = t - offset
        got = shift_series(t, v, at)
        for c in range(2):
            np.testing.assert_allclose(got[c], reference.shifted_linear(t, v[c], at), rtol=1e-12)
    # Grid points are reproduced exactly; a line is continued exactly past the ends.
    np.testing.assert_array_equal(shift_series(t, v, t), v)
    line = 2.0 + 3.0 * t[None, :]
    np.testing.assert_allclose(shift_series(t, line, t - 0.35), 2.0 + 3.0 * (t - 0.35)[None, :])


def test_time_offset_zero_is_bit_identical(engine: Engine) -> None:  # noqa: F811
    cfg = SimulationConfig(n_curves=3, seed=4)
    args = (engine.catalog, engine.model, engine.telescope, engine.site)
    plain = simulate_block(0, 3, cfg, *args)
    zero = simulate_block(
        0, 3, dataclasses.replace(cfg, effects=parse_effects("time_offset")), *args
    )
    for key, value in plain.items():
        assert np.array_equal(value, zero[key], equal_nan=value.dtype.kind == "f"), key


@pytest.mark.parametrize("k", [1, 3])
def test_time_offset_of_whole_samples_delays_the_curve(engine: Engine, k: int) -> None:  # noqa: F811
    # Tags late by k samples: the sample tagged t_i shows the true t_{i-k}.
    cfg = SimulationConfig(n_curves=4, seed=4)
    args = (engine.catalog, engine.model, engine.telescope, engine.site)
    plain = simulate_block(0, 4, cfg, *args)
    offset = k / cfg.rate_hz
    late = simulate_block(
        0,
        4,
        dataclasses.replace(cfg, effects=parse_effects(f"time_offset:offset_s={offset}")),
        *args,
    )
    e0 = plain["series/electrons"].astype(np.float64)
    e1 = late["series/electrons"].astype(np.float64)
    np.testing.assert_allclose(e1[:, k:], e0[:, :-k], rtol=2e-6, atol=1e-3)  # float32 series
    assert not np.allclose(e1, e0)


def test_time_offset_needs_sample_times() -> None:
    # observe() takes mesh-frame directions without times: nothing to shift.
    with pytest.raises(InputError, match="time_offset needs increasing sample times"):
        _observe_synthetic("time_offset:offset_s=0.1")


def test_effects_declare_their_parameters() -> None:
    s = get_effect("scintillation")
    assert s.stage == "noise" and s.parameter("c_y").default == 1.5
    t = get_effect("time_offset")
    assert t.stage == "geometry" and t.parameter("offset_s").unit == "s"
    assert all(p.free for p in (*s.parameters, *t.parameters))


def test_golden_curves_without_effects_still_hold() -> None:
    for case in CASES.values():
        assert np.isfinite(golden_curve(case)["electrons"]).all()


# --------------------------------------------------------------------------- twilight_sky


@pytest.mark.parametrize(
    ("depression", "m_v"), [(6, 13.30), (8, 15.88), (10, 18.00), (12, 19.67), (15, 21.32)]
)
def test_twilight_magnitude_matches_the_reference_values(depression: float, m_v: float) -> None:
    from rsolc.physics.twilight_sky import twilight_magnitude

    assert float(twilight_magnitude(depression)) == pytest.approx(m_v, abs=0.006)


def test_twilight_fades_monotonically_past_the_fit() -> None:
    from rsolc.physics.twilight_sky import sky_flux_ratio, twilight_magnitude

    d = np.linspace(5.0, 30.0, 251)
    assert np.all(np.diff(twilight_magnitude(d)) > 0)
    ratio = sky_flux_ratio(np.radians(-d), 21.0, 1.0)
    assert np.all(np.diff(ratio) < 0) and ratio[-1] == pytest.approx(1.0, abs=0.05)


def _core_dicts(engine: Engine) -> tuple[dict[str, float], dict[str, float]]:  # noqa: F811
    def plain(obj: object) -> dict[str, float]:
        return {
            k: float(getattr(obj, k)) for k in dir(obj) if not k.startswith("_") and k != "validate"
        }

    return plain(engine.telescope.to_core()), plain(engine.site.atmosphere())


def test_twilight_sky_raises_the_background_as_the_twin_computes(engine: Engine) -> None:  # noqa: F811
    from rsolc import _core
    from rsolc.attitude.maneuvers import Maneuver, to_mesh_frame
    from rsolc.attitude.models import BodyFixed
    from rsolc.geometry.synthetic import overhead_pass
    from rsolc.pipeline import Geometry, simulate_curves

    g = overhead_pass(altitude_km=600.0, max_elevation_deg=50.0)
    m, axis, r0 = Maneuver("tumbling", omega0_deg_s=8.0), np.array([0.0, 0.0, 1.0]), np.eye(3)
    n = g.t_s.size
    altitude = np.radians(np.linspace(-7.0, -13.0, n))  # civil to nautical twilight
    geometry = Geometry(
        times_s=g.t_s,
        sun=to_mesh_frame(m, axis, r0, g.t_s, g.sun)[None],
        observer=to_mesh_frame(m, axis, r0, g.t_s, g.observer)[None],
        range_m=g.range_km[None] * 1e3,
        zenith_rad=np.radians(90.0 - g.elevation_deg)[None],
        angular_rate_rad_s=np.radians(g.angular_rate_deg_s)[None],
        illumination=np.ones((1, n)),
        sun_altitude_rad=altitude[None],
    )

    def run(physics: str) -> object:
        return simulate_curves(
            engine.model,
            engine.telescope,
            engine.site,
            geometry,
            [BodyFixed()],
            seed=1,
            effects=parse_effects(physics),
        ).signal

    off, on = run(""), run("twilight_sky:scale=2")
    tel, atm = _core_dicts(engine)
    twin = reference.twilight_sky_rate(altitude, tel, atm, 2.0)
    night = _core.sky_electron_rate(engine.telescope.to_core(), engine.site.atmosphere())
    np.testing.assert_allclose(off.q_sky[0], night, rtol=1e-15)
    np.testing.assert_allclose(on.q_sky[0], twin, rtol=1e-10)
    assert twin[0] > 10 * night and twin[-1] < 3 * night  # bright at 7 deg, near night at 13
    t = engine.telescope.integration_time_s
    np.testing.assert_allclose(
        on.variance[0] - off.variance[0], off.m_dl[0] * (twin - night) * t, rtol=1e-9
    )
    np.testing.assert_array_equal(on.mean, off.mean)
    assert np.all(on.snr <= off.snr) and np.all(on.snr[off.snr > 0] < off.snr[off.snr > 0])


def test_twilight_sky_scale_zero_changes_nothing(engine: Engine) -> None:  # noqa: F811
    cfg = SimulationConfig(n_curves=3, seed=4)
    args = (engine.catalog, engine.model, engine.telescope, engine.site)
    plain = simulate_block(0, 3, cfg, *args)
    zero = simulate_block(
        0, 3, dataclasses.replace(cfg, effects=parse_effects("twilight_sky:scale=0")), *args
    )
    for key, value in plain.items():
        assert np.array_equal(value, zero[key], equal_nan=value.dtype.kind == "f"), key


def test_twilight_sky_needs_the_suns_altitude() -> None:
    with pytest.raises(InputError, match="twilight_sky needs the Sun's altitude"):
        _observe_synthetic("twilight_sky")
