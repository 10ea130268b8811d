"""Beard–Maxwell inversion: recovery of a synthetic material, the C++ objective
against the NumPy reference, repeatability, the material file."""

from __future__ import annotations

import json
import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from rsolc import _core, reference
from rsolc.errors import InputError
from rsolc.fit.brdf import (
    DEFAULT_BOUNDS,
    PAPER_BOUNDS,
    FitBounds,
    FitResult,
    FitSettings,
    best_run,
    evaluate,
    fit_beard_maxwell,
    fit_runs,
    metrics,
    rmse,
)
from rsolc.reflectance.materials import PARAMETER_NAMES, BeardMaxwell, load_material_table
from rsolc.reflectance.measurements import BrdfMeasurements, read_lumos

from .conftest import REPO

#: Table 2 of the paper, aluminium.
TABLE2_AL = BeardMaxwell(3.75, 4.47, 0.15, 0.13, 0.04, 0.01, 0.004, 0.003)
#: Small, fast swarm for the tests (the paper uses 1000 particles).
FAST = FitSettings(particles=200, iterations=30)
JSON_HEAD = (*PARAMETER_NAMES, "rmse_pso", "rmse_powell", "n_measurements")
CHASSIS = REPO.parent / "shared/data/real/brdf/starlink_v15_scatterworks/chassis_brdf.csv"


def synthetic(material: BeardMaxwell, n: int, seed: int) -> BrdfMeasurements:
    """Noise-free measurements of ``material``: half anywhere on the hemisphere,
    half near the specular direction (so the lobe is sampled)."""
    rng = np.random.default_rng(seed)
    half = n // 2
    ti = rng.uniform(0.0, 80.0, n)
    pi = rng.uniform(0.0, 360.0, n)
    tr = np.concatenate(
        [rng.uniform(0.0, 80.0, half), np.clip(ti[half:] + rng.normal(0, 8, n - half), 0, 85)]
    )
    pr = np.concatenate(
        [rng.uniform(0.0, 360.0, half), np.mod(pi[half:] + 180 + rng.normal(0, 15, n - half), 360)]
    )
    geometry = BrdfMeasurements(ti, pi, tr, pr, np.zeros(n), np.ones(n), source="synthetic")
    return replace(geometry, brdf=evaluate(material, geometry))


def median_relative_error(material: BeardMaxwell, meas: BrdfMeasurements) -> float:
    predicted = evaluate(material, meas)
    return float(np.median(np.abs(predicted - meas.brdf) / meas.brdf))


@pytest.fixture(scope="module")
def train() -> BrdfMeasurements:
    return synthetic(TABLE2_AL, 300, seed=11)


@pytest.fixture(scope="module")
def held_out() -> BrdfMeasurements:
    return synthetic(TABLE2_AL, 300, seed=12)


@pytest.fixture(scope="module")
def fit(train: BrdfMeasurements) -> FitResult:
    return fit_beard_maxwell(train, FAST, seed=3)


# --- recovery ---------------------------------------------------------------


def test_synthetic_data_is_not_trivial(train: BrdfMeasurements, held_out: BrdfMeasurements) -> None:
    # The lobe is sampled: values span more than a decade.
    assert train.brdf.max() / train.brdf.min() > 10
    assert np.all(held_out.brdf > 0)
    # The recovery threshold below can fail: a 30 % change in one parameter misses it.
    for name in ("sigma", "omega", "B", "rho_d"):
        wrong = replace(TABLE2_AL, **{name: getattr(TABLE2_AL, name) * 1.3})
        assert median_relative_error(wrong, held_out) > 0.02, name


def test_fit_recovers_predictions_at_held_out_geometries(
    fit: FitResult, held_out: BrdfMeasurements
) -> None:
    assert median_relative_error(fit.material, held_out) < 0.02
    assert fit.metrics["powell"]["median_relative_error"] < 0.02
    # n and k may be degenerate; the rest of the box is respected.
    x = fit.material.to_array()
    assert np.all(x >= np.array(DEFAULT_BOUNDS.lower)) and np.all(
        x <= np.array(DEFAULT_BOUNDS.upper)
    )


def test_refinement_improves_on_the_swarm(fit: FitResult, held_out: BrdfMeasurements) -> None:
    assert fit.rmse_powell <= fit.rmse_pso
    assert fit.evaluations > 0
    assert median_relative_error(fit.material, held_out) <= median_relative_error(
        fit.pso_params, held_out
    )


def test_fit_in_the_paper_box_and_linear_space(
    train: BrdfMeasurements, held_out: BrdfMeasurements
) -> None:
    settings = replace(FAST, bounds=PAPER_BOUNDS, space="linear")
    result = fit_beard_maxwell(train, settings, seed=1)
    assert median_relative_error(result.material, held_out) < 0.02
    assert result.to_json()["settings"]["space"] == "linear"


def test_no_refine_keeps_the_swarm_best(train: BrdfMeasurements) -> None:
    result = fit_beard_maxwell(train, replace(FAST, iterations=5, refine=False), seed=3)
    assert result.evaluations == 0
    assert result.material == result.pso_params
    assert result.rmse_powell == result.rmse_pso


def test_reported_errors_are_the_reference_eq8(fit: FitResult, train: BrdfMeasurements) -> None:
    sun, obs = train.directions()
    for params, reported in ((fit.pso_params, fit.rmse_pso), (fit.material, fit.rmse_powell)):
        p8 = reference.brdf_residual(params.to_array(), sun, obs, train.brdf, train.weight)
        assert reported == pytest.approx(math.sqrt(p8 / train.weight.sum()), rel=1e-9, abs=1e-15)
    assert rmse(fit.material, train) == fit.rmse_powell
    assert metrics(fit.material, train) == fit.metrics["powell"]
    assert fit.n_measurements == len(train)


# --- the objective in C++ against the NumPy reference -----------------------


def random_parameters(count: int, seed: int) -> np.ndarray:
    """Parameter sets spread over the default box (log-uniform where it is log)."""
    rng = np.random.default_rng(seed)
    lo, hi = np.array(DEFAULT_BOUNDS.lower), np.array(DEFAULT_BOUNDS.upper)
    log = np.array(DEFAULT_BOUNDS.log_scale)
    u = rng.uniform(0.0, 1.0, (count, 8))
    linear = lo + u * (hi - lo)
    logarithmic = 10.0 ** (
        np.log10(np.where(log, lo, 1.0)) * (1 - u) + np.log10(np.where(log, hi, 1.0)) * u
    )
    return np.where(log, logarithmic, linear)


def check_residual_matches(meas: BrdfMeasurements, weights: np.ndarray | None) -> None:
    sun, obs = meas.directions()
    # Table 2 with sigma 10 % off: a residual well away from round-off on synthetic data.
    near_table2 = replace(TABLE2_AL, sigma=0.165).to_array()
    params = np.vstack([random_parameters(40, 5), near_table2])
    for log_space in (False, True):
        expected = reference.brdf_residual(params, sun, obs, meas.brdf, weights, log_space)
        for threads in (0, 1):
            got = _core.brdf_residual(params, sun, obs, meas.brdf, weights, log_space, threads)
            np.testing.assert_allclose(got, expected, rtol=1e-10, atol=0)
        one = reference.brdf_residual(params[-1], sun, obs, meas.brdf, weights, log_space)
        assert one == pytest.approx(expected[-1], rel=1e-12)


@pytest.mark.skipif(not CHASSIS.exists(), reason="shared/data/real/brdf not present")
def test_cpp_objective_equals_reference_on_a_real_scan() -> None:
    meas = read_lumos(CHASSIS, drop_bad=True)
    assert len(meas) > 700
    check_residual_matches(meas, None)
    weights = np.random.default_rng(2).uniform(0.0, 3.0, len(meas))
    check_residual_matches(meas, weights)
    # The evaluation the fit reports uses agrees with the reference model, too.
    sun, obs = meas.directions()
    np.testing.assert_allclose(
        evaluate(TABLE2_AL, meas),
        reference.beard_maxwell(TABLE2_AL.to_array(), [0.0, 0.0, 1.0], sun, obs),
        rtol=1e-10,
        atol=0,
    )


def test_cpp_objective_equals_reference_on_synthetic_geometry(train: BrdfMeasurements) -> None:
    check_residual_matches(train, np.linspace(0.1, 2.0, len(train)))


# --- repeatability ------------------------------------------------------------


def numbers(result: FitResult) -> dict[str, object]:
    doc = result.to_json()
    doc.pop("elapsed_s")
    return doc


def test_same_seed_repeats_the_swarm_exactly(train: BrdfMeasurements) -> None:
    settings = replace(FAST, iterations=10, refine=False)
    first = fit_beard_maxwell(train, settings, seed=7)
    second = fit_beard_maxwell(train, settings, seed=7)
    assert json.dumps(numbers(first)) == json.dumps(numbers(second))


def test_same_seed_repeats_the_fit_exactly(train: BrdfMeasurements) -> None:
    settings = replace(FAST, iterations=10)
    first = fit_beard_maxwell(train, settings, seed=7)
    second = fit_beard_maxwell(train, settings, seed=7)
    assert json.dumps(numbers(first)) == json.dumps(numbers(second))


def test_different_seeds_and_runs_search_differently(train: BrdfMeasurements) -> None:
    settings = replace(FAST, iterations=10, refine=False)
    a = fit_beard_maxwell(train, settings, seed=7)
    b = fit_beard_maxwell(train, settings, seed=8)
    c = fit_beard_maxwell(train, settings, seed=7, run=1)
    assert a.pso_params != b.pso_params and a.rmse_pso != b.rmse_pso
    assert a.pso_params != c.pso_params


def test_fit_leaves_the_global_numpy_generator_alone(train: BrdfMeasurements) -> None:
    np.random.seed(123)  # noqa: NPY002 - PySwarms uses the legacy global generator
    before = np.random.get_state()  # noqa: NPY002
    fit_beard_maxwell(train, replace(FAST, particles=20, iterations=2, refine=False), seed=1)
    after = np.random.get_state()  # noqa: NPY002
    assert after[0] == before[0] and after[2:] == before[2:]
    np.testing.assert_array_equal(after[1], before[1])


def test_fit_runs_keys_runs_and_best_run_picks_the_lowest(train: BrdfMeasurements) -> None:
    settings = replace(FAST, particles=40, iterations=5, refine=False)
    results = fit_runs(train, settings, 3, seed=4)
    assert [r.run for r in results] == [0, 1, 2]
    assert all(r.seed == 4 for r in results)
    assert numbers(results[1]) == numbers(fit_beard_maxwell(train, settings, seed=4, run=1))
    best = best_run(results)
    assert best.metrics["powell"]["rmse_log"] == min(
        r.metrics["powell"]["rmse_log"] for r in results
    )
    with pytest.raises(InputError):
        best_run([])


# --- settings, bounds, bad input ------------------------------------------------


def test_default_settings_are_the_papers() -> None:
    s = FitSettings()
    assert (s.particles, s.c1, s.c2, s.w) == (1000, 0.5, 0.3, 0.9)
    assert s.bounds == DEFAULT_BOUNDS


def test_bounds_are_validated() -> None:
    with pytest.raises(InputError, match="bounds of sigma"):
        DEFAULT_BOUNDS.with_bound("sigma", 0.5, 0.1)
    with pytest.raises(InputError, match="bounds of sigma"):
        DEFAULT_BOUNDS.with_bound("sigma", 0.0, 0.1)  # log-scaled: lower must be > 0
    with pytest.raises(InputError, match="bounds of n"):
        DEFAULT_BOUNDS.with_bound("n", math.nan, 3.0)
    with pytest.raises(InputError):
        FitBounds.of(lower=(0.0,) * 8, upper=(1.0,) * 7 + (math.inf,), log_scale=(False,) * 8)
    narrowed = DEFAULT_BOUNDS.with_bound("sigma", 0.01, 0.5)
    assert narrowed.as_dict()["sigma"] == [0.01, 0.5, True]
    assert narrowed.as_dict()["n"] == DEFAULT_BOUNDS.as_dict()["n"]


def test_fit_stays_inside_narrowed_bounds(train: BrdfMeasurements) -> None:
    bounds = DEFAULT_BOUNDS.with_bound("sigma", 0.2, 0.5)  # excludes the true 0.15
    result = fit_beard_maxwell(train, replace(FAST, iterations=10, bounds=bounds), seed=2)
    assert 0.2 <= result.material.sigma <= 0.5
    assert 0.2 <= result.pso_params.sigma <= 0.5


def test_bad_settings_and_too_few_measurements(train: BrdfMeasurements) -> None:
    with pytest.raises(InputError):
        FitSettings(space="cubic")
    with pytest.raises(InputError):
        FitSettings(particles=1)
    with pytest.raises(InputError):
        FitSettings(iterations=0)
    with pytest.raises(InputError, match="at least 8 measurements"):
        fit_beard_maxwell(train.subset(np.arange(len(train)) < 7), FAST)


# --- the material file ----------------------------------------------------------


def test_json_has_the_specified_keys_first(fit: FitResult) -> None:
    doc = fit.to_json()
    assert tuple(doc)[: len(JSON_HEAD)] == JSON_HEAD
    assert {"seed", "settings"} <= set(doc)
    assert doc["seed"] == 3
    assert doc["n_measurements"] == 300
    for name in (*PARAMETER_NAMES, "rmse_pso", "rmse_powell"):
        assert isinstance(doc[name], float) and math.isfinite(doc[name]), name
    settings = doc["settings"]
    assert (settings["particles"], settings["iterations"]) == (200, 30)
    assert (settings["c1"], settings["c2"], settings["w"]) == (0.5, 0.3, 0.9)
    assert set(settings["bounds"]) == set(PARAMETER_NAMES)
    # Strict JSON (no NaN or Infinity).
    json.dumps(doc, allow_nan=False)


def test_json_loads_as_a_material_table_entry(fit: FitResult, tmp_path: Path) -> None:
    (tmp_path / "fits").mkdir()
    (tmp_path / "fits" / "al.json").write_text(json.dumps(fit.to_json(), indent=2), "utf-8")
    toml = tmp_path / "materials.toml"
    toml.write_text(
        '[materials.aluminium]\nfile = "fits/al.json"\n\n'
        "[materials.paint]\n"
        "n = 1.5\nk = 0.0\nsigma = 0.3\npsi = 0.5\nomega = 0.5\nB = 0.1\n"
        "rho_d = 0.2\nrho_v = 0.0\n",
        encoding="utf-8",
    )
    table = load_material_table(toml)
    assert table.names == ("aluminium", "paint")
    np.testing.assert_array_equal(
        table.parameters()[table.index("aluminium")], fit.material.to_array()
    )
    assert table.materials[0] == fit.material
