"""Pass finding: geometry, thresholds, shadow model, cross-checks and the cache."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from rsolc.constants import EARTH_RADIUS_KM
from rsolc.errors import InputError
from rsolc.geometry import astro, cache
from rsolc.geometry.cache import cache_key, cached_passes
from rsolc.geometry.catalog import SAMPLE_FIELDS, PassCatalog
from rsolc.geometry.pass_search import find_passes
from rsolc.geometry.shadow import illumination_fraction
from rsolc.geometry.tle import Tle, read_tles
from rsolc.radiometry.profiles import Site, load_site

from .conftest import DATA

SHIPPED = DATA / "tle" / "cryosat2_2010_2022.tle"
AU_KM = 1.495978707e8
# 2022-06-19 00:00 to 2022-06-21 12:00 UTC: three passes before dawn, all
# running out of the Earth's shadow into sunlight.
START = 1655596800.0
END = START + 2.5 * 86400.0
# A CryoSat-2 set moved to 2056, past any bundled IERS table (checksum redone).
SETS_2056 = (
    "1 36508U 10013A   56113.09757437  .00000003  00000-0  00000+0 0  999x",
    "2 36508 092.0235 290.3298 0011640 225.8394 134.1864 14.52134196  2109",
)
# One of them, for the cache tests: 2022-06-19 05:50 to 06:30 UTC.
ONE_START = START + 5 * 3600.0 + 50 * 60.0
ONE_END = ONE_START + 40 * 60.0


@pytest.fixture(scope="module")
def tles() -> list[Tle]:
    return read_tles(SHIPPED)


@pytest.fixture(scope="module")
def site() -> Site:
    return load_site(DATA / "site_atlanta.toml")


@pytest.fixture(scope="module")
def catalog(tles: list[Tle], site: Site) -> PassCatalog:
    return find_passes(tles, site, start_unix=START, end_unix=END)


# --------------------------------------------------------------------------- shadow model


def test_illumination_full_far_from_shadow() -> None:
    sun = np.array([AU_KM, 0.0, 0.0])
    sats = np.array([[7000.0, 0.0, 0.0], [0.0, 7000.0, 0.0], [0.0, 0.0, -7100.0]])
    np.testing.assert_array_equal(illumination_fraction(sats, sun), [1.0, 1.0, 1.0])


def test_illumination_zero_deep_in_umbra() -> None:
    sun = np.array([AU_KM, 0.0, 0.0])
    sats = np.array([[-7000.0, 0.0, 0.0], [-7000.0, 1000.0, 0.0], [-42164.0, 0.0, 3000.0]])
    np.testing.assert_array_equal(illumination_fraction(sats, sun), [0.0, 0.0, 0.0])


def test_illumination_partial_and_monotonic_across_the_penumbra() -> None:
    """A satellite at 7100 km crossing the shadow boundary, perpendicular to the Sun line."""
    r = 7100.0
    sun = np.array([AU_KM, 0.0, 0.0])
    # The Earth's limb is on the Sun's centre when the angle between -r and
    # s - r equals asin(R/r): there about half the disc is hidden.
    b = math.asin(EARTH_RADIUS_KM / r)
    # Position angle phi around the orbit (phi = pi: behind the Earth).
    phi_limb = math.pi - b  # the angle between -r and the Sun is pi - phi
    phi = phi_limb + np.linspace(-0.02, 0.02, 401)
    sats = np.column_stack([r * np.cos(phi), r * np.sin(phi), np.zeros_like(phi)])
    f = illumination_fraction(sats, sun)
    assert f[0] == 1.0 and f[-1] == 0.0
    assert np.all(np.diff(f) <= 1e-12)
    partial = (f > 0.0) & (f < 1.0)
    assert partial.sum() > 10
    mid = illumination_fraction(
        np.array([r * math.cos(phi_limb), r * math.sin(phi_limb), 0.0]), sun
    )
    assert 0.45 < float(mid) < 0.55
    # The penumbra spans about the Sun's angular diameter seen from the satellite.
    width = np.ptp(phi[partial])
    assert width == pytest.approx(2.0 * 695700.0 / AU_KM, rel=0.2)


def test_illumination_antumbra_formula() -> None:
    # A tiny "Earth" far from the observer lies inside the solar disc.
    sun = np.array([AU_KM, 0.0, 0.0])
    f = illumination_fraction(np.array([-1.0e6, 0.0, 0.0]), sun, earth_radius_km=1000.0)
    a = math.asin(695700.0 / (AU_KM + 1.0e6))
    b = math.asin(1000.0 / 1.0e6)
    assert float(f) == pytest.approx(1.0 - (b / a) ** 2)


# --------------------------------------------------------------------------- a short search


def test_short_search_finds_the_expected_passes(catalog: PassCatalog) -> None:
    assert catalog.n_passes == 3
    assert catalog.metadata["n_passes"] == 3
    assert catalog.offsets[0] == 0 and catalog.offsets[-1] == catalog.n_samples
    for i in range(catalog.n_passes):
        a = catalog.pass_arrays(i)
        assert set(a) == set(SAMPLE_FIELDS)
        np.testing.assert_allclose(np.diff(a["t_unix"]), 1.0, atol=1e-6)
        assert a["t_unix"][0] >= START and a["t_unix"][-1] <= END
        assert catalog.duration_s(i) == pytest.approx(a["t_unix"][-1] - a["t_unix"][0])
        assert catalog.duration_s(i) > 100.0
        assert np.any(a["illumination"] > 0.0)
    np.testing.assert_allclose(
        catalog.durations_s(), [catalog.duration_s(i) for i in range(catalog.n_passes)]
    )
    assert np.all(np.diff(catalog.t_unix[catalog.offsets[:-1]]) > 3600.0)
    assert np.all(catalog.tle_index >= 0)
    assert np.all(
        np.abs(catalog.tle_epoch_unix - catalog.t_unix[catalog.offsets[:-1]]) < 3 * 86400.0
    )
    assert np.all(catalog.norad_id == 36508)


def test_samples_meet_the_thresholds(catalog: PassCatalog) -> None:
    assert catalog.elevation_deg.min() >= 30.0
    assert catalog.sun_altitude_deg.max() <= -12.0
    assert np.all((catalog.illumination >= 0.0) & (catalog.illumination <= 1.0))
    assert np.all((catalog.azimuth_deg >= 0.0) & (catalog.azimuth_deg < 360.0))
    # These passes run out of the shadow: some samples in umbra, penumbra, sunlight.
    ill = catalog.illumination
    assert (ill == 0.0).any() and ((ill > 0.0) & (ill < 1.0)).any() and (ill == 1.0).any()
    # Each pass starts and ends near the elevation threshold (it is not cut short).
    for i in range(catalog.n_passes):
        el = catalog.pass_arrays(i)["elevation_deg"]
        assert el[0] < 31.0 and el[-1] < 31.0 and el.max() > 40.0


def test_unit_vectors_and_phase_angle(catalog: PassCatalog) -> None:
    np.testing.assert_allclose(np.linalg.norm(catalog.sun, axis=1), 1.0, atol=1e-12)
    np.testing.assert_allclose(np.linalg.norm(catalog.observer, axis=1), 1.0, atol=1e-12)
    cos_phase = np.einsum("ij,ij->i", catalog.sun, catalog.observer)
    np.testing.assert_allclose(np.cos(np.radians(catalog.phase_angle_deg)), cos_phase, atol=1e-9)
    assert np.all((catalog.phase_angle_deg >= 0.0) & (catalog.phase_angle_deg <= 180.0))


def test_range_is_consistent_with_elevation_for_a_720_km_orbit(catalog: PassCatalog) -> None:
    el = np.radians(catalog.elevation_deg)
    rng = catalog.range_km
    # Spherical Earth: (R + h)^2 = rho^2 + R^2 + 2 R rho sin(e), with R the
    # site's geocentric radius (6372 km at 33.8 deg N) and h the satellite's
    # height above it: the range it would have at 90 deg elevation.
    site_r = 6372.0
    height = np.sqrt(rng**2 + site_r**2 + 2.0 * site_r * rng * np.sin(el)) - site_r
    assert np.all((height > 690.0) & (height < 760.0))
    near_30 = np.abs(catalog.elevation_deg - 30.0) < 0.5
    assert near_30.any()
    assert np.all((rng[near_30] > 1200.0) & (rng[near_30] < 1300.0))
    # Range falls as the satellite climbs.
    top = int(np.argmax(catalog.elevation_deg))
    assert rng[top] < 1000.0 and rng[top] == pytest.approx(rng.min(), rel=0.05)


def test_angular_rate_is_the_rate_of_the_line_of_sight(catalog: PassCatalog) -> None:
    a = catalog.pass_arrays(0)
    el, az = np.radians(a["elevation_deg"]), np.radians(a["azimuth_deg"])
    enu = np.column_stack([np.cos(el) * np.sin(az), np.cos(el) * np.cos(az), np.sin(el)])
    step = np.degrees(np.arccos(np.clip(np.einsum("ij,ij->i", enu[1:], enu[:-1]), -1, 1)))
    mid = 0.5 * (a["angular_rate_deg_s"][1:] + a["angular_rate_deg_s"][:-1])
    np.testing.assert_allclose(step, mid, rtol=2e-3, atol=1e-4)
    # A 720 km orbit crosses the sky at 0.2-0.7 deg/s above 30 deg elevation.
    assert catalog.angular_rate_deg_s.min() > 0.2 and catalog.angular_rate_deg_s.max() < 0.7


def _gmst_elevation(tle: Tle, site: Site, t: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Elevation and range without astropy: SGP4 TEME, GMST (IAU 1982, UT1 ~ UTC), WGS84."""
    from sgp4.propagation import gstime

    sat = tle.satrec()
    jd = 2440587.5 + np.floor(t / 86400.0)
    fr = (t - np.floor(t / 86400.0) * 86400.0) / 86400.0
    err, r, _ = sat.sgp4_array(jd, fr)
    assert np.all(err == 0)
    theta = np.array([gstime(a + b) for a, b in zip(jd, fr, strict=True)])
    c, s = np.cos(theta), np.sin(theta)
    ecef = np.column_stack([c * r[:, 0] + s * r[:, 1], -s * r[:, 0] + c * r[:, 1], r[:, 2]])
    a, f = 6378.137, 1.0 / 298.257223563
    e2 = f * (2.0 - f)
    lat, lon = math.radians(site.latitude_deg), math.radians(site.longitude_deg)
    h = site.height_m / 1000.0
    n = a / math.sqrt(1.0 - e2 * math.sin(lat) ** 2)
    site_xyz = np.array(
        [
            (n + h) * math.cos(lat) * math.cos(lon),
            (n + h) * math.cos(lat) * math.sin(lon),
            (n * (1.0 - e2) + h) * math.sin(lat),
        ]
    )
    up = np.array([math.cos(lat) * math.cos(lon), math.cos(lat) * math.sin(lon), math.sin(lat)])
    topo = ecef - site_xyz
    rng = np.linalg.norm(topo, axis=1)
    return np.degrees(np.arcsin(topo @ up / rng)), rng


def test_elevation_matches_an_independent_gmst_computation(
    catalog: PassCatalog, tles: list[Tle], site: Site
) -> None:
    worst = 0.0
    for i in range(catalog.n_passes):
        a = catalog.pass_arrays(i)
        pick = np.linspace(0, a["t_unix"].size - 1, 5).astype(int)
        el, rng = _gmst_elevation(tles[int(catalog.tle_index[i])], site, a["t_unix"][pick])
        worst = max(worst, float(np.abs(el - a["elevation_deg"][pick]).max()))
        np.testing.assert_allclose(rng, a["range_km"][pick], atol=0.5)
    assert worst < 0.05


def test_gcrs_vectors_match_direct_astropy_transforms(
    catalog: PassCatalog, tles: list[Tle], site: Site
) -> None:
    """The per-segment rotation + Earth rotation equals astropy's own transforms."""
    astro.configure_offline()
    import astropy.units as u
    from astropy.coordinates import (
        GCRS,
        TEME,
        AltAz,
        CartesianRepresentation,
        EarthLocation,
        get_sun,
    )
    from astropy.time import Time

    i = 1
    a = catalog.pass_arrays(i)
    pick = np.array([0, a["t_unix"].size // 3, a["t_unix"].size - 1])
    t = a["t_unix"][pick]
    sat = tles[int(catalog.tle_index[i])].satrec()
    jd = 2440587.5 + np.floor(t / 86400.0)
    _, r, _ = sat.sgp4_array(jd, (t - np.floor(t / 86400.0) * 86400.0) / 86400.0)
    time = Time(t, format="unix", scale="utc")
    sat_g = (
        TEME(CartesianRepresentation(r.T * u.km), obstime=time)
        .transform_to(GCRS(obstime=time))
        .cartesian.xyz.to_value(u.km)
        .T
    )
    loc = EarthLocation.from_geodetic(
        site.longitude_deg * u.deg, site.latitude_deg * u.deg, site.height_m * u.m
    )
    site_g = loc.get_gcrs(time).cartesian.xyz.to_value(u.km).T
    sun = get_sun(time)
    sun_g = sun.cartesian.xyz.to_value(u.km).T
    obs = (site_g - sat_g) / np.linalg.norm(site_g - sat_g, axis=1)[:, None]
    to_sun = (sun_g - sat_g) / np.linalg.norm(sun_g - sat_g, axis=1)[:, None]
    # 1e-6 rad is 1 m at 1000 km.
    assert np.abs(obs - a["observer"][pick]).max() < 1e-6
    assert np.abs(to_sun - a["sun"][pick]).max() < 1e-6
    assert np.abs(sat_g - a["position_km"][pick]).max() < 1e-3  # 1 m
    np.testing.assert_allclose(
        np.linalg.norm(sun_g - sat_g, axis=1), a["sun_distance_km"][pick], rtol=1e-7
    )
    sun_alt = sun.transform_to(AltAz(obstime=time, location=loc)).alt.deg
    np.testing.assert_allclose(sun_alt, a["sun_altitude_deg"][pick], atol=0.01)


def test_a_fine_coarse_scan_finds_the_same_passes(
    catalog: PassCatalog, tles: list[Tle], site: Site
) -> None:
    finer = find_passes(tles, site, start_unix=START, end_unix=END, coarse_step_s=5.0)
    np.testing.assert_array_equal(finer.offsets, catalog.offsets)
    for name in SAMPLE_FIELDS:
        # Other windows, other frame segments: the same values to < 1e-6 (unit
        # vectors, degrees), 5 cm (positions), 1e-9 relative (the Sun's distance).
        atol = {"position_km": 5e-5, "sun_distance_km": 0.0}.get(name, 1e-6)
        rtol = 1e-9 if name == "sun_distance_km" else 0.0
        np.testing.assert_allclose(
            getattr(finer, name), getattr(catalog, name), rtol=rtol, atol=atol
        )


def test_thresholds_trim_and_filter(tles: list[Tle], site: Site, catalog: PassCatalog) -> None:
    # The Sun (rising: these passes are before dawn) is at -32.4 .. -29.4 deg
    # during them. At most -32.25 leaves the start of the first and the last
    # pass; in the first that part is still in the Earth's shadow, so only
    # the last pass stays, trimmed.
    darker = find_passes(tles, site, start_unix=START, end_unix=END, max_sun_altitude_deg=-32.25)
    assert darker.n_passes == 1
    assert darker.t_unix[0] == catalog.pass_arrays(2)["t_unix"][0]
    assert darker.illumination.max() > 0.0
    assert darker.n_samples < catalog.n_samples
    assert darker.sun_altitude_deg.max() <= -32.25
    assert np.isin(darker.t_unix, catalog.t_unix).all()
    # Above 40 deg all three passes are in the shadow; above 35 deg they are
    # sunlit for a while at the end, the first for less than 170 s.
    assert (
        find_passes(tles, site, start_unix=START, end_unix=END, min_elevation_deg=40.0).n_passes
        == 0
    )
    higher = find_passes(
        tles, site, start_unix=START, end_unix=END, min_elevation_deg=35.0, min_duration_s=170.0
    )
    assert higher.n_passes == 2
    assert higher.elevation_deg.min() >= 35.0
    assert np.all(higher.durations_s() >= 170.0)
    assert higher.metadata["min_elevation_deg"] == 35.0


def test_no_pass_is_an_empty_catalogue(tles: list[Tle], site: Site, tmp_path: Path) -> None:
    # None of these passes reaches 50 deg.
    empty = find_passes(tles, site, start_unix=START, end_unix=END, min_elevation_deg=50.0)
    assert empty.n_passes == 0 and empty.n_samples == 0
    assert empty.sun.shape == (0, 3) and empty.durations_s().shape == (0,)
    back = PassCatalog.load(empty.save(tmp_path / "empty.h5"))
    assert back.n_passes == 0 and back.offsets.tolist() == [0]


def test_progress_is_reported(tles: list[Tle], site: Site) -> None:
    seen: list[float] = []
    find_passes(tles, site, start_unix=ONE_START, end_unix=ONE_END, progress=seen.append)
    assert seen and seen[-1] == 1.0
    assert all(0.0 <= f <= 1.0 for f in seen)
    assert seen == sorted(seen)


def test_far_from_every_epoch_is_an_input_error(tles: list[Tle], site: Site) -> None:
    far = tles[-1].epoch_unix + 40 * 86400.0
    with pytest.raises(InputError, match=r"is 40\.0\d days from the nearest TLE epoch") as err:
        find_passes(tles, site, start_unix=far, end_unix=far + 3600.0)
    assert str(err.value).startswith(str(SHIPPED))
    assert "\n" not in str(err.value)


def test_times_beyond_the_bundled_iers_table_are_an_input_error(site: Site, tmp_path: Path) -> None:
    from rsolc.geometry.tle import tle_checksum

    line1 = SETS_2056[0][:68]
    path = tmp_path / "future.tle"
    path.write_text(f"{line1}{tle_checksum(line1)}\n{SETS_2056[1]}\n", encoding="ascii")
    future = read_tles(path)
    assert future[0].epoch.year == 2056
    with pytest.raises(InputError, match="after the bundled Earth-orientation table ends") as err:
        find_passes(
            future, site, start_unix=future[0].epoch_unix, end_unix=future[0].epoch_unix + 3600.0
        )
    assert str(err.value).startswith(str(path))


def test_configure_offline_is_idempotent() -> None:
    astro.configure_offline()
    astro.configure_offline()
    from astropy.utils import data, iers

    assert iers.conf.auto_download is False
    assert iers.conf.auto_max_age is None
    assert data.conf.allow_internet is False


@pytest.mark.parametrize(
    ("kw", "pattern"),
    [
        ({"min_elevation_deg": 95.0}, "min_elevation_deg must be in"),
        ({"step_s": 0.0}, "step_s must be in"),
        ({"coarse_step_s": 0.5}, "coarse_step_s must be in"),
        ({"end_unix": START - 1.0}, "empty search interval"),
    ],
)
def test_bad_settings(tles: list[Tle], site: Site, kw: dict[str, float], pattern: str) -> None:
    settings = {"start_unix": START, "end_unix": END, **kw}
    with pytest.raises(InputError, match=pattern):
        find_passes(tles, site, **settings)


# --------------------------------------------------------------------------- storage and cache


def test_save_and_load_round_trip(catalog: PassCatalog, tmp_path: Path) -> None:
    path = catalog.save(tmp_path / "passes.h5")
    back = PassCatalog.load(path)
    for name in (*SAMPLE_FIELDS, "offsets", "tle_index", "tle_epoch_unix", "norad_id"):
        np.testing.assert_array_equal(getattr(back, name), getattr(catalog, name))
    assert dict(back.metadata) == dict(catalog.metadata)
    assert not list(tmp_path.glob(".*.tmp"))


def test_load_rejects_other_files(tmp_path: Path) -> None:
    bad = tmp_path / "x.h5"
    bad.write_bytes(b"not hdf5")
    with pytest.raises(InputError, match="cannot read pass catalogue"):
        PassCatalog.load(bad)


def test_pass_arrays_are_read_only_views(catalog: PassCatalog) -> None:
    a = catalog.pass_arrays(-1)
    with pytest.raises(ValueError, match="read-only"):
        a["elevation_deg"][0] = 0.0
    with pytest.raises(IndexError):
        catalog.pass_arrays(catalog.n_passes)


def test_cache_hit_returns_identical_arrays_without_astropy(
    site: Site, tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    monkeypatch.setenv("RSOLC_CACHE_DIR", str(tmp_path / "cache"))
    first = cached_passes(SHIPPED, site, start_unix=ONE_START, end_unix=ONE_END)
    assert first.n_passes == 1
    files = list((tmp_path / "cache").glob("passes-*.h5"))
    assert len(files) == 1
    assert first.metadata["cache_key"] in files[0].name
    assert len(str(first.metadata["tle_file_sha256"])) == 64

    def boom(*args: object, **kwargs: object) -> None:
        raise AssertionError("astropy work on a cache hit")

    monkeypatch.setattr(cache, "find_passes", boom)
    monkeypatch.setattr(astro, "configure_offline", boom)
    # Defaults spelled out give the same key.
    again = cached_passes(
        SHIPPED, site, start_unix=ONE_START, end_unix=ONE_END, step_s=1.0, progress=lambda f: None
    )
    for name in (*SAMPLE_FIELDS, "offsets", "tle_index"):
        np.testing.assert_array_equal(getattr(again, name), getattr(first, name))
    assert dict(again.metadata) == dict(first.metadata)
    # Another setting is another key: that one has to be computed.
    with pytest.raises(AssertionError, match="cache hit"):
        cached_passes(
            SHIPPED, site, start_unix=ONE_START, end_unix=ONE_END, max_sun_altitude_deg=-15.0
        )


def test_cache_recomputes_a_damaged_file(site: Site, tmp_path: Path) -> None:
    first = cached_passes(SHIPPED, site, cache_dir=tmp_path, start_unix=ONE_START, end_unix=ONE_END)
    (path,) = tmp_path.glob("passes-*.h5")
    path.write_bytes(b"damaged")
    again = cached_passes(SHIPPED, site, cache_dir=tmp_path, start_unix=ONE_START, end_unix=ONE_END)
    np.testing.assert_array_equal(again.t_unix, first.t_unix)
    PassCatalog.load(path)  # rewritten


def test_cache_key_covers_inputs(site: Site) -> None:
    raw = SHIPPED.read_bytes()
    base = cache_key(raw, site, {})
    assert cache_key(raw, site, {"min_elevation_deg": 30}) == base
    assert cache_key(raw, site, {"min_elevation_deg": 31.0}) != base
    assert cache_key(raw + b"\n", site, {}) != base
    moved = Site(**{**site.__dict__, "latitude_deg": site.latitude_deg + 0.01})
    assert cache_key(raw, moved, {}) != base
    darker_sky = Site(**{**site.__dict__, "sky_brightness_mag_arcsec2": 21.0})
    assert cache_key(raw, darker_sky, {}) == base
    with pytest.raises(TypeError, match="min_elevation"):
        cache_key(raw, site, {"min_elevation": 30.0})
