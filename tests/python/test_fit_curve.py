"""fit-curve (rsolc.fit.curve): the model of a recording, its likelihood, the search
and the command's refusals. The accuracy targets are measured by
``rsolc bench fit-curve`` (not yet written), not here."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rsolc.attitude.maneuvers import Maneuver
from rsolc.errors import InputError
from rsolc.fit.curve import (
    FORMS,
    CurveData,
    CurveProblem,
    axis_vector,
    neg2_costs,
    neg2_log_likelihood,
    profiled_gain,
    rotation_matrix,
    rotvec_of,
)
from rsolc.fit.search import curvature_uncertainties, fit_form
from rsolc.fit.swarm import SwarmSettings
from rsolc.paths import data_path
from rsolc.recordings import read_recording
from rsolc.recordings.problem import problem_from_recording

from .harness import run

SAMPLE = "samples/sample_3.ecsv"  # tumbling, peak SNR 16


def _truth(rec: object) -> tuple[Maneuver, np.ndarray, np.ndarray]:
    m = rec.meta["maneuver"]  # type: ignore[attr-defined]
    keys = ("omega0_deg_s", "half_life_s", "period_s", "alpha_deg_s2", "duration_s")
    man = Maneuver(m["kind"], **{k: m[k] for k in keys})
    meta = rec.meta  # type: ignore[attr-defined]
    return man, np.array(meta["axis"]), np.array(meta["initial_orientation"])


@pytest.fixture(scope="module")
def sample() -> tuple[object, CurveProblem]:
    rec = read_recording(data_path(SAMPLE))
    return rec, problem_from_recording(rec)


def test_the_model_at_the_truth_is_the_recordings_expected_signal(
    sample: tuple[object, CurveProblem],
) -> None:
    rec, problem = sample
    man, axis, r0 = _truth(rec)
    mu, var = problem.expected([man], axis[None], r0[None])
    # The geometry is recomputed from the metadata's TLE and site at the
    # recording's own times (not the catalogue's 1 Hz interpolation): 1e-3.
    e = rec.series["electrons"] * problem.dn_per_electron  # type: ignore[attr-defined]
    np.testing.assert_allclose(mu[0], e, rtol=1e-3, atol=0.5)
    v = rec.series["variance"] * problem.dn_per_electron**2 + 1 / 12  # type: ignore[attr-defined]
    np.testing.assert_allclose(var[0], v, rtol=2e-3)
    # The counts scatter about it as the noise model says: chi2/N ~ 1.
    _, chi2 = neg2_log_likelihood(problem.data.counts[None], mu, var, np.array([1.0]))
    assert 0.8 < float(chi2[0]) / mu.shape[1] < 1.2


def test_the_likelihood_peaks_at_the_truth(sample: tuple[object, CurveProblem]) -> None:
    rec, problem = sample
    man, axis, r0 = _truth(rec)
    form = FORMS["tumbling"][0]
    cos_t = float(axis[2])
    phi = math.atan2(axis[1], axis[0])
    rotvec = rotvec_of(r0)
    np.testing.assert_allclose(rotation_matrix(rotvec), r0, atol=1e-9)
    np.testing.assert_allclose(axis_vector(cos_t, phi), axis, atol=1e-12)
    u = np.array([*rotvec, cos_t, phi, man.omega0_deg_s])
    worse = [u.copy() for _ in range(3)]
    worse[0][5] *= 1.05  # 5 % faster
    worse[1][4] += 0.1  # the axis 0.1 rad round
    worse[2][:3] += 0.1  # another start
    costs = neg2_costs(problem, form, np.array([u, *worse]), None)
    assert np.all(costs[1:] > costs[0] + 25)


def test_profiled_gain_recovers_a_scale() -> None:
    rng = np.random.default_rng(1)
    mu = rng.uniform(10, 100, size=(1, 500))
    var = mu + 4.0
    # Digitised as Eq. 27 does (floor): the profiled gain allows for the half count.
    counts = np.floor(1.2 * mu + rng.normal(size=mu.shape) * np.sqrt(var) * 0.01)
    assert float(profiled_gain(counts, mu, var)[0]) == pytest.approx(1.2, rel=1e-3)


def test_a_short_fit_finds_a_tumbling_rate_and_reports_its_terms(
    sample: tuple[object, CurveProblem],
) -> None:
    _, problem = sample
    result = fit_form(
        problem,
        FORMS["tumbling"][0],
        seed=2,
        swarms=1,
        swarm=SwarmSettings(particles=30, iterations=20),
    )
    assert result.n_samples == 1200 and result.n_parameters == 7
    assert math.isfinite(result.bic) and result.chi2_dof > 0
    assert result.bic == pytest.approx(7 * math.log(1200) + result.neg2_log_l)
    # Refinement never ends worse than the swarm's best it started from.
    assert result.optima[0][0] <= result.neg2_log_l + 1e-9


def test_fewer_than_50_valid_samples_are_refused(sample: tuple[object, CurveProblem]) -> None:
    _, problem = sample
    counts = np.full(problem.data.counts.shape, np.nan)
    counts[:49] = 100.0
    with pytest.raises(InputError, match="49 valid samples; a fit needs 50"):
        CurveProblem(
            problem.model,
            problem.telescope,
            problem.site,
            problem.geometry,
            CurveData(problem.data.time_s, counts),
        )


def test_fit_curve_command_refuses_a_plain_csv_without_tle(tmp_path: Path) -> None:
    csv = tmp_path / "track.csv"
    rows = ["time,counts"] + [
        f"2021-05-29T10:00:{i // 10:02d}.{i % 10}00Z,{100 + i}" for i in range(600)
    ]
    csv.write_text("\n".join(rows) + "\n", encoding="utf-8")
    r = run("fit-curve", str(csv), "--maneuver", "tumbling")
    assert r.returncode == 2
    assert "no TLE: pass --tle, or use an ECSV written by rsolc" in r.stderr
    assert "a site: pass --site" in r.stderr and r.stderr.count("\n") == 1


def test_fit_curve_command_writes_its_json(tmp_path: Path) -> None:
    out = tmp_path / "fit.json"
    r = run(
        "fit-curve",
        str(data_path(SAMPLE)),
        "--maneuver",
        "tumbling",
        "--swarms",
        "1",
        "--particles",
        "20",
        "--iterations",
        "5",
        "--json",
        str(out),
        "-o",
        str(tmp_path / "fitted.ecsv"),
        "--plot",
        str(tmp_path / "fit.png"),
    )
    assert r.returncode == 0, r.stderr
    fitted = read_recording(tmp_path / "fitted.ecsv")
    assert fitted.meta["fit"]["chi2_dof"] > 0 and fitted.meta["class"] == "tumbling"
    assert {"sigma_dn", "residual_sigma"} <= set(fitted.series)
    assert (tmp_path / "fit.png").stat().st_size > 5000
    doc = json.loads(out.read_text())
    for key in ("class", "maneuver", "axis", "initial_orientation", "gain", "chi2_dof"):
        assert key in doc
    for key in ("n_samples", "bic", "alternatives", "effects", "elapsed_s"):
        assert key in doc
    assert doc["class"] == "tumbling" and doc["n_samples"] == 1200
    assert set(doc["bic"]) == {"tumbling"}


def test_curvature_uncertainties_at_the_truth_are_finite_and_small(
    sample: tuple[object, CurveProblem],
) -> None:
    from rsolc.fit.curve import FitResult

    rec, problem = sample
    man, axis, r0 = _truth(rec)
    x = np.array(
        [
            *rotvec_of(r0),
            float(axis[2]),
            math.atan2(axis[1], axis[0]),
            man.omega0_deg_s,
            0.0,
        ]
    )
    form = FORMS["tumbling"][0]
    result = FitResult(form, x, 0.0, 0.0, 1200, x.size, 0)
    sigma = curvature_uncertainties(problem, result)
    assert set(sigma) == {"r0_x", "r0_y", "r0_z", "axis_cos_theta", "axis_phi"} | {
        "omega0_deg_s",
        "gain",
    }
    assert 0 < sigma["omega0_deg_s"] < 0.05 * man.omega0_deg_s
    assert 0 < sigma["gain"] < 0.05


def test_bench_summary_counts_errors_aliases_and_classes() -> None:
    from rsolc.bench.fit_curve import summarise

    made: list[int] = []

    def row(
        true_c: str, fit_c: str, w: float, fw: float, chi: float, snr: float, cnn_c: str
    ) -> dict:
        rel = abs(fw - w) / w if w else math.nan
        made.append(1)
        return {
            "true_class": true_c,
            "fit_class": fit_c,
            "true_omega0_deg_s": w,
            "fit_omega0_deg_s": fw,
            "omega0_rel_error": rel,
            "alias": bool(w and abs(fw / w - 2.0) < 0.1),
            "chi2_dof": chi,
            "peak_snr": snr,
            "seconds": 10.0,
            "cnn_class": cnn_c,
            "index": len(made) - 1,
        }

    rows = [
        row("tumbling", "tumbling", 10.0, 10.2, 1.0, 25.0, "tumbling"),  # 2 %
        row("tumbling", "tumbling", 10.0, 20.0, 3.0, 30.0, "accelerating"),  # an alias
        row("tumbling", "stabilizing", 8.0, 8.1, 1.05, 12.0, "tumbling"),
        row("inactive", "inactive", 0.0, 0.0, 0.95, 8.0, "inactive"),
    ]
    s = summarise(rows)
    t = s["tumbling"]
    assert t["curves"] == 3 and t["share_within_5pct"] == pytest.approx(2 / 3)
    assert t["share_at_alias"] == pytest.approx(1 / 3)
    assert t["peak_snr_ge_20_curves"] == 2 and t["peak_snr_ge_20_share_within_5pct"] == 0.5
    assert s["chi2_dof_within_0.9_1.1"] == 0.75 and s["class_accuracy"] == 0.75
    order = s["class_order"]
    assert s["confusion"][order.index("tumbling")][order.index("stabilizing")] == 1
    # The CNN on the same curves: right on 0, 2, 3; the fit on 0, 1, 3.
    assert s["cnn_class_accuracy"] == 0.75
    assert s["cnn_confusion"][order.index("tumbling")][order.index("accelerating")] == 1
    assert s["fit_right_cnn_wrong"] == [1] and s["cnn_right_fit_wrong"] == [2]
    assert s["class_accuracy_peak_snr_ge_20"] == 1.0
    assert s["cnn_class_accuracy_peak_snr_ge_20"] == 0.5


def _iso_csv(tmp_path: Path) -> Path:
    """The shipped tumbling sample as an observer would give it: ISO-8601 UTC times
    and counts, nothing else."""
    from datetime import datetime, timezone

    rec = read_recording(data_path(SAMPLE))
    t0 = float(rec.meta["t0_unix"])
    rows = ["time,counts"]
    for t, c in zip(rec.time_s, rec.counts, strict=True):
        stamp = datetime.fromtimestamp(t0 + float(t), tz=timezone.utc)
        rows.append(f"{stamp.isoformat(timespec='microseconds').replace('+00:00', 'Z')},{int(c)}")
    path = tmp_path / "track.csv"
    path.write_text("\n".join(rows) + "\n", encoding="utf-8")
    return path


def test_a_plain_csv_is_fitted_from_tle_and_site(tmp_path: Path) -> None:
    csv = _iso_csv(tmp_path)
    rec = read_recording(csv)
    problem = problem_from_recording(
        rec,
        tle=str(data_path("tle/cryosat2_2010_2022.tle")),
        site=str(data_path("site_atlanta.toml")),
    )
    man, axis, r0 = _truth(read_recording(data_path(SAMPLE)))
    mu, _ = problem.expected([man], axis[None], r0[None])
    ecsv = problem_from_recording(read_recording(data_path(SAMPLE)))
    mu_ecsv, _ = ecsv.expected([man], axis[None], r0[None])
    # The same geometry from the TLE history as from the ECSV's own TLE.
    np.testing.assert_allclose(mu, mu_ecsv, rtol=1e-6, atol=1e-6)


def test_a_stale_tle_is_a_warning_naming_the_days(tmp_path: Path) -> None:
    csv = _iso_csv(tmp_path)
    lines = data_path("tle/cryosat2_2010_2022.tle").read_text().splitlines()[:2]
    old = tmp_path / "old.tle"
    old.write_text("\n".join(lines) + "\n", encoding="ascii")
    warnings: list[str] = []
    with pytest.raises(InputError):
        # A 2010 TLE propagated to 2019 is far off: SGP4 still runs, but the
        # satellite is elsewhere (below the horizon) - the fit is refused; the
        # warning came first.
        problem_from_recording(
            read_recording(csv),
            tle=str(old),
            site=str(data_path("site_atlanta.toml")),
            warn=warnings.append,
        )
    assert warnings and "days from the recording" in warnings[0]
    days = float(warnings[0].split("is ")[1].split(" days")[0])
    assert days > 3000


def test_chi2_has_mean_one_per_sample_at_the_truth_however_many_are_clamped() -> None:
    """Faint curves sit at 0 for long stretches: a clamped count's χ² term is
    E[z² | clamped], so χ²/N ≈ 1 at the true model (a one-sided residual gave
    about 1 − the clamped share)."""
    rng = np.random.default_rng(7)
    n = 200_000
    mu = rng.uniform(-100.0, 300.0, n)[None, :]
    var = np.full_like(mu, 100.0**2)
    c = np.clip(np.floor(mu + rng.normal(0.0, 100.0, mu.shape)), 0, 350)
    assert 0.2 < np.mean(c == 0) < 0.5 and np.mean(c == 350) > 0.01
    _, chi2 = neg2_log_likelihood(c, mu, var, np.array([1.0]), full_scale=350.0)
    assert abs(float(chi2[0]) / n - 1.0) < 0.02


def test_the_full_scale_is_the_one_the_pipeline_digitised_with(
    sample: tuple[object, CurveProblem],
) -> None:
    """Without an effect the ADC's 2^b − 1; with saturation (the transect read out
    pixel by pixel) the widened range the pipeline clamps at, from the same call
    that gives the expectation."""
    from dataclasses import replace

    from rsolc.noise.counts import full_scale_dn, readout_telescope
    from rsolc.physics import parse_effects

    rec, problem = sample
    man, axis, r0 = _truth(rec)
    assert problem.full_scale_dn == 2**problem.telescope.adc_bits - 1
    saturated = replace(problem, effects=parse_effects("saturation"))
    e = saturated.expected_counts([man], axis[None], r0[None])
    signal = saturated._signal([man], axis[None], r0[None])
    widened = full_scale_dn(readout_telescope(problem.telescope, signal.readout_pixels))
    assert signal.readout_pixels is not None and float(signal.readout_pixels.max()) > 1.0
    assert e.full_scale_dn == widened > problem.full_scale_dn
    assert saturated.full_scale_dn == widened
