"""Every rsolc._core binding against its NumPy twin in rsolc.reference.

The engine and the reference implement the same formulas (docs/physics.md),
so on random inputs they must agree to a relative error of 1e-10. An absolute
floor is used only where a result is a difference of larger terms that can
cancel to ~0 (rotation-matrix entries, rotated vector components, maneuver
angles); there it is 1e-14 times the size of those terms, and each use says
why. Everywhere else the floor is 0, so exact zeros (unlit facets, zero
intensity) must be exact zeros in both.

Also here: results are bit-identical for 1 and several threads, and the
paper's Table 2 check values hold through the engine.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Final

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from numpy.typing import ArrayLike, NDArray

from rsolc import _core, reference

F64 = NDArray[np.float64]
Vec = tuple[float, float, float]
Params = tuple[float, float, float, float, float, float, float, float]

RTOL: Final = 1e-10
#: Scale factor of the absolute floor where results cancel to ~0: a few
#: rounding errors (2.2e-16 each) of the cancelling terms, with margin.
CANCEL: Final = 1e-14

HYPO: Final = settings(max_examples=60, deadline=None)
HYPO_FEW: Final = settings(max_examples=25, deadline=None)

TELESCOPE_FIELDS: Final = (
    "aperture_m",
    "focal_length_m",
    "pixel_pitch_m",
    "quantum_efficiency",
    "optical_transmittance",
    "lambda_lo_m",
    "lambda_hi_m",
    "integration_time_s",
    "dark_current_e_s",
    "read_noise_e",
    "binning",
    "full_well_e",
    "adc_bits",
    "transect_width_px",
)
ATMOSPHERE_FIELDS: Final = (
    "r0_zenith_m",
    "sky_brightness_mag_arcsec2",
    "zenith_transmittance",
    "t_sun_k",
)
SIGNAL_KEYS: Final = frozenset(
    {"q_so", "q_sky", "m0", "m", "m_dl", "fraction", "mean", "variance", "snr"}
)
Z_AXIS: Final = np.array([0.0, 0.0, 1.0])


def assert_close(
    actual: ArrayLike,
    desired: ArrayLike,
    *,
    rtol: float = RTOL,
    atol: float = 0.0,
    what: str = "",
) -> None:
    """Assert |actual - desired| <= atol + rtol |desired| elementwise.

    Shapes must match and ``actual`` must be float64; infinities and NaNs
    must sit at the same places with the same signs.
    """
    a = np.asarray(actual)
    d = np.asarray(desired, dtype=np.float64)
    assert a.dtype == np.float64, f"{what}: dtype {a.dtype}"
    assert a.shape == d.shape, f"{what}: shape {a.shape} != {d.shape}"
    np.testing.assert_allclose(a, d, rtol=rtol, atol=atol, err_msg=what)


# --------------------------------------------------------------------------
# Strategies and random-input helpers.
# --------------------------------------------------------------------------
def _spherical(cos_t: float, phi: float) -> Vec:
    # Cosines below 1e-50 are flushed to exact grazing: rho = x / (cos_i
    # cos_r) then overflows (or is 0/0 once the product underflows) and its
    # square in brdf_residual overflows, IEEE artefacts of both
    # implementations (the reference warns), not physics.
    if abs(cos_t) < 1e-50:
        cos_t = 0.0
    sin_t = math.sqrt(max(0.0, 1.0 - cos_t * cos_t))
    return (sin_t * math.cos(phi), sin_t * math.sin(phi), cos_t)


_PHI = st.floats(0.0, 2.0 * math.pi)
unit_vectors: st.SearchStrategy[Vec] = st.builds(_spherical, st.floats(-1.0, 1.0), _PHI)

#: Beard-Maxwell parameters n, k, sigma, psi, omega, B, rho_d, rho_v in
#: physically sensible ranges.
bm_params: st.SearchStrategy[Params] = st.tuples(
    st.floats(1.1, 5.0),
    st.floats(0.0, 6.0),
    st.floats(0.01, 1.0),
    st.floats(0.001, 1.0),
    st.floats(0.001, 1.0),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1.0),
    st.floats(0.0, 1.0),
)

#: log10 of the size of the perturbation off the mirror direction (None:
#: the exact mirror direction).
perturbations: st.SearchStrategy[float | None] = st.one_of(st.none(), st.floats(-12.0, -2.0))


def near_specular(normal: Vec, sun: Vec, log_size: float | None, direction: Vec) -> tuple[F64, F64]:
    """Sun flipped into the normal's hemisphere and an observer at its mirror
    image about the normal, moved by 10**log_size along ``direction``."""
    n = np.asarray(normal)
    s = np.asarray(sun)
    if float(n @ s) < 0.0:
        s = -s
    o = 2.0 * float(n @ s) * n - s
    if log_size is not None:
        o = o + 10.0**log_size * np.asarray(direction)
    return s, o / np.linalg.norm(o)


@st.composite
def specular_triples(draw: st.DrawFn) -> tuple[F64, F64, F64]:
    """(normal, sun, observer) with the observer near the specular direction."""
    n = np.asarray(draw(unit_vectors))
    s, o = near_specular(tuple(n), draw(unit_vectors), draw(perturbations), draw(unit_vectors))
    return n, s, o


def random_units(rng: np.random.Generator, shape: tuple[int, ...]) -> F64:
    """Isotropic random unit vectors of shape ``shape + (3,)``."""
    v = rng.normal(size=(*shape, 3))
    out: F64 = v / np.linalg.norm(v, axis=-1, keepdims=True)
    return out


def random_params(rng: np.random.Generator, shape: tuple[int, ...]) -> F64:
    """Random Beard-Maxwell parameters of shape ``shape + (8,)``."""
    lo = np.array([1.1, 0.0, 0.01, 0.001, 0.001, 0.0, 0.0, 0.0])
    hi = np.array([5.0, 6.0, 1.0, 1.0, 1.0, 1.0, 1.0, 1.0])
    out: F64 = lo + (hi - lo) * rng.random((*shape, 8))
    return out


def random_instrument(
    rng: np.random.Generator,
) -> tuple[_core.Telescope, _core.Atmosphere, dict[str, float], dict[str, float]]:
    """A random valid telescope and atmosphere, as engine objects and dicts."""
    tel = _core.Telescope()
    tel.aperture_m = rng.uniform(0.1, 2.0)
    tel.focal_length_m = rng.uniform(0.5, 20.0)
    tel.pixel_pitch_m = rng.uniform(2e-6, 2e-5)
    tel.quantum_efficiency = rng.uniform(0.1, 1.0)
    tel.optical_transmittance = rng.uniform(0.1, 1.0)
    tel.lambda_lo_m = rng.uniform(3e-7, 6e-7)
    tel.lambda_hi_m = tel.lambda_lo_m + rng.uniform(5e-8, 5e-7)
    tel.integration_time_s = rng.uniform(0.01, 2.0)
    tel.dark_current_e_s = rng.uniform(0.0, 5.0)
    tel.read_noise_e = rng.uniform(0.0, 10.0)
    tel.binning = float(rng.integers(1, 5))
    tel.full_well_e = rng.uniform(1e4, 1e5)
    tel.adc_bits = int(rng.integers(8, 17))
    tel.transect_width_px = rng.uniform(1.0, 10.0)
    atm = _core.Atmosphere()
    atm.r0_zenith_m = rng.uniform(0.02, 0.3)
    atm.sky_brightness_mag_arcsec2 = rng.uniform(15.0, 22.0)
    atm.zenith_transmittance = rng.uniform(0.5, 1.0)
    atm.t_sun_k = rng.uniform(5000.0, 6500.0)
    tel_d = {f: float(getattr(tel, f)) for f in TELESCOPE_FIELDS}
    atm_d = {f: float(getattr(atm, f)) for f in ATMOSPHERE_FIELDS}
    return tel, atm, tel_d, atm_d


def random_signal_inputs(rng: np.random.Generator, n: int) -> list[F64]:
    """intensity, range, zenith, angular rate, projected area, illumination."""
    intensity = rng.random(n) * 10.0 ** rng.uniform(-4.0, 1.0, n)
    illumination = rng.random(n)
    intensity[:5] = 0.0  # no reflected light
    illumination[5:10] = 0.0  # umbra
    illumination[10:15] = 1.0
    rate = rng.uniform(0.0, 0.05, n)
    rate[15:20] = 0.0  # at rest
    return [
        intensity,
        10.0 ** rng.uniform(5.0, 7.0, n),
        rng.uniform(0.0, 1.5, n),
        rate,
        rng.random(n) * 0.5,
        illumination,
    ]


# --------------------------------------------------------------------------
# 1. Beard-Maxwell BRDF.
# --------------------------------------------------------------------------
@HYPO
@given(
    cos_beta=st.lists(st.floats(0.0, 1.0), min_size=1, max_size=40),
    n=st.floats(1.1, 5.0),
    k=st.floats(0.0, 6.0),
)
def test_fresnel_reflectance(cos_beta: list[float], n: float, k: float) -> None:
    cb = np.array(cos_beta)
    assert_close(_core.fresnel_reflectance(cb, n, k), reference.fresnel_reflectance(cb, n, k))


def test_fresnel_reflectance_random_batch() -> None:
    rng = np.random.default_rng(11)
    cb = rng.random(20_000)
    for n, k in zip(rng.uniform(1.1, 5.0, 10), rng.uniform(0.0, 6.0, 10), strict=True):
        assert_close(_core.fresnel_reflectance(cb, n, k), reference.fresnel_reflectance(cb, n, k))


@HYPO
@given(
    params=bm_params,
    geometry=st.lists(st.tuples(unit_vectors, unit_vectors, unit_vectors), min_size=1, max_size=16),
    shared_normal=st.booleans(),
)
def test_beard_maxwell_random_geometry(
    params: Params, geometry: list[tuple[Vec, Vec, Vec]], shared_normal: bool
) -> None:
    p = np.array(params)
    normals = np.array([g[0] for g in geometry])
    sun = np.array([g[1] for g in geometry])
    obs = np.array([g[2] for g in geometry])
    nrm = normals[0] if shared_normal else normals  # (3,) broadcasts to all samples
    assert_close(_core.beard_maxwell(p, nrm, sun, obs), reference.beard_maxwell(p, nrm, sun, obs))


@HYPO
@given(params=bm_params, triples=st.lists(specular_triples(), min_size=1, max_size=16))
def test_beard_maxwell_near_specular(params: Params, triples: list[tuple[F64, F64, F64]]) -> None:
    p = np.array(params)
    normals, sun, obs = (np.array([t[i] for t in triples]) for i in range(3))
    got = _core.beard_maxwell(p, normals, sun, obs)
    assert_close(got, reference.beard_maxwell(p, normals, sun, obs))


@pytest.mark.parametrize("seed", [1, 2, 3])
def test_beard_maxwell_random_batch(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 10_000
    p = random_params(rng, ())
    normals = random_units(rng, (n,))
    sun = random_units(rng, (n,))
    obs = random_units(rng, (n,))
    assert_close(
        _core.beard_maxwell(p, normals, sun, obs), reference.beard_maxwell(p, normals, sun, obs)
    )
    # Half of them near the mirror direction, perturbed by 1e-14 .. 1e-2.
    cos_i = np.sum(normals * sun, axis=1, keepdims=True)
    sun = np.where(cos_i < 0.0, -sun, sun)
    mirror = 2.0 * np.abs(cos_i) * normals - sun
    size = 10.0 ** rng.uniform(-14.0, -2.0, (n, 1))
    obs = mirror + size * random_units(rng, (n,))
    obs /= np.linalg.norm(obs, axis=1, keepdims=True)
    got = _core.beard_maxwell(p, normals, sun, obs)
    assert np.count_nonzero(got) > n // 2  # the near-specular samples are lit
    assert_close(got, reference.beard_maxwell(p, normals, sun, obs))


@st.composite
def residual_cases(
    draw: st.DrawFn,
) -> tuple[F64, F64, F64, F64, F64 | None]:
    """Parameter sets, sun, observer, measured values and optional weights."""
    sets = np.array(draw(st.lists(bm_params, min_size=1, max_size=4)))
    n_meas = draw(st.integers(1, 20))
    sun = np.empty((n_meas, 3))
    obs = np.empty((n_meas, 3))
    for v in range(n_meas):
        if draw(st.booleans()):  # anywhere, lit or not
            sun[v], obs[v] = draw(unit_vectors), draw(unit_vectors)
        else:  # near the specular direction about +z
            sun[v], obs[v] = near_specular(
                (0.0, 0.0, 1.0), draw(unit_vectors), draw(perturbations), draw(unit_vectors)
            )
    # Measurements: a "true" material times a factor kept away from 1. At an
    # exact fit the residual is pure rounding noise and a relative error of
    # it means nothing.
    truth = np.array(draw(bm_params))
    factor = draw(st.one_of(st.floats(0.5, 0.9), st.floats(1.1, 2.0)))
    measured = reference.beard_maxwell(truth, Z_AXIS, sun, obs) * factor
    weights = None
    if draw(st.booleans()):
        weights = np.array(draw(st.lists(st.floats(0.0, 2.0), min_size=n_meas, max_size=n_meas)))
    return sets, sun, obs, measured, weights


@HYPO
@given(case=residual_cases(), log_space=st.booleans())
def test_brdf_residual(case: tuple[F64, F64, F64, F64, F64 | None], log_space: bool) -> None:
    sets, sun, obs, measured, weights = case
    got = _core.brdf_residual(sets, sun, obs, measured, weights, log_space)
    assert_close(got, reference.brdf_residual(sets, sun, obs, measured, weights, log_space))
    # The reference's single-set form (a float) agrees with one row.
    single = reference.brdf_residual(sets[0], sun, obs, measured, weights, log_space)
    assert isinstance(single, float)
    assert_close(got[0], single)


@pytest.mark.parametrize("log_space", [False, True])
def test_brdf_residual_random_batch(log_space: bool) -> None:
    rng = np.random.default_rng(21)
    sets = random_params(rng, (40,))
    sun = random_units(rng, (400,))
    obs = random_units(rng, (400,))
    sun[:300, 2] = np.abs(sun[:300, 2])  # most measurements lit, the rest maybe not
    obs[:300, 2] = np.abs(obs[:300, 2])
    truth = random_params(rng, ())
    measured = reference.beard_maxwell(truth, Z_AXIS, sun, obs) * rng.uniform(1.1, 2.0, 400)
    weights = rng.random(400)
    for w in (None, weights):
        assert_close(
            _core.brdf_residual(sets, sun, obs, measured, w, log_space),
            reference.brdf_residual(sets, sun, obs, measured, w, log_space),
            what=f"weights={'given' if w is not None else 'None'}",
        )


@pytest.mark.parametrize(
    ("name", "params", "sun_deg", "obs_deg", "expected"),
    [
        # Paper Table 2; check values of ERRATA / data/README.md.
        (
            "white paint, 10/10 deg specular",
            (1.99, 1.63, 0.15, 0.02, 0.06, 0.06, 0.02, 0.08),
            (10.0, 0.0),
            (10.0, 180.0),
            0.276,
        ),
        (
            "aluminium, 10 deg backscatter",
            (3.75, 4.47, 0.15, 0.13, 0.04, 0.01, 0.004, 0.003),
            (10.0, 0.0),
            (10.0, 0.0),
            0.037,
        ),
        (
            "aluminium, 10/10 deg specular",
            (3.75, 4.47, 0.15, 0.13, 0.04, 0.01, 0.004, 0.003),
            (10.0, 0.0),
            (10.0, 180.0),
            0.080,
        ),
    ],
)
def test_table2_check_values(
    name: str,
    params: Params,
    sun_deg: tuple[float, float],
    obs_deg: tuple[float, float],
    expected: float,
) -> None:
    def direction(zenith_deg: float, azimuth_deg: float) -> F64:
        z, a = math.radians(zenith_deg), math.radians(azimuth_deg)
        return np.array([[math.sin(z) * math.cos(a), math.sin(z) * math.sin(a), math.cos(z)]])

    p = np.array(params)
    s, o = direction(*sun_deg), direction(*obs_deg)
    rho = _core.beard_maxwell(p, Z_AXIS, s, o)
    assert rho.shape == (1,)
    assert abs(rho[0] - expected) <= 0.002, f"{name}: rho = {rho[0]:.4f} sr^-1"
    assert_close(rho, reference.beard_maxwell(p, Z_AXIS, s, o), what=name)


# --------------------------------------------------------------------------
# 2. Light-curve kernel.
# --------------------------------------------------------------------------
KernelCase = tuple[F64, F64, NDArray[np.int32], F64, F64, F64, str]


@st.composite
def kernel_cases(draw: st.DrawFn) -> KernelCase:
    """A small mesh, materials and geometry, possibly batched over P sets.

    ``layout`` is "single" (materials (M, 8), geometry (N, 3)), "materials"
    (materials (P, M, 8)), "geometry" (sun, observer (P, N, 3)) or "both".
    """
    n_mat = draw(st.integers(1, 3))
    n_fac = draw(st.integers(1, 24))
    n_smp = draw(st.integers(1, 40))  # the engine works in blocks of 16 samples
    layout = draw(st.sampled_from(["single", "materials", "geometry", "both"]))
    sets = draw(st.integers(1, 3))
    normals = np.array(draw(st.lists(unit_vectors, min_size=n_fac, max_size=n_fac)))
    # Some facets share another's normal bit for bit, as coplanar triangles of
    # a flat panel do: with merge_parallel the engine merges those of one
    # material into one facet, which must not change the results.
    for j in range(1, n_fac):
        if draw(st.booleans()):
            normals[j] = normals[draw(st.integers(0, j - 1))]
    # Facet areas 0 or 1e-9 .. 2 m^2: a subnormal area (< 2.2e-308 m^2) loses
    # bits in the engine's one-division form A (x / y), no physics.
    facet_areas = st.one_of(st.just(0.0), st.floats(1e-9, 2.0))
    areas = np.array(draw(st.lists(facet_areas, min_size=n_fac, max_size=n_fac)))
    index = np.array(
        draw(st.lists(st.integers(0, n_mat - 1), min_size=n_fac, max_size=n_fac)), dtype=np.int32
    )
    mat_sets = sets if layout in ("materials", "both") else 1
    geo_sets = sets if layout in ("geometry", "both") else 1
    materials = np.array(
        draw(st.lists(bm_params, min_size=mat_sets * n_mat, max_size=mat_sets * n_mat))
    ).reshape(mat_sets, n_mat, 8)
    sun = np.empty((geo_sets, n_smp, 3))
    obs = np.empty((geo_sets, n_smp, 3))
    for p in range(geo_sets):
        for t in range(n_smp):
            if draw(st.booleans()):
                sun[p, t], obs[p, t] = draw(unit_vectors), draw(unit_vectors)
            else:  # near the mirror direction of one facet
                facet = draw(st.integers(0, n_fac - 1))
                sun[p, t], obs[p, t] = near_specular(
                    tuple(normals[facet]),
                    draw(unit_vectors),
                    draw(perturbations),
                    draw(unit_vectors),
                )
    if layout not in ("materials", "both"):
        materials = materials[0]
    if layout not in ("geometry", "both"):
        sun, obs = sun[0], obs[0]
    return normals, areas, index, materials, sun, obs, layout


def check_kernel_against_reference(case: KernelCase, merge_parallel: bool) -> None:
    normals, areas, index, materials, sun, obs, layout = case
    got = _core.reflected_intensity(
        normals, areas, index, materials, sun, obs, merge_parallel=merge_parallel
    )
    if layout == "single":
        want = reference.reflected_intensity(normals, areas, index, materials, sun, obs)
        for name, g, w in zip(("intensity", "material_area", "projected"), got, want, strict=True):
            assert_close(g, w, what=name)
        return
    sets = materials.shape[0] if materials.ndim == 3 else sun.shape[0]
    n_smp, n_mat = sun.shape[-2], materials.shape[-2]
    assert got[0].shape == (sets, n_smp)
    assert got[1].shape == (sets, n_smp, n_mat)
    assert got[2].shape == (sets, n_smp)
    for p in range(sets):
        mats = materials[p] if materials.ndim == 3 else materials
        s, o = (sun[p], obs[p]) if sun.ndim == 3 else (sun, obs)
        want = reference.reflected_intensity(normals, areas, index, mats, s, o)
        for name, g, w in zip(("intensity", "material_area", "projected"), got, want, strict=True):
            assert_close(g[p], w, what=f"{layout} set {p}: {name}")


@HYPO
@given(case=kernel_cases(), merge_parallel=st.booleans())
def test_reflected_intensity(case: KernelCase, merge_parallel: bool) -> None:
    check_kernel_against_reference(case, merge_parallel)


@pytest.mark.parametrize("merge_parallel", [True, False])
@pytest.mark.parametrize("layout", ["single", "materials", "geometry", "both"])
def test_reflected_intensity_random_batch(layout: str, merge_parallel: bool) -> None:
    rng = np.random.default_rng(31)
    n_fac, n_mat, n_smp, sets = 220, 3, 400, 3
    normals = random_units(rng, (n_fac,))
    areas = rng.random(n_fac) * 1e-3
    index = rng.integers(0, n_mat, n_fac).astype(np.int32)
    mat_shape = (sets, n_mat) if layout in ("materials", "both") else (n_mat,)
    geo_shape = (sets, n_smp) if layout in ("geometry", "both") else (n_smp,)
    materials = random_params(rng, mat_shape)
    sun = random_units(rng, geo_shape)
    obs = random_units(rng, geo_shape)
    normals[::4] = normals[1::4]  # a quarter of the facets share a normal
    check_kernel_against_reference(
        (normals, areas, index, materials, sun, obs, layout), merge_parallel
    )


@pytest.mark.parametrize("merge_parallel", [True, False])
@pytest.mark.parametrize(
    ("tilt", "sun", "obs"),
    [
        # Sun grazing at cos_i = 1e-6 (a 1e-13 merge was off by 2e-8 in Eq. 9).
        (4e-14, (-math.sqrt(1.0 - 1e-12), 0.0, 1e-6), (0.0, math.sqrt(0.75), 0.5)),
        # Sun grazing at cos_i = 1e-14: only the first facet is lit.
        (4e-14, (-math.sqrt(1.0 - 1e-28), 0.0, 1e-14), (0.0, math.sqrt(0.75), 0.5)),
        # Seen edge-on, normals one ulp apart: only the second facet is seen.
        (2.220446049250313e-16, (0.0, 0.0, 1.0), (1.0, 0.0, 0.0)),
    ],
    ids=["sun-1e-6", "sun-1e-14", "edge-on"],
)
def test_reflected_intensity_nearly_parallel_facets(
    tilt: float, sun: Vec, obs: Vec, merge_parallel: bool
) -> None:
    # Two facets of one material, the second tilted by ``tilt`` rad about y
    # (about as far apart as the normals of coplanar triangles can be), at
    # the terminator. merge_parallel must keep them apart: merged, one of
    # them would cross the horizon, where Eq. 7's first-surface term jumps.
    tilted = np.array([tilt, 0.0, 1.0])
    normals = np.stack([Z_AXIS, tilted / np.linalg.norm(tilted)])
    areas = np.ones(2)
    index = np.zeros(2, dtype=np.int32)
    materials = np.array([[1.99, 1.63, 0.15, 0.02, 0.06, 0.06, 0.02, 0.08]])
    s, o = np.array([sun]), np.array([obs])
    got = _core.reflected_intensity(
        normals, areas, index, materials, s, o, merge_parallel=merge_parallel
    )
    want = reference.reflected_intensity(normals, areas, index, materials, s, o)
    for name, g, w in zip(("intensity", "material_area", "projected"), got, want, strict=True):
        assert_close(g, w, what=name)


def test_reflected_intensity_empty_inputs() -> None:
    rng = np.random.default_rng(32)
    materials = random_params(rng, (2,))
    sun, obs = random_units(rng, (5,)), random_units(rng, (5,))
    no_facets = (np.empty((0, 3)), np.empty(0), np.empty(0, dtype=np.int32))
    got = _core.reflected_intensity(*no_facets, materials, sun, obs)
    want = reference.reflected_intensity(*no_facets, materials, sun, obs)
    for g, w in zip(got, want, strict=True):
        assert_close(g, w)
        assert not np.any(g)
    normals = random_units(rng, (4,))
    facets = (normals, rng.random(4), np.array([0, 1, 1, 0], dtype=np.int32))
    got = _core.reflected_intensity(*facets, materials, np.empty((0, 3)), np.empty((0, 3)))
    assert [g.shape for g in got] == [(0,), (0, 2), (0,)]


def test_apparent_magnitude() -> None:
    rng = np.random.default_rng(41)
    n = 10_000
    # I/R^2 between 6e-22 and 1e-12 keeps the magnitude in [3, 28], away
    # from 0, where a relative error of a logarithm would mean nothing.
    intensity = 10.0 ** rng.uniform(-6.0, 0.0, n)
    intensity[:10] = 0.0  # +inf
    range_m = 10.0 ** rng.uniform(6.0, 7.6, n)
    got = _core.apparent_magnitude(intensity, range_m)
    assert np.all(np.isposinf(got[:10]))
    assert_close(got, reference.apparent_magnitude(intensity, range_m))


# --------------------------------------------------------------------------
# 3. Attitude.
# --------------------------------------------------------------------------
def angle_term_scale(
    kind: str, omega0: float, half_life_s: float, period_s: float, duration_s: float
) -> float:
    """Size of the terms whose difference is the rotation angle.

    The damped closed form adds omega0 e^(-at)(b sin bt - a cos bt) and
    omega0 a, both over a^2 + b^2, which cancel at small t; the accelerating
    forms subtract two stabilizing angles of size <= omega0 T_s. Each is
    computed to a few rounding errors, so the difference carries an
    absolute error ~ 1e-16 times this scale.
    """
    scale = omega0 * duration_s
    if kind.endswith("_damped"):
        a = math.log(2.0) / half_life_s
        b = 2.0 * math.pi / period_s
        scale = max(scale, omega0 * (2.0 * a + b) / (a * a + b * b))
    return scale


@HYPO
@given(
    kind=st.sampled_from(reference.MANEUVER_KINDS),
    omega0=st.one_of(st.just(0.0), st.floats(1e-6, 1.0)),  # rad/s, no subnormal rates
    half_life_s=st.floats(0.1, 1000.0),
    period_s=st.floats(0.1, 1000.0),
    alpha=st.one_of(st.just(0.0), st.floats(1e-6, 0.1)),
    duration_s=st.floats(1.0, 1000.0),
    fractions=st.lists(st.floats(0.0, 1.0), min_size=0, max_size=30),
)
def test_maneuver_rate_angle(
    kind: str,
    omega0: float,
    half_life_s: float,
    period_s: float,
    alpha: float,
    duration_s: float,
    fractions: list[float],
) -> None:
    t = np.array([0.0, *(f * duration_s for f in fractions), duration_s])
    rate, angle = _core.maneuver_rate_angle(
        kind, t, omega0, half_life_s, period_s, alpha, duration_s
    )
    want_rate, want_angle = reference.angular_rate_and_angle(
        kind, t, omega0, half_life_s, period_s, alpha, duration_s
    )
    assert_close(rate, want_rate, what=f"{kind} rate")
    scale = angle_term_scale(kind, omega0, half_life_s, period_s, duration_s)
    assert_close(angle, want_angle, atol=CANCEL * scale, what=f"{kind} angle")


@pytest.mark.parametrize("kind", reference.MANEUVER_KINDS)
def test_maneuver_rate_angle_random_batch(kind: str) -> None:
    rng = np.random.default_rng(51)
    for _ in range(20):
        duration = rng.uniform(1.0, 500.0)
        t = np.sort(rng.uniform(0.0, duration, 500))
        omega0, half_life, period = rng.uniform(0.0, 0.5), *rng.uniform(0.5, 200.0, 2)
        alpha = rng.uniform(0.0, 0.01)
        rate, angle = _core.maneuver_rate_angle(kind, t, omega0, half_life, period, alpha, duration)
        want_rate, want_angle = reference.angular_rate_and_angle(
            kind, t, omega0, half_life, period, alpha, duration
        )
        assert_close(rate, want_rate, what="rate")
        scale = angle_term_scale(kind, omega0, half_life, period, duration)
        assert_close(angle, want_angle, atol=CANCEL * scale, what="angle")


axes: st.SearchStrategy[Vec] = st.builds(
    lambda u, length: (u[0] * length, u[1] * length, u[2] * length),
    unit_vectors,
    st.floats(1e-3, 10.0),
)
angle_lists = st.lists(st.floats(-1000.0, 1000.0), min_size=0, max_size=20)


@HYPO
@given(axis=axes, angles=angle_lists)
def test_rodrigues(axis: Vec, angles: list[float]) -> None:
    k, theta = np.array(axis), np.array(angles)
    # Entries are sums of terms of size <= 2 that cancel to ~0 (off-diagonal
    # entries at small angles, for instance): the floor is 1e-14 of that scale.
    assert_close(_core.rodrigues(k, theta), reference.rodrigues(k, theta), atol=CANCEL)


@HYPO
@given(
    axis=axes,
    initial=st.lists(st.floats(-1.0, 1.0), min_size=9, max_size=9),
    angles_vectors=st.lists(
        st.tuples(st.floats(-1000.0, 1000.0), unit_vectors, st.floats(0.0, 1e7)),
        min_size=0,
        max_size=20,
    ),
)
def test_rotate_to_mesh_frame(
    axis: Vec, initial: list[float], angles_vectors: list[tuple[float, Vec, float]]
) -> None:
    k = np.array(axis)
    r0 = np.array(initial).reshape(3, 3)
    theta = np.array([a for a, _, _ in angles_vectors])
    vectors = np.array([np.array(v) * length for _, v, length in angles_vectors]).reshape(-1, 3)
    got = _core.rotate_to_mesh_frame(k, r0, theta, vectors)
    # Components are sums of products that cancel to ~0; each is bounded by
    # |R0| |v|, so the floor is 1e-14 of that, per row.
    scale = np.linalg.norm(r0) * np.linalg.norm(vectors, axis=1, keepdims=True)
    want = reference.rotate_to_mesh_frame(k, r0, theta, vectors)
    assert got.shape == want.shape
    assert np.all(np.abs(got - want) <= CANCEL * scale + RTOL * np.abs(want))


def test_rotate_to_mesh_frame_random_batch() -> None:
    rng = np.random.default_rng(61)
    for _ in range(10):
        k = rng.normal(size=3)
        r0 = reference.rodrigues(rng.normal(size=3), rng.uniform(-4.0, 4.0, 1))[0]
        theta = rng.uniform(-100.0, 100.0, 2000)
        v = random_units(rng, (2000,))
        # |R0| = 1 (a rotation) and |v| = 1: see test_rotate_to_mesh_frame.
        assert_close(
            _core.rotate_to_mesh_frame(k, r0, theta, v),
            reference.rotate_to_mesh_frame(k, r0, theta, v),
            atol=CANCEL,
        )


# --------------------------------------------------------------------------
# 4-5. Radiometry, atmosphere and sampling.
# --------------------------------------------------------------------------
@HYPO
@given(
    lo=st.floats(1e-7, 3e-6),
    width=st.floats(1e-10, 5e-6),
    t_sun=st.floats(2000.0, 20000.0),
)
def test_band_solar_irradiance(lo: float, width: float, t_sun: float) -> None:
    hi = lo + width
    got = _core.band_solar_irradiance(lo, hi, t_sun)
    assert isinstance(got, float)
    assert_close(got, reference.band_solar_irradiance(lo, hi, t_sun))


def test_band_solar_irradiance_default_temperature() -> None:
    assert_close(
        _core.band_solar_irradiance(4e-7, 7e-7), reference.band_solar_irradiance(4e-7, 7e-7)
    )


zeniths = st.lists(st.floats(0.0, math.pi / 2.0), min_size=1, max_size=30)


@HYPO
@given(z=zeniths, tau=st.floats(0.3, 1.0), r0=st.floats(0.01, 0.5))
def test_air_mass_transmittance_fried(z: list[float], tau: float, r0: float) -> None:
    zen = np.array(z)
    assert_close(_core.air_mass(zen), reference.air_mass(zen), what="air_mass")
    assert_close(
        _core.atmospheric_transmittance(zen, tau),
        reference.atmospheric_transmittance(zen, tau),
        what="atmospheric_transmittance",
    )
    assert_close(_core.fried_parameter(r0, zen), reference.fried_parameter(r0, zen), what="fried")


def test_atmosphere_random_batch() -> None:
    rng = np.random.default_rng(71)
    zen = rng.uniform(0.0, math.pi / 2.0, 50_000)
    assert_close(_core.air_mass(zen), reference.air_mass(zen))
    assert_close(
        _core.atmospheric_transmittance(zen, 0.8), reference.atmospheric_transmittance(zen, 0.8)
    )
    assert_close(_core.fried_parameter(0.05, zen), reference.fried_parameter(0.05, zen))
    # Beyond 96.07995 deg the Kasten & Young formula is undefined: NaN in both.
    below = rng.uniform(1.7, 3.1, 100)
    assert np.all(np.isnan(_core.air_mass(below)))
    assert np.all(np.isnan(reference.air_mass(below)))


@HYPO
@given(r0=st.floats(1e-3, 1.0), pitch=st.floats(1e-7, 1e-4), focal=st.floats(1e-2, 100.0))
def test_structure_constant_and_ifov(r0: float, pitch: float, focal: float) -> None:
    assert_close(_core.structure_constant(r0), reference.structure_constant(r0))
    assert_close(_core.ifov_rad(pitch, focal), reference.ifov(pitch, focal))


@pytest.mark.parametrize("seed", [81, 82, 83, 84])
def test_sky_electron_rate_and_expected_signal(seed: int) -> None:
    rng = np.random.default_rng(seed)
    tel, atm, tel_d, atm_d = random_instrument(rng)
    assert_close(_core.sky_electron_rate(tel, atm), reference.sky_electron_rate(tel_d, atm_d))
    inputs = random_signal_inputs(rng, 2000)
    got = _core.expected_signal(*inputs, tel, atm)
    want = reference.expected_signal(*inputs, tel_d, atm_d)
    assert set(got) == set(want) == SIGNAL_KEYS
    for key in sorted(SIGNAL_KEYS):
        assert_close(got[key], want[key], what=key)


def test_expected_signal_default_instrument() -> None:
    tel, atm = _core.Telescope(), _core.Atmosphere()
    tel_d = {f: float(getattr(tel, f)) for f in TELESCOPE_FIELDS}
    atm_d = {f: float(getattr(atm, f)) for f in ATMOSPHERE_FIELDS}
    inputs = random_signal_inputs(np.random.default_rng(85), 500)
    got = _core.expected_signal(*inputs, tel, atm)
    want = reference.expected_signal(*inputs, tel_d, atm_d)
    for key in sorted(SIGNAL_KEYS):
        assert_close(got[key], want[key], what=key)


# --------------------------------------------------------------------------
# 6. Random numbers and digitisation.
# --------------------------------------------------------------------------
@HYPO_FEW
@given(seed=st.integers(0, 2**64 - 1), curve=st.integers(0, 2**64 - 1), n=st.integers(0, 300))
def test_standard_normal(seed: int, curve: int, n: int) -> None:
    assert_close(_core.standard_normal(seed, curve, n), reference.standard_normal(seed, curve, n))


def assert_counts_match(
    signal: F64,
    counts: NDArray[np.int64],
    mean: F64,
    variance: F64,
    seed: int,
    curve: int,
    full_well: float,
    bits: int,
) -> None:
    """One curve's draw against the reference.

    Counts must be equal, except +-1 where the value before the floor lies
    within 1e-9 of an integer: the engine multiplies by 2^b / N_well, the
    reference by 2^b and then divides by N_well, which can round across it.
    """
    want_signal, want_counts = reference.digital_counts(
        mean, variance, seed, curve, full_well, bits
    )
    assert_close(signal, want_signal, what="signal_e")
    assert counts.dtype == np.int64
    assert counts.shape == want_counts.shape
    pre_floor = want_signal * 2.0**bits / full_well
    at_step = np.abs(pre_floor - np.rint(pre_floor)) <= 1e-9
    diff = counts - want_counts
    assert np.all(np.abs(diff) <= 1)
    assert np.all((diff == 0) | at_step), f"counts differ off a step at {np.flatnonzero(diff)}"


@pytest.mark.parametrize("seed", [0, 7, 2**63 + 12345])
def test_digital_counts(seed: int) -> None:
    rng = np.random.default_rng(seed % 1000)
    n = 5000
    full_well, bits = float(rng.uniform(1e4, 1e5)), int(rng.integers(8, 17))
    mean = rng.uniform(-0.05, 1.05, n) * full_well  # below 0 and saturated too
    variance = np.abs(mean) + rng.uniform(0.0, 100.0, n)
    # Noise-free samples exactly on and next to the ADC steps.
    steps = rng.integers(0, 2**bits, 200) * (full_well / 2.0**bits)
    mean[:200], variance[:200] = steps, 0.0
    mean[200:400], variance[200:400] = np.nextafter(steps, -np.inf), 0.0
    curve = int(rng.integers(0, 2**62))
    signal, counts = _core.digital_counts(mean, variance, seed, curve, full_well, bits)
    assert_counts_match(signal, counts, mean, variance, seed, curve, full_well, bits)


def test_digital_counts_batched_curves() -> None:
    rng = np.random.default_rng(91)
    curves, samples, seed, first = 6, 800, 424242, 1000
    mean = rng.uniform(0.0, 30000.0, (curves, samples))
    variance = mean + rng.uniform(0.0, 50.0, (curves, samples))
    signal, counts = _core.digital_counts(mean, variance, seed, first, 30000.0, 16)
    assert signal.shape == counts.shape == (curves, samples)
    for c in range(curves):  # row c is curve first + c
        assert_counts_match(
            signal[c], counts[c], mean[c], variance[c], seed, first + c, 30000.0, 16
        )


# --------------------------------------------------------------------------
# Thread invariance: bit-identical results for 1 and several threads.
# --------------------------------------------------------------------------
# Inputs are big enough that the engine really splits the work. Its smallest
# share per worker is 256 samples (beard_maxwell), 1 parameter set
# (brdf_residual), 1 block of 16 samples of one set (reflected_intensity),
# 1024 samples (expected_signal) and 1 curve (digital_counts: hence the
# batched (C, T) form).
def _thread_cases() -> dict[str, Callable[[int], tuple[NDArray[np.generic], ...]]]:
    rng = np.random.default_rng(2024)
    n = 5000
    p = random_params(rng, ())
    sets = random_params(rng, (64,))
    normals, sun, obs = (random_units(rng, (n,)) for _ in range(3))
    measured = rng.random(300)
    n_fac, n_mat = 60, 3
    fac_normals = random_units(rng, (n_fac,))
    areas = rng.random(n_fac)
    index = rng.integers(0, n_mat, n_fac).astype(np.int32)
    materials = random_params(rng, (n_mat,))
    batch_materials = random_params(rng, (4, n_mat))
    batch_sun, batch_obs = random_units(rng, (4, 1500)), random_units(rng, (4, 1500))
    tel, atm, _, _ = random_instrument(rng)
    signal_inputs = random_signal_inputs(rng, n)
    mean = rng.uniform(0.0, 30000.0, (8, 1000))
    variance = mean + 10.0

    def signal(threads: int) -> tuple[F64, ...]:
        out = _core.expected_signal(*signal_inputs, tel, atm, threads=threads)
        return tuple(out[k] for k in sorted(out))

    return {
        "beard_maxwell": lambda th: (_core.beard_maxwell(p, normals, sun, obs, threads=th),),
        "brdf_residual_linear": lambda th: (
            _core.brdf_residual(sets, sun[:300], obs[:300], measured, threads=th),
        ),
        "brdf_residual_log": lambda th: (
            _core.brdf_residual(sets, sun[:300], obs[:300], measured, log_space=True, threads=th),
        ),
        "reflected_intensity": lambda th: _core.reflected_intensity(
            fac_normals, areas, index, materials, sun, obs, threads=th
        ),
        "reflected_intensity_batched": lambda th: _core.reflected_intensity(
            fac_normals, areas, index, batch_materials, batch_sun, batch_obs, threads=th
        ),
        "expected_signal": signal,
        "digital_counts": lambda th: _core.digital_counts(
            mean, variance, 99, 5, 30000.0, 16, threads=th
        ),
    }


THREAD_CASES: Final = _thread_cases()


@pytest.mark.parametrize("threads", [2, 3])
@pytest.mark.parametrize("name", sorted(THREAD_CASES))
def test_thread_invariance(name: str, threads: int) -> None:
    run = THREAD_CASES[name]
    one = run(1)
    many = run(threads)
    assert len(one) == len(many) > 0
    for a, b in zip(one, many, strict=True):
        assert a.size > 0
        assert np.array_equal(a, b), f"{name}: threads=1 and threads={threads} differ"
