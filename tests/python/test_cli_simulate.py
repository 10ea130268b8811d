"""`rsolc simulate`, `rsolc export-curve` and the dataset plots, as a user runs them.

Every run names --cache-dir (under pytest's temporary directory, shared with
test_simulate.py) and a short --start/--end span, so the pass catalogue is
computed once and nothing touches ~/.cache.
"""

from __future__ import annotations

import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import h5py
import numpy as np
import pytest

from rsolc.dataset.draws import SimulationConfig
from rsolc.dataset.jobs import JobInputs, prepare_job, simulate_dataset
from rsolc.dataset.store import read_dataset
from rsolc.geometry.tle import tle_checksum
from rsolc.paths import DEFAULT_MATERIALS, DEFAULT_SITE, DEFAULT_TLE, data_path
from rsolc.recordings import read_recording

from .conftest import TEST_DATA
from .harness import run


@pytest.fixture(scope="session")
def job(span: list[str]) -> JobInputs:
    return prepare_job(cache_dir=span[1], start=span[3], end=span[5])


@pytest.fixture(scope="session")
def small(span: list[str], tmp_path_factory: pytest.TempPathFactory) -> Path:
    """`rsolc simulate -n 24 --seed 3`."""
    out = tmp_path_factory.mktemp("cli") / "data.h5"
    res = run("simulate", "-n", "24", "--seed", "3", "-o", str(out), *span)
    assert res.returncode == 0, res.stderr
    assert f"wrote {out} (24 curves x 1200 samples)" in res.stdout
    return out


def assert_same(a: dict, b: dict) -> None:
    keys = sorted(k for k, v in a.items() if isinstance(v, np.ndarray))
    assert keys == sorted(k for k, v in b.items() if isinstance(v, np.ndarray))
    for k in keys:
        assert np.array_equal(a[k], b[k], equal_nan=a[k].dtype.kind == "f"), k


def test_simulate_help_has_an_example() -> None:
    out = run("simulate", "--help")
    assert out.returncode == 0
    assert "Example" in out.stdout and "rsolc simulate -n 7500" in out.stdout
    for option in ("--seed", "--workers", "--scheduler", "--overwrite", "--cache-dir"):
        assert option in out.stdout


def test_simulate_writes_the_same_dataset_as_the_library(
    small: Path, job: JobInputs, tmp_path: Path
) -> None:
    data = read_dataset(small)
    assert data["counts"].shape == (24, 1200)
    assert data["config"] == SimulationConfig(n_curves=24, seed=3)
    assert np.bincount(data["labels"]).tolist() == [6, 6, 6, 6]
    assert not small.with_name(small.name + ".parts").exists()
    lib = simulate_dataset(
        SimulationConfig(n_curves=24, seed=3), job, tmp_path / "lib.h5", shard_size=5
    )
    assert_same(data, read_dataset(lib))


def test_scheduler_runs_the_same_job(small: Path, span: list[str], tmp_path: Path) -> None:
    from distributed import LocalCluster

    out = tmp_path / "dask.h5"
    with LocalCluster(
        host="127.0.0.1", n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        res = run(
            "simulate",
            "-q",
            "-n",
            "24",
            "--seed",
            "3",
            "-o",
            str(out),
            "--scheduler",
            cluster.scheduler_address,
            *span,
        )
    assert res.returncode == 0, res.stderr
    assert_same(read_dataset(small), read_dataset(out))


# --------------------------------------------------------------------------- interruption

# Enough curves for 16 shards of 250 (the command's shard size); 1 Hz keeps them small.
BIG = ["-q", "-n", "4000", "--rate", "1", "--seed", "5"]


@pytest.fixture(scope="module")
def clean(span: list[str], tmp_path_factory: pytest.TempPathFactory) -> dict:
    out = tmp_path_factory.mktemp("clean") / "clean.h5"
    res = run("simulate", *BIG, "--workers", "2", "-o", str(out), *span)
    assert res.returncode == 0, res.stderr
    return read_dataset(out)


def start_simulate(out: Path, span: list[str]) -> subprocess.Popen[str]:
    # A child started from a non-interactive shell may inherit SIGINT ignored;
    # restore Python's handler so that SIGINT is the user's Ctrl-C.
    code = (
        "import signal; signal.signal(signal.SIGINT, signal.default_int_handler); "
        "from rsolc_cli.main import main; main()"
    )
    return subprocess.Popen(
        [sys.executable, "-c", code, "simulate", *BIG, "-o", str(out), *span],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.parametrize("sig", [signal.SIGKILL, signal.SIGINT], ids=["SIGKILL", "SIGINT"])
def test_killed_run_leaves_no_output_and_resumes(
    clean: dict, span: list[str], tmp_path: Path, sig: signal.Signals
) -> None:
    out = tmp_path / "data.h5"
    parts = tmp_path / "data.h5.parts"
    proc = start_simulate(out, span)
    first = parts / "shard-00000000.h5"
    deadline = time.monotonic() + 120.0
    while not first.exists() and proc.poll() is None and time.monotonic() < deadline:
        time.sleep(0.005)
    proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    assert first.exists(), err
    if sig == signal.SIGINT:
        assert proc.returncode == 130
        assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    else:
        assert proc.returncode == -signal.SIGKILL
    assert not out.exists(), "the run finished before the signal: make it longer"
    shards = sorted(parts.glob("shard-*.h5"))
    assert 1 <= len(shards) < 16
    for path in shards:  # every shard on disk is complete
        with h5py.File(path, "r") as f:
            f0, n = int(f.attrs["first"]), int(f.attrs["count"])
            assert n == 250
            np.testing.assert_array_equal(f["counts"][...], clean["counts"][f0 : f0 + n])
    res = run("simulate", *BIG, "-o", str(out), *span)
    assert res.returncode == 0, res.stderr
    assert not parts.exists()
    assert [p.name for p in tmp_path.iterdir()] == ["data.h5"]
    assert_same(clean, read_dataset(out))


# --------------------------------------------------------------------------- export and plots


def test_export_curve_round_trip(small: Path, tmp_path: Path) -> None:
    out = tmp_path / "curve.ecsv"
    res = run("export-curve", str(small), "--index", "5", "-o", str(out))
    assert res.returncode == 0, res.stderr
    assert f"wrote {out}" in res.stdout
    data = read_dataset(small)
    rec = read_recording(out)
    np.testing.assert_array_equal(rec.counts, data["counts"][5])
    np.testing.assert_array_equal(rec.series["elevation_deg"], data["series/elevation_deg"][5])
    meta = rec.meta
    assert meta["class"] == data["class_names"][data["labels"][5]]
    assert meta["maneuver"]["kind"] == data["meta/kind"][5].decode()
    assert meta["maneuver"]["omega0_deg_s"] == data["meta/omega0_deg_s"][5]
    np.testing.assert_array_equal(meta["axis"], data["meta/axis"][5])
    np.testing.assert_array_equal(meta["initial_orientation"], data["meta/initial_orientation"][5])
    assert meta["config"]["seed"] == 3 and meta["curve_index"] == 5
    for key, n in (("line1", "1"), ("line2", "2")):
        line = meta["tle"][key]
        assert line[0] == n and int(line[68]) == tle_checksum(line)
    for key in ("site", "telescope", "materials", "mesh"):
        assert len(meta[key]["sha256"]) == 64, key
    again = run("export-curve", str(small), "--index", "5", "-o", str(out))
    assert again.returncode == 2 and "--overwrite" in again.stderr
    assert run("export-curve", str(small), "-i", "5", "-o", str(out), "--overwrite").returncode == 0
    bad = run("export-curve", str(small), "--index", "24", "-o", str(tmp_path / "x.ecsv"))
    assert bad.returncode == 2 and "Traceback" not in bad.stderr
    assert len(bad.stderr.strip().splitlines()) == 1 and "out of range" in bad.stderr


def test_plots_of_a_dataset_and_a_curve(small: Path, tmp_path: Path) -> None:
    ecsv = tmp_path / "c.ecsv"
    assert run("export-curve", str(small), "-i", "3", "-o", str(ecsv)).returncode == 0
    for args, png in (
        (["plot", "dataset", str(small)], tmp_path / "set.png"),
        (["plot", "curve", str(small), "--index", "3"], tmp_path / "c3.png"),
        (["plot", "curve", str(ecsv)], tmp_path / "ecsv.png"),
    ):
        res = run(*args, "-o", str(png))
        assert res.returncode == 0, res.stderr
        assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


# --------------------------------------------------------------------------- bad input


def bad_tle(tmp: Path) -> str:
    lines = data_path(DEFAULT_TLE).read_text(encoding="ascii").splitlines()[:6]
    line = lines[2]
    lines[2] = line[:68] + str((int(line[68]) + 1) % 10)
    path = tmp / "bad.tle"
    path.write_text("\n".join(lines) + "\n", encoding="ascii")
    return str(path)


def bad_site(tmp: Path, latitude: str) -> str:
    text = data_path(DEFAULT_SITE).read_text(encoding="utf-8")
    text, n = re.subn(r"(?m)^latitude_deg = .*$", f"latitude_deg = {latitude}", text)
    assert n == 1
    path = tmp / "site.toml"
    path.write_text(text, encoding="utf-8")
    return str(path)


def short_table(tmp: Path) -> str:
    """The shipped material table without solar_panel, which the shipped mesh uses."""
    text = data_path(DEFAULT_MATERIALS).read_text(encoding="utf-8")
    head, sep, tail = text.partition("[materials.solar_panel]")
    assert sep
    rest = tail.split("\n[", 1)
    path = tmp / "materials.toml"
    path.write_text(head + ("[" + rest[1] if len(rest) > 1 else ""), encoding="utf-8")
    return str(path)


BAD = {
    "unknown class": (lambda t: ["--classes", "inactive,spinning"], r"'spinning'"),
    "mesh material not in table": (
        lambda t: ["--mesh", str(TEST_DATA / "unknown_material.obj")],
        r"'kapton'",
    ),
    "table lacks a mesh material": (lambda t: ["--materials", short_table(t)], r"solar_panel"),
    "TLE checksum": (lambda t: ["--tle", bad_tle(t)], r"bad\.tle:3:69: checksum"),
    "far from every epoch": (
        lambda t: ["--start", "2030-01-01T00:00:00Z", "--end", "2030-01-02T00:00:00Z"],
        r"\d+\.\d+ days from the nearest TLE epoch",
    ),
    "latitude above 90": (lambda t: ["--site", bad_site(t, "95.0")], r"latitude"),
    "latitude below -90": (lambda t: ["--site", bad_site(t, "-90.5")], r"latitude"),
    "bad start time": (lambda t: ["--start", "yesterday"], r"--start 'yesterday'"),
    "rotation out of reach": (
        lambda t: ["--min-rotation", "5000"],
        r"min_rotation_deg = 5000 is out of reach: at most .* = 3600 deg",
    ),
}


@pytest.mark.parametrize("case", list(BAD))
def test_bad_input_is_one_line_exit_2(case: str, span: list[str], tmp_path: Path) -> None:
    extra, pattern = BAD[case]
    out = tmp_path / "data.h5"
    res = run("simulate", "-q", "-n", "8", "-o", str(out), *span, *extra(tmp_path))
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert re.search(pattern, lines[0]), lines[0]
    assert not out.exists() and not (tmp_path / "data.h5.parts").exists()


@pytest.mark.parametrize("n", ["0", "-3"])
def test_non_positive_curve_count_is_one_line_exit_2(
    n: str, span: list[str], tmp_path: Path
) -> None:
    res = run("simulate", "-q", "-n", n, "-o", str(tmp_path / "d.h5"), *span)
    assert res.returncode == 2
    assert "Traceback" not in res.stderr
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr
    assert "--curves" in lines[0]


def test_existing_output_is_refused_without_overwrite(span: list[str], tmp_path: Path) -> None:
    out = tmp_path / "data.h5"
    out.write_bytes(b"precious")
    res = run("simulate", "-q", "-n", "4", "-o", str(out), *span)
    assert res.returncode == 2 and "Traceback" not in res.stderr
    assert res.stderr.strip().splitlines() == [
        f"rsolc: error: {out}: output exists; pass --overwrite to replace it"
    ]
    assert out.read_bytes() == b"precious"
    res = run("simulate", "-q", "-n", "4", "-o", str(out), "--overwrite", *span)
    assert res.returncode == 0, res.stderr
    assert read_dataset(out)["counts"].shape == (4, 1200)
