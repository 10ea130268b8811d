"""The command line: help, the main job, one-line errors with exit status 2."""

from __future__ import annotations

import json
import shutil
import subprocess
from pathlib import Path
from typing import Any

import click
import pytest

from rsolc.dataset.jobs import JobInputs
from rsolc_cli.options import json_option
from rsolc_cli.outputs import JsonCommand

from .conftest import DATA, TEST_DATA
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
        ["plot", "effect"],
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
    argv = ("demo", "--curves", "8", "--out", tmp_path / "demo")
    argv += ("--cache-dir", tmp_path / "cache", "--workers", "1")
    out = run(*argv, "--json", "-")
    assert out.returncode == 0, out.stderr
    assert "deprecated" not in out.stderr
    doc = json.loads(out.stdout)
    rows = doc["curves"]
    assert len(rows) == 8
    assert {r["label"] for r in rows} == {"accelerating", "inactive", "stabilizing", "tumbling"}
    assert {"label", "peak_snr", "median_counts", "kind"} <= set(rows[0])
    for path in doc["files"].values():
        assert Path(path).is_file()
    assert Path(doc["files"]["dataset_plot"]).suffix == ".png"
    # To a file: the table on stdout, the same summary in the file.
    target = tmp_path / "demo.json"
    again = run(*argv, "--json", target)
    assert again.returncode == 0, again.stderr
    assert "shipped model:" in again.stdout and f"wrote {target}" in again.stdout
    assert json.loads(target.read_text(encoding="utf-8")) == doc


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
    argv = ("plot", "effect", "time_offset:offset_s=0.2", "--index", "1", "-o", str(out))
    r = run(*argv, "--json", "-")
    assert r.returncode == 0, r.stderr
    report = json.loads(r.stdout)
    assert report["figure"] == str(out) and out.stat().st_size > 5000
    assert report["delta_chi2"] > 0 and report["curve"]["curve_index"] == 1
    target = tmp_path / "fx.json"
    to_file = run(*argv, "--json", str(target), "--overwrite")
    assert to_file.returncode == 0, to_file.stderr
    assert to_file.stdout.startswith(f"wrote {out} (delta chi^2 = ")
    assert to_file.stdout.rstrip().endswith(f"wrote {target}")
    assert json.loads(target.read_text(encoding="utf-8")) == report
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
    """``rsolc bench TASK`` here (``--json -``) and on a one-worker local dask cluster
    (``--json FILE``); asserts both succeed with the same rows (times aside).
    Returns the dask run (its stdout has the summary) and the local JSON."""
    from distributed import LocalCluster

    local = run("bench", task, *tiny, "--json", "-")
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
    assert f"wrote {tmp_path / 'dask.json'}" in remote.stdout
    a, b = json.loads(local.stdout), json.loads((tmp_path / "dask.json").read_text())
    drop = ("seconds",)
    assert [{k: v for k, v in r.items() if k not in drop} for r in a["rows"]] == [
        {k: v for k, v in r.items() if k not in drop} for r in b["rows"]
    ]
    return remote, a


def test_bench_fit_curve_on_a_scheduler_matches_local_and_scores_the_cnn(
    tmp_path: Path,
    shared_pass_cache: None,
) -> None:
    tiny = ("-n", "2", "--seed", "4", "--maneuver", "inactive", "--swarms", "1")
    tiny += ("--particles", "4", "--iterations", "2", "-q")
    remote, a = _bench_here_and_on_dask(tmp_path, "fit-curve", tiny)
    assert all(r["cnn_class"] in a["class_order"] for r in a["rows"])
    assert sum(map(sum, a["cnn_confusion"])) == 2
    assert "shipped CNN on the same curves" in remote.stdout
    bad = run("bench", "fit-curve", *tiny, "--scheduler", "nowhere")
    assert bad.returncode == 2 and "tcp://HOST:PORT" in bad.stderr


def test_bench_diagnose_on_a_scheduler_matches_local(
    tmp_path: Path,
    shared_pass_cache: None,
) -> None:
    tiny = ("-n", "2", "--seed", "4", "-q")
    remote, a = _bench_here_and_on_dask(
        tmp_path, "diagnose", tiny, "--plot", str(tmp_path / "d.png")
    )
    assert [r["case"] for r in a["rows"]] == ["earth_shadow", "earthshine"]
    assert "false alarms on none" not in remote.stdout  # no "none" case among two
    assert "earth_shadow" in remote.stdout and (tmp_path / "d.png").stat().st_size > 10_000


# --------------------------------------------------------------------------- --json PATH|-

DEPRECATED = "rsolc: warning: --json without a value is deprecated; use --json -"
MESH = DATA / "meshes" / "range_a_1p5u.obj"
SAMPLES = DATA / "samples"
#: The smallest search fit-curve and diagnose take.
TINY_SEARCH = ("--swarms", "1", "--particles", "4", "--iterations", "2")


def _legacy_commands() -> tuple[click.Command, click.Command]:
    """A command with one argument and one with any number, both with the old flag."""

    @click.command(cls=JsonCommand)
    @click.argument("mesh")
    @click.option("-m", "--materials", default=None)
    @click.option("-q", "--quiet", is_flag=True)
    @json_option(legacy_flag=True)
    def one(**params: Any) -> None:
        """One argument."""

    @click.command(cls=JsonCommand)
    @click.argument("files", nargs=-1, required=True)
    @click.option("-m", "--model", default=None)
    @json_option(legacy_flag=True)
    def many(**params: Any) -> None:
        """Any number."""

    return one, many


def _parsed(cmd: click.Command, *args: str) -> dict[str, Any]:
    with cmd.make_context("rsolc x", list(args)) as ctx:
        return dict(ctx.params)


@pytest.mark.parametrize(
    ("args", "mesh", "target", "warned"),
    [
        (["m.obj", "--json", "out.json"], "m.obj", "out.json", False),
        (["--json", "out.json", "m.obj"], "m.obj", "out.json", False),
        (["m.obj", "--json", "-"], "m.obj", "-", False),
        (["m.obj", "--json"], "m.obj", "-", True),
        (["m.obj", "--json", "-q"], "m.obj", "-", True),
        (["--json", "--", "m.obj"], "m.obj", "-", True),
        # The old flag before the argument: the word is the argument it needs.
        (["--json", "m.obj"], "m.obj", "-", True),
        (["--json", "m.obj", "-q"], "m.obj", "-", True),
        (["-m", "t.toml", "--json", "m.obj"], "m.obj", "-", True),
        (["-mt.toml", "--json", "m.obj"], "m.obj", "-", True),
        (["--json=out.json", "m.obj"], "m.obj", "out.json", False),
        (["--json", "-", "--json", "m.obj"], "m.obj", "-", True),
    ],
)
def test_legacy_json_with_one_argument(
    args: list[str], mesh: str, target: str, warned: bool, capsys: pytest.CaptureFixture[str]
) -> None:
    one, _ = _legacy_commands()
    params = _parsed(one, *args)
    assert (params["mesh"], params["json_out"]) == (mesh, target)
    assert (DEPRECATED in capsys.readouterr().err) == warned


def test_legacy_json_with_any_number_of_files(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.chdir(tmp_path)
    for name in ("a.ecsv", "b.csv", "old.json"):
        (tmp_path / name).write_text("x", encoding="utf-8")
    _, many = _legacy_commands()
    cases = [
        # An existing file after --json is an input, as on the old command line ...
        (["--json", "a.ecsv", "b.csv"], ("a.ecsv", "b.csv"), "-", True),
        (["b.csv", "--json", "a.ecsv"], ("b.csv", "a.ecsv"), "-", True),
        (["--json", "old.json", "b.csv"], ("old.json", "b.csv"), "-", True),
        (["-m", "b.csv", "--json", "a.ecsv"], ("a.ecsv",), "-", True),
        # ... a new one is the output; --json= always is.
        (["--json", "new.json", "a.ecsv"], ("a.ecsv",), "new.json", False),
        (["--json=old.json", "a.ecsv"], ("a.ecsv",), "old.json", False),
        (["a.ecsv", "--json", "-"], ("a.ecsv",), "-", False),
    ]
    for args, files, target, warned in cases:
        params = _parsed(many, *args)
        assert (params["files"], params["json_out"]) == (files, target), args
        assert (DEPRECATED in capsys.readouterr().err) == warned, args


def test_json_is_a_path_or_dash_in_the_commands_that_always_took_a_path() -> None:
    for cmd in (["fit-curve", "x.ecsv"], ["diagnose", "x.ecsv"], ["bench", "fit-curve"]):
        bare = run(*cmd, "--json")
        assert bare.returncode == 2 and "'--json' requires an argument" in bare.stderr


def test_mesh_info_json_to_stdout_a_file_and_the_old_flag(tmp_path: Path) -> None:
    new = run("mesh-info", MESH, "--json", "-")
    assert new.returncode == 0 and new.stderr == "", new.stderr
    doc = json.loads(new.stdout)
    assert doc["facets"] > 0 and doc["mesh"] == str(MESH)
    for old in (("mesh-info", MESH, "--json"), ("mesh-info", "--json", MESH)):
        res = run(*old)
        assert res.returncode == 0 and res.stderr == DEPRECATED + "\n", res.stderr
        assert res.stdout == new.stdout
    target = tmp_path / "mesh.json"
    to_file = run("mesh-info", MESH, "--json", target)
    assert to_file.returncode == 0, to_file.stderr
    assert "facets" in to_file.stdout and to_file.stdout.endswith(f"wrote {target}\n")
    assert json.loads(target.read_text(encoding="utf-8")) == doc
    again = run("mesh-info", MESH, "--json", target)
    assert again.returncode == 2 and "--overwrite" in again.stderr
    assert run("mesh-info", MESH, "--json", target, "--overwrite").returncode == 0


def test_classify_json_never_takes_an_input_for_its_output(tmp_path: Path) -> None:
    a, b = tmp_path / "a.ecsv", tmp_path / "b.csv"
    shutil.copy(SAMPLES / "sample_0.ecsv", a)
    shutil.copy(SAMPLES / "sample_1.csv", b)
    before = {p: p.read_bytes() for p in (a, b)}
    new = run("classify", a, b, "--json", "-")
    assert new.returncode == 0 and new.stderr == "", new.stderr
    rows = json.loads(new.stdout)
    assert [r["file"] for r in rows] == [str(a), str(b)]
    # The old command line: --json then the files; both classified, none written.
    old = run("classify", "--json", a, b)
    assert old.returncode == 0 and old.stderr == DEPRECATED + "\n", old.stderr
    assert old.stdout == new.stdout
    later = run("classify", b, "--json", a)
    assert later.returncode == 0 and [r["file"] for r in json.loads(later.stdout)] == [
        str(b),
        str(a),
    ]
    for argv in ((f"--json={a}", a, b), (a, b, f"--json={b}", "--overwrite")):
        refused = run("classify", *argv)
        assert refused.returncode == 2 and "also an input" in refused.stderr, refused.stderr
    assert {p: p.read_bytes() for p in (a, b)} == before
    target = tmp_path / "rows.json"
    to_file = run("classify", a, b, "--json", target)
    assert to_file.returncode == 0, to_file.stderr
    assert "class" in to_file.stdout and to_file.stdout.endswith(f"wrote {target}\n")
    assert json.loads(target.read_text(encoding="utf-8")) == rows


def test_fit_curve_json_to_stdout_or_a_file(tmp_path: Path) -> None:
    rec = SAMPLES / "sample_0.ecsv"
    argv = ("fit-curve", rec, "--maneuver", "tumbling", *TINY_SEARCH)
    new = run(*argv, "--json", "-", "-o", tmp_path / "fitted.ecsv")
    assert new.returncode == 0, new.stderr
    doc = json.loads(new.stdout)  # the document alone: no summary, no "wrote"
    assert doc["class"] == "tumbling" and (tmp_path / "fitted.ecsv").is_file()
    target = tmp_path / "fit.json"
    to_file = run(*argv, "--json", target)
    assert to_file.returncode == 0, to_file.stderr
    assert to_file.stdout.startswith("tumbling (tumbling): omega0 = ")
    assert to_file.stdout.endswith(f"wrote {target}\n")
    again = json.loads(target.read_text(encoding="utf-8"))
    assert {k: v for k, v in again.items() if k != "elapsed_s"} == {
        k: v for k, v in doc.items() if k != "elapsed_s"
    }
    own = run(*argv, "--json", rec, "--overwrite")
    assert own.returncode == 2 and "also an input" in own.stderr


def test_diagnose_json_to_stdout(tmp_path: Path) -> None:
    # (--json FILE: tests/python/test_diagnose.py.)
    rec = SAMPLES / "sample_0.ecsv"
    res = run("diagnose", rec, "--attitude", "metadata", "-q", "--json", "-")
    assert res.returncode == 0, res.stderr
    report = json.loads(res.stdout)
    assert report["attitude"] == "metadata" and "chi2_dof_after" in report
