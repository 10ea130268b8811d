"""Fuzzing the text and small binary inputs (issue 15).

For each input kind (plain CSV and ECSV recordings, LUMOS scans, standard
BRDF CSVs, TOML profiles and material tables, material JSON, OBJ meshes,
model sidecars, exported ``.npz`` weights) malformed variants are made from
a valid shipped file: truncation at random offsets, deleted or retyped keys
and cells, non-finite and huge numbers, wrong encodings (UTF-16, Latin-1
bytes, NUL bytes), deep nesting, YAML anchors and aliases, 5,000-digit
integers, a FIFO and ``/dev/zero`` as the path, declared sizes beyond the
caps.

The bulk runs in process against the library readers: every variant either
reads as a valid value (a truncation can leave a valid file) or raises an
InputError with a one-line message, within a deadline; variants that must
fail are asserted to fail. A representative subset per kind runs the real
CLI in a subprocess: exit status 2, exactly one stderr line, no traceback,
no output file left, within a timeout; those that could allocate (the
bombs) run under a 2 GiB address-space limit.
"""

from __future__ import annotations

import io
import json
import os
import subprocess
import sys
import tempfile
import zipfile
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rsolc import reading
from rsolc.errors import InputError
from rsolc.geometry.tle import read_tles
from rsolc.ml.classifier import load_classifier
from rsolc.ml.export import load_exported
from rsolc.radiometry.profiles import load_site, load_telescope
from rsolc.recordings import Recording, read_recording
from rsolc.reflectance.materials import load_material_table, read_material_json
from rsolc.reflectance.measurements import BrdfMeasurements, read_measurements
from rsolc.reflectance.satellite import load_satellite

from .conftest import DATA, REPO, TEST_DATA
from .harness import MATERIAL as HARNESS_MATERIAL
from .harness import child_env, deadline, limit_memory, run

CSV = DATA / "samples" / "sample_0.csv"
ECSV = DATA / "samples" / "sample_0.ecsv"
LUMOS = TEST_DATA / "brdf" / "lumos_small.txt"
BRDF_CSV = DATA / "brdf" / "synthetic_aluminum.csv"
TELESCOPE = DATA / "telescope.toml"
SITE = DATA / "site_atlanta.toml"
MATERIALS = DATA / "materials.toml"
MESH = DATA / "meshes" / "range_a_1p5u.obj"
MODEL = REPO / "models" / "paper.keras"

MATERIAL = {
    **HARNESS_MATERIAL,
    "rmse_pso": 0.01,
    "metrics": {"powell": {"rmse_log": 0.1, "median_relative_error": 0.2}},
    "settings": {"particles": 20, "bounds": {"n": [1.0, 5.0, False]}},
}
TINY = ("--particles", "20", "--iterations", "2", "--quiet")

# Hypothesis: reproducible, small, no per-example deadline (the CLI timeout
# and the in-process alarm bound the time instead). RSOLC_FUZZ_EXAMPLES=2000
# searches harder (minutes).
EXAMPLES = int(os.environ.get("RSOLC_FUZZ_EXAMPLES", "50"))
FUZZ = settings(
    derandomize=True,
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)

BAD_NUMBERS = ("nan", "inf", "-inf", "1e308", "-1e308", "1e999", "abc", "", "0x1p3", "1_0")
HUGE_INT = "9" * 5000


# --------------------------------------------------------------------------- harness


def outcome(read: Callable[[], Any], seconds: float = 20.0) -> tuple[Any, str | None]:
    """(value, None) or (None, message) of an InputError with a one-line message;
    anything else raised fails the test."""
    with deadline(seconds):
        try:
            return read(), None
        except InputError as exc:
            message = str(exc)
            assert message.strip() and len(message.splitlines()) == 1, message
            assert message.isprintable(), message
            return None, message


def refused(read: Callable[[], Any], *fragments: str, seconds: float = 20.0) -> str:
    """The one-line InputError ``read`` must raise, holding every fragment."""
    value, message = outcome(read, seconds)
    assert message is not None, f"accepted: {value!r}"
    for fragment in fragments:
        assert fragment in message, message
    return message


def cli(
    *args: str | Path, cwd: Path, timeout: float = 60.0, memory: bool = True
) -> subprocess.CompletedProcess[str]:
    """The real CLI in a subprocess (under a 2 GiB address-space limit)."""
    return run(*args, cwd=cwd, timeout=timeout, memory_bytes=(2 << 30) if memory else None)


def one_line_exit_2(
    res: subprocess.CompletedProcess[str], *fragments: str, outputs: tuple[Path, ...] = ()
) -> None:
    """Exit 2, exactly one stderr line with the fragments, no traceback, no outputs."""
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert len(lines) == 1, res.stderr[-2000:]
    assert "Traceback" not in res.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    for out in outputs:
        assert not out.exists(), out
        assert not list(out.parent.glob(f".{out.name}*")), "a temporary file was left"


def fifo(tmp_path: Path, name: str) -> Path:
    """A FIFO with no writer: reading it would block forever."""
    path = tmp_path / name
    os.mkfifo(path)
    return path


def put(path: Path, data: bytes | str) -> Path:
    path.write_bytes(data.encode("utf-8") if isinstance(data, str) else data)
    return path


def encodings(text: str) -> dict[str, bytes]:
    """The same text in encodings rsolc refuses: UTF-16, a Latin-1 byte, a NUL."""
    raw = text.encode("utf-8")
    middle = raw.find(b"\n", len(raw) // 2) + 1
    return {
        "utf16": text.encode("utf-16"),
        "utf16-no-bom": text.encode("utf-16-le"),
        "latin1": raw[:middle] + "é,ü".encode("latin-1") + raw[middle:],
        "nul": raw[:middle] + b"\x00" + raw[middle:],
    }


def lines_of(path: Path) -> list[str]:
    return path.read_text(encoding="utf-8").splitlines(keepends=True)


# ---------------------------------------------------------------- every reader

# name -> (reader, a valid file of its kind, suffix)
READERS: dict[str, tuple[Callable[[Path], Any], Path, str]] = {
    "csv recording": (read_recording, CSV, ".csv"),
    "ecsv recording": (read_recording, ECSV, ".ecsv"),
    "lumos": (lambda p: read_measurements(p, fmt="lumos"), LUMOS, ".txt"),
    "brdf csv": (read_measurements, BRDF_CSV, ".csv"),
    "telescope": (load_telescope, TELESCOPE, ".toml"),
    "site": (load_site, SITE, ".toml"),
    "material table": (load_material_table, MATERIALS, ".toml"),
    "material json": (read_material_json, MATERIALS, ".json"),
    "mesh": (lambda p: load_satellite(p, MATERIALS), MESH, ".obj"),
    "npz": (load_exported, MODEL.with_name("paper.keras.npz"), ".npz"),
    "tle": (read_tles, DATA / "tle" / "cryosat2_2010_2022.tle", ".tle"),
}


@pytest.mark.parametrize("kind", list(READERS))
@pytest.mark.parametrize("where", ["fifo", "dev_zero", "directory", "missing"])
def test_only_regular_files_are_read(tmp_path: Path, kind: str, where: str) -> None:
    reader, _, suffix = READERS[kind]
    path = {
        "fifo": lambda: fifo(tmp_path, "pipe" + suffix),
        "dev_zero": lambda: Path("/dev/zero"),
        "directory": lambda: tmp_path,
        "missing": lambda: tmp_path / ("absent" + suffix),
    }[where]()
    message = refused(lambda: reader(path), str(path), seconds=5.0)
    if where in ("fifo", "dev_zero", "directory"):
        assert "not a file" in message


SIZE_KINDS = {
    "csv recording": "recording",
    "lumos": "measurements",
    "brdf csv": "measurements",
    "telescope": "toml",
    "material json": "json",
    "npz": "npz",
    "mesh": "mesh",
    "tle": "tle",
}


@pytest.mark.parametrize("kind", list(SIZE_KINDS))
def test_size_limits_refuse_before_reading(tmp_path: Path, kind: str) -> None:
    reader, _, suffix = READERS[kind]
    big = tmp_path / ("big" + suffix)
    with big.open("wb") as f:  # sparse: nothing is written
        f.truncate(reading.LIMITS[SIZE_KINDS[kind]] + 1)
    refused(lambda: reader(big), "too large", seconds=5.0)


def test_read_bytes_stops_at_the_limit(tmp_path: Path) -> None:
    path = put(tmp_path / "t.txt", "x" * 100)
    assert reading.read_text(path, 100) == "x" * 100
    refused(lambda: reading.read_bytes(path, 99), "too large")
    refused(lambda: reading.read_text(put(tmp_path / "u.txt", b"\xff\xfeab"), 10), "UTF-16")
    message = refused(lambda: reading.read_text(put(tmp_path / "v.txt", b"a\nb\xe9\n"), 10))
    assert message.startswith(f"{tmp_path / 'v.txt'}:2: not UTF-8")


def test_json_limits() -> None:
    assert reading.parse_json('{"a": [1, 2.5, null]}') == {"a": [1, 2.5, None]}
    deep = "[" * (reading.MAX_DEPTH + 1) + "]" * (reading.MAX_DEPTH + 1)
    very_deep = "[" * 100_000 + "]" * 100_000
    for text, fragment in [
        (deep, "nested"),
        (very_deep, "nested"),
        ('{"a": ' + HUGE_INT + "}", "digits"),
        ('{"a": NaN}', "NaN"),
        ('{"a": -Infinity}', "Infinity"),
        ('{"a": 1e999}', "overflows"),
        ('{"a": 1', "invalid JSON"),
    ]:
        refused(lambda t=text: reading.parse_json(t), fragment)
    assert reading.parse_json("[" * reading.MAX_DEPTH + "]" * reading.MAX_DEPTH) is not None
    assert np.isnan(reading.parse_json('{"a": NaN}', allow_nan=True)["a"])


# ------------------------------------------------------------------ recordings


def _check_recording(rec: Recording) -> None:
    assert rec.n_samples >= 2
    assert np.all(np.isfinite(rec.time_s)) and np.all(np.diff(rec.time_s) > 0)
    finite = rec.counts[np.isfinite(rec.counts)]
    assert finite.size >= 2 and np.all(np.abs(finite) <= 1e15)
    assert not np.any(np.isinf(rec.counts))


@FUZZ
@given(data=st.data())
def test_recordings_truncated_anywhere(tmp_path: Path, data: st.DataObject) -> None:
    source = data.draw(st.sampled_from([CSV, ECSV]))
    raw = source.read_bytes()
    cut = data.draw(st.integers(0, len(raw)))
    path = put(tmp_path / f"cut{source.suffix}", raw[:cut])
    value, _ = outcome(lambda: read_recording(path))
    if value is not None:
        _check_recording(value)


@FUZZ
@given(
    row=st.integers(1, 1200),
    column=st.sampled_from([0, 1]),
    token=st.sampled_from(BAD_NUMBERS),
)
def test_csv_recording_cells_replaced(tmp_path: Path, row: int, column: int, token: str) -> None:
    lines = lines_of(CSV)
    cells = lines[row].rstrip("\n").split(",")
    cells[column] = token
    lines[row] = ",".join(cells) + "\n"
    path = put(tmp_path / "cell.csv", "".join(lines))
    value, message = outcome(lambda: read_recording(path))
    if value is not None:
        _check_recording(value)
    if token in ("inf", "-inf", "1e308", "-1e308", "1e999", "abc"):
        assert message is not None and f"{path}:{row + 1}" in message, message


@FUZZ
@given(data=st.data())
def test_ecsv_header_lines_deleted_or_retyped(tmp_path: Path, data: st.DataObject) -> None:
    lines = lines_of(ECSV)
    header = [i for i, line in enumerate(lines) if line.startswith("#")]
    i = data.draw(st.sampled_from(header))
    action = data.draw(st.sampled_from(["delete", "retype", "garble", "duplicate"]))
    if action == "delete":
        del lines[i]
    elif action == "retype":
        lines[i] = (
            lines[i]
            .replace("float64", data.draw(st.sampled_from(["string", "int8", "bool", "complex"])))
            .replace("int64", "string")
        )
    elif action == "garble":
        lines[i] = lines[i][: len(lines[i]) // 2] + ": [{\n"
    else:
        lines.insert(i, lines[i])
    path = put(tmp_path / "edit.ecsv", "".join(lines))
    value, _ = outcome(lambda: read_recording(path))
    if value is not None:
        _check_recording(value)


def _ecsv_header_with(extra_meta: str) -> str:
    return (
        "# %ECSV 1.0\n# ---\n# datatype:\n# - {name: time_s, unit: s, datatype: float64}\n"
        "# - {name: counts, unit: adu, datatype: int64}\n# meta:\n" + extra_meta + "time_s counts\n"
    ) + "".join(f"{0.1 * i:.1f} {100 + (i * 37) % 50}\n" for i in range(1300))


def yaml_alias_bomb(levels: int = 9, width: int = 9) -> str:
    """The billion-laughs header: ``width ** levels`` strings from a few kB."""
    rows = ["#   l0: &l0 [" + ", ".join(["lol"] * width) + "]\n"]
    for k in range(1, levels):
        rows.append(f"#   l{k}: &l{k} [" + ", ".join([f"*l{k - 1}"] * width) + "]\n")
    return _ecsv_header_with("".join(rows))


ECSV_MUST_FAIL = {
    "alias bomb": (yaml_alias_bomb(), "anchors and aliases"),
    "one alias": (_ecsv_header_with("#   a: &x 1\n#   b: *x\n"), "anchors and aliases"),
    "alias after a form feed": (
        _ecsv_header_with("#   a: 1\x0c#   b: &x 1\r#   c: *x\n"),
        "anchors and aliases",
    ),
    "deep nesting": (
        _ecsv_header_with("#   deep: " + "[" * 200 + "]" * 200 + "\n"),
        "nested",
    ),
    "deep block nesting": (
        _ecsv_header_with("".join(f"#   {'  ' * k}k{k}:\n" for k in range(40)) + "#   x: 1\n"),
        "nested",
    ),
    "subtype": (
        _ecsv_header_with("#   a: 1\n").replace(
            "{name: counts, unit: adu, datatype: int64}",
            "{name: counts, datatype: string, subtype: 'float64[1000000,1000]'}",
        ),
        "subtypes",
    ),
    "counts 1e308": (
        _ecsv_header_with("#   a: 1\n").replace("datatype: int64", "datatype: float64")
        + "130.0 1e308\n",
        "1e+308",
    ),
    "counts inf": (
        _ecsv_header_with("#   a: 1\n").replace("datatype: int64", "datatype: float64")
        + "130.0 inf\n",
        "infinite",
    ),
    "time 1e300": (_ecsv_header_with("#   a: 1\n") + "1e300 5\n", "beyond"),
    "no counts column": (
        _ecsv_header_with("#   a: 1\n")
        .replace("# - {name: counts, unit: adu, datatype: int64}\n", "")
        .replace("time_s counts\n", "time_s\n"),
        "not a readable ECSV table",
    ),
    "string counts": (
        _ecsv_header_with("#   a: 1\n").replace("datatype: int64", "datatype: string"),
        "must be numeric",
    ),
    "bad yaml": (_ecsv_header_with("#   a: [1, 2\n"), "ECSV"),
    "one line": ("# %ECSV 1.0", "not a readable ECSV table"),
}


@pytest.mark.parametrize("case", list(ECSV_MUST_FAIL))
def test_ecsv_must_fail(tmp_path: Path, case: str) -> None:
    text, fragment = ECSV_MUST_FAIL[case]
    path = put(tmp_path / "bad.ecsv", text)
    refused(lambda: read_recording(path), str(path), fragment, seconds=10.0)


def test_ecsv_probe_header_reads(tmp_path: Path) -> None:
    rec = read_recording(put(tmp_path / "probe.ecsv", _ecsv_header_with("#   a: 1\n")))
    assert rec.n_samples == 1300 and rec.meta == {"a": 1}


@pytest.mark.parametrize("source", [CSV, ECSV], ids=["csv", "ecsv"])
@pytest.mark.parametrize("encoding", ["utf16", "utf16-no-bom", "latin1", "nul"])
def test_recording_wrong_encodings(tmp_path: Path, source: Path, encoding: str) -> None:
    path = put(tmp_path / f"enc{source.suffix}", encodings(source.read_text("utf-8"))[encoding])
    _, message = outcome(lambda: read_recording(path))
    assert message is not None, "a wrongly encoded recording was read"


# --------------------------------------------------------- BRDF measurements


def _check_measurements(meas: BrdfMeasurements) -> None:
    assert len(meas) > 0
    for values in (meas.theta_i, meas.phi_i, meas.theta_r, meas.phi_r, meas.brdf, meas.weight):
        assert np.all(np.isfinite(values))
    assert np.all(meas.brdf <= 1e8) and np.all(meas.weight <= 1e12) and np.all(meas.weight >= 0)


@FUZZ
@given(data=st.data())
def test_brdf_files_truncated_anywhere(tmp_path: Path, data: st.DataObject) -> None:
    source = data.draw(st.sampled_from([LUMOS, BRDF_CSV]))
    raw = source.read_bytes()
    path = put(tmp_path / f"cut{source.suffix}", raw[: data.draw(st.integers(0, len(raw)))])
    drop_bad = data.draw(st.booleans())
    value, _ = outcome(lambda: read_measurements(path, drop_bad=drop_bad))
    if value is not None:
        _check_measurements(value)


@FUZZ
@given(data=st.data(), token=st.sampled_from(BAD_NUMBERS), drop_bad=st.booleans())
def test_brdf_cells_replaced(
    tmp_path: Path, data: st.DataObject, token: str, drop_bad: bool
) -> None:
    source = data.draw(st.sampled_from([LUMOS, BRDF_CSV]))
    lines = lines_of(source)
    rows = [i for i, ln in enumerate(lines) if ln.strip() and ln.strip()[0] in "-0123456789"]
    i = data.draw(st.sampled_from(rows))
    sep = "," if source is BRDF_CSV else None
    cells = lines[i].split(sep)
    column = data.draw(st.integers(0, len(cells) - 1))
    cells[column] = token
    lines[i] = (sep or " ").join(c.strip() for c in cells) + "\n"
    path = put(tmp_path / f"cell{source.suffix}", "".join(lines))
    value, message = outcome(lambda: read_measurements(path, drop_bad=drop_bad))
    if value is not None:
        _check_measurements(value)
    # 1e308 is a valid azimuth (as a zenith, brdf or weight it is a bad row);
    # LUMOS skips a text line before the first data row as a header.
    header_like = source is LUMOS and column == 0 and i == rows[0]
    if (token in ("abc", "") and not header_like) or (
        not drop_bad and token in ("nan", "inf", "1e999")
    ):
        assert message is not None, (token, lines[i])


def _weighted_csv(tmp_path: Path, weight: str) -> Path:
    lines = lines_of(BRDF_CSV)
    out = []
    for line in lines:
        if line.startswith("theta_i"):
            out.append(line.rstrip("\n") + ",weight\n")
        elif line.strip() and not line.startswith("#"):
            out.append(line.rstrip("\n") + f",{weight}\n")
        else:
            out.append(line)
    return put(tmp_path / "weighted.csv", "".join(out))


@pytest.mark.parametrize("weight", ["1e308", "1e13", "inf", "nan", "-1"])
def test_brdf_weights_out_of_range(tmp_path: Path, weight: str) -> None:
    refused(lambda: read_measurements(_weighted_csv(tmp_path, weight)), "weight")


@pytest.mark.parametrize("source", [LUMOS, BRDF_CSV], ids=["lumos", "csv"])
@pytest.mark.parametrize("encoding", ["utf16", "latin1", "nul"])
def test_brdf_wrong_encodings(tmp_path: Path, source: Path, encoding: str) -> None:
    path = put(tmp_path / f"enc{source.suffix}", encodings(source.read_text("utf-8"))[encoding])
    refused(lambda: read_measurements(path), str(path))


# ------------------------------------------------------------------------ TOML

TOML_READERS: dict[str, tuple[Callable[[Path], Any], Path]] = {
    "telescope": (load_telescope, TELESCOPE),
    "site": (load_site, SITE),
    "materials": (load_material_table, MATERIALS),
}
TOML_VALUES = ('"text"', "true", "[1, 2]", "{ a = 1 }", "nan", "inf", "-1", "1e308", HUGE_INT)


@FUZZ
@given(data=st.data())
def test_toml_profiles_mutated(tmp_path: Path, data: st.DataObject) -> None:
    kind = data.draw(st.sampled_from(list(TOML_READERS)))
    reader, source = TOML_READERS[kind]
    lines = lines_of(source)
    action = data.draw(st.sampled_from(["truncate", "delete", "retype"]))
    values = [i for i, ln in enumerate(lines) if "=" in ln and not ln.lstrip().startswith("#")]
    if action == "truncate":
        text = "".join(lines)
        text = text[: data.draw(st.integers(0, len(text)))]
    elif action == "delete":
        del lines[data.draw(st.sampled_from(values))]
        text = "".join(lines)
    else:
        i = data.draw(st.sampled_from(values))
        key = lines[i].split("=", 1)[0]
        lines[i] = f"{key}= {data.draw(st.sampled_from(TOML_VALUES))}\n"
        text = "".join(lines)
    path = put(tmp_path / f"{kind}.toml", text)
    _, message = outcome(lambda: reader(path))
    if action == "retype" and kind == "materials" and "source" not in key:
        assert message is not None, lines[i]


TOML_MUST_FAIL = {
    "huge integer": ("x = " + HUGE_INT + "\n", "digits"),
    "huge hex integer": ("x = 0x" + "f" * 5000 + "\n", "digits"),
    "deep array": ("x = " + "[" * 5000 + "]" * 5000 + "\n", "nested"),
    "deep inline table": ("x = " + "{ a = " * 3000 + "1" + " }" * 3000 + "\n", "nested"),
    "deep dotted table": ("[" + ".".join(["a"] * 3000) + "]\nx = 1\n", "nested"),
    "syntax": ("x = = 1\n", "invalid TOML"),
}


@pytest.mark.parametrize("kind", list(TOML_READERS))
@pytest.mark.parametrize("case", list(TOML_MUST_FAIL))
def test_toml_must_fail(tmp_path: Path, kind: str, case: str) -> None:
    reader, source = TOML_READERS[kind]
    extra, fragment = TOML_MUST_FAIL[case]
    path = put(tmp_path / "bad.toml", extra + source.read_text("utf-8"))
    refused(lambda: reader(path), str(path), fragment, seconds=10.0)


@pytest.mark.parametrize("kind", list(TOML_READERS))
@pytest.mark.parametrize("encoding", ["utf16", "latin1", "nul"])
def test_toml_wrong_encodings(tmp_path: Path, kind: str, encoding: str) -> None:
    reader, source = TOML_READERS[kind]
    path = put(tmp_path / "enc.toml", encodings(source.read_text("utf-8"))[encoding])
    refused(lambda: reader(path), str(path))


@pytest.mark.parametrize("value", ["1e308", "1e3000", "nan", "-inf", "1e4", "-1", '"3"'])
def test_material_parameters_out_of_range(tmp_path: Path, value: str) -> None:
    text = MATERIALS.read_text("utf-8").replace("n = 1.99", f"n = {value}", 1)
    path = put(tmp_path / "m.toml", text)
    refused(lambda: load_material_table(path), "materials.white_paint.n")


# -------------------------------------------------------------- material JSON


def _table_with_file(tmp_path: Path, target: str) -> Path:
    return put(tmp_path / "table.toml", f'[materials.white_paint]\nfile = "{target}"\n')


@pytest.mark.parametrize("target", ["fifo", "/dev/zero", "dir", "5", '"', "absent.json"])
def test_material_table_file_entries(tmp_path: Path, target: str) -> None:
    if target == "fifo":
        target = str(fifo(tmp_path, "m.json"))
    elif target == "dir":
        (tmp_path / "d").mkdir()
        target = "d"
    elif target == "5":
        path = put(tmp_path / "t.toml", "[materials.white_paint]\nfile = 5\n")
        refused(lambda: load_material_table(path), "file", seconds=5.0)
        return
    elif target == '"':
        target = ""
    path = _table_with_file(tmp_path, target)
    refused(lambda: load_material_table(path), seconds=5.0)


@FUZZ
@given(data=st.data())
def test_material_json_mutated(tmp_path: Path, data: st.DataObject) -> None:
    doc = json.loads(json.dumps(MATERIAL))
    action = data.draw(st.sampled_from(["truncate", "delete", "retype"]))
    key = data.draw(st.sampled_from(sorted(MATERIAL)))
    if action == "delete":
        del doc[key]
        text = json.dumps(doc)
    elif action == "retype":
        doc[key] = data.draw(
            st.sampled_from(["1", None, True, [1.0], {"v": 1}, -1.0, 1e308, 1e30, 10**30])
        )
        text = json.dumps(doc)
    else:
        text = json.dumps(doc, indent=2)
        text = text[: data.draw(st.integers(0, len(text) - 1))]
    path = put(tmp_path / "m.json", text)
    value, message = outcome(lambda: read_material_json(path))
    if action != "retype" or key in {"rmse_pso", "metrics", "settings"}:
        if action == "truncate":
            assert message is not None
    else:
        assert message is not None, (key, doc[key])
    if value is not None:
        assert np.all(np.isfinite(value.to_array()))


MATERIAL_JSON_MUST_FAIL = {
    "nan": json.dumps({**MATERIAL, "n": float("nan")}),
    "infinity": json.dumps({**MATERIAL, "sigma": float("inf")}),
    "overflow": json.dumps(MATERIAL).replace('"n": 3.75', '"n": 1e999'),
    "huge": json.dumps({**MATERIAL, "B": 1e308}),
    "huge int": json.dumps(MATERIAL).replace('"n": 3.75', '"n": ' + HUGE_INT),
    "huge int elsewhere": json.dumps({**MATERIAL, "x": 0}).replace('"x": 0', '"x": ' + HUGE_INT),
    "deep": json.dumps({**MATERIAL, "x": 0}).replace('"x": 0', '"x": ' + "[" * 5000 + "]" * 5000),
    "list": json.dumps([MATERIAL]),
    "garbage": "\x7f ELF garbage {",
    "empty": "",
}


@pytest.mark.parametrize("case", list(MATERIAL_JSON_MUST_FAIL))
def test_material_json_must_fail(tmp_path: Path, case: str) -> None:
    path = put(tmp_path / "m.json", MATERIAL_JSON_MUST_FAIL[case])
    refused(lambda: read_material_json(path), str(path))
    refused(lambda: load_material_table(_table_with_file(tmp_path, "m.json")), "m.json")


@pytest.mark.parametrize("encoding", ["utf16", "latin1", "nul"])
def test_material_json_wrong_encodings(tmp_path: Path, encoding: str) -> None:
    path = put(tmp_path / "m.json", encodings(json.dumps(MATERIAL, indent=2))[encoding])
    refused(lambda: read_material_json(path), str(path))


# ----------------------------------------------------------------------- OBJ

_OBJ_PROBE = """
import json, sys
from rsolc.errors import InputError
from rsolc.reflectance.satellite import load_satellite
for path in sys.argv[2:]:
    print(json.dumps({"file": path}), flush=True)
    try:
        model = load_satellite(path, sys.argv[1])
        print(json.dumps({"ok": model.n_facets, "area": float(model.areas.sum())}), flush=True)
    except InputError as exc:
        print(json.dumps({"error": str(exc)}), flush=True)
"""


def _obj_variants(tmp_path: Path) -> dict[str, bytes]:
    src = MESH.read_bytes()
    rng = np.random.default_rng(15)
    first_v = src.index(b"\nv ") + 1
    out: dict[str, bytes] = {}
    for k, cut in enumerate(sorted(rng.integers(0, len(src), 12))):
        out[f"cut{k}"] = src[:cut]
    for k, at in enumerate(rng.integers(0, len(src), 4)):
        out[f"flip{k}"] = src[:at] + bytes([src[at] ^ 0x5A]) + src[at + 1 :]
    for token in ("nan", "inf", "-1e308", "1e999", "1e5"):
        out[f"vertex_{token}"] = src[:first_v] + f"v {token} 0 0\n".encode() + src[first_v:]
    out["face_index_huge"] = src + b"f 1 2 99999999999\n"
    out["face_index_negative"] = src + b"f -1 -2 -999999\n"
    out["face_words"] = src + b"f a b c\n"
    out["usemtl_unknown"] = src + b"usemtl nothing\nf 1 2 3\n"
    out["mtllib_fifo"] = b"mtllib " + str(fifo(tmp_path, "lib.mtl")).encode() + b"\n" + src
    out["mtllib_zero"] = b"mtllib /dev/zero\n" + src
    text = src.decode("utf-8")
    for name, raw in encodings(text).items():
        out[f"enc_{name}"] = raw
    out["empty"] = b""
    out["garbage"] = rng.bytes(4000)
    return out


# Variants that must be refused (the others may load: a truncation can leave
# a valid mesh, a flipped byte can land in a comment).
_OBJ_MUST_FAIL = (
    "vertex_nan",
    "vertex_inf",
    "vertex_-1e308",
    "vertex_1e999",
    "vertex_1e5",
    "face_index_huge",
    "face_index_negative",
    "usemtl_unknown",
    "mtllib_fifo",
    "mtllib_zero",
    "enc_utf16",
    "enc_utf16-no-bom",
    "enc_nul",
    "empty",
    "garbage",
)


def test_obj_meshes_malformed(tmp_path: Path) -> None:
    """Every variant through the C++ loader in one child process (a crash of
    assimp would end it: the last file it names is the culprit)."""
    variants = _obj_variants(tmp_path)
    paths = [put(tmp_path / f"{name}.obj", raw) for name, raw in variants.items()]
    (tmp_path / "range_a_1p5u.mtl").write_bytes(MESH.with_suffix(".mtl").read_bytes())
    res = subprocess.run(
        [sys.executable, "-c", _OBJ_PROBE, str(MATERIALS), *map(str, paths)],
        capture_output=True,
        text=True,
        timeout=120,
        check=False,
        env=child_env(None),
        preexec_fn=limit_memory(2 << 30),
    )
    records = [json.loads(line) for line in res.stdout.splitlines()]
    assert res.returncode == 0, (records[-1:], res.stderr[-2000:])
    results = {}
    for head, body in zip(records[::2], records[1::2], strict=True):
        results[Path(head["file"]).stem] = body
    assert set(results) == set(variants)
    for name, body in results.items():
        if "error" in body:
            error = body["error"]
            assert len(error.splitlines()) == 1 and error.isprintable(), error
            assert error.startswith(str(tmp_path)), error
        else:
            assert name not in _OBJ_MUST_FAIL, (name, body)
            assert body["ok"] > 0 and np.isfinite(body["area"])


# ------------------------------------------------------------- model sidecars


def _model_copy(tmp_path: Path, sidecar: str | bytes | None = None) -> Path:
    """``tmp_path/m.keras`` with the shipped paper model's files, the sidecar replaced."""
    model = tmp_path / "m.keras"
    model.symlink_to(MODEL)
    model.with_name("m.keras.npz").symlink_to(MODEL.with_name("paper.keras.npz"))
    text = MODEL.with_name("paper.keras.json").read_bytes() if sidecar is None else sidecar
    put(model.with_name("m.keras.json"), text)
    return model


def _sidecar() -> dict[str, Any]:
    return dict(json.loads(MODEL.with_name("paper.keras.json").read_text("utf-8")))


def _edit(**changes: Any) -> str:
    doc = _sidecar()
    for dotted, value in changes.items():
        *parents, last = dotted.split("__")
        target = doc
        for p in parents:
            target = target[p]
        if value is _DELETE:
            del target[last]
        else:
            target[last] = value
    return json.dumps(doc)


_DELETE = object()
NAMES = ["accelerating", "inactive", "stabilizing", "tumbling"]
SIDECAR_MUST_FAIL: dict[str, tuple[str, str]] = {
    "0 classes": (_edit(class_names=[]), "class_names"),
    "3 classes": (_edit(class_names=NAMES[:3]), "4 outputs"),
    "5 classes": (_edit(class_names=[*NAMES, "spinning"]), "4 outputs"),
    "repeated class": (_edit(class_names=[*NAMES[:3], NAMES[0]]), "distinct"),
    "empty class": (_edit(class_names=[*NAMES[:3], ""]), "non-empty"),
    "number class": (_edit(class_names=[*NAMES[:3], 4]), "non-empty"),
    "class names string": (_edit(class_names="abcd"), "class_names"),
    "no class names": (_edit(class_names=_DELETE), "class_names"),
    "rate 0": (_edit(preprocessing__rate_hz=0), "rate_hz"),
    "rate -10": (_edit(preprocessing__rate_hz=-10), "rate_hz"),
    "rate 1e308": (_edit(preprocessing__rate_hz=1e308), "rate_hz"),
    "rate string": (_edit(preprocessing__rate_hz="10"), "rate_hz"),
    "length string": (_edit(preprocessing__length="1200"), "length"),
    "length float": (_edit(preprocessing__length=1200.0), "length"),
    "length 0": (_edit(preprocessing__length=0), "length"),
    "length 1e9": (_edit(preprocessing__length=10**9), "length"),
    "length mismatch": (_edit(preprocessing__length=600), "the network takes 1200"),
    "min samples": (_edit(preprocessing__min_samples=5000), "min_samples"),
    "channels": (_edit(preprocessing__channels=["counts", "x"]), "channels"),
    "channel count": (_edit(preprocessing__channels=["counts", "mask"]), "channels"),
    "unknown key": (_edit(preprocessing__extra=1), "unknown keys"),
    "preprocessing list": (_edit(preprocessing=[1200]), "preprocessing"),
    "hyper list": (_edit(hyper=[1]), "hyper"),
    "hyper unknown": (_edit(hyper__warp=9), "hyper.warp"),
    "time reversal": (_edit(hyper__time_reversal=5), "time_reversal"),
    "format": (_edit(format="other"), "rsolc-model"),
    "format version": (_edit(format_version=2), "format_version"),
    "nan": (_edit(seed=0).replace('"seed": 0', '"seed": NaN'), "NaN"),
    "huge int": (_edit(seed=0).replace('"seed": 0', '"seed": ' + HUGE_INT), "digits"),
    "deep": (_edit(seed=0).replace('"seed": 0', '"seed": ' + "[" * 3000 + "]" * 3000), "nested"),
    "garbage": ("\x00\x01 not json", "not an rsolc model"),
    "top list": ("[1, 2]", "rsolc-model"),
}


@pytest.mark.parametrize("case", list(SIDECAR_MUST_FAIL))
def test_sidecar_must_fail(tmp_path: Path, case: str) -> None:
    text, fragment = SIDECAR_MUST_FAIL[case]
    model = _model_copy(tmp_path, text)
    refused(lambda: load_classifier(model), "not an rsolc model", fragment)


def test_sidecar_unchanged_loads(tmp_path: Path) -> None:
    clf = load_classifier(_model_copy(tmp_path))
    assert clf.class_names == tuple(NAMES) and clf.preprocessing.length == 1200


@FUZZ
@given(data=st.data())
def test_sidecar_mutated(tmp_path: Path, data: st.DataObject) -> None:
    doc = _sidecar()
    action = data.draw(st.sampled_from(["truncate", "delete", "retype"]))
    section = data.draw(st.sampled_from(["top", "preprocessing", "hyper"]))
    target = doc if section == "top" else doc[section]
    key = data.draw(st.sampled_from(sorted(target)))
    if action == "delete":
        del target[key]
    elif action == "retype":
        target[key] = data.draw(st.sampled_from(["x", None, -1, 0, 1e308, [], {}, True]))
    text = json.dumps(doc, indent=1)
    if action == "truncate":
        text = text[: data.draw(st.integers(0, len(text) - 1))]
    sub = Path(tempfile.mkdtemp(dir=tmp_path))
    value, _ = outcome(lambda: load_classifier(_model_copy(sub, text)))
    if value is not None:
        assert len(value.class_names) == 4 and value.preprocessing.rate_hz > 0


# ------------------------------------------------------------------ .npz weights


def _npz_member(array_header: dict[str, Any], body: bytes) -> bytes:
    """A raw .npy member: the version 1.0 header given, then ``body``."""
    buf = io.BytesIO()
    np.lib.format.write_array_header_1_0(buf, array_header)
    return buf.getvalue() + body


def _npz_with(tmp_path: Path, name: str, members: dict[str, bytes]) -> Path:
    """The shipped paper weights with some members added or replaced."""
    path = tmp_path / name
    with (
        zipfile.ZipFile(MODEL.with_name("paper.keras.npz")) as src,
        zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as out,
    ):
        for info in src.infolist():
            if info.filename not in members:
                out.writestr(info.filename, src.read(info))
        for member, raw in members.items():
            out.writestr(member, raw)
    return path


def npz_header_lie(tmp_path: Path) -> Path:
    """A member whose header declares 400 million float64s (3.2 GB) in 1 kB."""
    header = {"descr": "<f8", "fortran_order": False, "shape": (400_000_000,)}
    return _npz_with(tmp_path, "lie.npz", {"layer1.kernel.npy": _npz_member(header, b"\0" * 1024)})


def npz_zero_bomb(tmp_path: Path) -> Path:
    """A consistent member of 40 MB of zeros: a 40 kB file declaring 1000x its size."""
    header = {"descr": "<f8", "fortran_order": False, "shape": (5_000_000,)}
    path = tmp_path / "bomb.npz"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as out, out.open("zeros.npy", "w") as f:
        f.write(_npz_member(header, b""))
        chunk = b"\0" * (1 << 20)
        for _ in range(40_000_000 // len(chunk)):
            f.write(chunk)
        f.write(b"\0" * (40_000_000 % len(chunk)))
    return path


def test_npz_declared_sizes_are_capped(tmp_path: Path) -> None:
    refused(lambda: load_exported(npz_header_lie(tmp_path)), "declares", seconds=10.0)
    refused(lambda: load_exported(npz_zero_bomb(tmp_path)), "declare more than", seconds=10.0)
    obj = {"descr": "|O", "fortran_order": False, "shape": (3,)}
    path = _npz_with(tmp_path, "obj.npz", {"layer1.kernel.npy": _npz_member(obj, b"x" * 40)})
    refused(lambda: load_exported(path), "not accepted")


@FUZZ
@given(data=st.data())
def test_npz_truncated_or_flipped(tmp_path: Path, data: st.DataObject) -> None:
    raw = bytearray(MODEL.with_name("paper.keras.npz").read_bytes())
    if data.draw(st.booleans()):
        raw = raw[: data.draw(st.integers(0, len(raw) - 1))]
    else:
        for _ in range(data.draw(st.integers(1, 4))):
            at = data.draw(st.integers(0, len(raw) - 1))
            raw[at] ^= data.draw(st.integers(1, 255))
    path = put(tmp_path / "w.npz", bytes(raw))
    value, _ = outcome(lambda: load_exported(path))
    if value is not None:
        assert isinstance(value, list) and value


# ----------------------------------------------------- curves with no information


def _csv_curve(tmp_path: Path, name: str, times: Any, counts: Any) -> Path:
    rows = "".join(f"{float(t)!r},{c}\n" for t, c in zip(times, counts, strict=True))
    return put(tmp_path / name, "time,counts\n" + rows)


def test_classify_refuses_curves_without_information(tmp_path: Path) -> None:
    from rsolc.ml.classifier import load_classifier as load

    clf = load(MODEL)
    t = np.arange(1300) / 10.0

    def prepared(path: Path) -> Any:
        return clf.prepare_recording(read_recording(path, min_samples=100))

    constant = _csv_curve(tmp_path, "constant.csv", t, [500] * t.size)
    refused(lambda: prepared(constant), "constant")
    slow = _csv_curve(tmp_path, "slow.csv", np.arange(1300) * 1000.0, np.arange(1300) % 7)
    refused(lambda: prepared(slow), "sampled every 1000 s")
    huge = _csv_curve(tmp_path, "huge.csv", t, ["1e308"] * t.size)
    refused(lambda: prepared(huge), "beyond")
    nan_inf = _csv_curve(tmp_path, "inf.csv", t, ["nan"] * 1299 + ["inf"])
    refused(lambda: prepared(nan_inf), "infinite")
    good = _csv_curve(tmp_path, "ok.csv", t, (100 + 50 * np.sin(t)).round())
    assert np.all(np.isfinite(prepared(good)))


# ------------------------------------------------------------------- the real CLI


def test_cli_recordings(tmp_path: Path) -> None:
    bomb = put(tmp_path / "bomb.ecsv", yaml_alias_bomb(levels=12, width=10))
    assert bomb.stat().st_size > 1000
    one_line_exit_2(cli("classify", bomb, cwd=tmp_path, timeout=30), "anchors and aliases")
    pipe = fifo(tmp_path, "pipe.csv")
    one_line_exit_2(cli("classify", pipe, cwd=tmp_path, timeout=30), "FIFO")
    one_line_exit_2(cli("classify", "/dev/zero", cwd=tmp_path, timeout=30), "character device")
    t = np.arange(1300) / 10.0
    constant = _csv_curve(tmp_path, "c.csv", t, [7] * t.size)
    one_line_exit_2(cli("classify", constant, "-m", MODEL, cwd=tmp_path), "constant")
    slow = _csv_curve(tmp_path, "s.csv", np.arange(1300) * 1000.0, np.arange(1300) % 9)
    one_line_exit_2(cli("classify", slow, "-m", MODEL, cwd=tmp_path), "sampled every")
    huge = _csv_curve(tmp_path, "h.csv", t, ["1e308"] * t.size)
    out = tmp_path / "curve.png"
    one_line_exit_2(cli("plot", "curve", huge, "-o", out, cwd=tmp_path), "beyond", outputs=(out,))
    cut = put(tmp_path / "cut.ecsv", ECSV.read_bytes()[:20000])
    one_line_exit_2(cli("classify", cut, cwd=tmp_path), str(cut))


def test_cli_brdf(tmp_path: Path) -> None:
    out = tmp_path / "m.json"
    heavy = _weighted_csv(tmp_path, "1e308")
    one_line_exit_2(
        cli("fit-brdf", heavy, "-o", out, *TINY, cwd=tmp_path), "weight", outputs=(out,)
    )
    lumos = put(tmp_path / "l.txt", encodings(LUMOS.read_text("utf-8"))["utf16"])
    one_line_exit_2(
        cli("fit-brdf", lumos, "-o", out, *TINY, cwd=tmp_path), "UTF-16", outputs=(out,)
    )
    pipe = fifo(tmp_path, "scan.csv")
    one_line_exit_2(
        cli("fit-brdf", pipe, "-o", out, *TINY, cwd=tmp_path, timeout=30), "FIFO", outputs=(out,)
    )
    material = put(tmp_path / "bad.json", MATERIAL_JSON_MUST_FAIL["deep"])
    figure = tmp_path / "b.png"
    one_line_exit_2(
        cli("plot", "brdf", material, "--theta-i", "10", "-o", figure, cwd=tmp_path),
        "nested",
        outputs=(figure,),
    )


def test_cli_profiles_and_meshes(tmp_path: Path) -> None:
    huge = put(tmp_path / "tel.toml", "x = " + HUGE_INT + "\n" + TELESCOPE.read_text("utf-8"))
    data = tmp_path / "d.h5"
    one_line_exit_2(
        cli("simulate", "-n", "4", "--telescope", huge, "-o", data, cwd=tmp_path),
        "digits",
        outputs=(data,),
    )
    table = _table_with_file(tmp_path, str(fifo(tmp_path, "m.json")))
    one_line_exit_2(cli("mesh-info", MESH, "--materials", table, cwd=tmp_path, timeout=30), "FIFO")
    zero = _table_with_file(tmp_path, "/dev/zero")
    one_line_exit_2(cli("mesh-info", MESH, "--materials", zero, cwd=tmp_path), "device")
    for name, raw in [
        ("nul.obj", MESH.read_bytes().replace(b"\nv ", b"\n\0v ", 1)),
        ("nan.obj", MESH.read_bytes().replace(b"\nv ", b"\nv nan 0 0\nv ", 1)),
        ("lib.obj", b"mtllib " + str(fifo(tmp_path, "x.mtl")).encode() + b"\n" + MESH.read_bytes()),
    ]:
        one_line_exit_2(cli("mesh-info", put(tmp_path / name, raw), cwd=tmp_path, timeout=30))


def test_cli_models(tmp_path: Path) -> None:
    for k, case in enumerate(["3 classes", "rate 0", "garbage", "deep"]):
        sub = tmp_path / str(k)
        sub.mkdir()
        model = _model_copy(sub, SIDECAR_MUST_FAIL[case][0])
        one_line_exit_2(cli("classify", CSV, "-m", model, cwd=sub), "not an rsolc model")
    for k, make in enumerate([npz_header_lie, npz_zero_bomb]):
        sub = tmp_path / f"npz{k}"
        sub.mkdir()
        model = _model_copy(sub)
        model.with_name("m.keras.npz").unlink()
        make(sub).rename(model.with_name("m.keras.npz"))
        one_line_exit_2(cli("classify", CSV, "-m", model, cwd=sub, timeout=30), "m.keras.npz")
