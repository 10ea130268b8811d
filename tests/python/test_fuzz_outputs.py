"""Outputs are checked before any work and never replaced when they must not be
(issue 15), and the CLI's error funnel gives one line for every error type.

For every writing command, ``-o`` at a FIFO, a device node (made here, in
tmp_path), a directory, a symbolic link to a FIFO, a read-only location, a
missing directory, an existing file without ``--overwrite`` and the
command's own input: exit status 2, exactly one stderr line, no traceback,
nothing in the working directory created, replaced or left behind, within a
deadline. The bulk runs in process (``rsolc_cli.main.main(argv)``); a few
subprocesses prove the real exit path.
"""

from __future__ import annotations

import contextlib
import errno
import json
import os
import shutil
import stat
import subprocess
from collections.abc import Callable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import pytest

from rsolc import _core
from rsolc.errors import InputError
from rsolc.fileio import atomic_output, check_distinct_outputs, check_output, check_output_dir
from rsolc_cli import main as cli_main
from rsolc_cli.demo import mesh_info

from .conftest import DATA
from .harness import MATERIAL, Result, call, command, one_line
from .harness import run as harness_run

IS_ROOT = os.geteuid() == 0
TINY = ("--particles", "20", "--iterations", "2", "--quiet")
HINT = "(a bug; rerun with --debug or RSOLC_DEBUG=1 for the traceback)"


# --------------------------------------------------------------------------- harness


def run(*args: str | Path, env: dict[str, str] | None = None) -> Result:
    """``rsolc ARGS`` as the user runs it (a subprocess)."""
    out = harness_run(*args, env=env, timeout=60)
    return Result(out.returncode, out.stdout, out.stderr)


def snapshot(root: Path) -> dict[str, tuple[int, int, int]]:
    """Every entry under ``root``: file type, size, modification time (not followed;
    a directory's time is left out: the writability probe touches it)."""
    out: dict[str, tuple[int, int, int]] = {}
    for dirpath, dirnames, filenames in os.walk(root):
        for name in dirnames + filenames:
            p = Path(dirpath, name)
            st = p.lstat()
            kind = stat.S_IFMT(st.st_mode)
            size, mtime = (0, 0) if stat.S_ISDIR(kind) else (st.st_size, st.st_mtime_ns)
            out[str(p.relative_to(root))] = (kind, size, mtime)
    return out


def make_device(path: Path) -> None:
    """A character device node like /dev/null (1, 3), or skip where mknod is not allowed."""
    try:
        os.mknod(path, stat.S_IFCHR | 0o600, os.makedev(1, 3))
    except (PermissionError, OSError) as exc:
        pytest.skip(f"cannot make a device node here ({exc.strerror})")


def read_only_dir(work: Path) -> Path:
    """A directory no file can be created in: chmod 0o555, or /proc as root."""
    if not IS_ROOT:
        ro = work / "ro"
        ro.mkdir()
        ro.chmod(0o555)
        return ro
    # Root ignores permission bits; /proc takes no new files.
    proc = Path("/proc")
    if not proc.is_dir():
        pytest.skip("running as root and no read-only location (/proc) exists")
    return proc


@pytest.fixture
def work(tmp_path: Path) -> Iterator[Path]:
    """A working directory with every input the commands read (their contents do
    not matter: outputs are checked before any input is read)."""
    w = tmp_path / "work"
    w.mkdir()
    shutil.copy(DATA / "brdf" / "synthetic_aluminum.csv", w / "meas.csv")
    shutil.copy(DATA / "site_atlanta.toml", w / "site.toml")
    (w / "material.json").write_text(json.dumps(MATERIAL), encoding="utf-8")
    for name in ("data.h5", "model.keras", "model.keras.json", "model.keras.npz"):
        (w / name).write_bytes(b"input " + name.encode())
    yield w
    with contextlib.suppress(FileNotFoundError):
        (w / "ro").chmod(0o755)


# --------------------------------------------------------------------------- every writer


@dataclass(frozen=True)
class Writer:
    """A command that writes one output: its arguments for (work dir, output)."""

    name: str
    suffix: str
    argv: Callable[[Path, Path], list[str | Path]]
    own_input: str  # an input (in work) to pass as the output


WRITERS = (
    Writer(
        "simulate",
        ".h5",
        lambda w, o: ["simulate", "-n", "4", "-q", "--site", w / "site.toml", "-o", o],
        "site.toml",
    ),
    Writer(
        "export-curve", ".ecsv", lambda w, o: ["export-curve", w / "data.h5", "-o", o], "data.h5"
    ),
    Writer(
        "fit-brdf", ".json", lambda w, o: ["fit-brdf", w / "meas.csv", "-o", o, *TINY], "meas.csv"
    ),
    Writer(
        "fit-brdf --runs-plot",
        ".png",
        lambda w, o: ["fit-brdf", w / "meas.csv", "--runs", "2", "--runs-plot", o, *TINY],
        "meas.csv",
    ),
    Writer("train", ".keras", lambda w, o: ["train", w / "data.h5", "-o", o], "data.h5"),
    Writer(
        "evaluate",
        ".json",
        lambda w, o: ["evaluate", w / "model.keras", w / "data.h5", "-o", o],
        "model.keras.npz",
    ),
    Writer(
        "plot brdf",
        ".png",
        lambda w, o: ["plot", "brdf", w / "material.json", "--theta-i", "10", "-o", o],
        "material.json",
    ),
    Writer("plot curve", ".png", lambda w, o: ["plot", "curve", w / "data.h5", "-o", o], "data.h5"),
    Writer(
        "plot dataset", ".png", lambda w, o: ["plot", "dataset", w / "data.h5", "-o", o], "data.h5"
    ),
    # --json PATH of every command that takes an input (the mesh, recording and
    # classify's files are never read: the output is refused first).
    Writer(
        "mesh-info --json",
        ".json",
        lambda w, o: ["mesh-info", w / "material.json", "--json", o],
        "material.json",
    ),
    Writer(
        "fit-brdf --json",
        ".json",
        lambda w, o: ["fit-brdf", w / "meas.csv", "--json", o, *TINY],
        "meas.csv",
    ),
    Writer(
        "evaluate --json",
        ".json",
        lambda w, o: ["evaluate", w / "model.keras", w / "data.h5", "--json", o],
        "model.keras.json",
    ),
    # classify's FILES take any number: an existing file after --json is an input,
    # so the output is given as --json=PATH.
    Writer(
        "classify --json=",
        ".json",
        lambda w, o: ["classify", w / "meas.csv", f"--json={o}"],
        "meas.csv",
    ),
    Writer(
        "fit-curve --json",
        ".json",
        lambda w, o: ["fit-curve", w / "meas.csv", "--site", w / "site.toml", "--json", o],
        "site.toml",
    ),
    Writer(
        "diagnose --json",
        ".json",
        lambda w, o: ["diagnose", w / "meas.csv", "--json", o, "--plot", w / "d.png"],
        "meas.csv",
    ),
)


def _fifo(w: Path, o: Path) -> Path:
    os.mkfifo(o)
    return o


def _device(w: Path, o: Path) -> Path:
    make_device(o)
    return o


def _directory(w: Path, o: Path) -> Path:
    o.mkdir()
    return o


def _link_to_fifo(w: Path, o: Path) -> Path:
    os.mkfifo(w / "pipe")
    o.symlink_to(w / "pipe")
    return o


def _read_only(w: Path, o: Path) -> Path:
    return read_only_dir(w) / f"rsolc-fuzz-{os.getpid()}{o.suffix}"


def _missing_dir(w: Path, o: Path) -> Path:
    return w / "no" / "such" / o.name


def _existing(w: Path, o: Path) -> Path:
    o.write_bytes(b"keep me")
    return o


#: (name, make the output, extra arguments, what the error line says)
CASES: tuple[tuple[str, Callable[[Path, Path], Path], tuple[str, ...], str], ...] = (
    ("fifo", _fifo, ("--overwrite",), "FIFO"),
    ("device", _device, ("--overwrite",), "device"),
    ("directory", _directory, ("--overwrite",), "directory"),
    ("link-to-fifo", _link_to_fifo, ("--overwrite",), "FIFO"),
    ("read-only", _read_only, (), "output directory"),
    ("missing-dir", _missing_dir, (), "does not exist"),
    ("existing", _existing, (), "--overwrite"),
)


@pytest.mark.parametrize("case", CASES, ids=[c[0] for c in CASES])
@pytest.mark.parametrize("writer", WRITERS, ids=[w.name for w in WRITERS])
def test_output_refused_before_work(
    writer: Writer,
    case: tuple[str, Callable[[Path, Path], Path], tuple[str, ...], str],
    work: Path,
    capsys: pytest.CaptureFixture[str],
) -> None:
    _, make, extra, needle = case
    out = make(work, work / f"out{writer.suffix}")
    # Options are given after the output, where every command takes them.
    args = [*writer.argv(work, out), *extra]
    before = snapshot(work)
    line = one_line(call(capsys, *args, seconds=20), needle)
    assert line.startswith("rsolc: error: ")
    assert snapshot(work) == before  # nothing created, replaced or left behind
    if case[0] == "existing":
        assert out.read_bytes() == b"keep me"
    if case[0] == "device":
        assert stat.S_ISCHR(out.lstat().st_mode)
    if case[0] == "read-only":
        assert not out.exists()


@pytest.mark.parametrize("writer", WRITERS, ids=[w.name for w in WRITERS])
def test_own_input_is_never_the_output(
    writer: Writer, work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    own = work / writer.own_input
    before, content = snapshot(work), own.read_bytes()
    for extra in ((), ("--overwrite",)):
        line = one_line(call(capsys, *writer.argv(work, own), *extra), "also an input")
        assert str(own) in line
    assert snapshot(work) == before and own.read_bytes() == content


def test_own_input_through_a_hard_link(work: Path, capsys: pytest.CaptureFixture[str]) -> None:
    # evaluate -o ALIAS where ALIAS is a hard link to the model's weights.
    alias = work / "alias.json"
    os.link(work / "model.keras.npz", alias)
    res = call(
        capsys, "evaluate", work / "model.keras", work / "data.h5", "-o", alias, "--overwrite"
    )
    one_line(res, "also an input", "model.keras.npz")
    assert (work / "model.keras.npz").read_bytes() == b"input model.keras.npz"


def test_evaluate_needs_overwrite_and_checks_its_figure(
    work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    result = work / "eval.json"
    result.write_text("{}", encoding="utf-8")
    argv = ("evaluate", work / "model.keras", work / "data.h5", "-o")
    one_line(call(capsys, *argv, result), "--overwrite")
    # The PNG written beside the JSON is checked too ...
    result.unlink()
    os.mkfifo(work / "eval.png")
    one_line(call(capsys, *argv, result), "eval.png", "FIFO")
    # ... and may not be the JSON itself.
    one_line(call(capsys, *argv, work / "e.png"), "two outputs")


def test_fit_brdf_outputs_must_differ(work: Path, capsys: pytest.CaptureFixture[str]) -> None:
    res = call(
        capsys, "fit-brdf", work / "meas.csv", "-o", work / "x.png", "--runs", "2",
        "--runs-plot", work / "x.png", *TINY,
    )  # fmt: skip
    one_line(res, "two outputs")


def test_train_checks_the_files_beside_the_model(
    work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    os.mkfifo(work / "new.keras.npz")
    before = snapshot(work)
    one_line(call(capsys, "train", work / "data.h5", "-o", work / "new.keras"), "new.keras.npz")
    assert snapshot(work) == before


@pytest.mark.parametrize("make", [_fifo, _device, _directory, _link_to_fifo])
def test_export_model_never_replaces_a_non_file(
    make: Callable[[Path, Path], Path], work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    weights = make(work, work / "m.keras.npz")
    (work / "m.keras").write_bytes(b"not read")
    before = snapshot(work)
    one_line(call(capsys, "export-model", work / "m.keras"), str(weights))
    assert snapshot(work) == before


@pytest.mark.parametrize(
    ("layout", "needle"),
    [
        ("out-is-fifo", "not a directory"),
        ("out-under-a-file", "not a directory"),
        ("dataset-is-fifo", "FIFO"),
        ("figure-is-directory", "directory"),
        ("read-only", "output directory"),
    ],
)
def test_demo_checks_its_directory_first(
    layout: str, needle: str, work: Path, capsys: pytest.CaptureFixture[str]
) -> None:
    out = work / "demo"
    if layout == "out-is-fifo":
        os.mkfifo(out)
    elif layout == "out-under-a-file":
        out = work / "meas.csv" / "demo"
    elif layout == "read-only":
        out = read_only_dir(work) / f"rsolc-demo-{os.getpid()}"
    else:
        out.mkdir()
        if layout == "dataset-is-fifo":
            os.mkfifo(out / "demo.h5")
        else:
            (out / "curve_tumbling.png").mkdir()
    before = snapshot(work)
    one_line(call(capsys, "demo", "--out", out, "--cache-dir", work / "cache"), needle)
    assert snapshot(work) == before


# --------------------------------------------------------------------------- the library


def test_check_output_accepts_what_it_should(tmp_path: Path) -> None:
    check_output(tmp_path / "new.h5", overwrite=False)
    (tmp_path / "old.h5").write_bytes(b"x")
    check_output(tmp_path / "old.h5", overwrite=True, inputs=(tmp_path / "other", None))
    (tmp_path / "link.h5").symlink_to(tmp_path / "old.h5")  # a link to a regular file
    check_output(tmp_path / "link.h5", overwrite=True)
    check_distinct_outputs(tmp_path / "a", None, tmp_path / "b")
    check_output_dir(tmp_path / "new" / "deeper", files=("demo.h5",))
    assert sorted(p.name for p in tmp_path.iterdir()) == ["link.h5", "old.h5"]


def test_check_output_refuses_an_input_by_link(tmp_path: Path) -> None:
    data = tmp_path / "data.h5"
    data.write_bytes(b"x")
    (tmp_path / "sym.h5").symlink_to(data)
    with pytest.raises(InputError, match="also an input"):
        check_output(tmp_path / "sym.h5", overwrite=True, inputs=(data,))
    with pytest.raises(InputError, match="output directory is not a directory"):
        check_output(data / "x.json", overwrite=True)


def _listing(directory: Path) -> list[str]:
    return sorted(p.name for p in directory.iterdir())


def test_atomic_output_rename_failure_is_one_error_and_leaves_nothing(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    def refuse(src: Any, dst: Any) -> None:
        raise PermissionError(errno.EACCES, "Permission denied", str(dst))

    monkeypatch.setattr(os, "replace", refuse)
    target = tmp_path / "out.json"
    needle = r"out\.json: cannot write the output: Permission denied"
    with pytest.raises(InputError, match=needle), atomic_output(target) as tmp:
        tmp.write_text("{}", encoding="utf-8")
    assert _listing(tmp_path) == []


def test_atomic_output_temp_file_failure_is_one_error(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch
) -> None:
    import tempfile

    def refuse(*args: Any, **kwargs: Any) -> tuple[int, str]:
        raise OSError(errno.EROFS, "Read-only file system")

    monkeypatch.setattr(tempfile, "mkstemp", refuse)
    needle = "cannot write in the output directory: Read-only"
    with pytest.raises(InputError, match=needle), atomic_output(tmp_path / "out.json"):
        pytest.fail("the block must not run")


@pytest.mark.parametrize(
    ("error", "becomes_input_error"),
    [
        (OSError(errno.ENOSPC, "No space left on device"), True),
        (OSError(errno.EDQUOT, "Disk quota exceeded"), True),
        (OSError(errno.EACCES, "Permission denied", "TMP"), True),
        (OSError(errno.ENOENT, "No such file or directory", "/some/input.h5"), False),
        (ValueError("not an OSError"), False),
    ],
)
def test_atomic_output_write_failures(
    error: Exception, becomes_input_error: bool, tmp_path: Path
) -> None:
    target = tmp_path / "out.h5"
    expected: type[Exception] = InputError if becomes_input_error else type(error)
    with pytest.raises(expected) as info, atomic_output(target) as tmp:
        tmp.write_bytes(b"half")
        if isinstance(error, OSError) and error.filename == "TMP":
            error = OSError(error.errno, error.strerror, str(tmp))
        raise error
    if becomes_input_error:
        assert str(info.value).startswith(f"{target}: cannot write the output: ")
    assert _listing(tmp_path) == []


def test_atomic_output_refuses_a_device_even_with_overwrite(tmp_path: Path) -> None:
    null = tmp_path / "null"
    make_device(null)
    with pytest.raises(InputError, match="character device"), atomic_output(null, overwrite=True):
        pytest.fail("the block must not run")
    assert stat.S_ISCHR(null.lstat().st_mode) and _listing(tmp_path) == ["null"]


# --------------------------------------------------------------------------- the funnel


def _raising(exc: BaseException) -> Callable[..., None]:
    def command(**kwargs: Any) -> None:
        raise exc

    return command


@pytest.mark.parametrize(
    ("exc", "status", "line"),
    [
        (InputError("bad", path="f.toml", key="a.b"), 2, "rsolc: error: f.toml: a.b: bad"),
        (InputError("kept", path="my  data.h5"), 2, "rsolc: error: my  data.h5: kept"),
        (_core.InvalidArgument("scale must be > 0"), 2, "rsolc: error: scale must be > 0"),
        (_core.MeshError("no faces"), 2, "rsolc: error: no faces"),
        (
            PermissionError(errno.EACCES, "Permission denied", "/x/out.h5"),
            2,
            "rsolc: error: /x/out.h5: Permission denied",
        ),
        (OSError(errno.EIO, "Input/output error"), 2, "rsolc: error: Input/output error"),
        (
            OSError(errno.EXDEV, "Invalid cross-device link", "/a", None, "/b"),
            2,
            "rsolc: error: /a -> /b: Invalid cross-device link",
        ),
        (MemoryError("Unable to allocate 45.0 GiB"), 2, "rsolc: error: out of memory: Unable"),
        (MemoryError(), 2, "rsolc: error: out of memory"),
        (KeyError("counts"), 70, f"rsolc: internal error: KeyError: 'counts' {HINT}"),
        (RuntimeError("two\nlines"), 70, f"rsolc: internal error: RuntimeError: two lines {HINT}"),
        (ZeroDivisionError(), 70, "rsolc: internal error: ZeroDivisionError: (no message)"),
    ],
)  # fmt: skip
def test_funnel_maps_every_error_to_one_line(
    exc: BaseException,
    status: int,
    line: str,
    monkeypatch: pytest.MonkeyPatch,
    capsys: pytest.CaptureFixture[str],
) -> None:
    monkeypatch.delenv("RSOLC_DEBUG", raising=False)
    monkeypatch.setattr(mesh_info, "callback", _raising(exc))
    got = one_line(call(capsys, "mesh-info", "x.obj"), status=status)
    assert got.startswith(line), got


def test_interrupt_is_one_line_130(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.setattr(mesh_info, "callback", _raising(KeyboardInterrupt()))
    assert one_line(call(capsys, "mesh-info", "x.obj"), status=130) == "rsolc: aborted"


def test_debug_flag_and_environment_keep_the_traceback(
    monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    monkeypatch.delenv("RSOLC_DEBUG", raising=False)
    monkeypatch.setattr(mesh_info, "callback", _raising(KeyError("counts")))
    with pytest.raises(KeyError):
        cli_main.main(["--debug", "mesh-info", "x.obj"])
    # --debug does not stick to the next run in the same process.
    one_line(call(capsys, "mesh-info", "x.obj"), "internal error", status=70)
    monkeypatch.setenv("RSOLC_DEBUG", "1")
    with pytest.raises(KeyError):
        cli_main.main(["mesh-info", "x.obj"])
    monkeypatch.setenv("RSOLC_DEBUG", "0")
    one_line(call(capsys, "mesh-info", "x.obj"), "internal error", status=70)


def test_usage_errors_keep_their_message(capsys: pytest.CaptureFixture[str]) -> None:
    line = one_line(call(capsys, "simulate", "--nope"))
    assert line.startswith("rsolc: error: No such option") and "'rsolc simulate --help'" in line


# --------------------------------------------------------------------------- subprocesses


def test_subprocess_fifo_output_is_kept(tmp_path: Path) -> None:
    fifo = tmp_path / "curve.ecsv"
    os.mkfifo(fifo)
    (tmp_path / "data.h5").write_bytes(b"x")
    res = run("export-curve", tmp_path / "data.h5", "-o", fifo, "--overwrite")
    one_line(res, str(fifo), "FIFO")
    assert stat.S_ISFIFO(fifo.lstat().st_mode) and _listing(tmp_path) == ["curve.ecsv", "data.h5"]


def test_subprocess_evaluate_refuses_its_own_dataset(tmp_path: Path) -> None:
    data = tmp_path / "data.h5"
    data.write_bytes(b"dataset")
    model = DATA.parent / "models" / "paper.keras"
    one_line(run("evaluate", model, data, "-o", data, "--overwrite"), "also an input")
    assert data.read_bytes() == b"dataset"


def test_subprocess_debug_shows_the_traceback(tmp_path: Path) -> None:
    missing = tmp_path / "missing.obj"
    plain = run("mesh-info", missing)
    one_line(plain, str(missing))
    for res in (
        run("--debug", "mesh-info", missing),
        run("mesh-info", missing, env={"RSOLC_DEBUG": "1"}),
    ):
        assert res.status != 0 and "Traceback" in res.stderr, res


def test_subprocess_closed_stdout_is_quiet() -> None:
    with subprocess.Popen(
        command("simulate", "--help"),
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
    ) as proc:
        assert proc.stdout is not None
        proc.stdout.close()  # the reader leaves before the help is written
        _, err = proc.communicate(timeout=60)
    assert proc.returncode in (0, 1)
    assert b"Traceback" not in err and b"Exception ignored" not in err, err
