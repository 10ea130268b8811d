"""Light-curve recordings: the ECSV round trip, plain CSV input, its errors,
and curves taken from a dataset (rsolc.recordings)."""

from __future__ import annotations

import json
import math
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rsolc.dataset.store import dataset_curve, load_curve
from rsolc.errors import InputError
from rsolc.recordings import Recording, as_recording, read_recording, write_recording
from rsolc.recordings.layout import column_unit
from rsolc.recordings.utc import parse_utc

T0 = datetime(2024, 3, 1, 12, 0, 0, tzinfo=timezone.utc).timestamp()
MATERIALS = ("aluminum", "solar_panel", "white_paint")


def curve_series(n: int = 20) -> dict[str, np.ndarray]:
    """A small simulated-looking curve: time, counts, the simulator's series."""
    t = np.arange(n) / 10.0
    counts = np.round(1000 + 300 * np.sin(t)).astype(np.float64)
    counts[3] = np.nan  # a gap
    return {
        "time_s": t,
        "counts": counts,
        "electrons": 2000 + 600 * np.sin(t),
        "variance": 2500 + 600 * np.sin(t),
        "snr": 40 + 5 * np.sin(t),
        "magnitude": 11 - 0.3 * np.sin(t),
        "elevation_deg": 40 + t,
        "range_km": 900 - t,
        "angular_rate_deg_s": np.full(n, 0.7),
        "illumination": np.ones(n),
        "area_white_paint": (0.002 + 0.001 * np.cos(t)).astype(np.float32),
    }


def curve_meta() -> dict[str, Any]:
    return {
        "class": "tumbling",
        "maneuver": {"kind": "tumbling", "omega0_deg_s": 12.5, "duration_s": 2.0},
        "axis": np.array([0.0, 0.6, 0.8]),
        "initial_orientation": np.eye(3),
        "pass_id": np.int64(7),
        "t0_unix": T0,
        "peak_snr": np.float32(45.0),
        "tle": {
            "name": "RANGE-A",
            "line1": "1 44369U 19038AA  24061.50000000  .00016717  00000-0  10270-3 0  9005",
            "line2": "2 44369  24.0000 247.4627 0006703 130.5360 325.0288 15.49815308 12345",
        },
        "telescope": {
            "path": "data/telescope.toml",
            "sha256": "ab" * 32,
            "toml": ["[telescope]", "", "aperture_m = 0.25  # m"],
        },
        "mesh": {"path": "data/meshes/range_a.obj", "sha256": "cd" * 32},
        "flags": [True, None, 3],
    }


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


# ----------------------------------------------------------------------------- ECSV


def test_ecsv_round_trip(tmp_path: Path) -> None:
    series = curve_series()
    path = write_recording(tmp_path / "curve.ecsv", series, curve_meta())
    assert path.read_text(encoding="utf-8").startswith("# %ECSV")
    rec = read_recording(path)
    assert rec.source == path
    np.testing.assert_array_equal(rec.time_s, series["time_s"])
    np.testing.assert_array_equal(rec.counts, series["counts"])  # NaN gap kept
    assert math.isnan(rec.counts[3])
    assert list(rec.series) == [k for k in series if k not in ("time_s", "counts")]
    for name, values in rec.series.items():
        assert values.dtype == np.float64
        np.testing.assert_array_equal(values, np.asarray(series[name], dtype=np.float64))
    assert rec.units == {
        "time_s": "s",
        "counts": "adu",
        "electrons": "electron",
        "variance": "electron2",
        "magnitude": "mag",
        "elevation_deg": "deg",
        "range_km": "km",
        "angular_rate_deg_s": "deg / s",
        "area_white_paint": "m2",
    }
    meta = rec.meta
    assert meta["rsolc_recording_version"] == 1
    assert isinstance(meta["rsolc_version"], str)
    expected = json.loads(
        json.dumps({k: v.tolist() if hasattr(v, "tolist") else v for k, v in curve_meta().items()})
    )
    for key, value in expected.items():
        assert meta[key] == value, key
    assert type(meta["tle"]) is dict  # plain dicts, not astropy's OrderedDict


def test_ecsv_columns_as_astropy_sees_them(tmp_path: Path) -> None:
    from astropy.table import Table  # type: ignore[import-untyped,unused-ignore]

    path = write_recording(tmp_path / "curve.ecsv", curve_series(), curve_meta())
    table = Table.read(path, format="ascii.ecsv")
    assert table.colnames[:3] == ["time_s", "t_utc", "counts"]
    assert table["t_utc"][0] == "2024-03-01T12:00:00.000Z"
    assert table["t_utc"][11] == "2024-03-01T12:00:01.100Z"
    assert str(table["variance"].unit) == "electron2"
    assert str(table["angular_rate_deg_s"].unit) == "deg / s"
    assert table["snr"].unit is None and table["illumination"].unit is None
    assert table["area_white_paint"].dtype == np.float32


def test_integer_counts_are_written_as_integers(tmp_path: Path) -> None:
    from astropy.table import Table  # type: ignore[import-untyped,unused-ignore]

    series = {"time_s": np.arange(4.0), "counts": np.array([1.0, 2.0, 3.0, 4.0])}
    path = write_recording(tmp_path / "c.ecsv", series, {})
    table = Table.read(path, format="ascii.ecsv")
    assert table["counts"].dtype.kind == "i"
    assert "t_utc" not in table.colnames  # no t0_unix
    rec = read_recording(path)
    assert rec.counts.dtype == np.float64 and rec.series == {}
    # Recording.write gives the same file back.
    again = rec.write(tmp_path / "again.ecsv")
    np.testing.assert_array_equal(read_recording(again).counts, rec.counts)


def test_write_refuses_what_ecsv_cannot_keep(tmp_path: Path) -> None:
    base = {"time_s": np.arange(3.0), "counts": np.ones(3)}
    with pytest.raises(ValueError, match="line breaks"):
        write_recording(tmp_path / "a.ecsv", base, {"site": {"toml": "a = 1\nb = 2\n"}})
    with pytest.raises(TypeError, match="keys must be strings"):
        write_recording(tmp_path / "a.ecsv", base, {"x": {1: 2}})
    with pytest.raises(ValueError, match="'counts'"):
        write_recording(tmp_path / "a.ecsv", {"time_s": np.arange(3.0)}, {})
    with pytest.raises(ValueError, match="samples"):
        write_recording(tmp_path / "a.ecsv", {**base, "snr": np.ones(2)}, {})
    assert list(tmp_path.iterdir()) == []  # nothing half-written
    write_recording(tmp_path / "a.ecsv", base, {})
    with pytest.raises(InputError, match="exists"):
        write_recording(tmp_path / "a.ecsv", base, {}, overwrite=False)


def test_ecsv_unknown_unit_is_kept_without_a_warning(tmp_path: Path) -> None:
    path = write(
        tmp_path / "u.ecsv",
        "# %ECSV 1.0\n# ---\n# datatype:\n# - {name: time_s, datatype: float64}\n"
        "# - {name: counts, unit: furlongs_per_fortnight, datatype: float64}\n"
        "# schema: astropy-2.0\ntime_s counts\n0.0 1.0\n0.1 2.0\n",
    )
    rec = read_recording(path)
    assert rec.units == {"counts": "furlongs_per_fortnight"}


def test_ecsv_errors_name_the_file_and_line(tmp_path: Path) -> None:
    path = write_recording(tmp_path / "c.ecsv", curve_series(5), {})
    lines = path.read_text(encoding="utf-8").splitlines()
    first_data = next(i for i, ln in enumerate(lines) if ln.startswith("time_s ")) + 2
    lines[first_data + 2 - 1] = lines[first_data + 2 - 1].replace("0.2 ", "0.1 ", 1)
    write(path, "\n".join(lines) + "\n")
    with pytest.raises(InputError) as err:
        read_recording(path)
    assert str(err.value).startswith(f"{path}:{first_data + 2}: duplicated time")
    missing = write(
        tmp_path / "m.ecsv",
        "# %ECSV 1.0\n# ---\n"
        "# datatype:\n# - {name: time_s, datatype: float64}\n"
        "# schema: astropy-2.0\ntime_s\n0.0\n",
    )
    with pytest.raises(
        InputError, match=r"m\.ecsv: missing column 'counts'; found columns: time_s"
    ):
        read_recording(missing)
    broken = write(tmp_path / "b.ecsv", "# %ECSV 1.0\n# ---\n# datatype: [\n")
    with pytest.raises(InputError, match=r"b\.ecsv: not a readable ECSV table"):
        read_recording(broken)


# ------------------------------------------------------------------------ plain CSV


def test_csv_with_seconds(tmp_path: Path) -> None:
    path = write(
        tmp_path / "obs.csv",
        "# observed 2024-03-01\n"
        "time, counts, filter\n"
        "100.0, 5, V\n"
        "100.1,  , V\n"
        "\n"
        "100.2, 7.5, V\n"
        "100.3, nan, V\n"
        "100.4, 9, V\n",
    )
    rec = read_recording(path)
    np.testing.assert_allclose(rec.time_s, [0.0, 0.1, 0.2, 0.3, 0.4], atol=1e-12)
    np.testing.assert_array_equal(rec.counts, [5.0, np.nan, 7.5, np.nan, 9.0])
    assert rec.series == {} and rec.meta == {} and rec.source == path


def test_csv_with_iso_times(tmp_path: Path) -> None:
    path = write(
        tmp_path / "obs.csv",
        '"time","counts"\n'
        "2024-03-01T12:00:00Z,10\n"
        "2024-03-01T12:00:00.250Z,11\n"
        "2024-03-01T13:00:00.5+01:00,12\n"  # = 12:00:00.5 UTC
        "2024-03-01 12:00:01,13\n",  # naive: UTC
    )
    rec = read_recording(path)
    np.testing.assert_allclose(rec.time_s, [0.0, 0.25, 0.5, 1.0])
    assert rec.meta["t0_unix"] == T0
    assert parse_utc("2024-03-01T12:00:00z") == datetime.fromtimestamp(T0, timezone.utc)


BAD_CSV = {
    # name: (text, min_samples, line, fragment)
    "missing column": (
        "time,count\n0,1\n1,2\n",
        2,
        1,
        "missing column 'counts' (or 'mag'); found columns: 'time', 'count'",
    ),
    "non-numeric counts": ("time,counts\n0,1\n1,2\n2,  abc\n", 2, 4, "counts: expected a number"),
    "duplicated time": (
        "time,counts\n0,1\n1,2\n1,3\n",
        2,
        4,
        "duplicated time: '1' is also the time on line 3",
    ),
    "decreasing time": (
        "time,counts\n0,1\n2,2\n# comment\n1,3\n",
        2,
        5,
        "times must increase: '1' comes after '2' on line 3",
    ),
    "decreasing iso time": (
        "time,counts\n2024-03-01T12:00:01Z,1\n2024-03-01T12:00:00Z,2\n",
        2,
        3,
        "times must increase",
    ),
    "bad timestamp": (
        "time,counts\n2024-03-01T12:00:00Z,1\nyesterday,2\n",
        2,
        3,
        "expected an ISO-8601 UTC timestamp",
    ),
    "seconds then text": ("time,counts\n0,1\nnoon,2\n", 2, 3, "expected seconds"),
    "wrong field count": ("time,counts\n0,1\n1\n", 2, 3, "expected 2 comma-separated values"),
    "all NaN": ("time,counts\n0,\n1,nan\n2,\n", 2, None, "counts are all NaN or empty"),
    "too few samples": (
        "time,counts\n0,1\n1,\n2,3\n",
        5,
        None,
        "2 samples with counts; at least 5 are needed",
    ),
    "header only": ("time,counts\n", 2, 1, "no samples"),
}


@pytest.mark.parametrize("case", list(BAD_CSV))
def test_csv_errors_name_the_file_and_line(tmp_path: Path, case: str) -> None:
    text, min_samples, line, fragment = BAD_CSV[case]
    path = write(tmp_path / "bad.csv", text)
    with pytest.raises(InputError) as err:
        read_recording(path, min_samples=min_samples)
    message = str(err.value)
    where = f"{path}:{line}:" if line is not None else f"{path}: "
    assert message.startswith(where), message
    assert fragment in message, message
    assert "\n" not in message
    assert err.value.path == str(path) and err.value.line == line


def test_csv_non_numeric_counts_gives_the_column(tmp_path: Path) -> None:
    path = write(tmp_path / "bad.csv", "time,counts\n0,1\n1,  x7\n")
    with pytest.raises(InputError) as err:
        read_recording(path)
    assert str(err.value).startswith(f"{path}:3:5: counts: expected a number")


def test_unreadable_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="recording not found"):
        read_recording(tmp_path / "nothing.csv")
    with pytest.raises(InputError, match="not a file"):
        read_recording(tmp_path)
    binary = tmp_path / "b.csv"
    binary.write_bytes(b"time,counts\n\xff\xfe\n")
    with pytest.raises(InputError, match="not UTF-8"):
        read_recording(binary)
    with pytest.raises(InputError, match="empty file"):
        read_recording(write(tmp_path / "e.csv", "# only a comment\n\n"))


# -------------------------------------------------------------------------- datasets


def fake_dataset(n: int = 8, n_t: int = 50, seed: int = 0) -> dict[str, Any]:
    """Arrays in the layout of rsolc.dataset.jobs (what read_dataset returns, less
    ``attrs``, ``class_names`` and ``config``)."""
    rng = np.random.default_rng(seed)
    t = np.arange(n_t) / 10.0
    frac = np.linspace(0.0, 1.0, n_t)
    elevation = (30 + 50 * np.sin(np.pi * (0.2 + 0.6 * frac)))[None, :] * rng.uniform(
        0.6, 1.0, (n, 1)
    )
    rate = rng.uniform(2.0, 20.0, (n, 1))
    electrons = 3000 * (1.2 + np.sin(np.radians(rate * t)))
    magnitude = 11.0 - 2.5 * np.log10(electrons / 3000)
    magnitude[0, :5] = np.inf  # nothing reflected
    kinds = ["accelerating_constant", "inactive", "stabilizing_damped", "tumbling"]
    data: dict[str, Any] = {
        "counts": rng.poisson(electrons / 2).astype(np.int32),
        "labels": (np.arange(n) % 4).astype(np.int8),
        "split": (np.arange(n) % 5 == 4).astype(np.uint8),
        "time_s": t,
        "meta/curve_index": np.arange(n, dtype=np.int64),
        "meta/kind": np.array([kinds[i % 4] for i in range(n)], dtype="S"),
        "meta/omega0_deg_s": np.where(np.arange(n) % 4 == 1, 0.0, rate[:, 0]),
        "meta/half_life_s": np.where(np.arange(n) % 4 == 2, 40.0, 0.0),
        "meta/period_s": np.where(np.arange(n) % 4 == 2, 30.0, 0.0),
        "meta/alpha_deg_s2": np.where(np.arange(n) % 4 == 0, 0.1, 0.0),
        "meta/axis": np.tile([0.0, 0.0, 1.0], (n, 1)),
        "meta/initial_orientation": np.tile(np.eye(3), (n, 1, 1)),
        "meta/pass_id": np.arange(n, dtype=np.int64) % 3,
        "meta/window_offset_s": rng.uniform(0, 100, n),
        "meta/t0_unix": T0 + 600.0 * np.arange(n),
        "meta/peak_snr": np.array([5.0, 12.0, 17.0, 22.0, 27.0, 33.0, 45.0, 80.0])[:n],
        "meta/n_magnitude_peaks": np.arange(n, dtype=np.int32),
        "meta/min_elevation_deg": elevation.min(axis=1),
        "meta/max_elevation_deg": elevation.max(axis=1),
        "series/electrons": electrons.astype(np.float32),
        "series/variance": (electrons + 100).astype(np.float32),
        "series/snr": (electrons / np.sqrt(electrons + 100)).astype(np.float32),
        "series/magnitude": magnitude.astype(np.float32),
        "series/elevation_deg": elevation.astype(np.float32),
        "series/range_km": (600 / np.sin(np.radians(elevation))).astype(np.float32),
        "series/phase_angle_deg": (40 + 80 * frac[None, :] + 10 * rng.random((n, n_t))).astype(
            np.float32
        ),
        "series/sun_altitude_deg": np.full((n, n_t), -15.0, dtype=np.float32),
        "series/illumination": np.ones((n, n_t), dtype=np.float32),
        "series/angular_rate_deg_s": np.full((n, n_t), 0.8, dtype=np.float32),
    }
    for k, name in enumerate(MATERIALS):
        area = 0.004 * np.clip(np.sin(np.radians(rate * t) + k), 0, None)
        data[f"series/area_{name}"] = area.astype(np.float32)
    return data


def write_fake_dataset(path: Path, n: int = 8, n_t: int = 50) -> Path:
    """A dataset file as rsolc.dataset.jobs writes it, small."""
    import h5py

    from rsolc.dataset.draws import SimulationConfig

    cfg = SimulationConfig(n_curves=n, seed=0, duration_s=n_t / 10.0, rate_hz=10.0)
    with h5py.File(path, "w") as f:
        for name, value in fake_dataset(n, n_t).items():
            f.create_dataset(name, data=value)
        f.attrs["format"] = "rsolc-dataset"
        f.attrs["format_version"] = 1
        f.attrs["rsolc_version"] = "0.1.0"
        f.attrs["class_names"] = np.array(
            ["accelerating", "inactive", "stabilizing", "tumbling"], dtype="S"
        )
        f.attrs["config"] = cfg.to_json()
        inputs = ("passes", "mesh", "materials", "telescope", "site")
        f.attrs["inputs"] = json.dumps({k: f"inputs/{k}.x" for k in inputs})
        f.attrs["input_sha256"] = json.dumps({k: "0" * 64 for k in inputs})
        f.attrs["profiles"] = json.dumps(
            {k: f"[{k}]\nname = 'x'\n" for k in ("materials", "telescope", "site")}
        )
        f.attrs["created_utc"] = "2024-03-01T12:00:00+00:00"
    return path


def test_dataset_curve(tmp_path: Path) -> None:
    from rsolc.dataset.store import read_dataset

    data = read_dataset(write_fake_dataset(tmp_path / "d.h5"))
    rec = dataset_curve(data, 6)
    assert rec.n_samples == 50
    np.testing.assert_array_equal(rec.counts, data["counts"][6].astype(np.float64))
    assert list(rec.series)[:4] == ["electrons", "variance", "snr", "magnitude"]
    assert [k for k in rec.series if k.startswith("area_")] == [f"area_{m}" for m in MATERIALS]
    meta = rec.meta
    assert meta["class"] == "stabilizing" and meta["split"] == "train"
    assert meta["maneuver"] == {
        "kind": "stabilizing_damped",
        "omega0_deg_s": pytest.approx(data["meta/omega0_deg_s"][6]),
        "half_life_s": 40.0,
        "period_s": 30.0,
        "alpha_deg_s2": 0.0,
        "duration_s": 5.0,
    }
    assert meta["peak_snr"] == 45.0 and meta["t0_unix"] == T0 + 3600.0
    assert meta["initial_orientation"] == np.eye(3).tolist()
    assert meta["telescope"] == {
        "path": "inputs/telescope.x",
        "sha256": "0" * 64,
        "toml": ["[telescope]", "name = 'x'"],
    }
    assert meta["mesh"] == {"path": "inputs/mesh.x", "sha256": "0" * 64}
    assert dataset_curve(data, 4).meta["split"] == "test"
    # It writes and reads back as a recording.
    back = read_recording(rec.write(tmp_path / "c6.ecsv"))
    assert back.meta["maneuver"]["kind"] == "stabilizing_damped"
    np.testing.assert_allclose(back.series["area_aluminum"], rec.series["area_aluminum"])
    for bad in (-1, 8):
        with pytest.raises(InputError, match="out of range: the dataset has 8 curves"):
            dataset_curve(data, bad)


def test_load_curve_reads_one_row_or_a_recording(tmp_path: Path) -> None:
    import h5py

    from rsolc.dataset.store import read_dataset

    path = write_fake_dataset(tmp_path / "d.h5")
    whole = dataset_curve(read_dataset(path), 5)
    row = load_curve(path, 5)
    assert row.source == path
    np.testing.assert_array_equal(row.counts, whole.counts)
    np.testing.assert_array_equal(row.time_s, whole.time_s)
    assert row.series.keys() == whole.series.keys()
    for name in row.series:
        np.testing.assert_array_equal(row.series[name], whole.series[name])
    assert row.meta == whole.meta
    with pytest.raises(InputError) as err:
        load_curve(path, 8)
    assert str(err.value).startswith(f"{path}: --index 8 is out of range")
    ecsv = whole.write(tmp_path / "c.ecsv")
    assert load_curve(ecsv, 3).meta["dataset_index"] == 5  # index ignored
    other = tmp_path / "other.h5"
    with h5py.File(other, "w") as f:
        f.create_dataset("x", data=np.arange(3))
    with pytest.raises(InputError, match="not an rsolc dataset"):
        load_curve(other)
    with pytest.raises(InputError, match="file not found"):
        load_curve(tmp_path / "none.h5")


def test_as_recording_and_units() -> None:
    series = curve_series(6)
    rec = as_recording({**series, "meta": {"class": "inactive"}})
    assert isinstance(rec, Recording) and rec.meta == {"class": "inactive"}
    assert "snr" in rec.series and "time_s" not in rec.series
    nested = as_recording(
        {"time_s": series["time_s"], "counts": series["counts"], "series": {"snr": series["snr"]}}
    )
    assert list(nested.series) == ["snr"]
    assert as_recording(rec) is rec
    with pytest.raises(ValueError, match="shape"):
        Recording(np.arange(3.0), np.ones(3), {"snr": np.ones(4)})
    assert column_unit("sun_altitude_deg") == "deg"
    assert column_unit("area_x") == "m2"
    assert column_unit("snr") is None and column_unit("illumination") is None
