"""``rsolc fit-brdf`` and ``rsolc plot brdf`` as the user runs them (subprocess)."""

from __future__ import annotations

import json
import os
import stat
import subprocess
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rsolc.reflectance.materials import PARAMETER_NAMES, BeardMaxwell, load_material_table
from rsolc.reflectance.measurements import write_standard_csv

from .conftest import REPO, TEST_DATA
from .harness import run
from .test_brdf_fit import TABLE2_AL, median_relative_error, synthetic

LUMOS_SMALL = TEST_DATA / "brdf" / "lumos_small.txt"
CHASSIS = REPO.parent / "shared/data/real/brdf/starlink_v15_scatterworks/chassis_brdf.csv"
HEADER = "theta_i,phi_i,theta_r,phi_r,brdf"
GOOD_ROWS = [f"10,0,{5 * i},180,0.1" for i in range(1, 11)]
TINY = ("--particles", "20", "--iterations", "2", "--quiet")
FAST = ("--particles", "200", "--iterations", "30", "--quiet")
JSON_HEAD = [*PARAMETER_NAMES, "rmse_pso", "rmse_powell", "n_measurements"]


def write(path: Path, lines: list[str]) -> Path:
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def load(path: Path) -> dict[str, Any]:
    doc: dict[str, Any] = json.loads(path.read_text(encoding="utf-8"))
    return doc


def assert_one_line_error(out: subprocess.CompletedProcess[str], *fragments: str) -> str:
    assert out.returncode == 2, (out.returncode, out.stdout, out.stderr)
    assert "Traceback" not in out.stderr
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1, out.stderr
    for fragment in fragments:
        assert fragment in lines[0], (fragment, lines[0])
    return lines[0]


def without_timing(doc: dict[str, Any]) -> dict[str, Any]:
    return {k: v for k, v in doc.items() if k != "elapsed_s"}


@pytest.fixture(scope="module")
def fitted(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, Path, dict[str, Any]]:
    """Fit a synthetic Table 2 aluminium set through the CLI: (csv, json, doc)."""
    folder = tmp_path_factory.mktemp("fit")
    csv = folder / "al.csv"
    write_standard_csv(synthetic(TABLE2_AL, 300, seed=21), csv)
    out_json = folder / "al.json"
    out = run("fit-brdf", csv, "-o", out_json, "--seed", "5", *FAST)
    assert out.returncode == 0, out.stderr
    assert f"wrote {out_json}" in out.stdout
    return csv, out_json, load(out_json)


# --- help -------------------------------------------------------------------


@pytest.mark.parametrize("cmd", [["fit-brdf"], ["plot"], ["plot", "brdf"]])
def test_help_has_an_example(cmd: list[str]) -> None:
    out = run(*cmd, "--help")
    assert out.returncode == 0
    assert "Example" in out.stdout


# --- the main job -------------------------------------------------------------


def test_fit_brdf_recovers_a_synthetic_material(fitted: tuple[Path, Path, dict[str, Any]]) -> None:
    _, _, doc = fitted
    material = BeardMaxwell(**{name: doc[name] for name in PARAMETER_NAMES})
    assert median_relative_error(material, synthetic(TABLE2_AL, 300, seed=22)) < 0.02
    assert doc["rmse_powell"] <= doc["rmse_pso"]


def test_fit_brdf_json_keys(fitted: tuple[Path, Path, dict[str, Any]]) -> None:
    _, out_json, doc = fitted
    assert list(doc)[: len(JSON_HEAD)] == JSON_HEAD
    assert doc["n_measurements"] == 300
    assert doc["seed"] == 5
    assert doc["settings"]["particles"] == 200 and doc["settings"]["iterations"] == 30
    assert doc["dropped_rows"] == {}
    umask = os.umask(0)
    os.umask(umask)
    assert stat.S_IMODE(out_json.stat().st_mode) == 0o666 & ~umask  # not mkstemp's 0600
    # Strict JSON: no NaN or Infinity anywhere.
    json.loads(out_json.read_text(encoding="utf-8"), parse_constant=pytest.fail)


def test_fit_brdf_json_is_a_material_table_entry(
    fitted: tuple[Path, Path, dict[str, Any]], tmp_path: Path
) -> None:
    _, out_json, doc = fitted
    toml = write(
        tmp_path / "materials.toml",
        ["[materials.aluminium]", f"file = {json.dumps(str(out_json))}"],
    )
    table = load_material_table(toml)
    assert table.names == ("aluminium",)
    np.testing.assert_array_equal(table.parameters()[0], [doc[name] for name in PARAMETER_NAMES])


@pytest.mark.parametrize("suffix", [".png", ".pdf"])
def test_plot_brdf(fitted: tuple[Path, Path, dict[str, Any]], tmp_path: Path, suffix: str) -> None:
    csv, out_json, _ = fitted
    figure = tmp_path / f"brdf{suffix}"
    out = run(
        "plot", "brdf", out_json, "--theta-i", "10", "--theta-i", "50", "--data", csv, "-o", figure
    )
    assert out.returncode == 0, out.stderr
    magic = b"\x89PNG" if suffix == ".png" else b"%PDF"
    assert figure.read_bytes().startswith(magic)


def test_fit_brdf_json_to_stdout_or_a_file(tmp_path: Path) -> None:
    csv = write(tmp_path / "m.csv", [HEADER, *GOOD_ROWS])
    out = run("fit-brdf", csv, "--json", "-", *TINY)
    assert out.returncode == 0 and out.stderr == "", out.stderr
    doc = json.loads(out.stdout)
    assert list(doc)[: len(JSON_HEAD)] == JSON_HEAD
    assert doc["n_measurements"] == len(GOOD_ROWS)
    # A file: the readable summary on stdout, the same document in the file.
    target = tmp_path / "fit.json"
    to_file = run("fit-brdf", csv, "--json", target, "-o", tmp_path / "mat.json", *TINY)
    assert to_file.returncode == 0, to_file.stderr
    assert "Beard–Maxwell fit of" in to_file.stdout
    assert to_file.stdout.rstrip().endswith(f"wrote {target}")
    again = load(target)
    assert again.pop("elapsed_s") is not None and doc.pop("elapsed_s") is not None
    assert again == doc and load(tmp_path / "mat.json")["n"] == doc["n"]
    # The old flag, before an option or last, prints the document (deprecated).
    for argv in ((csv, "--json", *TINY), (csv, *TINY, "--json"), ("--json", csv, *TINY)):
        old = run("fit-brdf", *argv)
        assert old.returncode == 0, old.stderr
        assert old.stderr == "rsolc: warning: --json without a value is deprecated; use --json -\n"
        assert json.loads(old.stdout)["n_measurements"] == len(GOOD_ROWS)
    # --json MEASUREMENTS after the argument names the input: refused, untouched.
    before = csv.read_bytes()
    for argv in ((csv, "--json", csv), (f"--json={csv}", csv)):
        same = run("fit-brdf", *argv, "--overwrite", *TINY)
        assert same.returncode == 2 and "also an input" in same.stderr, same.stderr
    assert csv.read_bytes() == before


def test_fit_brdf_same_seed_same_swarm(tmp_path: Path) -> None:
    csv = write(tmp_path / "m.csv", [HEADER, *GOOD_ROWS])
    docs = []
    for name, seed in (("a", "3"), ("b", "3"), ("c", "4")):
        out = run(
            "fit-brdf", csv, "-o", tmp_path / f"{name}.json", "--seed", seed, "--no-refine", *TINY
        )
        assert out.returncode == 0, out.stderr
        docs.append(without_timing(load(tmp_path / f"{name}.json")))
    a, b, c = docs
    assert a["source"] == b["source"]
    assert json.dumps(a) == json.dumps(b)
    assert a["pso"] != c["pso"] and a["seed"] != c["seed"]


def test_fit_brdf_same_seed_same_json(tmp_path: Path) -> None:
    csv = write(tmp_path / "m.csv", [HEADER, *GOOD_ROWS])
    docs = []
    for name in ("a", "b"):
        out = run("fit-brdf", csv, "-o", tmp_path / f"{name}.json", "--seed", "3", *TINY)
        assert out.returncode == 0, out.stderr
        docs.append(without_timing(load(tmp_path / f"{name}.json")))
    assert json.dumps(docs[0]) == json.dumps(docs[1])


def test_fit_brdf_runs_keeps_the_best_and_plots(tmp_path: Path) -> None:
    csv = write(tmp_path / "m.csv", [HEADER, *GOOD_ROWS])
    out_json, plot = tmp_path / "best.json", tmp_path / "runs.png"
    out = run(
        "fit-brdf", csv, "-o", out_json, "--runs", "3", "--runs-plot", plot, "--seed", "2", *TINY
    )
    assert out.returncode == 0, out.stderr
    doc = load(out_json)
    assert [r["run"] for r in doc["runs"]] == [0, 1, 2]
    best = min(doc["runs"], key=lambda r: r["metrics"]["powell"]["rmse_log"])
    assert doc["run"] == best["run"]
    assert [doc[name] for name in PARAMETER_NAMES] == [best[name] for name in PARAMETER_NAMES]
    assert plot.read_bytes().startswith(b"\x89PNG")


# --- LUMOS input ---------------------------------------------------------------


@pytest.mark.parametrize("fmt", [(), ("--format", "lumos")])
def test_fit_brdf_reads_lumos(tmp_path: Path, fmt: tuple[str, ...]) -> None:
    out_json = tmp_path / "m.json"
    out = run(
        "fit-brdf", LUMOS_SMALL, "-o", out_json, *fmt, "--particles", "20", "--iterations", "2"
    )
    assert out.returncode == 0, out.stderr
    assert "note: line 4: header without '#' skipped" in out.stderr
    assert load(out_json)["n_measurements"] == 9


def test_fit_brdf_lumos_file_read_as_csv_is_an_error(tmp_path: Path) -> None:
    out_json = tmp_path / "m.json"
    out = run("fit-brdf", LUMOS_SMALL, "--format", "csv", "-o", out_json, *TINY)
    assert_one_line_error(out, f"{LUMOS_SMALL}:4:", "header must be")
    assert not out_json.exists()


@pytest.mark.skipif(not CHASSIS.exists(), reason="shared/data/real/brdf not present")
def test_fit_brdf_real_lumos_scan(tmp_path: Path) -> None:
    out_json = tmp_path / "chassis.json"
    out = run("fit-brdf", CHASSIS, "-o", out_json, "--particles", "20", "--iterations", "2")
    assert_one_line_error(out, "chassis_brdf.csv:15:", "zenith angles")
    assert not out_json.exists()
    out = run(
        "fit-brdf", CHASSIS, "-o", out_json, "--drop-bad", "--particles", "20", "--iterations", "2"
    )
    assert out.returncode == 0, out.stderr
    assert "dropped 8 rows" in out.stderr
    doc = load(out_json)
    assert doc["n_measurements"] == 716
    assert sum(doc["dropped_rows"].values()) == 8


# --- bad input: one line, exit 2, no output --------------------------------------


BAD_CSV = [
    ("10,0,nan,180,0.1", 5, None, "theta_r is not finite"),
    ("10,0,20,inf,0.1", 5, None, "phi_r is not finite"),
    ("90,0,20,180,0.1", 5, None, "theta_i = 90"),
    ("10,0,95,180,0.1", 5, None, "theta_r = 95"),
    ("10,0,20,180,-0.1", 5, None, "negative"),
    ("10,0,abc,180,0.1", 5, 6, "expected a number"),
    ("10,0,180,0.1", 5, None, "expected 5 values"),
]


@pytest.mark.parametrize(("row", "line", "column", "message"), BAD_CSV)
def test_bad_csv_row(tmp_path: Path, row: str, line: int, column: int | None, message: str) -> None:
    csv = write(tmp_path / "bad.csv", [HEADER, *GOOD_ROWS[:3], row, *GOOD_ROWS[3:]])
    out_json = tmp_path / "out.json"
    out = run("fit-brdf", csv, "-o", out_json, *TINY)
    where = f"{csv}:{line}:" if column is None else f"{csv}:{line}:{column}:"
    text = assert_one_line_error(out, where, message)
    assert text.startswith("rsolc: error: ")
    assert not out_json.exists()
    assert list(tmp_path.iterdir()) == [csv]  # no temporary left behind either


BAD_LUMOS = [
    ("30 -180 -90 0 1e-4", "zenith angles"),
    ("30 -180 30 0 nan", "not finite"),
    ("30 -180 30 0 -1e-3", "negative"),
    ("30 -180 30 0", "expected 5 values"),
    ("the end", "expected 5 numbers"),
]


@pytest.mark.parametrize(("row", "message"), BAD_LUMOS)
def test_bad_lumos_row(tmp_path: Path, row: str, message: str) -> None:
    scan = write(tmp_path / "scan.txt", ["# LUMOS", "30 -180 10 0 0.1", "30 -180 20 0 0.1", row])
    out_json = tmp_path / "out.json"
    out = run("fit-brdf", scan, "-o", out_json, *TINY)
    assert_one_line_error(out, f"{scan}:4:", message)
    assert not out_json.exists()


def test_lumos_infinite_azimuth_is_one_line(tmp_path: Path) -> None:
    scan = write(tmp_path / "scan.txt", ["5 -180 30 0 0.1", "5 -180 30 inf 0.1"])
    assert_one_line_error(run("fit-brdf", scan, *TINY), f"{scan}:2:", "not finite")


@pytest.mark.parametrize(
    ("lines", "fragment"),
    [
        ([], "no measurements found"),
        ([HEADER], "no measurements found"),
        (["theta_i,phi_i,theta_r,brdf", "10,0,20,0.1"], "header must be"),
        ([HEADER, *GOOD_ROWS[:5]], "at least 8 measurements"),
    ],
)
def test_bad_csv_file(tmp_path: Path, lines: list[str], fragment: str) -> None:
    csv = write(tmp_path / "bad.csv", lines)
    out_json = tmp_path / "out.json"
    assert_one_line_error(run("fit-brdf", csv, "-o", out_json, *TINY), fragment)
    assert not out_json.exists()


def test_missing_input_file(tmp_path: Path) -> None:
    missing = tmp_path / "absent.csv"
    assert_one_line_error(run("fit-brdf", missing, *TINY), str(missing), "cannot read")


def test_output_in_a_missing_directory(tmp_path: Path) -> None:
    csv = write(tmp_path / "m.csv", [HEADER, *GOOD_ROWS])
    assert_one_line_error(
        run("fit-brdf", csv, "-o", tmp_path / "nowhere" / "m.json", *TINY), "does not exist"
    )


def test_existing_output_is_kept_without_overwrite(tmp_path: Path) -> None:
    csv = write(tmp_path / "m.csv", [HEADER, *GOOD_ROWS])
    out_json = tmp_path / "m.json"
    out_json.write_text('{"keep": true}\n', encoding="utf-8")
    assert_one_line_error(run("fit-brdf", csv, "-o", out_json, *TINY), str(out_json), "--overwrite")
    assert out_json.read_text(encoding="utf-8") == '{"keep": true}\n'
    out = run("fit-brdf", csv, "-o", out_json, "--overwrite", *TINY)
    assert out.returncode == 0, out.stderr
    assert load(out_json)["n_measurements"] == len(GOOD_ROWS)


def test_drop_bad_drops_and_reports_counts(tmp_path: Path) -> None:
    bad = ["10,0,nan,180,0.1", "95,0,20,180,0.1", "10,0,20,180,-1"]
    csv = write(tmp_path / "m.csv", [HEADER, *GOOD_ROWS, *bad])
    out_json = tmp_path / "m.json"
    out = run(
        "fit-brdf", csv, "-o", out_json, "--drop-bad", "--particles", "20", "--iterations", "2"
    )
    assert out.returncode == 0, out.stderr
    counts = [
        int(line.split()[1]) for line in out.stderr.splitlines() if line.startswith("dropped")
    ]
    assert sum(counts) == len(bad)
    doc = load(out_json)
    assert sum(doc["dropped_rows"].values()) == len(bad)
    assert doc["n_measurements"] == len(GOOD_ROWS)


@pytest.mark.parametrize(
    ("bound", "fragment"),
    [
        ("sigma=0.5:0.1", "bounds of sigma"),  # lower > upper
        ("foo=1:2", "unknown parameter"),
        ("sigma=abc", "NAME=LOWER:UPPER"),
        ("sigma", "NAME=LOWER:UPPER"),
        ("sigma=0:0.5", "lower > 0"),  # log-scaled
        ("n=nan:3", "bounds of n"),
    ],
)
def test_bad_bound(tmp_path: Path, bound: str, fragment: str) -> None:
    csv = write(tmp_path / "m.csv", [HEADER, *GOOD_ROWS])
    out_json = tmp_path / "m.json"
    assert_one_line_error(run("fit-brdf", csv, "-o", out_json, "--bound", bound, *TINY), fragment)
    assert not out_json.exists()


def test_bound_override_is_used_and_recorded(tmp_path: Path) -> None:
    csv = write(tmp_path / "m.csv", [HEADER, *GOOD_ROWS])
    out_json = tmp_path / "m.json"
    out = run(
        "fit-brdf", csv, "-o", out_json, "--bound", "sigma=0.2:0.4", "--bound", "n=1.5:2", *TINY
    )
    assert out.returncode == 0, out.stderr
    doc = load(out_json)
    assert doc["settings"]["bounds"]["sigma"] == [0.2, 0.4, True]
    assert doc["settings"]["bounds"]["n"] == [1.5, 2.0, False]
    assert 0.2 <= doc["sigma"] <= 0.4 and 1.5 <= doc["n"] <= 2.0


def test_bad_runs_plot_suffix_writes_nothing(tmp_path: Path) -> None:
    csv = write(tmp_path / "m.csv", [HEADER, *GOOD_ROWS])
    out_json, plot = tmp_path / "m.json", tmp_path / "runs.jpg"
    out = run("fit-brdf", csv, "-o", out_json, "--runs", "2", "--runs-plot", plot, *TINY)
    assert_one_line_error(out, ".png or .pdf")
    assert not plot.exists()
    assert not out_json.exists()


def test_plot_brdf_bad_inputs(fitted: tuple[Path, Path, dict[str, Any]], tmp_path: Path) -> None:
    _, out_json, _ = fitted
    jpg = tmp_path / "brdf.jpg"
    assert_one_line_error(
        run("plot", "brdf", out_json, "--theta-i", "10", "-o", jpg), ".png or .pdf"
    )
    assert not jpg.exists()
    png = tmp_path / "brdf.png"
    assert_one_line_error(run("plot", "brdf", out_json, "--theta-i", "95", "-o", png), "--theta-i")
    not_json = write(tmp_path / "x.json", ["not json"])
    assert_one_line_error(
        run("plot", "brdf", not_json, "--theta-i", "10", "-o", png), f"{not_json}:1:"
    )
    partial = write(tmp_path / "p.json", ['{"n": 1.5}'])
    assert_one_line_error(run("plot", "brdf", partial, "--theta-i", "10", "-o", png), "k")
    bad_data = write(tmp_path / "bad.csv", [HEADER, "10,0,95,180,0.1"])
    assert_one_line_error(
        run("plot", "brdf", out_json, "--theta-i", "10", "--data", bad_data, "-o", png),
        f"{bad_data}:2:",
    )
    assert not png.exists()
