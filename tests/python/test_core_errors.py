"""How rsolc._core rejects bad input, and which odd-but-valid input it takes.

* a wrong dtype is a TypeError naming the argument and the expected dtype;
* a wrong shape is a ValueError spelling the expected shape, e.g. "(N, 3)";
* something that is not a NumPy array (a list) is a TypeError;
* a non-contiguous float64 array (a strided, reversed or Fortran-ordered
  view) is accepted and gives exactly what its contiguous copy gives;
* bad values are ValueErrors (_core.InvalidArgument, _core.MeshError) that
  name what is wrong.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path
from typing import Any, Final

import numpy as np
import pytest
from numpy.typing import NDArray

from rsolc import _core

DATA: Final = Path(__file__).resolve().parents[1] / "data"
MANEUVER_KINDS: Final = (
    "inactive",
    "tumbling",
    "stabilizing_damped",
    "stabilizing_constant",
    "accelerating_damped",
    "accelerating_constant",
)

Call = tuple[Callable[..., Any], dict[str, Any]]


def _units(rng: np.random.Generator, n: int) -> NDArray[np.float64]:
    v = rng.normal(size=(n, 3))
    out: NDArray[np.float64] = v / np.linalg.norm(v, axis=1, keepdims=True)
    return out


def good_calls() -> dict[str, Call]:
    """A valid call of every binding that takes arrays (fresh arrays each time)."""
    rng = np.random.default_rng(5)
    n, f = 6, 5
    params = np.array([1.99, 1.63, 0.15, 0.02, 0.06, 0.06, 0.02, 0.08])
    sun, obs = _units(rng, n), _units(rng, n)
    sun[:, 2], obs[:, 2] = np.abs(sun[:, 2]), np.abs(obs[:, 2])
    tel, atm = _core.Telescope(), _core.Atmosphere()
    return {
        "fresnel_reflectance": (
            _core.fresnel_reflectance,
            {"cos_beta": rng.random(n), "n": 1.5, "k": 0.5},
        ),
        "beard_maxwell": (
            _core.beard_maxwell,
            {"params": params, "normals": _units(rng, n), "sun": sun, "observer": obs},
        ),
        "brdf_residual": (
            _core.brdf_residual,
            {
                "params": np.stack([params, params * 1.01]),
                "sun": sun,
                "observer": obs,
                "measured": rng.random(n),
                "weights": rng.random(n),
            },
        ),
        "reflected_intensity": (
            _core.reflected_intensity,
            {
                "normals": _units(rng, f),
                "areas": rng.random(f),
                "material_index": np.array([0, 1, 1, 0, 1], dtype=np.int32),
                "materials": np.stack([params, params * 1.01]),
                "sun": sun,
                "observer": obs,
            },
        ),
        "apparent_magnitude": (
            _core.apparent_magnitude,
            {"intensity": rng.random(n), "range_m": 1e6 * (1.0 + rng.random(n))},
        ),
        "maneuver_rate_angle": (
            _core.maneuver_rate_angle,
            {
                "kind": "accelerating_damped",
                "t": np.linspace(0.0, 10.0, n),
                "omega0_rad_s": 0.1,
                "half_life_s": 3.0,
                "period_s": 4.0,
                "duration_s": 10.0,
            },
        ),
        "rodrigues": (
            _core.rodrigues,
            {"axis": np.array([1.0, 2.0, 3.0]), "angle": rng.uniform(-3.0, 3.0, n)},
        ),
        "rotate_to_mesh_frame": (
            _core.rotate_to_mesh_frame,
            {
                "axis": np.array([1.0, 2.0, 3.0]),
                "initial": rng.normal(size=(3, 3)),
                "angle": rng.uniform(-3.0, 3.0, n),
                "vectors": rng.normal(size=(n, 3)),
            },
        ),
        "air_mass": (_core.air_mass, {"zenith_rad": rng.uniform(0.0, 1.4, n)}),
        "atmospheric_transmittance": (
            _core.atmospheric_transmittance,
            {"zenith_rad": rng.uniform(0.0, 1.4, n), "tau_zenith": 0.8},
        ),
        "fried_parameter": (
            _core.fried_parameter,
            {"r0_zenith_m": 0.05, "zenith_rad": rng.uniform(0.0, 1.4, n)},
        ),
        "expected_signal": (
            _core.expected_signal,
            {
                "intensity": rng.random(n),
                "range_m": 1e6 * (1.0 + rng.random(n)),
                "zenith_rad": rng.uniform(0.0, 1.4, n),
                "angular_rate_rad_s": rng.uniform(0.0, 0.01, n),
                "projected_area_m2": rng.random(n) * 0.05,
                "illumination": np.ones(n),
                "telescope": tel,
                "atmosphere": atm,
            },
        ),
        "digital_counts": (
            _core.digital_counts,
            {
                "mean": rng.uniform(0.0, 3e4, n),
                "variance": rng.uniform(1.0, 3e4, n),
                "seed": 1,
                "first_curve_index": 2,
                "full_well_e": 3e4,
                "adc_bits": 16,
            },
        ),
        "digital_counts_batched": (
            _core.digital_counts,
            {
                "mean": rng.uniform(0.0, 3e4, (3, n)),
                "variance": rng.uniform(1.0, 3e4, (3, n)),
                "seed": 1,
                "first_curve_index": 2,
                "full_well_e": 3e4,
                "adc_bits": 16,
            },
        ),
        "refine_beard_maxwell": (
            _core.refine_beard_maxwell,
            {
                "x0": params,
                "lower": params * 0.5,
                "upper": params * 2.0,
                "sun": sun,
                "observer": obs,
                "measured": rng.random(n),
                "weights": rng.random(n),
                "max_evaluations": 50,
            },
        ),
    }


def call(name: str, **replace: Any) -> Any:
    """Run the good call ``name`` with some arguments replaced."""
    func, kwargs = good_calls()[name]
    return func(**{**kwargs, **replace})


def float_array_args() -> list[tuple[str, str]]:
    """(call, argument) for every float64 array argument of every call."""
    return [
        (name, arg)
        for name, (_, kwargs) in good_calls().items()
        for arg, value in kwargs.items()
        if isinstance(value, np.ndarray) and value.dtype == np.float64
    ]


FLOAT_ARGS: Final = float_array_args()


def test_every_binding_with_arrays_is_covered() -> None:
    covered = {func.__name__ for func, _ in good_calls().values()}
    assert covered == {
        "fresnel_reflectance", "beard_maxwell", "brdf_residual", "reflected_intensity",
        "apparent_magnitude", "maneuver_rate_angle", "rodrigues", "rotate_to_mesh_frame",
        "air_mass", "atmospheric_transmittance", "fried_parameter", "expected_signal",
        "digital_counts", "refine_beard_maxwell",
    }  # fmt: skip
    assert len(FLOAT_ARGS) >= 35


@pytest.mark.parametrize("name", sorted(good_calls()))
def test_good_calls_succeed(name: str) -> None:
    assert call(name) is not None


# --------------------------------------------------------------------------
# dtype
# --------------------------------------------------------------------------
@pytest.mark.parametrize("bad", [np.float32, np.int64])
@pytest.mark.parametrize(("name", "arg"), FLOAT_ARGS)
def test_wrong_dtype_is_type_error(name: str, arg: str, bad: type[np.generic]) -> None:
    _, kwargs = good_calls()[name]
    wrong = kwargs[arg].astype(bad)
    with pytest.raises(TypeError, match=rf"^{arg} must have dtype float64, got {wrong.dtype}$"):
        call(name, **{arg: wrong})


@pytest.mark.parametrize("bad", [np.float64, np.int64, np.uint32, np.int16])
def test_material_index_must_be_int32(bad: type[np.generic]) -> None:
    index = np.array([0, 1, 1, 0, 1], dtype=bad)
    with pytest.raises(TypeError, match=r"^material_index must have dtype int32, got "):
        call("reflected_intensity", material_index=index)


# --------------------------------------------------------------------------
# shape
# --------------------------------------------------------------------------
N = 6  # samples of the good calls
SHAPE_CASES: Final = [
    ("fresnel_reflectance", "cos_beta", (N, 1), "(N,)"),
    ("beard_maxwell", "params", (7,), "(8,)"),
    ("beard_maxwell", "params", (1, 8), "(8,)"),
    ("beard_maxwell", "sun", (N, 4), "(N, 3)"),
    ("beard_maxwell", "sun", (), "(N, 3)"),
    ("beard_maxwell", "sun", (3,), "(N, 3)"),
    ("beard_maxwell", "observer", (N + 1, 3), "(N, 3) like sun"),
    ("beard_maxwell", "normals", (N - 1, 3), "(3,) or (N, 3)"),
    ("beard_maxwell", "normals", (2,), "(3,) or (N, 3)"),
    ("brdf_residual", "params", (8,), "(P, 8)"),
    ("brdf_residual", "params", (2, 9), "(P, 8)"),
    ("brdf_residual", "sun", (N, 2), "(N, 3)"),
    ("brdf_residual", "observer", (N - 1, 3), "(N, 3) like sun"),
    ("brdf_residual", "measured", (N + 1,), "(N,) like sun"),
    ("brdf_residual", "weights", (N, 1), "(N,) like sun"),
    ("reflected_intensity", "normals", (5, 2), "(F, 3)"),
    ("reflected_intensity", "areas", (4,), "(F,) like normals"),
    ("reflected_intensity", "materials", (2, 7), "(M, 8) or (P, M, 8)"),
    ("reflected_intensity", "materials", (8,), "(M, 8) or (P, M, 8)"),
    ("reflected_intensity", "sun", (N, 4), "(N, 3) or (P, N, 3)"),
    ("reflected_intensity", "sun", (1, 1, N, 3), "(N, 3) or (P, N, 3)"),
    ("reflected_intensity", "observer", (N - 1, 3), "like sun"),
    ("reflected_intensity", "observer", (2, N, 3), "like sun"),
    ("apparent_magnitude", "intensity", (N, 1), "(N,)"),
    ("apparent_magnitude", "range_m", (N - 1,), "(N,) like intensity"),
    ("maneuver_rate_angle", "t", (N, 2), "(T,)"),
    ("rodrigues", "axis", (4,), "(3,)"),
    ("rodrigues", "axis", (1, 3), "(3,)"),
    ("rodrigues", "angle", (N, 1), "(T,)"),
    ("rotate_to_mesh_frame", "initial", (3, 4), "(3, 3)"),
    ("rotate_to_mesh_frame", "initial", (9,), "(3, 3)"),
    ("rotate_to_mesh_frame", "vectors", (N - 1, 3), "(T, 3) like angle"),
    ("air_mass", "zenith_rad", (2, 3), "(N,)"),
    ("atmospheric_transmittance", "zenith_rad", (), "(N,)"),
    ("fried_parameter", "zenith_rad", (1, N), "(N,)"),
    ("expected_signal", "intensity", (N, 1), "(N,)"),
    ("expected_signal", "range_m", (N - 1,), "(N,) like intensity"),
    ("expected_signal", "zenith_rad", (N + 1,), "(N,) like intensity"),
    ("expected_signal", "angular_rate_rad_s", (1,), "(N,) like intensity"),
    ("expected_signal", "projected_area_m2", (N, 1), "(N,) like intensity"),
    ("expected_signal", "illumination", (0,), "(N,) like intensity"),
    ("digital_counts", "mean", (2, 3, 4), "(T,) or (C, T)"),
    ("digital_counts", "variance", (N - 1,), "like mean"),
    ("digital_counts_batched", "variance", (3, N - 1), "like mean"),
    ("digital_counts_batched", "variance", (N,), "like mean"),
    ("refine_beard_maxwell", "x0", (7,), "(8,)"),
    ("refine_beard_maxwell", "upper", (2, 8), "(8,)"),
    ("refine_beard_maxwell", "measured", (N + 1,), "(N,) like sun"),
]


@pytest.mark.parametrize(("name", "arg", "shape", "expected"), SHAPE_CASES)
def test_wrong_shape_is_value_error(
    name: str, arg: str, shape: tuple[int, ...], expected: str
) -> None:
    wrong = np.ones(shape, dtype=np.float64)
    message = rf"^{arg} must have shape {re.escape(expected)}, got "
    with pytest.raises(ValueError, match=message) as info:
        call(name, **{arg: wrong})
    # The actual shape is spelled too, e.g. "(6, 4)", "(7,)" or "()".
    got = "(" + ", ".join(map(str, shape)) + ("," if len(shape) == 1 else "") + ")"
    assert str(info.value).endswith(f"got {got}")


def test_wrong_shape_of_integer_argument() -> None:
    with pytest.raises(ValueError, match=re.escape("material_index must have shape (F,) like")):
        call("reflected_intensity", material_index=np.zeros((5, 1), dtype=np.int32))


def test_batched_materials_and_geometry_must_agree_on_p() -> None:
    rng = np.random.default_rng(6)
    _, kwargs = good_calls()["reflected_intensity"]
    materials = np.broadcast_to(kwargs["materials"], (2, 2, 8)).copy()
    sun = np.abs(rng.normal(size=(3, N, 3)))
    with pytest.raises(ValueError, match="agree on P: got 2 and 3"):
        call("reflected_intensity", materials=materials, sun=sun, observer=sun)


# --------------------------------------------------------------------------
# not an array
# --------------------------------------------------------------------------
@pytest.mark.parametrize(("name", "arg"), FLOAT_ARGS)
def test_list_is_type_error(name: str, arg: str) -> None:
    _, kwargs = good_calls()[name]
    as_list = kwargs[arg].tolist()
    with pytest.raises(TypeError):
        call(name, **{arg: as_list})


def test_list_for_optional_weights_names_it() -> None:
    with pytest.raises(TypeError, match=r"^weights must be a numpy array of float64 with shape"):
        call("brdf_residual", weights=[1.0] * N)


@pytest.mark.parametrize("value", [None, 1.0, "abc"])
def test_non_array_scalars_are_type_errors(value: object) -> None:
    with pytest.raises(TypeError):
        call("air_mass", zenith_rad=value)


def test_list_material_index_is_type_error() -> None:
    with pytest.raises(TypeError):
        call("reflected_intensity", material_index=[0, 1, 1, 0, 1])


# --------------------------------------------------------------------------
# non-contiguous input
# --------------------------------------------------------------------------
def strided(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """The values of ``a`` in a view with a stride of 2 along the last axis."""
    base = np.full((*a.shape[:-1], 2 * a.shape[-1]), np.nan)
    view = base[..., ::2]
    view[...] = a
    return view


def reversed_view(a: NDArray[np.float64]) -> NDArray[np.float64]:
    """The values of ``a`` in a view with negative strides."""
    flipped = np.ascontiguousarray(a[::-1, ...])
    out: NDArray[np.float64] = flipped[::-1, ...]
    return out


def results(value: Any) -> list[Any]:
    """A call's result as a flat list of arrays and scalars."""
    if isinstance(value, dict):
        return [x for key in sorted(value) for x in results(value[key])]
    if isinstance(value, tuple):
        return [x for item in value for x in results(item)]
    return [value]


def non_contiguous_cases() -> list[tuple[str, str, str]]:
    """(call, argument, layout); Fortran order only for arrays of 2 or more
    dimensions (a 1-d array is both C- and Fortran-contiguous)."""
    calls = good_calls()
    return [
        (name, arg, layout)
        for name, arg in FLOAT_ARGS
        for layout in ("strided", "reversed", "fortran")
        if layout != "fortran" or calls[name][1][arg].ndim >= 2
    ]


@pytest.mark.parametrize(("name", "arg", "layout"), non_contiguous_cases())
def test_non_contiguous_input_is_accepted(name: str, arg: str, layout: str) -> None:
    _, kwargs = good_calls()[name]
    original = kwargs[arg]
    if layout == "fortran":
        view = np.asfortranarray(original)
    else:
        view = strided(original) if layout == "strided" else reversed_view(original)
    assert not view.flags.c_contiguous
    assert np.array_equal(view, original)
    want = results(call(name))
    got = results(call(name, **{arg: view}))
    assert len(got) == len(want)
    for g, w in zip(got, want, strict=True):
        assert np.array_equal(g, w)
    assert np.array_equal(view, original)  # the input is left alone


# --------------------------------------------------------------------------
# bad values
# --------------------------------------------------------------------------
def test_engine_errors_are_value_errors() -> None:
    assert issubclass(_core.InvalidArgument, ValueError)
    assert issubclass(_core.MeshError, ValueError)


def test_unknown_maneuver_kind_names_the_valid_kinds() -> None:
    with pytest.raises(_core.InvalidArgument, match="unknown maneuver kind 'spinning'") as info:
        _core.maneuver_rate_angle("spinning", np.zeros(3), 0.1)
    assert isinstance(info.value, ValueError)
    for kind in MANEUVER_KINDS:
        assert kind in str(info.value)


@pytest.mark.parametrize("kind", ["stabilizing_damped", "accelerating_damped"])
@pytest.mark.parametrize(
    ("half_life_s", "period_s", "named"),
    [(0.0, 4.0, "half_life_s"), (-1.0, 4.0, "half_life_s"), (3.0, 0.0, "period_s")],
)
def test_damped_maneuver_needs_positive_half_life_and_period(
    kind: str, half_life_s: float, period_s: float, named: str
) -> None:
    with pytest.raises(ValueError, match=named):
        _core.maneuver_rate_angle(
            kind, np.zeros(3), 0.1, half_life_s=half_life_s, period_s=period_s, duration_s=10.0
        )


@pytest.mark.parametrize(
    ("kind", "kwargs", "named"),
    [
        ("tumbling", {"omega0_rad_s": -0.1}, "omega0"),
        ("stabilizing_constant", {"omega0_rad_s": 0.1, "alpha_rad_s2": -1e-3}, "alpha"),
        ("accelerating_constant", {"omega0_rad_s": 0.1, "duration_s": 0.0}, "duration_s"),
    ],
)
def test_other_maneuver_parameters_are_checked(
    kind: str, kwargs: dict[str, float], named: str
) -> None:
    with pytest.raises(ValueError, match=named):
        _core.maneuver_rate_angle(kind, np.zeros(3), **kwargs)


def test_load_mesh_unknown_material_names_it() -> None:
    path = DATA / "unknown_material.obj"
    assert path.is_file()
    with pytest.raises(_core.MeshError, match="kapton"):
        _core.load_mesh(str(path), ["paint", "metal"])


def test_load_mesh_missing_file(tmp_path: Path) -> None:
    missing = tmp_path / "missing.obj"
    with pytest.raises(_core.MeshError, match=re.escape(str(missing))):
        _core.load_mesh(str(missing), ["paint", "metal"])


def test_load_mesh_reads_the_test_plate() -> None:
    # The happy path next to the failures above: 4 facets, 2 materials.
    mesh = _core.load_mesh(str(DATA / "two_materials.obj"), ["paint", "metal"])
    assert mesh["material_index"].dtype == np.int32
    assert mesh["material_index"].tolist() == [0, 0, 1, 1]
    assert np.allclose(mesh["areas"], 0.5)


@pytest.mark.parametrize(
    ("field", "value"),
    [
        ("aperture_m", -1.0),
        ("aperture_m", 0.0),
        ("aperture_m", float("nan")),
        ("focal_length_m", 0.0),
        ("quantum_efficiency", 1.5),
        ("integration_time_s", -0.1),
    ],
)
def test_bad_telescope_is_value_error_naming_the_field(field: str, value: float) -> None:
    tel = _core.Telescope()
    setattr(tel, field, value)
    with pytest.raises(ValueError, match=rf"^{field} must be"):
        tel.validate()
    with pytest.raises(ValueError, match=rf"^{field} must be"):
        call("expected_signal", telescope=tel)


@pytest.mark.parametrize(
    ("field", "value"), [("r0_zenith_m", -1.0), ("zenith_transmittance", 0.0), ("t_sun_k", 0.0)]
)
def test_bad_atmosphere_is_value_error_naming_the_field(field: str, value: float) -> None:
    atm = _core.Atmosphere()
    setattr(atm, field, value)
    with pytest.raises(ValueError, match=rf"^{field} must be"):
        call("expected_signal", atmosphere=atm)


def test_material_index_out_of_range() -> None:
    index = np.array([0, 1, 2, 0, 1], dtype=np.int32)  # 2 materials
    with pytest.raises(ValueError, match="material index 2"):
        call("reflected_intensity", material_index=index)


@pytest.mark.parametrize("adc_bits", [0, 33])
def test_digital_counts_adc_bits_range(adc_bits: int) -> None:
    with pytest.raises(ValueError, match="adc_bits"):
        call("digital_counts", adc_bits=adc_bits)


def test_digital_counts_full_well_must_be_positive() -> None:
    with pytest.raises(ValueError, match="full_well_e"):
        call("digital_counts", full_well_e=0.0)


def test_standard_normal_negative_count() -> None:
    with pytest.raises(ValueError, match="n must be >= 0"):
        _core.standard_normal(1, 2, -1)


def test_rodrigues_zero_axis() -> None:
    with pytest.raises(ValueError, match="axis"):
        call("rodrigues", axis=np.zeros(3))
