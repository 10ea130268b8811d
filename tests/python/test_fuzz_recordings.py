"""Fuzzing the recording readers and classify batches (issue 24, part C).

A hostile user's probes, each through the real CLI in a subprocess (exit
status 2, one stderr line naming the file, no traceback, no output left):

* **batches**: every argument of ``rsolc classify`` is judged alone — a
  directory, a vanished file, a FIFO, a file over the size limit, a file
  that cannot be read, a symbolic-link loop, among the shipped good
  recordings — one line each, the good ones still classified, exit 2;
* **values that could overflow** (1e308 elevations, ranges, magnitudes,
  areas, times, ``t0_unix``) are refused by the reader with the file, line
  and column, so ``plot curve`` and ``fit-curve`` give exit 2, not 70;
* **silent acceptance**: negative counts, a column named twice in any CSV
  header (plain, CARA, MMT) or ECSV, two different magnitudes of one camera
  at one MMT epoch; repeated identical samples are dropped and reported;
  all-zero and constant curves are refused by classify.

Unreadable files: the tests run as root, for whom ``chmod 000`` changes
nothing. ``/proc/self/mem`` is a regular file that even root cannot read
from its start (EIO), so it stands in for an unreadable file in the CLI
batch; an in-process test makes ``os.open`` fail with EACCES for one path;
and where the tests do not run as root, a real ``chmod 000`` file is used.

The bulk of the hostile values runs in process against ``read_recording``
(each case an InputError with a one-line message naming the line and the
column, or a recording whose every value is within its range).
"""

from __future__ import annotations

import errno
import json
import os
import shutil
import subprocess
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rsolc import reading
from rsolc.errors import InputError
from rsolc.recordings import Recording, read_recording, read_tracks
from rsolc.recordings.layout import value_range

from .conftest import DATA
from .harness import deadline, run

SAMPLES = DATA / "samples"
GOOD = sorted(SAMPLES.glob("*.ecsv")) + sorted(SAMPLES.glob("*.csv"))
ECSV = SAMPLES / "sample_0.ecsv"
CSV = SAMPLES / "sample_0.csv"
CARA = DATA / "real" / "mmt_cara_tracks.csv"
MMT_HEADER = (
    "# satellite: 51722 STARLINK-3535 / US\n# catalogue: 1 NORAD\n#\n"
    "# Date Time StdMag Mag Filter Penumbra Distance Phase Channel Track\n"
)

EXAMPLES = int(os.environ.get("RSOLC_FUZZ_EXAMPLES", "40"))
FUZZ = settings(
    derandomize=True,
    max_examples=EXAMPLES,
    deadline=None,
    database=None,
    suppress_health_check=[HealthCheck.function_scoped_fixture, HealthCheck.too_slow],
)


# --------------------------------------------------------------------------- harness


def cli(*args: str | Path, cwd: Path, timeout: float = 120.0) -> subprocess.CompletedProcess[str]:
    """The real CLI in a subprocess (under a 2 GiB address-space limit)."""
    return run(*args, cwd=cwd, timeout=timeout, memory_bytes=2 << 30)


def one_line_exit_2(
    res: subprocess.CompletedProcess[str], *fragments: str, outputs: tuple[Path, ...] = ()
) -> str:
    """Exit 2, exactly one stderr line with the fragments, no traceback, no outputs."""
    lines = res.stderr.strip().splitlines()
    assert res.returncode == 2, (res.returncode, res.stderr[-2000:])
    assert len(lines) == 1, res.stderr[-2000:]
    assert "Traceback" not in res.stderr and "internal error" not in res.stderr
    for fragment in fragments:
        assert fragment in lines[0], lines[0]
    for out in outputs:
        assert not out.exists(), out
    return lines[0]


def refused(path: Path, *fragments: str, **kwargs: Any) -> str:
    """The one-line InputError read_recording must raise for ``path``."""
    with deadline(30.0), pytest.raises(InputError) as err:
        read_recording(path, **kwargs)
    message = str(err.value)
    assert len(message.splitlines()) == 1 and message.isprintable(), message
    for fragment in fragments:
        assert fragment in message, message
    return message


def put(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def ecsv_columns() -> list[str]:
    """The column names of the shipped ECSV (its column-name row)."""
    row = next(ln for ln in ECSV.read_text(encoding="utf-8").splitlines() if ln[:1] != "#")
    return row.split()


def ecsv_with(tmp_path: Path, column: str, value: str, *, row: int = 5, name: str = "") -> Path:
    """The shipped ECSV with one cell (data row ``row``, 0-based) replaced."""
    lines = ECSV.read_text(encoding="utf-8").splitlines(keepends=True)
    first = next(i for i, ln in enumerate(lines) if ln[:1] != "#") + 1
    cells = lines[first + row].split()
    cells[ecsv_columns().index(column)] = value
    lines[first + row] = " ".join(cells) + "\n"
    return put(tmp_path / (name or f"{column}.ecsv"), "".join(lines))


def ecsv_line(row: int = 5) -> int:
    """The 1-based line of data row ``row`` of the shipped ECSV."""
    lines = ECSV.read_text(encoding="utf-8").splitlines()
    return next(i for i, ln in enumerate(lines) if ln[:1] != "#") + 2 + row


def csv_curve(path: Path, header: str, rows: list[str]) -> Path:
    return put(path, header + "\n" + "".join(r + "\n" for r in rows))


def counts_rows(counts: Any) -> list[str]:
    return [f"{i / 10:.1f},{c}" for i, c in enumerate(counts)]


def mmt_rows(
    t: Any, mag: Any, channel: Any, *, track: str = "20416355", t0: float = 1.65e9
) -> list[str]:
    out = []
    for ti, m, ch in zip(t, mag, channel, strict=True):
        stamp = datetime.fromtimestamp(t0 + ti, tz=timezone.utc).strftime("%Y-%m-%d %H:%M:%S.%f")
        out.append(f"{stamp} {m + 1:.3f} {m:.5f} Clear 0 597.555 94.476 {ch} {track}\n")
    return out


def mmt_track(n: int = 300, track: str = "20416355", t0: float = 1.65e9) -> list[str]:
    t = np.round(np.arange(n) / 10, 3)
    return mmt_rows(t, 6 + 0.3 * np.sin(t / 2), [8] * n, track=track, t0=t0)


def in_range(rec: Recording) -> None:
    """Every value of an accepted recording is within its column's range."""
    assert np.all(np.isfinite(rec.time_s)) and np.all(np.diff(rec.time_s) > 0)
    for name, values in {"counts": rec.counts, **rec.series}.items():
        assert not value_range(name).outside(values).any(), name


# ------------------------------------------------------------------------- batches


def _bad_arguments(tmp_path: Path) -> dict[str, Path]:
    """One of each argument a batch must survive, by what it is."""
    directory = tmp_path / "a_directory.csv"
    directory.mkdir()
    pipe = tmp_path / "pipe.csv"
    os.mkfifo(pipe)
    big = tmp_path / "big.csv"
    with big.open("wb") as f:  # sparse: nothing is written
        f.truncate(reading.LIMITS["recording"] + 1)
    loop = tmp_path / "loop.csv"
    loop.symlink_to(tmp_path / "loop2.csv")
    (tmp_path / "loop2.csv").symlink_to(loop)
    gone = put(tmp_path / "gone.csv", CSV.read_text(encoding="utf-8"))
    gone.unlink()  # vanished since it was named
    return {
        "a directory": directory,
        "recording not found": gone,
        "FIFO": pipe,
        "too large": big,
        "Input/output error": Path("/proc/self/mem"),  # unreadable, even for root
        "symbolic links": loop,
    }


def test_batch_judges_each_argument_alone(tmp_path: Path) -> None:
    bad = _bad_arguments(tmp_path)
    good = []
    for i in range(50):  # 50 good recordings: the shipped ECSV and CSV samples
        source = GOOD[i % len(GOOD)]
        good.append(shutil.copyfile(source, tmp_path / f"good_{i:02d}{source.suffix}"))
    args = [*list(bad.values())[:3], *good, *list(bad.values())[3:]]
    res = cli("classify", *args, "--json", "-", cwd=tmp_path)
    assert res.returncode == 2, res.stderr[-2000:]
    assert res.stderr == "", res.stderr  # --json -: the errors are in the JSON
    rows = json.loads(res.stdout)
    assert [r["file"] for r in rows] == [str(a) for a in args]
    failed = {r["file"]: r for r in rows if "error" in r}
    assert set(failed) == {str(p) for p in bad.values()}
    for what, path in bad.items():
        row = failed[str(path)]
        assert row == {"file": str(path), "error": row["error"]}
        assert row["error"].startswith(f"{path}: ") and what in row["error"], row
    assert sum("class" in r for r in rows) == 50
    text = cli("classify", *args, cwd=tmp_path)
    assert text.returncode == 2 and "Traceback" not in text.stderr
    lines = text.stderr.strip().splitlines()
    assert len(lines) == len(bad), text.stderr
    for line, path in zip(lines, bad.values(), strict=True):
        assert line.startswith(f"rsolc: error: {path}: "), line
    assert all(g.name in text.stdout for g in good)


def test_batch_all_bad_is_exit_2_without_a_table(tmp_path: Path) -> None:
    bad = _bad_arguments(tmp_path)
    res = cli("classify", *bad.values(), "", cwd=tmp_path)
    assert res.returncode == 2 and res.stdout == ""
    lines = res.stderr.strip().splitlines()
    assert len(lines) == len(bad) + 1 and "Traceback" not in res.stderr
    assert lines[-1] == "rsolc: error: the recording's path is empty"


def test_batch_file_that_cannot_be_opened(
    tmp_path: Path, monkeypatch: pytest.MonkeyPatch, capsys: pytest.CaptureFixture[str]
) -> None:
    """In process: opening one file fails with EACCES (what chmod 000 gives a
    user who is not root); the batch goes on."""
    from rsolc_cli.main import main

    locked = shutil.copyfile(CSV, tmp_path / "locked.csv")
    real_open = os.open

    def deny(path: Any, flags: int, *args: Any, **kwargs: Any) -> int:
        if Path(path) == locked:
            raise PermissionError(errno.EACCES, os.strerror(errno.EACCES), str(path))
        return real_open(path, flags, *args, **kwargs)

    monkeypatch.setattr(os, "open", deny)  # what rsolc.reading opens files with
    with pytest.raises(SystemExit) as exit_:
        main(["classify", str(locked), str(GOOD[0]), str(CSV), "--json", "-"])
    assert exit_.value.code == 2
    rows = json.loads(capsys.readouterr().out)
    assert rows[0] == {
        "file": str(locked),
        "error": f"{locked}: cannot read recording: Permission denied",
    }
    assert "class" in rows[1] and "class" in rows[2]


@pytest.mark.skipif(os.geteuid() == 0, reason="root reads a chmod 000 file")
def test_batch_chmod_000(tmp_path: Path) -> None:
    locked = shutil.copyfile(CSV, tmp_path / "locked.csv")
    locked.chmod(0)
    res = cli("classify", locked, GOOD[0], cwd=tmp_path)
    line = one_line_exit_2(res, f"{locked}: cannot read recording: Permission denied")
    assert line.startswith("rsolc: error: ") and GOOD[0].name in res.stdout


# -------------------------------------------------------- values that could overflow

#: ECSV column -> hostile values (each outside the column's range).
ECSV_HOSTILE = {
    "time_s": ["1e308", "-1e308", "inf"],
    "counts": ["-5", "1e308", "inf"],
    "electrons": ["-1", "1e308"],
    "variance": ["-1", "inf"],
    "snr": ["-3", "1e308"],
    "magnitude": ["-inf", "1e308", "-1e308"],
    "elevation_deg": ["1e308", "-91", "inf"],
    "range_km": ["0", "-5", "1e308"],
    "phase_angle_deg": ["181", "-1", "1e308"],
    "sun_altitude_deg": ["-1e308", "90.5"],
    "illumination": ["2", "-0.5"],
    "angular_rate_deg_s": ["1e308", "-1"],
    "area_aluminum": ["1e308", "-1"],
}


@pytest.mark.parametrize(
    ("column", "value"), [(c, v) for c, vs in ECSV_HOSTILE.items() for v in vs]
)
def test_ecsv_values_outside_their_range(tmp_path: Path, column: str, value: str) -> None:
    path = ecsv_with(tmp_path, column, value)
    line = ecsv_line()
    if column == "time_s":  # the time checks name the line
        refused(path, f"{path}:{line}:", "time")
    else:
        col = ECSV.read_text(encoding="utf-8").splitlines()[line - 1].split()
        at = len(" ".join(col[: ecsv_columns().index(column)])) + 2
        # An int64 column (counts) given a float is astropy's error, at the cell too.
        refused(path, f"{path}:{line}:{at}: ", column)


@pytest.mark.parametrize(
    ("column", "value", "fragment"),
    [
        ("elevation_deg", "1e308", "beyond 90 deg"),
        ("range_km", "1e308", "beyond 1e+06 km"),
        ("magnitude", "-1e308", "below -30 mag"),
        ("area_aluminum", "1e308", "beyond 100000 m2"),
        ("counts", "-5", "negative"),
    ],
)
def test_plot_curve_refuses_what_would_overflow(
    tmp_path: Path, column: str, value: str, fragment: str
) -> None:
    path = ecsv_with(tmp_path, column, value)
    out = tmp_path / "curve.png"
    res = cli("plot", "curve", path, "-o", out, cwd=tmp_path)
    one_line_exit_2(res, f"{path}:{ecsv_line()}:", column, fragment, outputs=(out,))


def test_plot_curve_every_elevation_1e308(tmp_path: Path) -> None:
    """The probe that ended in exit 70 (arange: cannot compute length)."""
    lines = ECSV.read_text(encoding="utf-8").splitlines(keepends=True)
    first = next(i for i, ln in enumerate(lines) if ln[:1] != "#") + 1
    k = ecsv_columns().index("elevation_deg")
    for i in range(first, len(lines)):
        cells = lines[i].split()
        cells[k] = "1e308" if i % 2 else "-1e308"
        lines[i] = " ".join(cells) + "\n"
    path = put(tmp_path / "elevation.ecsv", "".join(lines))
    out = tmp_path / "curve.png"
    res = cli("plot", "curve", path, "-o", out, cwd=tmp_path)
    one_line_exit_2(res, f"{path}:{first + 1}:", "elevation_deg: 1e+308 is beyond", outputs=(out,))


def test_t0_unix_out_of_range(tmp_path: Path) -> None:
    text = ECSV.read_text(encoding="utf-8")
    assert "t0_unix: 1622255101.4685135" in text
    huge = text.replace("t0_unix: 1622255101.4685135", "t0_unix: 1.0e+308")
    path = put(tmp_path / "t0.ecsv", huge)
    out = tmp_path / "curve.png"
    res = cli("plot", "curve", path, "-o", out, cwd=tmp_path)
    one_line_exit_2(res, f"{path}: meta t0_unix: 1e+308 s is not finite", outputs=(out,))
    for value in ("noon", "1e+308", "true"):  # YAML 1.1: 1e+308 (no dot) is text
        odd = put(tmp_path / "t0s.ecsv", text.replace("1622255101.4685135", value, 1))
        refused(odd, "meta t0_unix: expected the UNIX time")


#: Plain CSV: (header, a row, where the bad cell's column starts, fragment).
CSV_HOSTILE = {
    "negative counts": ("time,counts", "0.5,-3", 5, "counts: -3 is negative"),
    "huge counts": ("time,counts", "0.5,1e308", 5, "counts: 1e308 is beyond 1e+15"),
    "infinite counts": ("time,counts", "0.5,inf", 5, "counts: inf is infinite"),
    "counts_err": ("time,counts,counts_err", "0.5,3,-1", 7, "counts_err: -1 is negative"),
    "range_km": ("time,counts,range_km", "0.5,3,1e308", 7, "range_km: 1e308 is beyond"),
    "range 0": ("time,counts,range_km", "0.5,3,0", 7, "range_km: 0 is not above 0 km"),
    "phase": ("time,counts,phase_angle_deg", "0.5,3,-1", 7, "phase_angle_deg: -1 is negative"),
    "mag_err": ("time,mag,mag_err", "0.5,7,1e308", 7, "mag_err: 1e308 is beyond 100 mag"),
    "time": ("time,counts", "1e308,3", 1, "time: '1e308' is not finite or beyond"),
}


@pytest.mark.parametrize("case", list(CSV_HOSTILE))
def test_csv_values_outside_their_range(tmp_path: Path, case: str) -> None:
    header, bad, column, fragment = CSV_HOSTILE[case]
    width = header.count(",") + 1
    rows = [",".join(["0.1", "3", "1"][:width]), bad, ",".join(["0.9", "4", "1"][:width])]
    path = csv_curve(tmp_path / "bad.csv", header, rows)
    refused(path, f"{path}:3:{column}: {fragment}")


def test_cli_csv_negative_counts_classify_and_fit_curve(tmp_path: Path) -> None:
    t = np.arange(1300) / 10
    path = csv_curve(
        tmp_path / "negative.csv",
        "time,counts",
        [f"{a:.1f},{-100 - 50 * np.sin(a):.1f}" for a in t],  # the probe: all negative
    )
    one_line_exit_2(cli("classify", path, cwd=tmp_path), f"{path}:2:5: counts: -100.0 is negative")
    ecsv = ecsv_with(tmp_path, "counts", "-5", name="negative.ecsv")
    out = tmp_path / "fit.ecsv"
    res = cli("fit-curve", ecsv, "-o", out, "--json", tmp_path / "fit.json", cwd=tmp_path)
    one_line_exit_2(res, f"{ecsv}:{ecsv_line()}:", "counts: -5 is negative", outputs=(out,))
    assert not (tmp_path / "fit.json").exists()


def test_cli_batch_with_hostile_values_and_good_files(tmp_path: Path) -> None:
    hostile = [
        ecsv_with(tmp_path, "elevation_deg", "1e308"),
        ecsv_with(tmp_path, "range_km", "-1e308"),
        ecsv_with(tmp_path, "counts", "-1"),
        csv_curve(tmp_path / "neg.csv", "time,counts", counts_rows([5, -5, 7])),
    ]
    args = [hostile[0], *GOOD[:4], *hostile[1:], *GOOD[4:]]
    res = cli("classify", *args, "--json", "-", cwd=tmp_path)
    assert res.returncode == 2 and res.stderr == ""
    rows = json.loads(res.stdout)
    assert [r["file"] for r in rows] == [str(a) for a in args]
    for r in rows:
        if Path(r["file"]) in hostile:
            assert set(r) == {"file", "error"} and r["error"].startswith(f"{r['file']}:")
        else:
            assert r["class"] in r["probabilities"]


# ------------------------------------------------------------------ MMT and CARA


@pytest.mark.parametrize(
    ("old", "new", "fragment"),
    [
        (" 597.555 ", " 1e308 ", "Distance: 1e308 is beyond 1e+06 km"),
        (" 597.555 ", " 0 ", "Distance: 0 is not above 0 km"),
        (" 94.476 ", " 400 ", "Phase: 400 is beyond 180 deg"),
        (" Clear 0 ", " Clear 7 ", "Penumbra: 7 is beyond 1"),
        (" 94.476 8 ", " 94.476 99999 ", "Channel: 99999 is beyond 9999"),
        (" 94.476 8 ", " 94.476 " + "9" * 5000 + " ", "Channel: expected an integer"),
    ],
)
def test_mmt_native_values_outside_their_range(
    tmp_path: Path, old: str, new: str, fragment: str
) -> None:
    rows = mmt_track(50)
    rows[10] = rows[10].replace(old, new, 1)
    path = put(tmp_path / "sat.txt", MMT_HEADER + "".join(rows))
    refused(path, f"{path}:15:", fragment)


def test_mmt_satellite_line_with_a_huge_number(tmp_path: Path) -> None:
    header = MMT_HEADER.replace("51722", "9" * 5000)
    path = put(tmp_path / "sat.txt", header + "".join(mmt_track(50)))
    rec = read_recording(path)
    assert "norad" not in rec.meta


def test_cara_values_outside_their_range(tmp_path: Path) -> None:
    lines = CARA.read_text(encoding="utf-8").splitlines(keepends=True)
    lines[4] = lines[4].replace(",1378.575,", ",1e308,", 1)
    path = put(tmp_path / "cara.csv", "".join(lines))
    res = cli("classify", path, cwd=tmp_path)
    one_line_exit_2(res, f"{path}:5:52: range_km: 1e308 is beyond 1e+06 km")


# ------------------------------------------------------------------ columns twice


def test_column_named_twice_in_any_header(tmp_path: Path) -> None:
    plain = csv_curve(tmp_path / "plain.csv", "time,counts,range_km,range_km", ["0,1,5,5"] * 2)
    lines = CARA.read_text(encoding="utf-8").splitlines()
    cara = put(
        tmp_path / "cara.csv",
        "\n".join([lines[0] + ",mag_observed", *(ln + ",7.1" for ln in lines[1:])]) + "\n",
    )
    mmt = put(
        tmp_path / "mmt.txt",
        MMT_HEADER.replace("Phase Channel", "Channel Channel") + "".join(mmt_track(50)),
    )
    text = ECSV.read_text(encoding="utf-8")
    names = " ".join(ecsv_columns())
    ecsv = put(
        tmp_path / "twice.ecsv",
        text.replace(names, names.replace(" snr ", " electrons ", 1), 1).replace(
            "{name: snr, datatype: float64}", "{name: electrons, unit: electron, datatype: float64}"
        ),
    )
    cases = {
        plain: f"{plain}:1:22: column 'range_km' appears twice in the header",
        cara: f"{cara}:1:{len(lines[0]) + 2}: column 'mag_observed' appears twice in the header",
        mmt: f"{mmt}:4: MMT columns: 'Channel' appears twice",
        ecsv: "column 'electrons' appears twice in the header",
    }
    for path, fragment in cases.items():
        one_line_exit_2(cli("classify", path, cwd=tmp_path), fragment)
    res = cli("classify", *cases, *GOOD[:2], "--json", "-", cwd=tmp_path)
    rows = json.loads(res.stdout)
    assert res.returncode == 2 and [("error" in r) for r in rows] == [True] * 4 + [False] * 2


def test_empty_header_names_may_repeat(tmp_path: Path) -> None:
    path = csv_curve(
        tmp_path / "trailing.csv", "time,counts,,", [f"{i},{i + 1},," for i in range(5)]
    )
    assert read_recording(path).n_samples == 5


# ------------------------------------------------------------ one camera, one epoch


def test_mmt_conflicting_samples_are_refused(tmp_path: Path) -> None:
    rows = mmt_track()
    twin = rows[99].split(" ")
    twin[3] = "7.00000"  # Mag of the same camera at the same stamp
    rows.insert(100, " ".join(twin))
    path = put(tmp_path / "conflict.txt", MMT_HEADER + "".join(rows))
    res = cli("classify", path, cwd=tmp_path)
    one_line_exit_2(
        res,
        f"{path}:105: camera (channel) 8 has two samples at one epoch with different magnitudes:",
        "on line 104 and 7 on line 105",
    )
    # In a file of two tracks, only that track is refused.
    other = mmt_track(track="2", t0=1.65e9 + 1000)
    two = put(tmp_path / "two.txt", MMT_HEADER + "".join(rows + other))
    rows_out = json.loads(cli("classify", two, "--json", "-", cwd=tmp_path).stdout)
    assert rows_out[0]["track"] == "20416355" and "one epoch" in rows_out[0]["error"]
    assert set(rows_out[0]) == {"file", "track", "error"}
    assert rows_out[1]["track"] == "2" and "class" in rows_out[1]


def test_mmt_conflict_at_a_hand_over_across_cameras(tmp_path: Path) -> None:
    """Two cameras at one epoch are merged (the documented rule); a camera that
    appears twice there with two magnitudes is not."""
    t = np.round(np.arange(60) / 10, 3)
    mag = 6 + 0.2 * np.sin(t)
    rows = mmt_rows(t, mag, [8] * 60) + mmt_rows(t[20:40] + 0.001, mag[20:40] + 0.3, [3] * 20)
    merged = read_recording(put(tmp_path / "ok.txt", MMT_HEADER + "".join(rows)))
    assert merged.n_samples == 60 and "duplicate_rows" not in merged.meta
    bad = rows + mmt_rows(t[30:31] + 0.002, mag[30:31] + 0.9, [3])
    refused(put(tmp_path / "bad.txt", MMT_HEADER + "".join(bad)), "camera (channel) 3 has two")


def test_mmt_repeated_rows_are_dropped_and_reported(tmp_path: Path) -> None:
    rows = mmt_track()
    rows[100:100] = [rows[99], rows[99], rows[120]]
    gap = rows[200].split(" ")
    gap[3] = "99.999"  # a gap of the same camera at the same stamp adds nothing
    rows.insert(201, " ".join(gap))
    path = put(tmp_path / "dup.txt", MMT_HEADER + "".join(rows))
    rec = read_recording(path)
    assert rec.n_samples == 300 and rec.meta["duplicate_rows"] == 4
    # rows[120] repeated out of order: a repeated row is one, wherever it is.
    assert np.all(np.isfinite(rec.counts))
    res = cli("classify", path, "--json", "-", cwd=tmp_path)
    assert res.returncode == 0, res.stderr
    (row,) = json.loads(res.stdout)
    assert row["duplicate_rows"] == 4 and "class" in row
    text = cli("classify", path, cwd=tmp_path)
    assert "note: 4 repeated rows dropped" in text.stdout
    clean = read_recording(put(tmp_path / "clean.txt", MMT_HEADER + "".join(mmt_track())))
    np.testing.assert_allclose(rec.counts, clean.counts)


def test_mmt_limits_on_cameras_and_tracks(tmp_path: Path) -> None:
    """What bounds the cost of a track file: 32 cameras per track, 10,000 tracks."""
    from rsolc.recordings.merge import MAX_CAMERAS
    from rsolc.recordings.tracks import MAX_TRACKS

    t = np.round(np.arange(40) / 10, 3)
    rows = [
        row
        for c in range(MAX_CAMERAS + 1)
        for row in mmt_rows(t + c / 1000, 6 + 0.01 * c + 0 * t, [c] * t.size)
    ]
    path = put(tmp_path / "cameras.txt", MMT_HEADER + "".join(rows))
    refused(path, f"{path}: {MAX_CAMERAS + 1} cameras (channels) in one track")
    assert read_recording(path, channel=3).n_samples == t.size
    merged = read_recording(put(tmp_path / "ok.txt", MMT_HEADER + "".join(rows[t.size :])))
    assert merged.n_samples == t.size and len(merged.meta["channel_offsets_mag"]) == 31
    head = CARA.read_text(encoding="utf-8").splitlines()[:2]
    cells = head[1].split(",")
    many = [",".join([cells[0], cells[1], str(k), *cells[3:]]) for k in range(MAX_TRACKS + 1)]
    table = put(tmp_path / "tracks.csv", "\n".join([head[0], *many]) + "\n")
    with deadline(60.0), pytest.raises(InputError) as err:
        read_tracks(table)
    assert (
        str(err.value) == f"{table}:{MAX_TRACKS + 2}: more than 10,000 tracks in one file; split it"
    )
    res = cli("classify", table, GOOD[0], cwd=tmp_path)
    assert res.returncode == 2 and GOOD[0].name in res.stdout
    assert res.stderr.strip().splitlines() == [f"rsolc: error: {err.value}"]


def test_real_tracks_have_no_repeated_samples() -> None:
    recs = read_tracks(CARA)
    assert len(recs) == 4
    for rec in recs:
        assert isinstance(rec, Recording) and "duplicate_rows" not in rec.meta


# ------------------------------------------------------- curves with no light curve


def test_classify_refuses_all_zero_and_constant_curves(tmp_path: Path) -> None:
    t = np.arange(1300)
    zero = csv_curve(tmp_path / "zero.csv", "time,counts", counts_rows([0] * t.size))
    flat = csv_curve(tmp_path / "flat.csv", "time,counts", counts_rows([250] * t.size))
    lines = ECSV.read_text(encoding="utf-8").splitlines(keepends=True)
    first = next(i for i, ln in enumerate(lines) if ln[:1] != "#") + 1
    k = ecsv_columns().index("counts")
    for i in range(first, len(lines)):
        cells = lines[i].split()
        cells[k] = "0"
        lines[i] = " ".join(cells) + "\n"
    dark = put(tmp_path / "dark.ecsv", "".join(lines))
    for path, value in ((zero, "0"), (flat, "250"), (dark, "0")):
        one_line_exit_2(
            cli("classify", path, cwd=tmp_path),
            f"{path}: the counts are constant ({value}): there is no light curve to classify",
        )
    mags = csv_curve(tmp_path / "mags.csv", "time,mag", counts_rows([7.5] * t.size))
    one_line_exit_2(cli("classify", mags, cwd=tmp_path), "the counts are constant")


# ------------------------------------------------------------------- in process


@FUZZ
@given(
    column=st.sampled_from(ecsv_columns()),
    value=st.sampled_from(["1e308", "-1e308", "inf", "-inf", "nan", "-0", "0", "1e-320", "-7"]),
    row=st.integers(0, 1199),
)
def test_ecsv_cells_replaced(tmp_path: Path, column: str, value: str, row: int) -> None:
    if column == "t_utc":
        value = "x" + value
    path = ecsv_with(tmp_path, column, value, row=row)
    with deadline(30.0):
        try:
            rec = read_recording(path)
        except InputError as exc:
            message = str(exc)
            assert len(message.splitlines()) == 1, message
            assert message.startswith(f"{path}:{ecsv_line(row)}"), message
            return
    in_range(rec)


@FUZZ
@given(
    column=st.sampled_from(["time", "counts", "counts_err", "range_km", "phase_angle_deg"]),
    value=st.sampled_from(["1e308", "-1e308", "inf", "-inf", "nan", "", "-0", "-1", "1e999"]),
    row=st.integers(0, 99),
)
def test_csv_cells_replaced(tmp_path: Path, column: str, value: str, row: int) -> None:
    header = ["time", "counts", "counts_err", "range_km", "phase_angle_deg"]
    rows = [[f"{i / 10:.1f}", f"{100 + i % 7}", "3", "900", "45"] for i in range(100)]
    rows[row][header.index(column)] = value
    path = csv_curve(tmp_path / "c.csv", ",".join(header), [",".join(r) for r in rows])
    with deadline(30.0):
        try:
            rec = read_recording(path)
        except InputError as exc:
            message = str(exc)
            assert len(message.splitlines()) == 1, message
            assert message.startswith(f"{path}:"), message
            return
    in_range(rec)
