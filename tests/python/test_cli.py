"""The command line: help, the main job, one-line errors with exit status 2."""

from __future__ import annotations

import json
import subprocess
from pathlib import Path
from typing import Any

import pytest

from rsolc.dataset.jobs import JobInputs

from .conftest import TEST_DATA
from .harness import run
from .test_simulate import job  # noqa: F401 - session fixture


@pytest.mark.parametrize(
    "cmd",
    [
        [],
        ["demo"],
        ["mesh-info"],
        ["simulate"],
        ["fit-brdf"],
        ["train"],
        ["evaluate"],
        ["classify"],
        ["export-curve"],
        ["export-model"],
        ["plot"],
        ["plot", "brdf"],
        ["plot", "curve"],
        ["plot", "dataset"],
        ["fit-curve"],
        ["diagnose"],
        ["bench"],
        ["bench", "fit-curve"],
        ["bench", "diagnose"],
    ],
)
def test_every_command_has_help_with_an_example(cmd: list[str]) -> None:
    out = run(*cmd, "--help")
    assert out.returncode == 0
    assert "Example" in out.stdout


def test_demo_json(tmp_path: Path) -> None:
    # The main job end to end on a small set (the pass search is cached in tmp_path).
    out = run(
        "demo",
        "--curves",
        "8",
        "--json",
        "--out",
        str(tmp_path / "demo"),
        "--cache-dir",
        str(tmp_path / "cache"),
        "--workers",
        "1",
    )
    assert out.returncode == 0, out.stderr
    doc = json.loads(out.stdout)
    rows = doc["curves"]
    assert len(rows) == 8
    assert {r["label"] for r in rows} == {"accelerating", "inactive", "stabilizing", "tumbling"}
    assert {"label", "peak_snr", "median_counts", "kind"} <= set(rows[0])
    for path in doc["files"].values():
        assert Path(path).is_file()
    assert Path(doc["files"]["dataset_plot"]).suffix == ".png"


def test_unknown_material_is_one_line_exit_2() -> None:
    out = run("mesh-info", str(TEST_DATA / "unknown_material.obj"))
    assert out.returncode == 2
    lines = out.stderr.strip().splitlines()
    assert len(lines) == 1
    assert "'kapton'" in lines[0] and "known:" in lines[0]
    assert "Traceback" not in out.stderr


def test_bad_profile_is_one_line_exit_2(tmp_path: Path) -> None:
    bad = tmp_path / "m.toml"
    bad.write_text("[materials.x]\nn = -1\n", encoding="utf-8")
    out = run("mesh-info", str(TEST_DATA / "two_materials.obj"), "--materials", str(bad))
    assert out.returncode == 2
    assert out.stderr.count("\n") == 1
    assert "materials.x" in out.stderr


def test_bad_option_value_exits_2() -> None:
    out = run("demo", "--curves", "0")
    assert out.returncode == 2
    assert "Traceback" not in out.stderr


@pytest.fixture
def shared_pass_cache(job: JobInputs, monkeypatch: pytest.MonkeyPatch) -> None:  # noqa: F811
    """Commands run here find the session's pass catalogue in their cache."""
    monkeypatch.setenv("RSOLC_CACHE_DIR", str(Path(job.passes).parent))


def test_plot_effect_writes_the_figure_and_reports_delta_chi2(
    tmp_path: Path,
    shared_pass_cache: None,
) -> None:
    out = tmp_path / "fx.png"
    r = run("plot", "effect", "time_offset:offset_s=0.2", "--index", "1", "-o", str(out), "--json")
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["figure"] == str(out) and out.stat().st_size > 5000
    assert report["delta_chi2"] > 0 and report["curve"]["curve_index"] == 1
    again = run("plot", "effect", "time_offset", "-o", str(out))
    assert again.returncode == 2 and "--overwrite" in again.stderr
    bad = run("plot", "effect", "earthshine:albedo=3", "-o", str(tmp_path / "x.png"))
    assert bad.returncode == 2 and "albedo" in bad.stderr and "Traceback" not in bad.stderr


def test_an_effect_that_does_not_apply_is_refused_before_any_work(
    tmp_path: Path,
    shared_pass_cache: None,
) -> None:
    sheet = tmp_path / "sheet.obj"
    sheet.write_text(
        "v 0 0 0\nv 0.1 0 0\nv 0.1 0.1 0\nv 0 0.1 0\nusemtl aluminum\nf 1 2 3\nf 1 3 4\n",
        encoding="ascii",
    )
    out = tmp_path / "d.h5"
    r = run(
        "simulate",
        "-n",
        "4",
        "-o",
        str(out),
        "--mesh",
        str(sheet),
        "--physics",
        "self_shadowing",
        "-q",
    )
    assert r.returncode == 2, r.stderr
    assert r.stderr.count("\n") == 1 and "needs a closed surface" in r.stderr
    assert not out.exists() and not Path(f"{out}.parts").exists()


def _bench_here_and_on_dask(
    tmp_path: Path, task: str, tiny: tuple[str, ...], *remote_extra: str
) -> tuple[subprocess.CompletedProcess[str], dict[str, Any]]:
    """``rsolc bench TASK`` here and on a one-worker local dask cluster; asserts
    both succeed with the same rows (times aside). Returns the local run and
    its JSON."""
    from distributed import LocalCluster

    local = run("bench", task, *tiny, "--json", str(tmp_path / "local.json"))
    assert local.returncode == 0, local.stderr
    with LocalCluster(
        host="127.0.0.1", n_workers=1, threads_per_worker=1, processes=True, dashboard_address=None
    ) as cluster:
        remote = run(
            "bench",
            task,
            *tiny,
            "--scheduler",
            cluster.scheduler_address,
            "--json",
            str(tmp_path / "dask.json"),
            *remote_extra,
        )
    assert remote.returncode == 0, remote.stderr
    a, b = (json.loads((tmp_path / f).read_text()) for f in ("local.json", "dask.json"))
    drop = ("seconds",)
    assert [{k: v for k, v in r.items() if k not in drop} for r in a["rows"]] == [
        {k: v for k, v in r.items() if k not in drop} for r in b["rows"]
    ]
    return local, a


def test_bench_fit_curve_on_a_scheduler_matches_local_and_scores_the_cnn(
    tmp_path: Path,
    shared_pass_cache: None,
) -> None:
    tiny = ("-n", "2", "--seed", "4", "--maneuver", "inactive", "--swarms", "1")
    tiny += ("--particles", "4", "--iterations", "2", "-q")
    local, a = _bench_here_and_on_dask(tmp_path, "fit-curve", tiny)
    assert all(r["cnn_class"] in a["class_order"] for r in a["rows"])
    assert sum(map(sum, a["cnn_confusion"])) == 2
    assert "shipped CNN on the same curves" in local.stdout
    bad = run("bench", "fit-curve", *tiny, "--scheduler", "nowhere")
    assert bad.returncode == 2 and "tcp://HOST:PORT" in bad.stderr


def test_bench_diagnose_on_a_scheduler_matches_local(
    tmp_path: Path,
    shared_pass_cache: None,
) -> None:
    tiny = ("-n", "2", "--seed", "4", "-q")
    local, a = _bench_here_and_on_dask(
        tmp_path, "diagnose", tiny, "--plot", str(tmp_path / "d.png")
    )
    assert [r["case"] for r in a["rows"]] == ["earth_shadow", "earthshine"]
    assert "false alarms on none" not in local.stdout  # no "none" case among two
    assert "earth_shadow" in local.stdout and (tmp_path / "d.png").stat().st_size > 10_000
