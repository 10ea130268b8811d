"""A command's inputs are never its outputs, and the files a recording's metadata
names are read like inputs (issue 24, part B).

* Every (command, input, output option) pair with ``--overwrite``: refused
  before any work (one line, exit 2, "also an input"), the input byte-identical
  and nothing written, for the input itself, a symbolic link to it and a hard
  link to it; the inputs are the arguments and option files, the files a
  recording's metadata or a dataset names, and the shipped files and models a
  command falls back on. The matrix runs in process (``rsolc_cli.main.main``).
* The files a recording's metadata names, through the real CLI (a subprocess):
  a FIFO (no hang), a 300 MB sparse file (under a 1 GiB memory cap), an
  unreadable file, a directory, a changed checksum, a gone mesh: one line
  naming the recording, the key and the path, or, where the recording carries
  a copy, a warning naming what was used instead; messages name the user's
  files, never a temporary copy; ``--norad`` absent from ``--tle``.
"""

from __future__ import annotations

import copy
import hashlib
import json
import os
import shutil
import stat
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import h5py
import pytest

from rsolc.geometry.tle import tle_checksum
from rsolc.paths import data_path
from rsolc.recordings import Recording, read_recording, write_recording
from rsolc_cli.outputs import shipped_data, shipped_models

from .harness import MATERIAL, Result, call, one_line
from .harness import run as harness_run

IS_ROOT = os.geteuid() == 0
SAMPLE = "samples/sample_0.ecsv"
#: The fit's search, kept tiny (every case here is refused before it).
TINY = ("--swarms", "1", "--particles", "4", "--iterations", "2")


# --------------------------------------------------------------------------- harness


def run(*args: str | Path, memory_bytes: int | None = None) -> Result:
    """``rsolc ARGS`` as the user runs it (a subprocess, 60 s at most)."""
    done = harness_run(*args, timeout=60, memory_bytes=memory_bytes)
    return Result(done.returncode, done.stdout, done.stderr)


def digest(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def contents(root: Path) -> dict[str, tuple[int, str]]:
    """Every entry under ``root``, not followed: its type and, for a file, its SHA-256."""
    out: dict[str, tuple[int, str]] = {}
    for p in sorted(root.rglob("*")):
        st = p.lstat()
        data = digest(p) if stat.S_ISREG(st.st_mode) else os.readlink(p) if p.is_symlink() else ""
        out[str(p.relative_to(root))] = (stat.S_IFMT(st.st_mode), data)
    return out


# --------------------------------------------------------------------------- the inputs

#: The files of the input folder: name -> the shipped file it copies.
COPIES = {
    "site.toml": "site_atlanta.toml",
    "telescope.toml": "telescope.toml",
    "materials.toml": "materials.toml",
    "sat.obj": "meshes/range_a_1p5u.obj",
    "range_a_1p5u.mtl": "meshes/range_a_1p5u.mtl",  # the OBJ's material library
    "sat.tle": "tle/cryosat2_2010_2022.tle",
    # What the recording's metadata names (distinct from the option files).
    "meta_site.toml": "site_atlanta.toml",
    "meta_telescope.toml": "telescope.toml",
    "meta_materials.toml": "materials.toml",
    "meta_sat.obj": "meshes/range_a_1p5u.obj",
    "meta_sat.tle": "tle/cryosat2_2010_2022.tle",
}


def entry(path: Path, *, text: bool = False) -> dict[str, Any]:
    """A metadata entry naming ``path`` as rsolc writes it (its text too: ``text``)."""
    out: dict[str, Any] = {"path": str(path), "sha256": digest(path)}
    if text:
        out["toml"] = path.read_text(encoding="utf-8").splitlines()
    return out


@pytest.fixture(scope="module")
def sample() -> Recording:
    return read_recording(data_path(SAMPLE))


def write_rec(path: Path, sample: Recording, **changes: Any) -> Path:
    """The sample recording with metadata entries replaced (None: removed)."""
    meta = copy.deepcopy(sample.meta)
    for key, value in changes.items():
        if value is None:
            meta.pop(key, None)
        else:
            meta[key] = value
    return write_recording(path, sample.columns(), meta)


def named_by(w: Path) -> dict[str, Any]:
    """Metadata entries naming the input folder's meta_* files, checksums right."""
    return {
        "site": entry(w / "meta_site.toml", text=True),
        "telescope": entry(w / "meta_telescope.toml", text=True),
        "materials": entry(w / "meta_materials.toml", text=True),
        "mesh": entry(w / "meta_sat.obj"),
        "tle_file": entry(w / "meta_sat.tle"),
        "passes": entry(w / "meta_passes.h5"),
    }


@pytest.fixture(scope="module")
def inputs(tmp_path_factory: pytest.TempPathFactory, sample: Recording) -> Path:
    """Every input the commands read, in one folder; rec.ecsv's metadata names
    the meta_* files, data.h5's attributes name dataset.tle."""
    w = tmp_path_factory.mktemp("inputs")
    for name, shipped in COPIES.items():
        shutil.copy(data_path(shipped), w / name)
    (w / "meta_passes.h5").write_bytes(b"a pass catalogue")
    shutil.copy(data_path("brdf", "synthetic_aluminum.csv"), w / "meas.csv")
    (w / "material.json").write_text(json.dumps(MATERIAL), encoding="utf-8")
    for name in ("model.keras", "model.keras.json", "model.keras.npz"):
        (w / name).write_bytes(b"input " + name.encode())
    lines = data_path("tle", "cryosat2_2010_2022.tle").read_text(encoding="ascii").splitlines()
    (w / "dataset.tle").write_text("\n".join(lines[:2]) + "\n", encoding="ascii")
    with h5py.File(w / "data.h5", "w") as f:
        f.attrs["inputs"] = json.dumps({"tle": str(w / "dataset.tle")})
    write_rec(w / "rec.ecsv", sample, **named_by(w))
    return w


# --------------------------------------------------------------------------- the matrix


@dataclass(frozen=True)
class Command:
    """A command: its arguments (the input folder), the inputs in that folder it
    reads, and its output options with the suffix an output of each takes."""

    name: str
    argv: Callable[[Path], list[str | Path]]
    inputs: tuple[str, ...]
    outputs: tuple[tuple[str, str], ...]


def words(template: str) -> Callable[[Path], list[str | Path]]:
    """Arguments from a template, ``{w}`` the input folder (whose path has no spaces)."""
    return lambda w: list(template.format(w=w).split())


#: The option files fit-curve, diagnose and simulate are given.
MODEL_OPTIONS = (
    " --tle {w}/sat.tle --site {w}/site.toml --telescope {w}/telescope.toml"
    " --mesh {w}/sat.obj --materials {w}/materials.toml"
)
SEARCH = " " + " ".join(TINY)

RECORDING_INPUTS = (
    "rec.ecsv",
    "sat.tle",
    "site.toml",
    "telescope.toml",
    "sat.obj",
    "materials.toml",
    # The recording's metadata names these (read or not: an option wins).
    "meta_site.toml",
    "meta_telescope.toml",
    "meta_materials.toml",
    "meta_sat.obj",
    "meta_sat.tle",
    "meta_passes.h5",
)
JSON, PLOT, ECSV = ("--json", ".json"), ("--plot", ".png"), ("-o", ".ecsv")

COMMANDS = (
    Command(
        "fit-curve",
        words("fit-curve {w}/rec.ecsv" + MODEL_OPTIONS + SEARCH),
        RECORDING_INPUTS,
        (JSON, ECSV, PLOT),
    ),
    Command(
        "diagnose",
        words("diagnose {w}/rec.ecsv" + MODEL_OPTIONS + SEARCH),
        RECORDING_INPUTS,
        (JSON, PLOT),
    ),
    Command(
        "simulate",
        words("simulate -n 4 -q" + MODEL_OPTIONS),
        ("sat.tle", "site.toml", "telescope.toml", "sat.obj", "materials.toml"),
        (("-o", ".h5"),),
    ),
    # The dataset, and the TLE file its attributes name.
    Command("export-curve", words("export-curve {w}/data.h5"), ("data.h5", "dataset.tle"), (ECSV,)),
    Command(
        "fit-brdf",
        words("fit-brdf {w}/meas.csv --runs 2 --particles 20 -q"),
        ("meas.csv",),
        (("-o", ".json"), JSON, ("--runs-plot", ".png")),
    ),
    Command("train", words("train {w}/data.h5"), ("data.h5",), (("-o", ".keras"),)),
    Command(
        "evaluate",
        words("evaluate {w}/model.keras {w}/data.h5"),
        ("model.keras", "model.keras.json", "model.keras.npz", "data.h5"),
        (("-o", ".json"), JSON),
    ),
    Command(
        "classify",
        words("classify {w}/rec.ecsv --model {w}/model.keras"),
        ("rec.ecsv", "model.keras", "model.keras.json", "model.keras.npz"),
        (("--json=", ".json"),),
    ),
    Command(
        "plot brdf",
        words("plot brdf {w}/material.json --theta-i 10 --data {w}/meas.csv"),
        ("material.json", "meas.csv"),
        (("-o", ".png"),),
    ),
    Command("plot curve", words("plot curve {w}/rec.ecsv"), ("rec.ecsv",), (("-o", ".png"),)),
    Command("plot dataset", words("plot dataset {w}/data.h5"), ("data.h5",), (("-o", ".png"),)),
    Command(
        "mesh-info",
        words("mesh-info {w}/sat.obj -m {w}/materials.toml"),
        ("sat.obj", "materials.toml"),
        (JSON,),
    ),
    Command(
        "bench diagnose",
        words("bench diagnose -n 1 -q --mesh {w}/sat.obj --materials {w}/materials.toml"),
        ("sat.obj", "materials.toml"),
        (JSON, PLOT),
    ),
)

PAIRS = [
    pytest.param(c, name, option, suffix, id=f"{c.name}:{option}:{name}")
    for c in COMMANDS
    for name in c.inputs
    for option, suffix in c.outputs
]

VARIANTS = ("itself", "symlink", "hardlink")


def output_for(source: Path, variant: str, folder: Path, suffix: str) -> Path:
    """The output given for ``source``: the path itself, or a link to it in ``folder``."""
    if variant == "itself":
        return source
    alias = folder / f"alias{suffix}"
    if variant == "symlink":
        alias.symlink_to(source)
    else:
        try:
            os.link(source, alias)
        except OSError as exc:  # another file system
            pytest.skip(f"cannot hard-link {source} here ({exc.strerror})")
    return alias


def with_output(argv: list[str | Path], option: str, out: Path) -> list[str | Path]:
    given: list[str | Path] = [f"{option}{out}"] if option.endswith("=") else [option, out]
    return [*argv, *given, "--overwrite"]


@pytest.mark.parametrize("variant", VARIANTS)
@pytest.mark.parametrize(("command", "name", "option", "suffix"), PAIRS)
def test_no_input_is_ever_an_output(
    command: Command,
    name: str,
    option: str,
    suffix: str,
    variant: str,
    inputs: Path,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    source = inputs / name
    out = output_for(source, variant, tmp_path, suffix)
    before, here = contents(inputs), contents(tmp_path)
    line = one_line(call(capsys, *with_output(command.argv(inputs), option, out)), "also an input")
    assert str(out) in line
    assert contents(inputs) == before and contents(tmp_path) == here


@pytest.mark.parametrize("variant", VARIANTS[1:])
@pytest.mark.parametrize("kind", ["gone", "itself"])
def test_export_model_never_writes_over_its_model(
    kind: str, variant: str, inputs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # MODEL.keras.npz is derived from MODEL and always replaced: not when it is
    # a link to MODEL or its .json.
    model = tmp_path / "m.keras"
    model.write_bytes(b"a model")
    (tmp_path / "m.keras.json").write_bytes(b"{}")
    target = model if kind == "itself" else tmp_path / "m.keras.json"
    weights = tmp_path / "m.keras.npz"
    if variant == "symlink":
        weights.symlink_to(target)
    else:
        os.link(target, weights)
    before = contents(tmp_path)
    one_line(call(capsys, "export-model", model), "also an input")
    assert contents(tmp_path) == before


# --------------------------------------------------------------------------- shipped files


@dataclass(frozen=True)
class Shipped:
    """A command that reads the shipped files (and, ``models``, the shipped
    classifiers) when given none: its arguments (a scratch folder) and outputs."""

    name: str
    argv: Callable[[Path], list[str | Path]]
    outputs: tuple[tuple[str, str], ...]
    models: bool = False


SHIPPED = (
    Shipped("demo", words("demo --out {w}/demo"), (JSON,), models=True),
    Shipped("plot effect", words("plot effect earthshine"), (("-o", ".png"), JSON)),
    Shipped("bench fit-curve", words("bench fit-curve -n 1 -q"), (JSON, PLOT), models=True),
    Shipped("bench diagnose", words("bench diagnose -n 1 -q"), (JSON, PLOT)),
    Shipped("simulate", words("simulate -n 4 -q"), (("-o", ".h5"),)),
    Shipped("mesh-info", words(f"mesh-info {data_path('meshes', 'range_a_1p5u.obj')}"), (JSON,)),
)


def _shipped_pairs() -> Iterator[Any]:
    for command in SHIPPED:
        files = (*shipped_data(), *(shipped_models() if command.models else ()))
        for option, suffix in command.outputs:
            for k, source in enumerate(files):
                # Symbolic links to each; a hard link to the first (a hard link
                # to a file of another file system cannot be made).
                for variant in VARIANTS[1:] if k == 0 else VARIANTS[1:2]:
                    name = f"{command.name}:{option}:{source.name}:{variant}"
                    yield pytest.param(command.argv, option, suffix, source, variant, id=name)


@pytest.mark.parametrize(("argv", "option", "suffix", "source", "variant"), list(_shipped_pairs()))
def test_no_shipped_file_is_ever_an_output(
    argv: Callable[[Path], list[str | Path]],
    option: str,
    suffix: str,
    source: Path,
    variant: str,
    tmp_path: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    # Only links to the shipped files are given: a check that failed would
    # replace the link, never the file.
    out = output_for(source, variant, tmp_path, suffix)
    before, here = digest(source), contents(tmp_path)
    line = one_line(call(capsys, *with_output(argv(tmp_path), option, out)), "also an input")
    assert str(out) in line
    assert digest(source) == before and contents(tmp_path) == here


def test_demo_never_replaces_a_shipped_file_from_its_folder(
    tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = tmp_path / "demo"
    out.mkdir()
    (out / "demo.h5").symlink_to(data_path("tle", "cryosat2_2010_2022.tle"))
    before = contents(tmp_path)
    one_line(call(capsys, "demo", "--out", out), "demo.h5", "also an input")
    assert contents(tmp_path) == before


def test_fit_curve_never_writes_over_its_shipped_fallbacks(
    inputs: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    # A recording that names no telescope, materials or mesh reads the shipped ones.
    rec = write_rec(
        tmp_path / "r.ecsv",
        read_recording(inputs / "rec.ecsv"),
        telescope=None,
        materials=None,
        mesh=None,
    )
    for source in shipped_data():
        out = output_for(source, "symlink", tmp_path, ".json")
        one_line(call(capsys, "fit-curve", rec, "--json", out, "--overwrite"), "also an input")
        out.unlink()


def test_a_file_the_recording_names_is_protected_when_gone(
    inputs: Path, tmp_path: Path, sample: Recording, capsys: pytest.CaptureFixture[str]
) -> None:
    gone = tmp_path / "gone_site.toml"
    rec = write_rec(
        tmp_path / "r.ecsv", sample, **{**named_by(inputs), "site": {"path": str(gone)}}
    )
    dangling = tmp_path / "fit.json"
    dangling.symlink_to(gone)
    for out in (gone, dangling):
        line = one_line(
            call(capsys, "fit-curve", rec, "--json", out, "--overwrite"), "also an input"
        )
        assert f"meta.site.path {gone}" in line
    assert not gone.exists()


# --------------------------------------------------------------------------- metadata


@pytest.fixture
def bad_telescope(tmp_path: Path) -> Path:
    """A telescope that stops the run after the files the metadata names are read
    (the telescope profile is loaded after them): a warning case stays quick."""
    p = tmp_path / "stop.toml"
    p.write_text("[elsewhere]\n", encoding="utf-8")
    return p


def refused(rec: Path, *extra: str | Path, memory_bytes: int | None = None) -> Result:
    return run("fit-curve", rec, *extra, *TINY, memory_bytes=memory_bytes)


def named(inputs: Path, key: str, value: Any) -> dict[str, Any]:
    return {**named_by(inputs), key: value}


def test_metadata_naming_a_fifo_is_refused_without_opening_it(
    inputs: Path, tmp_path: Path, sample: Recording
) -> None:
    fifo = tmp_path / "pipe.toml"
    os.mkfifo(fifo)
    for key in ("site", "mesh"):
        rec = write_rec(
            tmp_path / f"{key}.ecsv",
            sample,
            **named(inputs, key, {"path": str(fifo), "sha256": "0" * 64}),
        )
        one_line(refused(rec), rec, f"meta.{key}.path {fifo}", "not a regular file", f"--{key}")


@pytest.mark.parametrize("key", ["site", "telescope", "materials", "mesh"])
def test_metadata_naming_a_huge_file_is_refused_before_reading(
    key: str, inputs: Path, tmp_path: Path, sample: Recording
) -> None:
    big = tmp_path / "big.bin"
    with big.open("wb") as fh:
        fh.truncate(300 * 10**6)  # sparse: no disk used
    rec = write_rec(
        tmp_path / "r.ecsv", sample, **named(inputs, key, {"path": str(big), "sha256": "0" * 64})
    )
    line = one_line(refused(rec, memory_bytes=1 << 30), rec, f"meta.{key}.path {big}")
    assert "too large" in line and "the limit is" in line


def test_metadata_naming_an_unreadable_file(
    inputs: Path, tmp_path: Path, sample: Recording
) -> None:
    targets = [Path("/etc/shadow")] if Path("/etc/shadow").exists() else []
    if not IS_ROOT:  # root reads any file: there only the checksum tells
        locked = tmp_path / "locked.toml"
        shutil.copy(inputs / "site.toml", locked)
        locked.chmod(0)
        targets.append(locked)
    if not targets:
        pytest.skip("no unreadable file here")
    for target in targets:
        rec = write_rec(
            tmp_path / "r.ecsv",
            sample,
            **named(inputs, "site", {"path": str(target), "sha256": "0" * 64}),
        )
        one_line(refused(rec), rec, f"meta.site.path {target}", "--site")


def test_metadata_naming_a_directory(inputs: Path, tmp_path: Path, sample: Recording) -> None:
    rec = write_rec(
        tmp_path / "r.ecsv",
        sample,
        **named(inputs, "telescope", {"path": str(tmp_path), "sha256": "0" * 64}),
    )
    one_line(refused(rec), rec, f"meta.telescope.path {tmp_path}", "not a regular file")


def test_a_changed_file_is_an_error_or_its_embedded_copy_with_a_warning(
    inputs: Path, tmp_path: Path, sample: Recording, bad_telescope: Path
) -> None:
    site = tmp_path / "site.toml"  # not the shipped file: no shipped stand-in
    site.write_text(inputs.joinpath("site.toml").read_text(encoding="utf-8") + "# mine\n")
    recorded = entry(site, text=True)
    with site.open("a", encoding="utf-8") as fh:
        fh.write("# edited since\n")
    # Without its text the recording cannot have it.
    plain = {k: v for k, v in recorded.items() if k != "toml"}
    rec = write_rec(tmp_path / "plain.ecsv", sample, **named(inputs, "site", plain))
    one_line(refused(rec), rec, f"meta.site.path {site} has changed", "--site")
    # With it, the copy is used and the warning says so.
    rec = write_rec(tmp_path / "copy.ecsv", sample, **named(inputs, "site", recorded))
    res = refused(rec, "--telescope", bad_telescope)
    warning, error = res.stderr.strip().splitlines()
    assert warning == (
        f"rsolc: warning: {rec}: meta.site.path {site} has changed (its SHA-256 is not the "
        "recorded meta.site.sha256); using the copy embedded in the recording"
    )
    assert error.startswith(f"rsolc: error: {bad_telescope}")  # the run went on


def test_a_gone_profile_warns_that_its_embedded_copy_is_used(
    inputs: Path, tmp_path: Path, sample: Recording, bad_telescope: Path
) -> None:
    gone = tmp_path / "gone.toml"
    recorded = {**entry(inputs / "materials.toml", text=True), "path": str(gone)}
    rec = write_rec(tmp_path / "r.ecsv", sample, **named(inputs, "materials", recorded))
    res = refused(rec, "--telescope", bad_telescope)
    assert res.status == 2 and "Traceback" not in res.stderr
    assert res.stderr.splitlines()[0] == (
        f"rsolc: warning: {rec}: meta.materials.path {gone} is gone; "
        "using the copy embedded in the recording"
    )


def test_a_gone_mesh_is_an_error_unless_mesh_is_given(
    inputs: Path, tmp_path: Path, sample: Recording, bad_telescope: Path
) -> None:
    gone = tmp_path / "gone.obj"
    rec = write_rec(
        tmp_path / "r.ecsv",
        sample,
        **named(inputs, "mesh", {"path": str(gone), "sha256": "0" * 64}),
    )
    one_line(refused(rec), rec, f"meta.mesh.path {gone} is gone", "pass --mesh")
    # Given --mesh, the run goes on (to the telescope, loaded next).
    one_line(
        refused(rec, "--mesh", inputs / "sat.obj", "--telescope", bad_telescope), bad_telescope
    )


def test_a_gone_mesh_with_the_shipped_checksum_is_the_shipped_one_with_a_warning(
    inputs: Path, tmp_path: Path, sample: Recording, bad_telescope: Path
) -> None:
    gone = tmp_path / "gone.obj"
    shipped = data_path("meshes", "range_a_1p5u.obj")
    rec = write_rec(
        tmp_path / "r.ecsv",
        sample,
        **named(inputs, "mesh", {"path": str(gone), "sha256": digest(shipped)}),
    )
    res = refused(rec, "--telescope", bad_telescope)
    warning, error = res.stderr.strip().splitlines()
    assert warning.startswith(f"rsolc: warning: {rec}: meta.mesh.path {gone} is gone; ")
    assert f"using the shipped {shipped}" in warning
    assert error.startswith(f"rsolc: error: {bad_telescope}")


# --------------------------------------------------------------------------- messages


def test_a_bad_embedded_tle_names_the_recording_and_the_key(
    inputs: Path, tmp_path: Path, sample: Recording
) -> None:
    tle = dict(sample.meta["tle"])
    short = write_rec(
        tmp_path / "short.ecsv", sample, **named_by(inputs), tle={**tle, "line1": "1 36508U 1"}
    )
    line = one_line(refused(short), f"{short}: meta.tle.line1: TLE line 1 has 10 columns")
    assert "/tmp/tmp" not in line and "recording.tle" not in line
    lacking = write_rec(
        tmp_path / "lacking.ecsv",
        sample,
        **named_by(inputs),
        tle={k: v for k, v in tle.items() if k != "line2"},
    )
    one_line(refused(lacking), f"{lacking}: meta.tle.line2: ")


@pytest.mark.parametrize(
    ("value", "says"),
    [("1e300", ": site.r0_zenith_m: expected a number"), ("= 1", ":{line}:15: invalid TOML")],
)
def test_an_error_in_an_embedded_profile_names_the_recording(
    value: str, says: str, inputs: Path, tmp_path: Path, sample: Recording
) -> None:
    lines = (inputs / "site.toml").read_text(encoding="utf-8").splitlines()
    at = next(i for i, x in enumerate(lines) if x.startswith("r0_zenith_m"))
    lines[at] = f"r0_zenith_m = {value}"
    recorded = {"path": str(tmp_path / "gone.toml"), "toml": lines}
    rec = write_rec(tmp_path / "r.ecsv", sample, **named(inputs, "site", recorded))
    res = refused(rec)
    assert res.status == 2 and "Traceback" not in res.stderr
    warning, error = res.stderr.strip().splitlines()
    assert warning.startswith(f"rsolc: warning: {rec}: meta.site.path ") and "gone" in warning
    # The line of the embedded text, never the temporary copy it was loaded from.
    assert error.startswith(f"rsolc: error: {rec} (meta.site)" + says.format(line=at + 1)), error
    assert "/tmp/tmp" not in error


def test_metadata_of_the_wrong_shape_names_the_key(
    inputs: Path, tmp_path: Path, sample: Recording
) -> None:
    for key, value, where in (
        ("site", "a string", "meta.site"),
        ("mesh", {"path": 7}, "meta.mesh.path"),
        ("tle", ["x"], "meta.tle"),
    ):
        rec = write_rec(tmp_path / "r.ecsv", sample, **named(inputs, key, value))
        one_line(refused(rec), f"{rec}: {where}: ")


def test_a_refusal_without_a_file_of_its_own_names_the_recording(
    inputs: Path, tmp_path: Path, sample: Recording
) -> None:
    meta_less = write_rec(tmp_path / "r.ecsv", sample, **named_by(inputs), maneuver=None)
    res = run("diagnose", meta_less, "--attitude", "metadata", *TINY)
    one_line(res, f"{meta_less}: --attitude metadata: ")


def _renumbered(line: str, number: int) -> str:
    text = f"{line[:2]}{number:05d}{line[7:68]}"
    return text + str(tle_checksum(text))


def test_norad_absent_from_the_given_tle_names_the_file_and_its_objects(
    inputs: Path, tmp_path: Path
) -> None:
    rec = inputs / "rec.ecsv"
    one_line(
        refused(rec, "--tle", inputs / "sat.tle", "--norad", "12345"),
        f"{inputs / 'sat.tle'}: --norad 12345: ",
        "the sets hold only 36508",
    )
    l1, l2 = (inputs / "dataset.tle").read_text(encoding="ascii").splitlines()
    many = tmp_path / "many.tle"
    many.write_text(
        "".join(f"{_renumbered(l1, n)}\n{_renumbered(l2, n)}\n" for n in range(1, 8)),
        encoding="ascii",
    )
    one_line(refused(rec, "--tle", many, "--norad", "12345"), "7 objects: 1, 2, 3, 4, 5, ...")
    one_line(refused(rec, "--tle", many), many, "choose one catalogue number with --norad")
    # The recording's own TLE is of one object: another --norad is refused.
    one_line(refused(rec, "--norad", "12345"), rec, "meta.tle", "36508")


@pytest.mark.parametrize("model", shipped_models(), ids=lambda p: p.name)
def test_classify_never_writes_over_the_shipped_model_it_loads(
    capsys: pytest.CaptureFixture[str], tmp_path: Path, model: Path
) -> None:
    """Without --model classify loads the shipped networks: they are its inputs
    too, through a symbolic link as well, whatever --overwrite says."""
    if not model.exists():
        pytest.skip(f"{model.name} is not shipped")
    before = digest(model)
    backup = tmp_path / "backup"
    shutil.copy2(model, backup)  # a failure here must not leave the repository damaged
    link = tmp_path / "out.json"
    link.symlink_to(model)
    sample_ecsv = data_path("samples/sample_0.ecsv")
    try:
        for target in (model, link):
            res = call(capsys, "classify", sample_ecsv, f"--json={target}", "--overwrite")
            one_line(res, "input")
        assert digest(model) == before
    finally:
        if digest(model) != before:
            shutil.copy2(backup, model)
