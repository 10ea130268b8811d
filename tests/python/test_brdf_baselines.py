"""ABg and Phong baselines: geometry, self-recovery, metrics, and a real scan."""

from __future__ import annotations

import math
import os
from pathlib import Path

import numpy as np
import pytest

from rsolc.reflectance.baselines import (
    BaselineFit,
    abg,
    evaluate_fit,
    fit_abg,
    fit_metrics,
    fit_phong,
    phong,
)
from rsolc.reflectance.measurements import BrdfMeasurements, read_lumos

from .conftest import REPO

ABG_TRUE = {"A": 0.02, "B": 1e-4, "g": 2.2, "rho_d": 0.01}
PHONG_TRUE = {"rho_d": 0.005, "rho_s": 0.3, "m": 150.0}
PHONG_SHARP = {"rho_d": 0.002, "rho_s": 0.5, "m": 2.0e4}


def _meas(
    theta_i: np.ndarray,
    phi_i: np.ndarray,
    theta_r: np.ndarray,
    phi_r: np.ndarray,
    brdf: np.ndarray | None = None,
    weight: np.ndarray | None = None,
) -> BrdfMeasurements:
    n = theta_i.shape[0]
    return BrdfMeasurements(
        theta_i=np.asarray(theta_i, dtype=np.float64),
        phi_i=np.asarray(phi_i, dtype=np.float64),
        theta_r=np.asarray(theta_r, dtype=np.float64),
        phi_r=np.asarray(phi_r, dtype=np.float64),
        brdf=np.zeros(n) if brdf is None else np.asarray(brdf, dtype=np.float64),
        weight=np.ones(n) if weight is None else np.asarray(weight, dtype=np.float64),
    )


def _scan_geometry() -> BrdfMeasurements:
    """In-plane scans (1° steps, both sides) plus a cross-plane cut, several incidences."""
    rows = []
    for theta_i in (10.0, 35.0, 60.0):
        for phi_i in (0.0, 130.0):
            for theta_r in np.arange(0.5, 86.0, 1.0):
                for dphi in (180.0, 0.0, 90.0):
                    rows.append((theta_i, phi_i, theta_r, (phi_i + dphi) % 360.0))
    a = np.array(rows)
    return _meas(a[:, 0], a[:, 1], a[:, 2], a[:, 3])


def _synthetic(model: str, params: dict[str, float]) -> BrdfMeasurements:
    geom = _scan_geometry()
    s, o = geom.directions()
    values = abg(params, s, o) if model == "abg" else phong(params, s, o)
    return _meas(geom.theta_i, geom.phi_i, geom.theta_r, geom.phi_r, values)


# Noise-free data from the model itself: the global minimum has zero residual, and the
# solver runs with ftol = xtol = gtol = 1e-12 in log10 parameters, so the parameters come
# back to ~1e-8 relative; 1e-5 leaves room for the worst-conditioned one (B against A),
# and the predictions are held to the 1e-6 relative the fit is meant to reach.
@pytest.mark.parametrize("space", ["log", "linear"])
def test_abg_recovers_its_own_parameters(space: str) -> None:
    meas = _synthetic("abg", ABG_TRUE)
    fit = fit_abg(meas, space=space)
    assert fit.model == "abg"
    assert fit.space == space
    assert fit.n_measurements == len(meas)
    for name, value in ABG_TRUE.items():
        assert fit.params[name] == pytest.approx(value, rel=1e-5), name
    s, o = meas.directions()
    np.testing.assert_allclose(evaluate_fit(fit, s, o), meas.brdf, rtol=1e-6)
    assert fit.median_relative_error < 1e-6
    assert fit.rmse_log < 1e-6


@pytest.mark.parametrize("space", ["log", "linear"])
@pytest.mark.parametrize("truth", [PHONG_TRUE, PHONG_SHARP], ids=["m150", "m2e4"])
def test_phong_recovers_its_own_parameters(space: str, truth: dict[str, float]) -> None:
    meas = _synthetic("phong", truth)
    fit = fit_phong(meas, space=space)
    assert fit.model == "phong"
    for name, value in truth.items():
        assert fit.params[name] == pytest.approx(value, rel=1e-5), name
    s, o = meas.directions()
    np.testing.assert_allclose(evaluate_fit(fit, s, o), meas.brdf, rtol=1e-6)
    assert fit.median_relative_error < 1e-6


def _hemisphere(theta_i: float, phi_i: float) -> BrdfMeasurements:
    tr, pr = np.meshgrid(np.arange(0.0, 90.0, 1.0), np.arange(0.0, 360.0, 1.0), indexing="ij")
    n = tr.size
    return _meas(np.full(n, theta_i), np.full(n, phi_i), tr.ravel(), pr.ravel())


@pytest.mark.parametrize("phi_i", [0.0, 40.0, 180.0, 290.0])
def test_peak_is_at_specular_azimuth_plus_180(phi_i: float) -> None:
    # Uses BrdfMeasurements.directions(), so the convention is checked end to end.
    theta_i = 30.0
    geom = _hemisphere(theta_i, phi_i)
    s, o = geom.directions()
    for values in (abg(ABG_TRUE, s, o), phong(PHONG_TRUE, s, o)):
        k = int(np.argmax(values))
        assert geom.theta_r[k] == pytest.approx(theta_i)
        assert geom.phi_r[k] == pytest.approx((phi_i + 180.0) % 360.0)
    # ABg at the specular direction is exactly rho_d + A/B; backscatter is far lower.
    spec = _meas(
        np.array([theta_i]), np.array([phi_i]), np.array([theta_i]), np.array([phi_i + 180.0])
    )
    back = _meas(np.array([theta_i]), np.array([phi_i]), np.array([theta_i]), np.array([phi_i]))
    peak = abg(ABG_TRUE, *spec.directions())[0]
    assert peak == pytest.approx(ABG_TRUE["rho_d"] + ABG_TRUE["A"] / ABG_TRUE["B"], rel=1e-9)
    assert abg(ABG_TRUE, *back.directions())[0] < 1e-3 * peak


def test_zero_below_horizon() -> None:
    up = np.array([[0.3, 0.1, math.sqrt(1 - 0.1)]])
    down = up * np.array([1.0, 1.0, -1.0])
    grazing = np.array([[1.0, 0.0, 0.0]])
    mirror = up * np.array([-1.0, -1.0, 1.0])
    for model, params in ((abg, ABG_TRUE), (phong, PHONG_TRUE)):
        assert model(params, up, mirror)[0] > 0.0
        assert model(params, down, mirror)[0] == 0.0
        assert model(params, up, -mirror)[0] == 0.0
        assert model(params, grazing, mirror)[0] == 0.0
        assert model(params, up, grazing)[0] == 0.0


def test_parameters_by_name_or_position() -> None:
    geom = _hemisphere(20.0, 10.0)
    s, o = geom.directions()
    np.testing.assert_array_equal(abg(ABG_TRUE, s, o), abg([0.02, 1e-4, 2.2, 0.01], s, o))
    np.testing.assert_array_equal(phong(PHONG_TRUE, s, o), phong((0.005, 0.3, 150.0), s, o))
    with pytest.raises(ValueError, match="missing"):
        abg({"A": 1.0}, s, o)
    with pytest.raises(ValueError, match="expected 3"):
        phong([1.0, 2.0], s, o)


def test_phong_is_energy_normalised() -> None:
    # Normal incidence, lobe only: albedo = ρ_s (m + 2) ∫ cos^(m+1) θ sin θ dθ = ρ_s.
    t = np.linspace(0.0, math.pi / 2, 20001)
    o = np.column_stack([np.sin(t), np.zeros_like(t), np.cos(t)])
    s = np.tile([0.0, 0.0, 1.0], (t.size, 1))
    rho = phong({"rho_d": 0.0, "rho_s": 0.7, "m": 40.0}, s, o)
    f = rho * np.cos(t) * np.sin(t)
    albedo = 2.0 * math.pi * float(np.sum(0.5 * (f[1:] + f[:-1]) * np.diff(t)))
    assert albedo == pytest.approx(0.7, rel=1e-5)


def test_fit_metrics_hand_example() -> None:
    meas = _meas(
        np.zeros(3),
        np.zeros(3),
        np.zeros(3),
        np.zeros(3),
        brdf=np.array([1.0, 2.0, 0.0]),
        weight=np.array([1.0, 3.0, 1.0]),
    )
    got = fit_metrics(np.array([2.0, 2.0, 1e-3]), meas)
    assert set(got) == {"rmse_linear", "rmse_log", "median_relative_error"}
    assert got["rmse_linear"] == pytest.approx(math.sqrt((1.0 + 0.0 + 1e-6) / 5.0))
    # The zero measurement is floored at 1e-12 in log space: ln(1e-3) - ln(1e-12) = ln(1e9).
    assert got["rmse_log"] == pytest.approx(
        math.sqrt((math.log(2.0) ** 2 + math.log(1e9) ** 2) / 5)
    )
    # Relative errors over rows with brdf > 0 only: [1, 0] -> median 0.5.
    assert got["median_relative_error"] == pytest.approx(0.5)
    with pytest.raises(ValueError, match="shape"):
        fit_metrics(np.zeros(2), meas)


def test_bad_space_and_result_is_frozen() -> None:
    meas = _synthetic("abg", ABG_TRUE)
    with pytest.raises(ValueError, match="space"):
        fit_abg(meas, space="sqrt")
    with pytest.raises(ValueError, match="space"):
        fit_phong(meas, space="")
    fit = BaselineFit("abg", {"A": 1.0}, "log", 0.0, 0.0, 0.0, 1)
    with pytest.raises(AttributeError):
        fit.space = "linear"  # type: ignore[misc]
    assert isinstance(hash(fit), int)


def _real_scan(relative: str) -> Path:
    roots = [
        os.environ.get("RSOLC_REAL_DATA", ""),
        str(REPO / "shared" / "data" / "real"),
        "/work/shared/data/real",
    ]
    for root in roots:
        if root and (Path(root) / relative).is_file():
            return Path(root) / relative
    pytest.skip(f"real scan {relative} not available (set RSOLC_REAL_DATA)")


def test_fits_on_real_chassis_scan() -> None:
    path = _real_scan("brdf/starlink_v15_scatterworks/chassis_brdf.csv")
    meas = read_lumos(path, drop_bad=True)
    meas = meas.subset(meas.theta_r < 88.0)  # |phi_o| >= 88 rows are 1e-4 placeholders
    for fit_fn in (fit_abg, fit_phong):
        for space in ("log", "linear"):
            fit = fit_fn(meas, space=space)
            print(
                f"{fit.model:5s} {space:6s} n={fit.n_measurements} "
                f"rmse_linear={fit.rmse_linear:.4g} rmse_log={fit.rmse_log:.4g} "
                f"median_rel={fit.median_relative_error:.4g} params={fit.params}"
            )
            values = (fit.rmse_linear, fit.rmse_log, fit.median_relative_error)
            assert all(math.isfinite(v) for v in values)
            assert all(math.isfinite(v) for v in fit.params.values())
            if space == "log":
                assert fit.median_relative_error < 1.0
