"""diagnose (rsolc.diagnosis): the locate step's false-alarm rate and power,
the covariates, the candidates, the report's keys, the command's report and
refusals, and the reduced proof: concealed effects of the bench (seed 1,
never used for the figures in RESULTS.md) identified blind."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from rsolc.bench import diagnose as bench
from rsolc.diagnosis.evidence import covariate_names, shadow_distance_km
from rsolc.diagnosis.locate import locate
from rsolc.errors import InputError
from rsolc.paths import data_path
from rsolc.physics.registry import COVARIATES
from rsolc.recordings.problem import recording_attitude

from .conftest import REPO
from .harness import run

SAMPLE = "samples/sample_0.ecsv"


def test_locate_flags_pure_noise_rarely() -> None:
    # Bonferroni at 1 %: at the noise model a recording is flagged <= 1 % of the time.
    rng = np.random.default_rng(3)
    t = np.arange(1200) / 10.0
    flagged = sum(
        bool(locate(t, rng.normal(size=t.size), np.ones(t.size, bool))) for _ in range(300)
    )
    assert flagged <= 9  # expected <= 3; P(>= 10 | 1 %) ~ 1e-3


@pytest.mark.parametrize(("length_s", "shift"), [(12.0, 0.8), (30.0, 0.5), (3.0, 1.6)])
def test_locate_finds_a_sub_sigma_shift_where_it_is(length_s: float, shift: float) -> None:
    # A shift below 2 sigma per sample (Sum z / sqrt(n) >= 7) at random places:
    # found nearly always, and located (IoU with the truth) well.
    t = np.arange(1200) / 10.0
    found, ious = 0, []
    for seed in range(20):
        rng = np.random.default_rng(seed)
        z = rng.normal(size=t.size)
        start = rng.uniform(0.0, t[-1] - length_s)
        inside = (t >= start) & (t < start + length_s)
        z[inside] -= shift
        located = np.zeros(t.size, bool)
        for iv in locate(t, z, np.ones(t.size, bool)):
            a, b = iv.t
            located |= (t >= a) & (t <= b)
        found += bool((located & inside).any())
        ious.append(np.count_nonzero(located & inside) / np.count_nonzero(located | inside))
    assert found >= 19
    assert np.median(ious) > 0.6


def test_unusable_samples_are_not_tested() -> None:
    t = np.arange(600) / 10.0
    z = np.random.default_rng(1).normal(size=t.size)
    z[100:300] += 5.0
    usable = np.ones(t.size, bool)
    usable[90:310] = False
    assert locate(t, z, usable) == [] or all(
        iv.t[1] < 9.0 or iv.t[0] > 31.0 for iv in locate(t, z, usable)
    )


def test_shadow_distance_is_negative_inside_the_shadow() -> None:
    sun = np.array([[1.0, 0.0, 0.0]] * 3)
    r = np.array([[-7000e3, 0.0, 0.0], [-7000e3, 7000e3, 0.0], [7000e3, 0.0, 0.0]])
    d = shadow_distance_km(r, sun)
    assert d[0] == pytest.approx(-6378.137)
    assert d[1] == pytest.approx(7000.0 - 6378.137)
    assert d[2] > 6000.0


def test_the_covariates_are_the_registrys() -> None:
    assert set(covariate_names()) == set(COVARIATES)


def _json_keys(doc: object, path: str = "") -> dict[str, list[str]]:
    """The keys of every object in a JSON document, by where they lie (list
    items under ``[]``); the keys of name-keyed maps are not keys of the format."""
    out: dict[str, list[str]] = {}
    if isinstance(doc, dict):
        if path not in _NAME_KEYED:
            out[path] = list(doc)
        for k, v in doc.items():
            out.update(_json_keys(v, f"{path}.{'*' if path in _NAME_KEYED else k}"))
    elif isinstance(doc, list):
        for v in doc:
            out.update(_json_keys(v, f"{path}[]"))
    return out


#: Maps keyed by a parameter, covariate or class name.
_NAME_KEYED = frozenset(
    {
        ".baseline",
        ".baseline.maneuver",
        ".covariates",
        ".effects[].params",
        ".effects[].uncertainties",
        ".effects[].interval_2sigma",
        ".candidates[].params",
        ".candidates[].uncertainties",
    }
)
#: The keys of docs/formats.md, "diagnose JSON", in the report's order.
DOCUMENTED_KEYS = {
    "": [
        "attitude",
        "baseline",
        "warnings",
        "chi2_dof_before",
        "chi2_dof_after",
        "n_samples",
        "intervals",
        "interval_tests",
        "largest_residuals",
        "effects",
        "parameter_changes",
        "unexplained",
        "unexplained_intervals",
        "anomalies",
        "gain_before",
        "gain_after",
        "candidates",
        "covariates",
        "elapsed_s",
    ],
    ".interval_tests[]": ["t", "test", "p", "chi2_excess"],
    ".effects[]": [
        "name",
        "params",
        "uncertainties",
        "interval_2sigma",
        "delta_bic",
        "evidence",
        "alternatives",
    ],
    ".effects[].evidence": ["covariate", "statistic", "rho", "p"],
    ".effects[].alternatives[]": ["name", "delta_bic"],
    ".parameter_changes[]": ["name", "before", "after", "delta_bic", "evidence", "alternatives"],
    ".parameter_changes[].evidence": ["covariate", "statistic", "rho", "p"],
    ".parameter_changes[].alternatives[]": ["name", "delta_bic"],
    ".anomalies[]": ["t", "amplitude", "centre_s", "width_s", "delta_bic", "best_registered"],
    ".anomalies[].best_registered": ["name", "delta_bic"],
    ".candidates[]": ["round", "name", "kind", "params", "uncertainties", "delta_bic", "chi2_dof"],
    ".covariates.*": ["mean", "variance"],
    ".covariates.*.mean": ["rho", "p"],
    ".covariates.*.variance": ["rho", "p"],
}


def test_the_reports_keys_are_the_documented_ones() -> None:
    from rsolc.diagnosis.evidence import Correlation, CovariateRelation, Evidence
    from rsolc.diagnosis.locate import IntervalTest
    from rsolc.diagnosis.report import (
        AcceptedEffect,
        Alternative,
        Anomaly,
        CandidateTrial,
        DiagnosisReport,
        ParameterChange,
    )
    from rsolc.reports import json_text

    why = Evidence("airmass", "mean", 0.3, 1e-9)
    alt = [Alternative("scintillation", 9.0)]
    report = DiagnosisReport(
        attitude="metadata",
        baseline={"class": "tumbling", "effects": []},
        warnings=[],
        chi2_dof_before=1.4,
        chi2_dof_after=1.0,
        n_samples=1200,
        intervals=[[1.0, 2.0]],
        interval_tests=[IntervalTest([1.0, 2.0], "mean", 1e-12, 40.0)],
        largest_residuals=[[1.0, 5.0]],
        effects=[
            AcceptedEffect(
                "time_offset", {"offset_s": 0.1}, {"offset_s": math.nan}, {}, 30.0, why, alt
            )
        ],
        parameter_changes=[ParameterChange("site.r0_zenith_m", 0.1, 0.2, 12.0, why, alt)],
        unexplained=True,
        unexplained_intervals=[[1.0, 2.0]],
        anomalies=[Anomaly([1.0, 2.0], -0.1, 1.5, 0.25, 20.0, alt[0])],
        gain_before=1.0,
        gain_after=1.0,
        candidates=[CandidateTrial(1, "time_offset", "effect", {"offset_s": 0.1}, {}, 30.0, 1.0)],
        covariates={
            "airmass": CovariateRelation(Correlation(0.3, 1e-9), Correlation(0.0, 0.5), [[1.0]])
        },
        elapsed_s=3.0,
    )
    doc = json.loads(json_text(report))
    assert doc == report.to_dict()
    assert doc["effects"][0]["uncertainties"] == {"offset_s": None}
    keys = _json_keys(doc)
    assert keys == DOCUMENTED_KEYS
    section = (REPO / "docs" / "formats.md").read_text(encoding="utf-8")
    section = section.split("## diagnose JSON", 1)[1].split("\n## ", 1)[0]
    named = {k for ks in keys.values() for k in ks}
    undocumented = {k for k in named if f'"{k}"' not in section and f"`{k}`" not in section}
    assert undocumented == set()


def test_recording_attitude_names_what_is_missing() -> None:
    with pytest.raises(InputError, match="no maneuver, axis, initial_orientation"):
        recording_attitude({})
    with pytest.raises(InputError, match="not a rotation matrix"):
        recording_attitude(
            {
                "maneuver": {"kind": "tumbling", "omega0_deg_s": 3.0},
                "axis": [0, 0, 1],
                "initial_orientation": [[2, 0, 0], [0, 1, 0], [0, 0, 1]],
            }
        )


def test_diagnose_command_reports_nothing_on_the_papers_physics(tmp_path: Path) -> None:
    out = tmp_path / "report.json"
    plot = tmp_path / "report.png"
    r = run(
        "diagnose",
        str(data_path(SAMPLE)),
        "--attitude",
        "metadata",
        "--json",
        str(out),
        "--plot",
        str(plot),
        "--quiet",
    )
    assert r.returncode == 0, r.stderr
    doc = json.loads(out.read_text())
    for key in (
        "chi2_dof_before",
        "chi2_dof_after",
        "intervals",
        "effects",
        "parameter_changes",
        "unexplained",
        "unexplained_intervals",
        "candidates",
        "elapsed_s",
    ):
        assert key in doc
    # The sample is the paper's physics with its own attitude: nothing to add.
    assert doc["effects"] == [] and doc["parameter_changes"] == []
    names = {c["name"] for c in doc["candidates"]}
    assert {"scintillation", "time_offset", "site.zenith_transmittance"} <= names
    assert all(math.isfinite(c["delta_bic"]) for c in doc["candidates"])
    assert plot.stat().st_size > 10_000
    assert "no candidate passes delta-BIC 10" in r.stdout


def test_diagnose_command_refusals(tmp_path: Path) -> None:
    r = run("diagnose", str(data_path(SAMPLE)), "--physics", "fog")
    assert r.returncode == 2 and "unknown effect 'fog'; known effects:" in r.stderr
    assert "scintillation" in r.stderr and r.stderr.count("\n") == 1
    csv = tmp_path / "track.csv"
    rows = ["time,counts"] + [
        f"2021-05-29T10:00:{i // 10:02d}.{i % 10}00Z,{100 + i}" for i in range(600)
    ]
    csv.write_text("\n".join(rows) + "\n", encoding="utf-8")
    r = run("diagnose", str(csv), "--attitude", "metadata")
    assert r.returncode == 2 and "no TLE: pass --tle" in r.stderr
    assert r.stderr.count("\n") == 1


@pytest.fixture(scope="module")
def bench_state() -> None:
    bench.init(1, "metadata", (1, 10, 2))


#: One recording of each case the shipped CubeSat can carry concealed yet
#: detectable at seed 1 (bench indices: case = index mod 10).
REDUCED = {
    "earth_shadow": (0, 10),
    "scintillation": (4, 14),
    "time_offset": (6, 16),
    "none": (8, 18),
    "thin_cloud": (9, 19),
}


@pytest.mark.parametrize("case", sorted(REDUCED))
def test_concealed_effects_are_identified_blind(bench_state: None, case: str) -> None:
    for index in REDUCED[case]:
        row = bench.one(index)
        assert row["case"] == case
        assert row["concealed"], f"{case} {index}: not concealable ({row['attempts']} draws)"
        assert row["correct"], f"{case} {index}: diagnosed {row['diagnosed']}"
        if case not in ("none", bench.FOREIGN):
            assert row["detectability"] >= bench.MIN_DETECTABILITY
            assert row["concealment"] <= 1.0
            assert row["chi2_dof_after"] == pytest.approx(row["chi2_dof_true"], rel=0.1)
