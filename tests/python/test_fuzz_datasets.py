"""Hostile input to what a dataset is made of and read from (issue 24, part D), each
case through the real CLI in a subprocess.

* ``--physics``: a parameter set twice (``scintillation:c_y=1:c_y=2``) is refused
  before any work.
* Material tables: an alias whose name is itself a material of the table (two of
  them swap materials), an alias of an alias (chains, cycles): refused by
  ``mesh-info --materials`` and ``simulate --materials``.
* Dataset HDF5 files: a group inside ``meta/`` or ``series/`` (even empty), more
  than 256 attributes on any object (not only the root), a key given twice in one
  JSON object of the ``effects`` or ``config`` attribute, an effect entry with an
  unknown key: refused by ``export-curve``, ``plot dataset`` and ``evaluate``.
* A failed ``simulate`` leaves nothing but what rerunning it needs: no
  ``OUTPUT.parts/`` when no shard was finished; otherwise the finished shards,
  their checksums and ``job.json``, with one note saying so; the same command then
  resumes from them. The failure is made by a monkeypatched run (a shard that
  raises ``ENOSPC``, or Ctrl-C), with shards of 4 curves.

Every refusal: exit status 2, exactly one line on stderr naming the file or the
option and what is wrong, no traceback, no output left behind.
"""

from __future__ import annotations

import re
import subprocess
import sys
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest

from rsolc.dataset.store import read_dataset
from rsolc.paths import DEFAULT_MATERIALS, data_path

from .conftest import DATA
from .harness import child_env, run
from .test_fuzz_hdf5 import MODEL, N, T, assert_one_line_error, cli, config_with, variant
from .test_fuzz_hdf5 import write_base as write_hdf5_base

MESH = DATA / "meshes" / "range_a_1p5u.obj"
TIMEOUT_S = 120.0


def one_line(res: subprocess.CompletedProcess[str], *outputs: Path) -> str:
    """The one stderr line of a refusal (exit status 2, no traceback, no output)."""
    line = assert_one_line_error(res, *outputs)
    assert line.startswith("rsolc: error: "), line
    return line


# --------------------------------------------------------------------------- --physics

PHYSICS_TWICE = {
    "value twice": ("scintillation:c_y=1:c_y=2", "c_y", "scintillation"),
    "same value twice": ("scintillation:c_y=1:c_y=1", "c_y", "scintillation"),
    "value and range": ("scintillation:c_y=1:c_y=1..2", "c_y", "scintillation"),
    "range twice": ("scintillation:c_y=1..2:c_y=2..3", "c_y", "scintillation"),
    "spaced": (
        "earth_shadow:h_atm_km=40:grazing_scale=2: h_atm_km =41",
        "h_atm_km",
        "earth_shadow",
    ),
    "second effect": ("time_offset,scintillation:c_y=1:c_y=2", "c_y", "scintillation"),
}


@pytest.mark.parametrize("name", list(PHYSICS_TWICE))
def test_a_physics_parameter_set_twice_is_refused_before_work(name: str, tmp_path: Path) -> None:
    text, param, effect = PHYSICS_TWICE[name]
    out, cache = tmp_path / "d.h5", tmp_path / "cache"
    res = run(
        "simulate",
        "-q",
        "-n",
        "4",
        "-o",
        out,
        "--cache-dir",
        cache,
        "--physics",
        text,
        timeout=TIMEOUT_S,
    )
    line = one_line(res, out)
    assert line.startswith(f"rsolc: error: --physics {text!r}: "), line
    assert f"parameter {param} of {effect} is set more than once" in line, line
    assert not cache.exists() and not (tmp_path / "d.h5.parts").exists()  # before any work


def test_each_parameter_once_is_accepted() -> None:
    from rsolc.physics import parse_effects

    (fx,) = parse_effects("earth_shadow:h_atm_km=40:grazing_scale=2")
    assert fx.values == {"h_atm_km": 40.0, "grazing_scale": 2.0}


# --------------------------------------------------------------------------- [aliases]


def table_with(tmp_path: Path, aliases: str, name: str = "t.toml") -> Path:
    """The shipped material table with ``aliases`` added at the top of its [aliases]."""
    body = data_path(DEFAULT_MATERIALS).read_text(encoding="utf-8")
    assert body.count("\n[aliases]\n") == 1
    path = tmp_path / name
    path.write_text(body.replace("\n[aliases]\n", f"\n[aliases]\n{aliases}\n"), encoding="utf-8")
    return path


# name: (lines added to [aliases], the alias refused, what the line says)
ALIASES = {
    "two materials swapped": (
        'solar_panel = "aluminum"\naluminum = "solar_panel"',
        "solar_panel",
        "'solar_panel' is a material of this table, so it cannot also be an alias",
    ),
    "a material renamed": (
        'aluminum = "white_paint"',
        "aluminum",
        "'aluminum' is a material of this table, so it cannot also be an alias",
    ),
    "a material mapped to itself": (
        'white_paint = "white_paint"',
        "white_paint",
        "'white_paint' is a material of this table",
    ),
    "an alias of an alias": (
        'Shiny = "Aluminum"',
        "Shiny",
        "maps to 'Aluminum', which is another alias, not a material; aliases do not chain",
    ),
    "a cycle of two": (
        'foo = "bar"\nbar = "foo"',
        "foo",
        "maps to 'bar', which is another alias, not a material",
    ),
    "a cycle of one": ('loop = "loop"', "loop", "maps to 'loop', which is another alias"),
}


@pytest.mark.parametrize("name", list(ALIASES))
def test_bad_aliases_are_refused_by_mesh_info(name: str, tmp_path: Path) -> None:
    added, alias, needle = ALIASES[name]
    table = table_with(tmp_path, added)
    out = tmp_path / "facets.json"
    res = run("mesh-info", MESH, "--materials", table, "--json", out, timeout=TIMEOUT_S)
    line = one_line(res, out)
    assert line.startswith(f"rsolc: error: {table}: aliases.{alias}: "), line
    assert needle in line, line


@pytest.mark.parametrize("name", ["two materials swapped", "a cycle of two"])
def test_bad_aliases_are_refused_by_simulate_before_work(name: str, tmp_path: Path) -> None:
    added, alias, needle = ALIASES[name]
    table = table_with(tmp_path, added)
    out, cache = tmp_path / "d.h5", tmp_path / "cache"
    res = run(
        "simulate",
        "-q",
        "-n",
        "4",
        "-o",
        out,
        "--cache-dir",
        cache,
        "--materials",
        table,
        timeout=TIMEOUT_S,
    )
    line = one_line(res, out)
    assert f"{table}: aliases.{alias}: {needle}" in line, line
    assert not cache.exists() and not (tmp_path / "d.h5.parts").exists()


def test_aliases_of_other_names_still_map(tmp_path: Path) -> None:
    """The shipped table (aliases of CAD names) and one more alias load; the mesh's
    own material names keep their materials."""
    areas = []
    for args in ([], ["--materials", str(table_with(tmp_path, 'Shiny = "aluminum"'))]):
        res = run("mesh-info", MESH, *args, timeout=TIMEOUT_S)
        assert (res.returncode, res.stderr) == (0, ""), res.stderr
        areas.append(res.stdout.splitlines()[1:])
    assert areas[0] == areas[1] and len(areas[0]) == 3, areas


# --------------------------------------------------------------------------- datasets


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_hdf5_base(tmp_path_factory.mktemp("datasets") / "base.h5")


def many_attributes(name: str, count: int) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        attrs = f.attrs if name == "/" else f[name].attrs
        for i in range(count):
            attrs[f"junk_{i:04d}"] = i

    return change


def set_attr(name: str, value: str) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        f.attrs[name] = value

    return change


def _effects_in_config(entry: str) -> str:
    text = config_with(effects=[])
    assert text.count('"effects": []') == 1
    return text.replace('"effects": []', f'"effects": [{entry}]')


DUP_PARAM = '{"name": "scintillation", "params": {"c_y": 1.0, "c_y": 2.0}}'

# name: (change of the base, libver, the path named in the line, what the line says)
DATASET_VARIANTS: dict[str, tuple[Callable[[h5py.File], None], str, str]] = {
    "empty group in meta": (
        lambda f: f.create_group("meta/extra"),
        "/meta/extra",
        "is a group inside meta/; nested groups are not part of the dataset format",
    ),
    "group of groups in meta": (
        lambda f: f.create_group("meta/a/b/c"),
        "/meta/a",
        "is a group inside meta/",
    ),
    "group in series": (
        lambda f: f.create_group("series/extra"),
        "/series/extra",
        "is a group inside series/",
    ),
    "group with a dataset in meta": (
        lambda f: f.create_dataset("meta/extra/peak_snr", data=np.zeros(N)),
        "/meta/extra",
        "is a group inside meta/",
    ),
    "400 attributes on counts": (
        many_attributes("counts", 400),
        "/counts",
        "carries 400 attributes (at most 256 per object)",
    ),
    "257 attributes on labels": (
        many_attributes("labels", 257),
        "/labels",
        "carries 257 attributes (at most 256 per object)",
    ),
    "300 attributes on the meta group": (
        many_attributes("meta", 300),
        "/meta",
        "carries 300 attributes",
    ),
    "300 attributes on a series": (
        many_attributes("series/snr", 300),
        "/series/snr",
        "carries 300 attributes",
    ),
    "300 attributes on the root": (
        many_attributes("/", 300),
        "",
        "the root group carries",
    ),
    "effects parameter twice": (
        set_attr("effects", f"[{DUP_PARAM}]"),
        "/@effects",
        "JSON object holds the key 'c_y' more than once",
    ),
    "effects name twice": (
        set_attr("effects", '[{"name": "scintillation", "name": "earthshine"}]'),
        "/@effects",
        "JSON object holds the key 'name' more than once",
    ),
    "effects params twice": (
        set_attr(
            "effects",
            '[{"name": "scintillation", "params": {"c_y": 1.0}, "params": {"c_y": 2.0}}]',
        ),
        "/@effects",
        "holds the key 'params' more than once",
    ),
    "effects misspelt params": (
        set_attr("effects", '[{"name": "scintillation", "parms": {"c_y": 4.0}}]'),
        "/@effects",
        "effect 'scintillation' has unknown key(s) parms; expected name, params, draws",
    ),
    "config effects parameter twice": (
        set_attr("config", _effects_in_config(DUP_PARAM)),
        "/@config",
        "JSON object holds the key 'c_y' more than once",
    ),
    "config key twice": (
        set_attr("config", config_with(seed=0).replace('"seed": 0', '"seed": 0, "seed": 1')),
        "/@config",
        "holds the key 'seed' more than once",
    ),
    "inputs key twice": (
        set_attr("inputs", '{"tle": "a.tle", "tle": "b.tle"}'),
        "/@inputs",
        "holds the key 'tle' more than once",
    ),
}
# Attributes beyond 64 KiB of an object header need the newer file format.
LATEST = {name for name in DATASET_VARIANTS if "attributes" in name}
PLOTTED = {
    "group in series",
    "400 attributes on counts",
    "effects parameter twice",
    "effects misspelt params",
    "config key twice",
}
EVALUATED = {"empty group in meta", "400 attributes on counts", "effects parameter twice"}


def commands(data: Path, folder: Path, name: str) -> list[tuple[list[str], Path]]:
    """(arguments, output) of each command a variant goes through."""
    runs = [(["export-curve", str(data), "-o", str(folder / "c.ecsv")], folder / "c.ecsv")]
    if name in PLOTTED:
        runs.append((["plot", "dataset", str(data), "-o", str(folder / "d.png")], folder / "d.png"))
    if name in EVALUATED:
        out = folder / "e.json"
        runs.append((["evaluate", str(MODEL), str(data), "-o", str(out)], out))
    return runs


def test_the_base_dataset_is_read(base: Path, tmp_path: Path) -> None:
    for args, out in commands(base, tmp_path, "empty group in meta"):
        res = cli(*args)
        assert res.returncode == 0, (args, res.stderr)
        assert out.is_file()


@pytest.mark.parametrize("name", list(DATASET_VARIANTS))
def test_hostile_dataset_is_one_line_exit_2(name: str, base: Path, tmp_path: Path) -> None:
    change, where, needle = DATASET_VARIANTS[name]
    kw: dict[str, Any] = {"libver": "latest"} if name in LATEST else {}
    data = variant(base, tmp_path / "data.h5", change, **kw)
    prefix = f"rsolc: error: {data}: {where + ': ' if where else ''}"
    for args, out in commands(data, tmp_path, name):
        line = one_line(cli(*args), out)
        assert line.startswith(prefix), (args, line)
        assert needle in line, (args, line)


def test_256_attributes_per_object_are_accepted(base: Path, tmp_path: Path) -> None:
    data = variant(base, tmp_path / "data.h5", many_attributes("counts", 256), libver="latest")
    assert read_dataset(data).counts.shape == (N, T)


# --------------------------------------------------------------------------- failed runs

# A simulate whose shard-making fails as asked (the environment variables below),
# with shards of SHARD curves; a shard finished records its first curve.
SHARD = 4
PATCHED = f"""
import errno, os, sys
from rsolc.dataset import jobs

jobs.simulate_dataset.__kwdefaults__["shard_size"] = {SHARD}
fail_at = os.environ.get("FAIL_AT", "")
fail_with = os.environ.get("FAIL_WITH", "enospc")
record = os.environ.get("RECORD")

def fail():
    if fail_with == "interrupt":
        raise KeyboardInterrupt
    raise OSError(errno.ENOSPC, "No space left on device", "disk")

real_block, real_assemble = jobs.simulate_block, jobs._assemble

def block(first, *args, **kwargs):
    if fail_at.isdigit() and first >= int(fail_at):
        fail()
    if record:
        with open(record, "a") as fh:
            fh.write(f"{{first}}\\n")
    return real_block(first, *args, **kwargs)

def assemble(*args, **kwargs):
    if fail_at == "assemble":
        fail()
    return real_assemble(*args, **kwargs)

jobs.simulate_block, jobs._assemble = block, assemble
from rsolc_cli.main import main
main()
"""
SIM = ["-q", "-n", str(3 * SHARD), "--rate", "1", "--seed", "11"]
KEPT = re.compile(
    r"^rsolc: note: (?P<parts>.+)/ kept \((?P<kept>\d+) of 3 shards finished\): "
    r"run the same command again to resume from them$"
)
DISK_FULL = "rsolc: error: disk: No space left on device"
#: Ctrl-C's one line (click reports an interrupt inside a command as an abort).
INTERRUPTED = re.compile(r"\Arsolc: (interrupted|aborted)\Z")


def simulate(
    out: Path, span: list[str], *extra: str, **env: str
) -> subprocess.CompletedProcess[str]:
    """``rsolc simulate SIM -o OUT`` with the patch above, in a subprocess."""
    return subprocess.run(
        [sys.executable, "-c", PATCHED, "simulate", *SIM, "-o", str(out), *span, *extra],
        capture_output=True,
        text=True,
        check=False,
        timeout=300,
        env=child_env(env),
    )


def files(folder: Path) -> list[str]:
    return sorted(p.name for p in folder.iterdir())


def shard_names(*firsts: int) -> list[str]:
    names = [f"shard-{f:08d}.h5" for f in firsts]
    return sorted(["job.json", *names, *(n + ".sha256" for n in names)])


@pytest.mark.parametrize("how", ["enospc", "interrupt"])
def test_a_run_failing_before_any_shard_leaves_nothing(
    how: str, span: list[str], tmp_path: Path
) -> None:
    out = tmp_path / "d.h5"
    res = simulate(out, span, FAIL_AT="0", FAIL_WITH=how)
    assert "Traceback" not in res.stderr, res.stderr
    lines = res.stderr.strip().splitlines()
    if how == "interrupt":
        assert res.returncode == 130 and INTERRUPTED.match(res.stderr.strip()), res.stderr
    else:
        assert (res.returncode, lines) == (2, [DISK_FULL]), res.stderr
    assert files(tmp_path) == []  # no output, no OUTPUT.parts, no temporary


def test_a_run_failing_after_some_shards_keeps_them_and_resumes(
    span: list[str], tmp_path: Path
) -> None:
    out, parts = tmp_path / "d.h5", tmp_path / "d.h5.parts"
    record = tmp_path.parent / f"{tmp_path.name}.first-curves"
    res = simulate(out, span, FAIL_AT=str(2 * SHARD))
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    note, error = res.stderr.strip().splitlines()
    m = KEPT.match(note)
    assert m is not None and m.group("parts") == str(parts) and m.group("kept") == "2", note
    assert error == DISK_FULL
    assert files(tmp_path) == ["d.h5.parts"]
    assert files(parts) == shard_names(0, SHARD)  # no lock, no temporary
    # The same command resumes: it computes the missing shard only.
    record.unlink(missing_ok=True)
    res = simulate(out, span, RECORD=str(record))
    assert res.returncode == 0 and res.stderr == "", res.stderr
    assert record.read_text().split() == [str(2 * SHARD)]
    assert files(tmp_path) == ["d.h5"]
    resumed = read_dataset(out)
    fresh = read_dataset(simulate_ok(tmp_path.parent / f"{tmp_path.name}-fresh", span))
    np.testing.assert_array_equal(resumed.counts, fresh.counts)


def simulate_ok(folder: Path, span: list[str]) -> Path:
    folder.mkdir()
    out = folder / "d.h5"
    res = simulate(out, span)
    assert res.returncode == 0, res.stderr
    return out


def test_a_run_failing_in_assembly_keeps_every_shard(span: list[str], tmp_path: Path) -> None:
    out, parts = tmp_path / "d.h5", tmp_path / "d.h5.parts"
    res = simulate(out, span, FAIL_AT="assemble")
    assert res.returncode == 2, res.stderr
    note, error = res.stderr.strip().splitlines()
    m = KEPT.match(note)
    assert m is not None and m.group("kept") == "3", note
    assert error == DISK_FULL
    assert files(tmp_path) == ["d.h5.parts"]  # no temporary of the output
    assert files(parts) == shard_names(0, SHARD, 2 * SHARD)
    res = simulate(out, span)
    assert res.returncode == 0, res.stderr
    assert files(tmp_path) == ["d.h5"]


def test_an_interrupted_run_keeps_its_shards_quietly(span: list[str], tmp_path: Path) -> None:
    out, parts = tmp_path / "d.h5", tmp_path / "d.h5.parts"
    res = simulate(out, span, FAIL_AT=str(SHARD), FAIL_WITH="interrupt")
    assert res.returncode == 130 and INTERRUPTED.match(res.stderr.strip()), res.stderr
    assert files(parts) == shard_names(0)


def test_workers_failing_leave_no_temporaries(span: list[str], tmp_path: Path) -> None:
    """With worker processes, the shards running when one fails are stopped: their
    temporary files and lone checksums go; the finished shards stay, each with its
    checksum."""
    out, parts = tmp_path / "d.h5", tmp_path / "d.h5.parts"
    res = simulate(out, span, "--workers", "2", FAIL_AT=str(2 * SHARD))
    assert res.returncode == 2, res.stderr
    assert "Traceback" not in res.stderr, res.stderr
    note, error = res.stderr.strip().splitlines()
    assert error == DISK_FULL
    # The third shard starts once a worker is free: after the first or second is done.
    shards = sorted(p.name for p in parts.glob("shard-*.h5"))
    m = KEPT.match(note)
    assert m is not None and m.group("kept") == str(len(shards)) != "0", note
    assert files(parts) == shard_names(*(int(name[6:14]) for name in shards))
    assert files(tmp_path) == ["d.h5.parts"]


def test_a_json_file_with_a_key_twice_is_refused(tmp_path: Path) -> None:
    """The bounded reader's JSON (materials, sidecars, reports) refuses what
    json.loads would collapse silently."""
    from rsolc.errors import InputError
    from rsolc.reading import load_json

    path = tmp_path / "m.json"
    path.write_text('{"n": 1.5, "k": 0.1, "n": 2.5}', encoding="utf-8")
    with pytest.raises(InputError, match="the key 'n' more than once"):
        load_json(path)
    path.write_text('{"outer": {"x": 1}, "other": {"x": 2}}', encoding="utf-8")
    assert load_json(path) == {"outer": {"x": 1}, "other": {"x": 2}}
