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


def assert_same_blocks(a: dict, b: dict) -> None:
    """Every array of two simulate_block results equal, bit for bit (NaN = NaN)."""
    for key, value in a.items():
        assert np.array_equal(value, b[key], equal_nan=value.dtype.kind == "f"), key


def _with_and_without(engine: Engine, n: int, physics: str) -> tuple[dict, dict]:  # noqa: F811
    """Curves 0 .. n-1 of seed 4 on the engine's passes, without and with ``physics``."""
    cfg = SimulationConfig(n_curves=n, seed=4)
    args = (engine.catalog, engine.model, engine.telescope, engine.site)
    with_fx = dataclasses.replace(cfg, effects=parse_effects(physics))
    return simulate_block(0, n, cfg, *args), simulate_block(0, n, with_fx, *args)


def test_time_offset_zero_is_bit_identical(engine: Engine) -> None:  # noqa: F811
    plain, zero = _with_and_without(engine, 3, "time_offset")
    assert_same_blocks(plain, zero)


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


def _body_fixed(engine: Engine, geometry: object, physics: str) -> object:  # noqa: F811
    """simulate_curves of one mesh-frame geometry (BodyFixed), noise key (1, 0)."""
    from rsolc.attitude.models import BodyFixed
    from rsolc.pipeline import simulate_curves

    return simulate_curves(
        engine.model,
        engine.telescope,
        engine.site,
        geometry,  # type: ignore[arg-type]
        [BodyFixed()],
        seed=1,
        effects=parse_effects(physics),
    )


def test_twilight_sky_raises_the_background_as_the_twin_computes(engine: Engine) -> None:  # noqa: F811
    from rsolc import _core
    from rsolc.attitude.maneuvers import Maneuver, to_mesh_frame
    from rsolc.geometry.synthetic import overhead_pass
    from rsolc.pipeline import Geometry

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
        return _body_fixed(engine, geometry, physics).signal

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
    plain, zero = _with_and_without(engine, 3, "twilight_sky:scale=0")
    assert_same_blocks(plain, zero)


def test_twilight_sky_needs_the_suns_altitude() -> None:
    with pytest.raises(InputError, match="twilight_sky needs the Sun's altitude"):
        _observe_synthetic("twilight_sky")


# --------------------------------------------------------------------------- earth_shadow


def _shadow_crossing(altitude_km: float = 550.0, n: int = 200) -> tuple[np.ndarray, np.ndarray]:
    """A satellite moving into the Earth's shadow (Sun along +x, orbit in the x-y plane)."""
    r = 6378.137 + altitude_km
    ang = np.radians(np.linspace(110.0, 118.0, n))  # angle from the Sun direction
    sat = np.stack([r * np.cos(ang), r * np.sin(ang), np.zeros(n)], axis=1)
    return sat, np.broadcast_to([1.496e8, 0.0, 0.0], sat.shape)


def test_earth_shadow_without_atmosphere_is_the_conical_model() -> None:
    from rsolc.geometry.shadow import illumination_fraction
    from rsolc.physics.earth_shadow import atmospheric_illumination

    sat, sun = _shadow_crossing()
    bare = atmospheric_illumination(sat, sun, 0.0, 0.0)
    np.testing.assert_array_equal(bare, illumination_fraction(sat, sun))
    # An opaque layer alone is the cone of the larger Earth.
    np.testing.assert_array_equal(
        atmospheric_illumination(sat, sun, 30.0, 0.0),
        illumination_fraction(sat, sun, earth_radius_km=6378.137 + 30.0),
    )


@pytest.mark.parametrize(("h_atm", "scale"), [(12.0, 1.0), (0.0, 3.0), (25.0, 0.5)])
def test_earth_shadow_matches_its_brute_force_twin(h_atm: float, scale: float) -> None:
    from rsolc.physics.earth_shadow import atmospheric_illumination

    sat, sun = _shadow_crossing(n=120)
    got = atmospheric_illumination(sat, sun, h_atm, scale)
    pick = np.flatnonzero((got > 1e-4) & (got < 1 - 1e-4))[::4]  # the fade itself
    assert pick.size >= 5
    twin = reference.atmospheric_illumination(sat[pick], sun[pick], h_atm, scale)
    np.testing.assert_allclose(got[pick], twin, atol=5e-4)


def test_earth_shadow_starts_the_fade_earlier_and_softer() -> None:
    from rsolc.geometry.shadow import illumination_fraction
    from rsolc.physics.earth_shadow import atmospheric_illumination

    sat, sun = _shadow_crossing(n=800)
    cone = illumination_fraction(sat, sun)
    atm = atmospheric_illumination(sat, sun, 12.0, 1.0)
    assert np.all(atm <= cone + 1e-12)  # the atmosphere only removes light
    assert np.all(np.diff(atm) <= 1e-12)  # monotonic fade into the shadow

    def width(nu: np.ndarray) -> int:  # samples from 99 % to 1 %
        return int(np.count_nonzero((nu < 0.99) & (nu > 0.01)))

    first = int(np.argmax(cone < 0.99))
    assert int(np.argmax(atm < 0.99)) < first and width(atm) > width(cone)
    # Smooth in its parameters (PRAXIS refines them): small steps, small changes.
    step = atmospheric_illumination(sat, sun, 12.0 + 1e-3, 1.0) - atm
    assert np.abs(step).max() < 1e-3


def test_earth_shadow_defaults_off_is_bit_identical(engine: Engine) -> None:  # noqa: F811
    plain, zero = _with_and_without(engine, 3, "earth_shadow:h_atm_km=0:grazing_scale=0")
    assert_same_blocks(plain, zero)


def test_earth_shadow_needs_the_satellite_position() -> None:
    with pytest.raises(InputError, match="earth_shadow needs the satellite's geocentric"):
        _observe_synthetic("earth_shadow")


# --------------------------------------------------------------------------- earthshine


@pytest.mark.parametrize(
    ("zenith_deg", "value"),
    [(0, 0.253), (30, 0.219), (60, 0.126), (80, 0.044), (90, 0.008), (95, 0.002)],
)
def test_earthshine_nadir_plate_matches_the_reference_values(
    zenith_deg: float, value: float
) -> None:
    from rsolc.physics.earthshine import plate_irradiance

    r, z = 6378.137 + 550.0, np.radians(zenith_deg)
    pos, sun = np.array([[0.0, 0.0, r]]), np.array([[np.sin(z), 0.0, np.cos(z)]])
    got = 0.3 * float(plate_irradiance(pos, sun, [0.0, 0.0, -1.0])[0])
    assert got == pytest.approx(value, abs=5e-4)  # the values are given to 3 decimals
    if zenith_deg == 0:  # below A (R / (R + h))^2, the value for a uniformly bright disc
        bound = 0.3 * (6378.137 / r) ** 2
        assert 0.99 * bound < got < bound


def _earthshine_geometry(seed: int, n: int) -> tuple[object, np.ndarray, np.ndarray, np.ndarray]:
    """Random samples at 550 km: solar zenith 0-100 deg at the sub-satellite point,
    observer within ~60 deg of nadir; one frame for everything (BodyFixed)."""
    from rsolc.pipeline import Geometry

    rng = np.random.default_rng(seed)
    r = 6378.137 + 550.0
    pos = rng.normal(size=(n, 3))
    pos *= r / np.linalg.norm(pos, axis=1)[:, None]
    nadir = -pos / r
    sun, obs = np.empty((n, 3)), np.empty((n, 3))
    for i in range(n):
        z = np.radians(rng.uniform(0.0, 100.0))
        e = np.cross(nadir[i], [1.0, 0.0, 0.0])
        e /= np.linalg.norm(e)
        sun[i] = -nadir[i] * np.cos(z) + e * np.sin(z)
        o = nadir[i] + 0.5 * rng.normal(size=3)
        obs[i] = o / np.linalg.norm(o)
    geometry = Geometry(
        times_s=np.arange(n) * 10.0,  # >= STEP_S apart: the blocks at every sample
        sun=sun[None],
        observer=obs[None],
        range_m=np.full((1, n), 1.0e6),
        zenith_rad=np.full((1, n), 0.5),
        angular_rate_rad_s=np.zeros((1, n)),
        illumination=np.ones((1, n)),
        position_m=pos[None] * 1e3,
        sun_distance_m=np.full((1, n), 1.496e11),
    )
    return geometry, pos, sun, obs


def test_earthshine_is_within_two_percent_of_the_fine_integral(engine: Engine) -> None:  # noqa: F811

    geometry, pos, sun, obs = _earthshine_geometry(seed=5, n=40)
    lc = _body_fixed(engine, geometry, "earthshine:albedo=0.3")
    got = lc.reflection.secondary_intensity[0]
    m = engine.model
    twin = reference.earthshine_intensity(
        m.normals, m.areas, m.material_index, m.materials.parameters(), pos, sun, obs, 0.3
    )
    seen = twin > 0.01 * twin.max()
    assert seen.sum() >= 30
    np.testing.assert_allclose(got[seen], twin[seen], rtol=0.02)
    np.testing.assert_allclose(got, twin, atol=0.02 * twin.max())


def test_earthshine_lights_a_satellite_in_the_umbra(engine: Engine) -> None:  # noqa: F811

    geometry, *_ = _earthshine_geometry(seed=6, n=20)
    dark = dataclasses.replace(geometry, illumination=np.zeros((1, 20)))

    def mean(physics: str, g: object) -> np.ndarray:
        return _body_fixed(engine, g, physics).signal.mean[0]

    assert np.all(mean("", dark) == 0.0)
    lit_earth = mean("earthshine", dark)
    assert np.count_nonzero(lit_earth > 0) >= 15
    # Linear in the albedo; zero albedo is the paper's signal.
    np.testing.assert_allclose(mean("earthshine:albedo=0.6", dark), 2 * lit_earth, rtol=1e-12)
    np.testing.assert_array_equal(mean("earthshine:albedo=0", geometry), mean("", geometry))


def test_earthshine_on_simulated_passes(engine: Engine) -> None:  # noqa: F811
    plain, lit = _with_and_without(engine, 3, "earthshine")
    e0, e1 = plain["series/electrons"], lit["series/electrons"]
    assert np.all(e1 >= e0) and np.any(e1 > e0)


def test_earthshine_needs_the_satellite_position() -> None:
    with pytest.raises(InputError, match="earthshine needs the satellite's geocentric"):
        _observe_synthetic("earthshine")


# --------------------------------------------------------------------------- saturation


def test_saturation_peak_pixel_matches_the_reference_value() -> None:
    from rsolc.physics.saturation import peak_pixel_fraction

    # PHYSICS-EXTRAS.md: a centred Gaussian of FWHM 1.5 px puts ~32 % in its pixel.
    assert float(peak_pixel_fraction(1.5)) == pytest.approx(0.32, abs=0.005)
    # Motion spreads it: a 10 px trail leaves a fraction of it.
    assert float(peak_pixel_fraction(1.5, 10.0)) < 0.32 / 5


def test_saturation_default_optics_put_about_a_third_in_the_peak_pixel() -> None:
    from rsolc.physics.saturation import peak_pixel_fraction

    model = load_satellite(
        data_path(DEFAULT_MESH), load_material_table(data_path(DEFAULT_MATERIALS))
    )
    at_zenith = observe(
        model,
        load_telescope(data_path(DEFAULT_TELESCOPE)),
        load_site(data_path(DEFAULT_SITE)),
        [[0.0, 0.6, 0.8]],
        [[0.0, 0.0, 1.0]],
        600.0,
        0.0,
    )
    frac = float(peak_pixel_fraction(np.sqrt(at_zenith.m0[0]), 0.0))
    # "About a third" of a point source's flux: the spot (lambda / r0 at 550 nm,
    # 1.7 px) is a little wider than PHYSICS-EXTRAS.md's 1.5 px, so 26 %.
    assert 0.25 < frac < 0.34


@pytest.mark.parametrize(
    ("source", "fwhm", "trail"),
    [(2e5, 1.7, 0.0), (2e5, 1.7, 5.0), (1e6, 2.0, 30.0), (5e6, 1.7, 150.0), (8e4, 1.5, 0.3)],
)
def test_saturation_loss_matches_its_pixel_grid_twin(
    source: float, fwhm: float, trail: float
) -> None:
    from rsolc.physics.saturation import transect_loss

    full_scale = 30000.0 * 65535 / 65536
    loss, _ = transect_loss(
        np.array([source]),
        np.array([10.0]),
        np.array([fwhm]),
        np.array([trail]),
        3,
        30000.0,
        0.33,
        full_scale,
    )
    lin, sat = reference.saturated_transect(source, 10.0, fwhm, trail, 3, 30000.0, 0.33, full_scale)
    assert float(loss[0]) == pytest.approx(lin - sat, rel=0.01)


def test_saturation_leaves_faint_curves_bit_identical(engine: Engine) -> None:  # noqa: F811
    # The shipped CubeSat's peak pixels stay far below a third of the full well.
    plain, sat = _with_and_without(engine, 3, "saturation")
    assert_same_blocks(plain, sat)


def _bright(physics: str) -> object:
    from rsolc.attitude.models import BodyFixed
    from rsolc.pipeline import Geometry, simulate_curves

    telescope = load_telescope(data_path(DEFAULT_TELESCOPE))
    site = load_site(data_path(DEFAULT_SITE))
    model = load_satellite(
        data_path(DEFAULT_MESH), load_material_table(data_path(DEFAULT_MATERIALS)), scale=20.0
    )
    n = 60
    sun = np.tile([0.0, 0.6, 0.8], (n, 1))
    obs = np.tile([0.0, 0.0, 1.0], (n, 1))
    geometry = Geometry(
        times_s=np.arange(n) / 10.0,
        sun=sun[None],
        observer=obs[None],
        range_m=np.geomspace(3e6, 2e5, n)[None],  # brightening 60-fold
        zenith_rad=np.full((1, n), 0.3),
        angular_rate_rad_s=np.full((1, n), np.radians(0.05)),
        illumination=np.ones((1, n)),
    )
    return simulate_curves(
        model, telescope, site, geometry, [BodyFixed()], seed=2, effects=parse_effects(physics)
    )


def test_saturation_flattens_bright_signals_pixel_by_pixel() -> None:
    off, on = _bright(""), _bright("saturation")
    mu0, mu1 = off.signal.mean[0], on.signal.mean[0]
    assert np.all(mu1 <= mu0) and mu1[-1] < 0.9 * mu0[-1]
    assert np.all(np.diff(mu1) > 0)  # still brighter as it nears, but compressed
    assert np.all(on.signal.variance[0] <= off.signal.variance[0])
    # The paper's clamp holds the whole streak at one pixel's full scale; read out
    # pixel by pixel the transect goes past it.
    top = 2**16 - 1
    assert off.counts[0, -1] == top and on.counts[0, -1] > top
    # A very deep linear well leaves only the ADC's clip of each pixel: less lost.
    deep = _bright("saturation:full_well_e=1000000:onset_fraction=1").signal.mean[0]
    assert np.all(deep >= mu1) and deep[-1] < mu0[-1]
    faint = off.signal.mean[0] < 1e4
    np.testing.assert_array_equal(deep[faint], mu0[faint])
    # Smooth in its parameters.
    a = _bright("saturation:onset_fraction=0.3").signal.mean
    b = _bright("saturation:onset_fraction=0.3001").signal.mean
    assert np.abs(a - b).max() < 1e-3 * mu0.max()


# --------------------------------------------------------------------------- npa_tumbling


@pytest.mark.parametrize(
    ("omega0", "period", "short"),
    [
        ((0.1, 0.0, 0.5), 12.6086, True),
        ((0.5, 0.05, 0.1), 22.4099, False),
        ((0.3, 0.2, 0.3), 22.2885, True),
    ],
)
def test_npa_body_rate_periods_match_the_reference_values(
    omega0: tuple[float, float, float], period: float, short: bool
) -> None:
    from rsolc.attitude.torque_free import _modes, body_rate_period, body_rates

    moments = np.array([1.0, 2.0, 3.0])
    assert body_rate_period(moments, omega0) == pytest.approx(period, abs=1e-4)
    assert _modes(moments, np.asarray(omega0)).short_axis is short
    # The rates repeat after one period and start where they were given.
    w = body_rates(moments, omega0, np.array([0.0, body_rate_period(moments, omega0)]))
    np.testing.assert_allclose(w[0], omega0, atol=1e-12)
    np.testing.assert_allclose(w[1], omega0, atol=1e-9)


def test_npa_conserves_energy_and_angular_momentum_over_a_pass() -> None:
    from rsolc.attitude.torque_free import TorqueFreeAttitude, body_rates

    rng = np.random.default_rng(8)
    moments = np.array([1.0, 1.7, 2.4])
    for _ in range(5):
        w0 = rng.normal(size=3) * 0.4
        t = np.linspace(0.0, 600.0, 6001)
        w = body_rates(moments, w0, t)
        energy = np.sum(moments * w**2, axis=1)
        h = np.linalg.norm(moments * w, axis=1)
        np.testing.assert_allclose(energy, energy[0], rtol=1e-9)
        np.testing.assert_allclose(h, h[0], rtol=1e-9)
        # H is fixed in the observation frame.
        att = TorqueFreeAttitude(np.diag(moments), w0, np.eye(3))
        rot = att.rotation(t[::100])
        h_obs = np.einsum("tij,tj->ti", rot, moments * body_rates(moments, w0, t[::100]))
        np.testing.assert_allclose(h_obs, np.broadcast_to(h_obs[0], h_obs.shape), atol=1e-9 * h[0])


def test_npa_orientation_matches_the_integrated_twin() -> None:
    from scipy.spatial.transform import Rotation

    from rsolc.attitude.torque_free import TorqueFreeAttitude

    rng = np.random.default_rng(2)
    for trial in range(3):
        q = np.linalg.qr(rng.normal(size=(3, 3)))[0]
        inertia = q @ np.diag(np.sort(rng.uniform(1.0, 3.0, 3))) @ q.T
        r0 = Rotation.random(random_state=trial).as_matrix()
        w0 = rng.normal(size=3) * 0.3
        t = np.linspace(0.0, 30.0, 31)
        got = TorqueFreeAttitude(inertia, w0, r0).rotation(t)
        twin = reference.torque_free_rotation(inertia, w0, r0, t)
        np.testing.assert_allclose(got, twin, atol=1e-8)


def test_npa_with_a_spherical_tensor_is_fixed_axis_rotation() -> None:
    from rsolc.attitude.maneuvers import Maneuver
    from rsolc.attitude.models import FixedAxisAttitude
    from rsolc.attitude.torque_free import TorqueFreeAttitude

    rng = np.random.default_rng(4)
    axis = rng.normal(size=3)
    axis /= np.linalg.norm(axis)
    r0 = np.linalg.qr(rng.normal(size=(3, 3)))[0]
    r0 *= np.sign(np.linalg.det(r0))
    t = np.arange(200) / 10.0
    sun = np.tile([0.0, 0.6, 0.8], (200, 1))
    obs = np.tile([0.6, 0.0, 0.8], (200, 1))
    fixed = FixedAxisAttitude(Maneuver("tumbling", omega0_deg_s=7.0), axis, r0).to_body(t, sun, obs)
    free = TorqueFreeAttitude(2.5 * np.eye(3), np.radians(7.0) * axis, r0).to_body(t, sun, obs)
    np.testing.assert_allclose(free[0], fixed[0], atol=1e-12)
    np.testing.assert_allclose(free[1], fixed[1], atol=1e-12)
    # So is a spin about a principal axis of any tensor.
    spin = TorqueFreeAttitude(np.diag([1.0, 2.0, 3.0]), np.radians(7.0) * r0[:, 2], r0)
    z_fixed = FixedAxisAttitude(Maneuver("tumbling", omega0_deg_s=7.0), r0[:, 2], r0)
    np.testing.assert_allclose(
        spin.to_body(t, sun, obs)[0], z_fixed.to_body(t, sun, obs)[0], atol=1e-12
    )


def test_npa_tumbling_changes_only_tumbling_curves(engine: Engine) -> None:  # noqa: F811
    plain, npa = _with_and_without(engine, 12, "npa_tumbling")
    tumbling = plain["meta/kind"] == "tumbling"
    assert tumbling.any() and not tumbling.all()
    e0, e1 = plain["series/electrons"], npa["series/electrons"]
    np.testing.assert_array_equal(e1[~tumbling], e0[~tumbling])
    for c in np.flatnonzero(tumbling):
        assert not np.allclose(e1[c], e0[c])
        # The first samples agree: the same start, the same initial rates.
        np.testing.assert_allclose(e1[c, :2], e0[c, :2], rtol=2e-2, atol=1.0)


def test_npa_tumbling_refuses_what_it_cannot_do(engine: Engine) -> None:  # noqa: F811
    from rsolc.attitude.torque_free import principal_axes

    with pytest.raises(InputError, match="npa_tumbling needs each curve's maneuver"):
        _observe_synthetic("npa_tumbling")
    with pytest.raises(InputError, match="not a physical inertia tensor"):
        principal_axes(np.diag([1.0, 1.0, 3.0]))


# --------------------------------------------------------------------------- self_shadowing


def _mesh(tmp_path: object, text: str, name: str) -> object:
    path = tmp_path / f"{name}.obj"  # type: ignore[operator]
    path.write_text(text, encoding="utf-8")
    return load_satellite(path, load_material_table(data_path(DEFAULT_MATERIALS)))


def _unit(rng: np.random.Generator, n: int) -> np.ndarray:
    v = rng.normal(size=(n, 3))
    return v / np.linalg.norm(v, axis=1)[:, None]


def test_self_shadowing_leaves_a_convex_mesh_unchanged(tmp_path: object) -> None:
    from rsolc.physics.self_shadowing import shadowed_reflection
    from rsolc.reflectance.shapes import box_obj

    box = _mesh(tmp_path, box_obj((1.0, 0.6, 0.3)), "box")
    rng = np.random.default_rng(9)
    sun, obs = _unit(rng, 500), _unit(rng, 500)
    plain = box.reflect(sun, obs)
    shadowed = shadowed_reflection(box, sun, obs)
    for a, b in zip(plain, shadowed, strict=True):
        np.testing.assert_allclose(b, a, rtol=1e-12, atol=1e-15)


def _grid_direction(face: int, i: int, j: int) -> np.ndarray:
    from rsolc import _core
    from rsolc.physics.self_shadowing import GRID_N

    return np.asarray(_core.grid_directions(GRID_N)[face * GRID_N**2 + i * GRID_N + j])


def test_self_shadowing_box_wing_matches_the_shadow_computed_by_hand(tmp_path: object) -> None:
    from rsolc.physics.self_shadowing import shadowed_reflection
    from rsolc.reflectance.shapes import box_wing_obj

    # The Sun along a grid direction on the -y cube face: d = (0, -1, u)/|.|,
    # u = 2 (34 + 1/2)/41 - 1 = 28/41 = cot(beta). The bus (top at z = 0.5, its
    # +y face at y = 0.5) then shadows the wing's top (z = h) up to
    # y = 0.5 + (0.5 - h) tan(beta); h is chosen so that edge is y = 1.2, a strip
    # edge (the wing runs 0.7..2.7 in 20 strips): 0.5 m^2 of its 2 m^2 in shadow.
    h = 0.5 - 0.7 * 28 / 41
    wing = _mesh(tmp_path, box_wing_obj(wing_half_thickness_m=h, strips=20), "bw")
    sun = _grid_direction(3, 34, 20)
    np.testing.assert_allclose(sun, np.array([0.0, -1.0, 28 / 41]) / np.hypot(1.0, 28 / 41))
    cos_b = float(sun[2])
    panel = wing.materials.index("solar_panel")
    above = np.array([0.0, 0.0, 1.0])
    _, area, _ = shadowed_reflection(wing, sun[None], above[None])
    _, bare, _ = wing.reflect(sun[None], above[None])
    # (assimp reads vertices as float32: areas hold to ~1e-7.)
    assert float(bare[0, panel]) == pytest.approx(2.0 * cos_b, rel=1e-6)
    assert float(area[0, panel]) == pytest.approx(1.5 * cos_b, rel=1e-6)
    # At zero phase what is lit is seen: the same 1.5 m^2, now cos^2.
    _, zero, _ = shadowed_reflection(wing, sun[None], sun[None])
    assert float(zero[0, panel]) == pytest.approx(1.5 * cos_b**2, rel=1e-6)
    # The bus's top is lit and seen whole; nothing shadows it.
    bus = wing.materials.index("aluminum")
    assert float(area[0, bus]) == pytest.approx(float(bare[0, bus]), rel=1e-12)


def test_self_shadowing_agrees_with_the_ray_traced_twin(tmp_path: object) -> None:
    from rsolc.physics.self_shadowing import shadowed_reflection
    from rsolc.reflectance.shapes import box_wing_obj

    wing = _mesh(tmp_path, box_wing_obj(strips=10), "bw10")
    rng = np.random.default_rng(12)
    got_total, twin_total = 0.0, 0.0
    for _ in range(6):
        # Directions from above the wing, tilted toward the bus so it shadows.
        sun = np.array([rng.uniform(-0.3, 0.3), -rng.uniform(0.3, 0.9), 1.0])
        obs = np.array([rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 1.0])
        sun, obs = sun / np.linalg.norm(sun), obs / np.linalg.norm(obs)
        share = reference.self_shadowed_share(wing.corners, wing.normals, sun, obs)
        weight = wing.areas * np.maximum(wing.normals @ sun, 0) * np.maximum(wing.normals @ obs, 0)
        _, area, _ = shadowed_reflection(wing, sun[None], obs[None])
        got_total += float(area.sum())
        twin_total += float(np.sum(weight * share))
        assert float(area.sum()) == pytest.approx(float(np.sum(weight * share)), rel=0.03)
    assert got_total == pytest.approx(twin_total, rel=0.01)


def test_self_shadowing_only_removes_light_on_simulated_passes(engine: Engine) -> None:  # noqa: F811
    plain, shadow = _with_and_without(engine, 4, "self_shadowing")
    area0 = sum(v for k, v in plain.items() if k.startswith("series/area_"))
    area1 = sum(v for k, v in shadow.items() if k.startswith("series/area_"))
    assert np.all(area1 <= area0 * (1 + 1e-6) + 1e-9)


def test_self_shadowing_refuses_open_meshes_and_bare_models(tmp_path: object) -> None:
    from rsolc.physics.self_shadowing import shadowed_reflection

    square = "v 0 0 0\nv 1 0 0\nv 1 1 0\nv 0 1 0\nusemtl aluminum\nf 1 2 3\nf 1 3 4\n"
    sheet = _mesh(tmp_path, square, "sheet")
    d = np.array([[0.0, 0.0, 1.0]])
    with pytest.raises(InputError, match="needs a closed surface: mesh 'sheet' has 4 edges"):
        shadowed_reflection(sheet, d, d)
    bare = dataclasses.replace(sheet, corners=None)
    with pytest.raises(InputError, match="needs the mesh's triangles"):
        shadowed_reflection(bare, d, d)


def test_batched_fixed_axis_rotation_is_bit_for_bit_the_per_curve_one() -> None:
    from rsolc.attitude.maneuvers import Maneuver, random_axis, random_rotation
    from rsolc.attitude.models import FixedAxisAttitude
    from rsolc.pipeline import Geometry, to_body_frame

    rng = np.random.default_rng(21)
    n_c, n_t = 5, 300
    t = np.arange(n_t) / 10.0
    sun = rng.normal(size=(n_c, n_t, 3))
    obs = rng.normal(size=(n_c, n_t, 3))
    sun /= np.linalg.norm(sun, axis=-1, keepdims=True)
    obs /= np.linalg.norm(obs, axis=-1, keepdims=True)
    kinds = [
        Maneuver("tumbling", omega0_deg_s=12.0),
        Maneuver("inactive"),
        Maneuver("stabilizing_damped", omega0_deg_s=9.0, half_life_s=40.0, period_s=30.0),
        Maneuver("accelerating_constant", omega0_deg_s=20.0, alpha_deg_s2=0.2),
        Maneuver("stabilizing_constant", omega0_deg_s=5.0, alpha_deg_s2=0.1),
    ]
    atts = [FixedAxisAttitude(m, random_axis(rng), random_rotation(rng)) for m in kinds]
    ones = np.ones((n_c, n_t))
    g = Geometry(t, sun, obs, ones, 0.3 * ones, 0.0 * ones, ones)
    body = to_body_frame(g, atts)
    for c, att in enumerate(atts):
        s, o = att.to_body(t, sun[c], obs[c])
        np.testing.assert_array_equal(body.sun[c], s)
        np.testing.assert_array_equal(body.observer[c], o)
