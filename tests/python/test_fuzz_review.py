"""Probes a hostile-input review found after the fuzz suites landed (issue 15):
each must be exit 2, one stderr line, no traceback, nothing left behind."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path

import h5py
import numpy as np
import pytest

from rsolc.dataset.draws import SimulationConfig
from rsolc.dataset.jobs import JobInputs, simulate_dataset
from rsolc.dataset.store import export_curve
from rsolc.paths import data_path, model_path

from .harness import run as harness_run
from .test_simulate import job  # noqa: F401 - session fixture


@pytest.fixture(scope="module")
def small(job: JobInputs, tmp_path_factory: pytest.TempPathFactory) -> Path:  # noqa: F811
    out = tmp_path_factory.mktemp("review") / "d16.h5"
    return simulate_dataset(SimulationConfig(n_curves=16, seed=7), job, out)


def run(*args: str, cwd: Path) -> subprocess.CompletedProcess[str]:
    return harness_run(*args, cwd=cwd, timeout=120)


def assert_one_line_error(done: subprocess.CompletedProcess[str], needle: str = "") -> None:
    assert done.returncode == 2, done.stderr[-2000:]
    lines = done.stderr.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("rsolc: error: "), lines[:3]
    assert "Traceback" not in done.stderr and needle in lines[0]


def test_ecsv_field_beyond_the_csv_field_limit(small: Path, tmp_path: Path) -> None:
    rec = export_curve(small, 0, tmp_path / "c0.ecsv")
    lines = rec.read_text(encoding="utf-8").split("\n")
    first = max(k for k, line in enumerate(lines) if line.startswith("#")) + 2
    cells = lines[first].split(" ")
    lines[first] = " ".join([cells[0], '"' + "2" * 300_000 + '"', *cells[2:]])
    bad = tmp_path / "long_field.ecsv"
    bad.write_text("\n".join(lines), encoding="utf-8")
    assert_one_line_error(run("classify", str(bad), cwd=tmp_path), "not a readable ECSV table")


def test_empty_class_names_attribute(small: Path, tmp_path: Path) -> None:
    bad = tmp_path / "cn0.h5"
    shutil.copyfile(small, bad)
    with h5py.File(bad, "r+") as f:
        f.attrs["class_names"] = np.array([], dtype="S1")
    assert_one_line_error(run("plot", "dataset", str(bad), "-o", "x.png", cwd=tmp_path))
    assert_one_line_error(run("export-curve", str(bad), "-o", "x.ecsv", cwd=tmp_path))
    assert not (tmp_path / "x.png").exists() and not (tmp_path / "x.ecsv").exists()


def test_evaluate_on_an_empty_test_split(small: Path, tmp_path: Path) -> None:
    bad = tmp_path / "train_only.h5"
    shutil.copyfile(small, bad)
    with h5py.File(bad, "r+") as f:
        del f["split"]
        f["split"] = np.zeros(16, dtype="u1")
    done = run("evaluate", str(model_path("paper.keras")), str(bad), "-o", "e.json", cwd=tmp_path)
    assert_one_line_error(done, "the test split is empty")
    assert not (tmp_path / "e.json").exists()


def test_a_huge_quoted_value_is_cut_in_the_message(tmp_path: Path) -> None:
    lines = data_path("samples", "sample_0.csv").read_text(encoding="utf-8").split("\n")
    lines[5] = "0.4," + "x" * (1 << 20)
    bad = tmp_path / "junk.csv"
    bad.write_text("\n".join(lines), encoding="utf-8")
    done = run("classify", str(bad), cwd=tmp_path)
    assert_one_line_error(done)
    assert len(done.stderr) < 3000


def test_a_class_name_with_a_line_break_is_refused(tmp_path: Path) -> None:
    for suffix in ("", ".json", ".npz"):
        shutil.copyfile(model_path("paper.keras" + suffix), tmp_path / ("m.keras" + suffix))
    side = tmp_path / "m.keras.json"
    meta = json.loads(side.read_text(encoding="utf-8"))
    meta["class_names"][0] = "a\nrsolc: fake"
    side.write_text(json.dumps(meta), encoding="utf-8")
    sample = data_path("samples", "sample_0.csv")
    done = run("classify", "-m", str(tmp_path / "m.keras"), str(sample), cwd=tmp_path)
    assert_one_line_error(done, "must be printable text")
    assert done.stdout == ""
