"""Fuzzing the HDF5 readers (issue 15): malformed variants of a valid dataset, pass
catalogue and shard, each run through the real CLI in a subprocess.

For every variant of the dataset: exit status 2, exactly one line on stderr, no
traceback, no output left behind, within a time bound, and (for the commands
that do not load TensorFlow) under a 2 GiB address-space limit, so that a
declared-but-absent 10^7 x 1200 array cannot be allocated. The base files are
tiny and written with h5py directly; Hypothesis runs seeded (derandomize) with
few examples.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
import shutil
import subprocess
import tempfile
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import h5py
import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from rsolc.dataset.draws import SimulationConfig
from rsolc.dataset.jobs import prepare_job, simulate_dataset
from rsolc.dataset.store import read_dataset
from rsolc.errors import InputError
from rsolc.geometry.catalog import FORMAT_VERSION, SAMPLE_FIELDS, PassCatalog
from rsolc.geometry.tle import read_tles
from rsolc.paths import DEFAULT_TLE, data_path

from .conftest import REPO
from .harness import run
from .test_recording import fake_dataset

N, T = 8, 1200
TIMEOUT_S = 60.0
MEMORY_LIMIT = 2 << 30  # RLIMIT_AS of the CLI runs (bytes)
MODEL = REPO / "models" / "paper.keras"
SECRET = b"TOP-SECRET-BYTES-"

FUZZ = settings(
    derandomize=True,
    max_examples=8,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


# --------------------------------------------------------------------------- helpers


def cli(*args: str, limit_memory: bool = True) -> subprocess.CompletedProcess[str]:
    """The real CLI in a subprocess, with a time bound (and a memory bound)."""
    start = time.monotonic()
    res = run(*args, timeout=TIMEOUT_S, memory_bytes=MEMORY_LIMIT if limit_memory else None)
    assert time.monotonic() - start < TIMEOUT_S
    return res


def assert_one_line_error(res: subprocess.CompletedProcess[str], *outputs: Path) -> str:
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert "Traceback" not in res.stderr, res.stderr[-2000:]
    lines = res.stderr.strip().splitlines()
    assert len(lines) == 1, res.stderr[-2000:]
    assert SECRET.decode() not in res.stdout + res.stderr
    for out in outputs:
        assert not out.exists(), out
        assert not list(out.parent.glob(f".{out.name}.*")), out  # no temporary left
    return lines[0]


def write_base(path: Path) -> Path:
    """A small valid dataset (8 curves of 1200 samples) whose curves export: the TLE
    file named in ``inputs`` holds the epoch in ``meta/tle_epoch_unix``."""
    tle_file = data_path(DEFAULT_TLE)
    epoch = read_tles(tle_file)[0].epoch_unix
    cfg = SimulationConfig(n_curves=N, seed=0, duration_s=T / 10.0, rate_hz=10.0)
    data = fake_dataset(N, T)
    data["meta/tle_epoch_unix"] = np.full(N, epoch)
    with h5py.File(path, "w") as f:
        for name, value in data.items():
            f.create_dataset(name, data=value)
        f.attrs["format"] = "rsolc-dataset"
        f.attrs["format_version"] = 1
        f.attrs["rsolc_version"] = "0.1.0"
        f.attrs["class_names"] = np.array(
            ["accelerating", "inactive", "stabilizing", "tumbling"], dtype="S"
        )
        f.attrs["config"] = cfg.to_json()
        f.attrs["effects"] = "[]"
        inputs = {k: f"inputs/{k}.x" for k in ("passes", "mesh", "materials", "telescope")}
        f.attrs["inputs"] = json.dumps({**inputs, "site": "inputs/site.x", "tle": str(tle_file)})
        f.attrs["input_sha256"] = json.dumps({k: "0" * 64 for k in (*inputs, "site", "tle")})
        f.attrs["profiles"] = json.dumps({k: f"[{k}]\nname = 'x'\n" for k in ("site",)})
        f.attrs["created_utc"] = "2024-03-01T12:00:00+00:00"
    return path


@pytest.fixture(scope="module")
def base(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_base(tmp_path_factory.mktemp("base") / "base.h5")


@pytest.fixture(scope="module")
def secret(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """A file a hostile dataset points at (external storage)."""
    path = tmp_path_factory.mktemp("secret") / "secret.bin"
    path.write_bytes((SECRET * (N * T * 8 // len(SECRET) + 1))[: N * T * 8])
    return path


def variant(base: Path, out: Path, change: Callable[[h5py.File], None], **kw: Any) -> Path:
    shutil.copy(base, out)
    with h5py.File(out, "a", **kw) as f:
        change(f)
    return out


def replace(name: str, **create: Any) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        del f[name]
        f.create_dataset(name, **create)

    return change


def set_attr(name: str, value: Any) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        f.attrs[name] = value

    return change


def del_attr(name: str) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        del f.attrs[name]

    return change


def delete(name: str) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        del f[name]

    return change


def edit(name: str, fn: Callable[[np.ndarray], np.ndarray]) -> Callable[[h5py.File], None]:
    def change(f: h5py.File) -> None:
        value = fn(f[name][...])
        del f[name]
        f.create_dataset(name, data=value)

    return change


def config_with(**changes: Any) -> str:
    cfg = json.loads(SimulationConfig(n_curves=N, seed=0, duration_s=T / 10.0).to_json())
    cfg.update(changes)
    return json.dumps(cfg)


def deep(depth: int) -> str:
    return "[" * depth + "]" * depth


def _external(f: h5py.File, secret: Path) -> None:
    del f["counts"]
    f.create_dataset("counts", shape=(N, T), dtype="<i4", external=[(str(secret), 0, N * T * 4)])


def _external_link(f: h5py.File, other: Path) -> None:
    del f["counts"]
    f["counts"] = h5py.ExternalLink(str(other), "/counts")


def _virtual(f: h5py.File, other: Path) -> None:
    layout = h5py.VirtualLayout(shape=(N, T), dtype="<i4")
    layout[:] = h5py.VirtualSource(str(other), "counts", shape=(N, T))
    del f["counts"]
    f.create_virtual_dataset("counts", layout)


def _soft(f: h5py.File) -> None:
    del f["counts"]
    f["counts"] = h5py.SoftLink("/series/electrons")


def _huge(f: h5py.File) -> None:
    """10^7 x 1200 counts declared, nothing written (a chunked dataset of fill values)."""
    big = 10**7
    for name in list(f):
        if name != "series":
            del f[name]
    f.create_dataset("counts", shape=(big, T), dtype="<i4", chunks=(1, T), fillvalue=7)
    for name in ("labels", "split"):
        f.create_dataset(name, shape=(big,), dtype="i1", chunks=(4096,))
    f.create_dataset("time_s", data=np.arange(T) / 10.0)


def _gzip_bomb(f: h5py.File) -> None:
    del f["counts"]
    f.create_dataset(
        "counts", data=np.zeros((N * 500, T), "<i4"), compression="gzip", compression_opts=9
    )


def _many_objects(f: h5py.File) -> None:
    g = f.create_group("junk")
    for i in range(10_001):
        g.create_group(str(i))


def _nested_meta(f: h5py.File) -> None:
    f.create_dataset("meta/extra/deeper", data=np.zeros(N))


def _big_attr(f: h5py.File) -> None:
    f.attrs["created_utc"] = "x" * (17 << 20)


# Each: (change of the base file, needs the secret or another file).
VARIANTS: dict[str, Callable[..., None]] = {
    # deleted datasets and attributes
    "no counts": delete("counts"),
    "no labels": delete("labels"),
    "no split": delete("split"),
    "no time_s": delete("time_s"),
    "no format": del_attr("format"),
    "no config": del_attr("config"),
    "no class_names": del_attr("class_names"),
    # retyped
    "string counts": replace("counts", data=np.full((N, T), b"12", dtype="S2")),
    "vlen string counts": replace(
        "counts", data=np.full((N, T), "12", dtype=object), dtype=h5py.string_dtype()
    ),
    "float labels": edit("labels", lambda a: a.astype(np.float64)),
    "string time_s": edit("time_s", lambda a: a.astype("S8")),
    "string peak_snr": edit("meta/peak_snr", lambda a: a.astype("S8")),
    "numeric meta/kind": replace("meta/kind", data=np.zeros(N)),
    "complex series": edit("series/snr", lambda a: a.astype(np.complex64)),
    "compound counts": replace("counts", data=np.zeros((N, T), dtype=[("a", "i4"), ("b", "f4")])),
    "counts a group": lambda f: (f.__delitem__("counts"), f.create_group("counts/x")),
    # shapes
    "1-D counts": edit("counts", lambda a: a.reshape(-1)),
    "transposed counts": edit("counts", lambda a: np.ascontiguousarray(a.T)),
    "3-D counts": edit("counts", lambda a: a.reshape(N, T // 2, 2)),
    "labels one too many": edit("labels", lambda a: np.append(a, 0)),
    "short time_s": edit("time_s", lambda a: a[:-1]),
    "axis of 4": edit("meta/axis", lambda a: np.zeros((N, 4))),
    "short series": edit("series/snr", lambda a: a[:, :-1]),
    "meta of other N": edit("meta/pass_id", lambda a: a[:-1]),
    "nested meta group": _nested_meta,
    "empty counts": replace("counts", shape=(0, T), dtype="<i4"),
    "scalar counts": replace("counts", data=5),
    # declared sizes
    "huge declared counts": _huge,
    "gzip bomb": _gzip_bomb,
    "huge declared series": replace("series/snr", shape=(N, 10**9), dtype="<f4", chunks=(1, 4096)),
    "too many objects": _many_objects,
    # values
    "NaN counts": edit("counts", lambda a: np.where(a > 0, a, 0).astype(float) * np.nan),
    "inf counts": edit("counts", lambda a: np.full(a.shape, np.inf)),
    "1e308 counts": edit("counts", lambda a: np.full(a.shape, 1e308)),
    "negative counts": edit("counts", lambda a: a - 10**6),
    "labels out of range": edit("labels", lambda a: np.full_like(a, 9)),
    "negative labels": edit("labels", lambda a: np.full_like(a, -1)),
    "split 2": edit("split", lambda a: np.full_like(a, 2)),
    "NaN time_s": edit("time_s", lambda a: np.where(np.arange(a.size) == 3, np.nan, a)),
    "time_s backwards": edit("time_s", lambda a: a[::-1].copy()),
    "inf meta": edit("meta/t0_unix", lambda a: np.full_like(a, np.inf)),
    "NaN series": edit("series/elevation_deg", lambda a: a * np.nan),
    # attributes
    "other format": set_attr("format", "something-else"),
    "future format_version": set_attr("format_version", 99),
    "format_version text": set_attr("format_version", "one"),
    "config not JSON": set_attr("config", "{"),
    "config a list": set_attr("config", "[]"),
    "config ranges a string": set_attr("config", json.dumps({"n_curves": N, "ranges": "x"})),
    "config other N": set_attr("config", config_with(n_curves=N + 1)),
    "config duration text": set_attr("config", config_with(duration_s="abc")),
    "config duration Infinity": set_attr("config", config_with(duration_s=float("inf"))),
    "config 5000-digit seed": set_attr(
        "config", config_with(seed=0).replace('"seed": 0', '"seed": ' + "9" * 5000)
    ),
    "config unknown key": set_attr("config", config_with(colour="blue")),
    "config deeply nested": set_attr("config", deep(100_000)),
    "config nested 40": set_attr("config", config_with(seed=json.loads(deep(40)))),
    "config bytes not UTF-8": set_attr("config", np.bytes_(b"\xff\xfe{")),
    "effects unknown": set_attr("effects", json.dumps([{"name": "no_such_effect"}])),
    "effects deeply nested": set_attr("effects", deep(50_000)),
    "inputs a list": set_attr("inputs", "[1, 2]"),
    "inputs deeply nested": set_attr("inputs", '{"tle": ' + deep(50_000) + "}"),
    "inputs tle a number": set_attr("inputs", json.dumps({"tle": 5})),
    "inputs path with newline": set_attr("inputs", json.dumps({"tle": "a\nb"})),
    "profiles not text": set_attr("profiles", json.dumps({"site": [1]})),
    "class_names a string": set_attr("class_names", "accelerating"),
    "class_names duplicated": set_attr("class_names", np.array([b"a", b"a", b"b", b"c"])),
    "class_names not UTF-8": set_attr("class_names", np.array([b"\xff", b"b", b"c", b"d"])),
    "class_names too few for labels": set_attr("class_names", np.array([b"a", b"b"])),
    "meta/kind not UTF-8": edit("meta/kind", lambda a: np.full(a.shape, b"\xff\xfe")),
    "meta/kind with a newline": edit("meta/kind", lambda a: np.full(a.shape, b"a\nb")),
    "17 MiB attribute": _big_attr,
    # links, external storage, virtual datasets
    "soft link counts": _soft,
    "stray soft link": lambda f: f.__setitem__("extra", h5py.SoftLink("/counts")),
}
NEEDS_OTHER = {
    "external storage counts": _external,
    "external link counts": _external_link,
    "virtual counts": _virtual,
}
LATEST = {"17 MiB attribute", "too many objects"}  # need the newer file format

# A sample of variants also goes through the commands that cost more to start.
PLOTTED = ["huge declared counts", "external storage counts"]
CURVE_PLOTTED = ["soft link counts", "NaN counts"]
EVALUATED = [
    "base",
    "no labels",
    "vlen string counts",
    "transposed counts",
    "huge declared counts",
    "gzip bomb",
    "labels out of range",
    "config deeply nested",
    "class_names duplicated",
    "virtual counts",
    "external link counts",
    "external storage counts",
]
TRAINED = ["external storage counts"]


def make_variant(
    name: str, base: Path, secret: Path, folder: Path, other: Path | None = None
) -> Path:
    out = folder / "data.h5"
    if name in NEEDS_OTHER:
        if name == "external storage counts":
            target = secret
        else:
            target = other or shutil.copy(base, folder / "other.h5")
        return variant(base, out, lambda f: NEEDS_OTHER[name](f, Path(target)))
    kw = {"libver": "latest"} if name in LATEST else {}
    return variant(base, out, VARIANTS[name], **kw)


def commands(data: Path, folder: Path, name: str) -> list[tuple[list[str], Path, bool]]:
    """(arguments, output, memory-limited) of every command a variant goes through."""
    runs = [
        (["export-curve", str(data), "-o", str(folder / "c.ecsv")], folder / "c.ecsv", True),
    ]
    if name in EVALUATED:
        out = folder / "e.json"
        runs.append((["evaluate", str(MODEL), str(data), "-o", str(out)], out, True))
    if name in PLOTTED:
        runs.append(
            (["plot", "dataset", str(data), "-o", str(folder / "d.png")], folder / "d.png", True)
        )
    if name in CURVE_PLOTTED:
        runs.append(
            (["plot", "curve", str(data), "-o", str(folder / "p.png")], folder / "p.png", True)
        )
    if name in TRAINED:
        out = folder / "m.keras"
        runs.append((["train", str(data), "-o", str(out), "-q"], out, False))
    return runs


# --------------------------------------------------------------------------- the dataset


def test_the_base_dataset_is_valid(base: Path, tmp_path: Path) -> None:
    for args, out, limited in commands(base, tmp_path, "base"):
        res = cli(*args, limit_memory=limited)
        assert res.returncode == 0, (args, res.stderr)
        assert out.is_file()
    res = cli("plot", "dataset", str(base), "-o", str(tmp_path / "d.png"))
    assert res.returncode == 0, res.stderr


@pytest.mark.parametrize("name", [*VARIANTS, *NEEDS_OTHER])
def test_malformed_dataset_is_one_line_exit_2(
    name: str, base: Path, secret: Path, tmp_path: Path
) -> None:
    data = make_variant(name, base, secret, tmp_path)
    for args, out, limited in commands(data, tmp_path, name):
        line = assert_one_line_error(cli(*args, limit_memory=limited), out)
        assert str(data) in line, line


def test_refusals_name_the_path_inside_the_file(base: Path, secret: Path, tmp_path: Path) -> None:
    from rsolc.dataset.store import read_dataset

    expect = {
        "external storage counts": "/counts: uses external storage",
        "external link counts": "/counts: external link",
        "virtual counts": "/counts: is a virtual dataset",
        "soft link counts": "/counts: soft link",
        "huge declared counts": "/counts: declares shape (10000000, 1200)",
        "string counts": "/counts: has type bytes",
        "config deeply nested": "/@config: JSON nested too deeply",
        "labels out of range": "/labels: labels must index",
    }
    for i, (name, needle) in enumerate(expect.items()):
        folder = tmp_path / str(i)
        folder.mkdir()
        data = make_variant(name, base, secret, folder)
        with pytest.raises(InputError) as err:
            read_dataset(data)
        assert str(err.value).startswith(f"{data}: {needle}"), str(err.value)


@FUZZ
@given(data=st.data())
def test_truncated_dataset_is_one_line_exit_2(base: Path, tmp_path: Path, data: Any) -> None:
    size = base.stat().st_size
    cut = data.draw(st.integers(min_value=0, max_value=size - 1), label="offset")
    folder = tmp_path / f"cut{cut}"
    folder.mkdir()
    path = folder / "data.h5"
    path.write_bytes(base.read_bytes()[:cut])
    out = folder / "c.ecsv"
    assert_one_line_error(cli("export-curve", str(path), "-o", str(out)), out)


# Shapes that are wrong for each dataset (any other shape is).
SHAPED = {"counts": (N, T), "labels": (N,), "split": (N,), "time_s": (T,), "meta/axis": (N, 3)}
SHAPED.update({"series/snr": (N, T), "meta/peak_snr": (N,)})


@FUZZ
@given(
    name=st.sampled_from(sorted(SHAPED)),
    shape=st.lists(st.integers(min_value=1, max_value=9), min_size=1, max_size=3),
    kind=st.sampled_from(["<i4", "<f8", "S4", "<c8"]),
)
def test_random_shapes_and_types_are_one_line_exit_2(
    base: Path, tmp_path: Path, name: str, shape: list[int], kind: str
) -> None:
    wrong_kind = kind in ("S4", "<c8") or (name == "labels" and kind == "<f8")
    assume(tuple(shape) != SHAPED[name] or wrong_kind)
    folder = tmp_path / f"{name.replace('/', '_')}-{'x'.join(map(str, shape))}-{kind}"
    folder.mkdir()
    values = np.ones(shape, dtype=kind)
    data = variant(base, folder / "data.h5", replace(name, data=values))
    out = folder / "c.ecsv"
    assert_one_line_error(cli("export-curve", str(data), "-o", str(out)), out)


json_values = st.recursive(
    st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=8),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=6), inner),
    max_leaves=12,
)


@FUZZ
@given(key=st.sampled_from(["config", "effects", "inputs", "class_names"]), value=json_values)
def test_random_attribute_json_is_one_line_exit_2(
    base: Path, tmp_path: Path, key: str, value: Any
) -> None:
    assume(not (key == "effects" and value in ([], None)))  # both mean: no effects
    folder = Path(tempfile.mkdtemp(dir=tmp_path))
    data = variant(base, folder / "data.h5", set_attr(key, json.dumps(value)))
    out = folder / "c.ecsv"
    assert_one_line_error(cli("export-curve", str(data), "-o", str(out)), out)


def test_files_that_are_not_datasets(base: Path, tmp_path: Path) -> None:
    ecsv = tmp_path / "c.ecsv"
    assert cli("export-curve", str(base), "-o", str(ecsv)).returncode == 0
    fifo = tmp_path / "fifo.h5"
    os.mkfifo(fifo)
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.create_dataset("x", data=np.arange(3))
    for path, needle in (
        (ecsv, "not an (rsolc dataset|HDF5 file)"),
        (fifo, "not a regular file"),
        (tmp_path, "not a regular file|is a directory"),
        (Path("/dev/zero"), "not a regular file"),
        (other, "not an rsolc dataset"),
        (tmp_path / "missing.h5", "not found"),
    ):
        for cmd in ("export-curve", "evaluate"):
            out = tmp_path / ("x.ecsv" if cmd == "export-curve" else "x.json")
            args = [str(path), "-o", str(out)]
            if cmd == "evaluate":
                args = [str(MODEL), *args]
            line = assert_one_line_error(cli(cmd, *args), out)
            assert re.search(needle, line), line


# --------------------------------------------------------------------------- pass catalogue


def write_catalogue(path: Path) -> Path:
    s, p = 12, 3
    t = 1.6e9 + np.arange(s, dtype=np.float64)
    vec = np.tile([0.0, 0.6, 0.8], (s, 1))
    arrays = {name: np.full(s, 45.0) for name in SAMPLE_FIELDS}
    arrays.update(
        t_unix=t,
        sun=vec,
        observer=vec[:, ::-1].copy(),
        illumination=np.ones(s),
        position_km=vec * 7000.0,
    )
    catalog = PassCatalog(
        **arrays,
        offsets=np.array([0, 4, 8, 12]),
        tle_index=np.arange(p),
        tle_epoch_unix=np.full(p, 1.6e9),
        norad_id=np.full(p, 36508),
        metadata={"site": "x", "cache_key": "k"},
    )
    return catalog.save(path)


CATALOGUE_VARIANTS: dict[str, Callable[[h5py.File], None]] = {
    "no t_unix": delete("samples/t_unix"),
    "no offsets": delete("offsets"),
    "no tle_index": delete("passes/tle_index"),
    "no kind": del_attr("kind"),
    "old format": set_attr("format_version", FORMAT_VERSION + 1),
    "string range": edit("samples/range_km", lambda a: a.astype("S8")),
    "sun of 2": edit("samples/sun", lambda a: a[:, :2].copy()),
    "short elevation": edit("samples/elevation_deg", lambda a: a[:-1]),
    "float offsets": edit("offsets", lambda a: a.astype(float)),
    "offsets past the end": edit("offsets", lambda a: a + 1),
    "offsets backwards": edit("offsets", lambda a: np.array([0, 8, 4, 12])),
    "NaN times": edit("samples/t_unix", lambda a: a * np.nan),
    "negative TLE index": edit("passes/tle_index", lambda a: a - 5),
    "per-pass of other length": edit("passes/norad_id", lambda a: a[:-1]),
    "huge samples": replace("samples/t_unix", shape=(10**10,), dtype="<f8", chunks=(4096,)),
    "soft link": lambda f: f.__setitem__("extra", h5py.SoftLink("/offsets")),
    "external link": lambda f: (
        f.__delitem__("offsets"),
        f.__setitem__("offsets", h5py.ExternalLink("elsewhere.h5", "/offsets")),
    ),
    "deep metadata": set_attr("meta/site", "x" * (17 << 20)),
}


@pytest.fixture(scope="module")
def catalogue(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return write_catalogue(tmp_path_factory.mktemp("cat") / "passes.h5")


@pytest.mark.parametrize("name", [*CATALOGUE_VARIANTS, "external storage", "truncated"])
def test_malformed_pass_catalogue_is_an_input_error(
    name: str, catalogue: Path, secret: Path, tmp_path: Path
) -> None:
    PassCatalog.load(catalogue)  # the base is valid
    path = tmp_path / "passes.h5"
    if name == "external storage":

        def change(f: h5py.File) -> None:
            del f["samples/t_unix"]
            f.create_dataset(
                "samples/t_unix", shape=(12,), dtype="<f8", external=[(str(secret), 0, 96)]
            )

        variant(catalogue, path, change)
    elif name == "truncated":
        path.write_bytes(catalogue.read_bytes()[: catalogue.stat().st_size // 2])
    else:
        kw = {"libver": "latest"} if name == "deep metadata" else {}
        variant(catalogue, path, CATALOGUE_VARIANTS[name], **kw)
    with pytest.raises(InputError) as err:
        PassCatalog.load(path)
    message = str(err.value)
    assert message.startswith(f"{path}: ") and "\n" not in message, message
    assert SECRET.decode() not in message


def test_hostile_cache_entry_is_computed_again_by_simulate(
    span: list[str], secret: Path, tmp_path: Path
) -> None:
    """A pass-cache entry with external storage is never read: simulate recomputes it."""
    cache = tmp_path / "cache"
    cache.mkdir()
    name = Path(prepare_job(cache_dir=span[1], start=span[3], end=span[5]).passes).name
    entry = cache / name
    shutil.copy(Path(span[1]) / name, entry)
    good = PassCatalog.load(entry)

    def change(f: h5py.File) -> None:
        n = f["samples/t_unix"].shape[0]
        del f["samples/t_unix"]
        f.create_dataset(
            "samples/t_unix", shape=(n,), dtype="<f8", external=[(str(secret), 0, 8 * n)]
        )

    variant(Path(entry), entry.with_suffix(".tmp.h5"), change)
    entry.with_suffix(".tmp.h5").replace(entry)
    out = tmp_path / "d.h5"
    args = ["simulate", "-q", "-n", "4", "--rate", "1", "-o", str(out)]
    res = cli(*args, "--cache-dir", str(cache), *span[2:], limit_memory=False)
    assert res.returncode == 0, res.stderr
    np.testing.assert_array_equal(PassCatalog.load(entry).t_unix, good.t_unix)


# --------------------------------------------------------------------------- shards

SMALL = ["-n", "8", "--rate", "1", "--seed", "3"]


@pytest.fixture(scope="module")
def interrupted(span: list[str], tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict]:
    """The folder an interrupted ``simulate SMALL`` leaves (its one shard, the shard's
    checksum, job.json), and the finished dataset."""
    folder = tmp_path_factory.mktemp("shards")
    job = prepare_job(cache_dir=span[1], start=span[3], end=span[5])
    cfg = SimulationConfig(n_curves=8, seed=3, rate_hz=1.0)

    def stop(count: int) -> None:
        raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        simulate_dataset(cfg, job, folder / "data.h5", on_progress=stop)
    parts = folder / "data.h5.parts"
    assert sorted(p.name for p in parts.iterdir()) == [
        "job.json",
        "shard-00000000.h5",
        "shard-00000000.h5.sha256",
    ]
    return parts, read_dataset(simulate_dataset(cfg, job, folder / "clean.h5"))


def _forged(parts: Path, secret: Path) -> None:
    """A shard with external storage and a checksum that matches it."""
    shard = parts / "shard-00000000.h5"
    with h5py.File(shard, "a") as f:
        shape = f["counts"].shape
        del f["counts"]
        f.create_dataset(
            "counts", shape=shape, dtype="<i4", external=[(str(secret), 0, 4 * shape[0] * shape[1])]
        )
    digest = hashlib.sha256(shard.read_bytes()).hexdigest()
    (parts / "shard-00000000.h5.sha256").write_text(f"{digest}  {shard.name}\n")


def _truncate(fraction: float) -> Callable[[Path, Path], None]:
    def change(parts: Path, secret: Path) -> None:
        shard = parts / "shard-00000000.h5"
        shard.write_bytes(shard.read_bytes()[: int(shard.stat().st_size * fraction)])

    return change


def _shard_change(fn: Callable[[h5py.File], None]) -> Callable[[Path, Path], None]:
    def change(parts: Path, secret: Path) -> None:
        with h5py.File(parts / "shard-00000000.h5", "a") as f:
            fn(f)

    return change


def _replace_shard(make: Callable[[Path], None]) -> Callable[[Path, Path], None]:
    def change(parts: Path, secret: Path) -> None:
        shard = parts / "shard-00000000.h5"
        shard.unlink()
        make(shard)

    return change


def _write(name: str, data: bytes) -> Callable[[Path, Path], None]:
    def change(parts: Path, secret: Path) -> None:
        (parts / name).write_bytes(data)

    return change


def _stale(parts: Path, secret: Path) -> None:
    (parts / ".shard-00000008.h5.k3j_x9q0.tmp").write_bytes(b"half a shard")
    (parts.parent / ".data.h5.ab12cd34.tmp").write_bytes(b"half a dataset")


# name: (change of the folder, what the note says; None: no note)
SHARD_VARIANTS: dict[str, tuple[Callable[[Path, Path], None], str | None]] = {
    "truncated to a half": (_truncate(0.5), "checksum mismatch"),
    "last byte cut": (_truncate(0.99999), "checksum mismatch"),
    "a dataset deleted": (_shard_change(lambda f: f.__delitem__("counts")), "checksum mismatch"),
    "no checksum": (
        lambda parts, secret: (parts / "shard-00000000.h5.sha256").unlink(),
        "no checksum",
    ),
    "forged checksum, external storage": (_forged, "external storage"),
    "shard a folder": (_replace_shard(lambda p: p.mkdir()), "not a regular file"),
    "shard a FIFO": (_replace_shard(lambda p: os.mkfifo(p)), "not a regular file"),
    "job.json garbage": (_write("job.json", b"\x00{{{\xff"), "job.json is damaged"),
    "job.json deeply nested": (_write("job.json", deep(100_000).encode()), "job.json is damaged"),
    "stale temporaries": (_stale, None),
}


@pytest.mark.parametrize("name", list(SHARD_VARIANTS))
def test_damaged_run_folder_is_recomputed_with_a_note(
    name: str, interrupted: tuple[Path, dict], span: list[str], secret: Path, tmp_path: Path
) -> None:
    pristine, clean = interrupted
    parts = tmp_path / "data.h5.parts"
    shutil.copytree(pristine, parts)
    change, note = SHARD_VARIANTS[name]
    change(parts, secret)
    out = tmp_path / "data.h5"
    res = cli("simulate", "-q", *SMALL, "-o", str(out), *span, limit_memory=False)
    assert res.returncode == 0, res.stderr
    assert "Traceback" not in res.stderr and SECRET.decode() not in res.stderr
    notes = res.stderr.strip().splitlines()
    if note is None:
        assert notes == []
    else:
        assert len(notes) == 1 and notes[0].startswith("rsolc: note: "), res.stderr
        assert note in notes[0], notes[0]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["data.h5"]
    again = read_dataset(out)
    for key in ("counts", "labels", "meta/axis", "series/electrons"):
        np.testing.assert_array_equal(again[key], clean[key])
