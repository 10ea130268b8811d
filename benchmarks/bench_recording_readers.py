"""Peak memory and time of the recording readers at their size limit (issue 24).

For each reader (rsolc's ECSV, the plain CSV, the Mini-MegaTORTORA native
file and NASA CARA's MMT CSV) the worst file it accepts at the limit
(``LIMITS["recording"]``, 32 MiB: the most cells, the most rows, the merge of
the most cameras, the most tracks), and the worst hostile file it refuses
(the file at the limit with the bad value on its last line, so all of it is
read first; a file one byte over the limit). Each file is read by
``rsolc.recordings.read_tracks`` in a fresh child process, which reports the
seconds of the read and its own peak resident set size (``ru_maxrss``);
the first row is the child doing nothing but importing the readers.

Usage: .venv/bin/python benchmarks/bench_recording_readers.py [--only NAME] [--json]
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
from collections.abc import Callable, Iterator
from datetime import datetime, timezone
from pathlib import Path
from typing import Any

from rsolc.reading import LIMITS
from timing import machine

CAP = LIMITS["recording"]

CHILD = r"""
import json, resource, sys, time
from rsolc.errors import InputError
from rsolc.recordings import read_tracks
path = sys.argv[1]
t0 = time.perf_counter()
out = {}
if path != "-":
    try:
        got = read_tracks(path, min_samples=2)
        errors = sum(1 for g in got if isinstance(g, InputError))
        out["result"] = f"accepted: {len(got)} recording(s), {errors} track error(s)"
        out["samples"] = sum(getattr(g, "n_samples", 0) for g in got)
    except InputError as exc:
        out["result"] = "refused: " + str(exc).split(": ", 1)[-1][:90]
out["seconds"] = time.perf_counter() - t0
out["peak_rss_mib"] = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
print(json.dumps(out))
"""


def fill(path: Path, head: str, rows: Iterator[str], last: str | None = None) -> Path:
    """``head``, then ``rows`` while the file stays within CAP (``last``: the
    final row, written in place of the row that would have been)."""
    budget = CAP - len(head.encode()) - (len(last.encode()) if last else 0)
    with path.open("w", encoding="utf-8", newline="\n") as f:
        f.write(head)
        for row in rows:
            n = len(row.encode())
            if n > budget:
                break
            f.write(row)
            budget -= n
        if last:
            f.write(last)
    assert path.stat().st_size <= CAP, path
    return path


# ----------------------------------------------------------------------------- ECSV


def _ecsv_head(names: list[str], types: dict[str, str]) -> str:
    datatype = "".join(f"# - {{name: {n}, datatype: {types.get(n, 'int64')}}}\n" for n in names)
    return (
        "# %ECSV 1.0\n# ---\n# datatype:\n" + datatype + "# meta: !!omap\n"
        "# - {rsolc_recording_version: 1}\n# schema: astropy-2.0\n" + " ".join(names) + "\n"
    )


def ecsv_long(path: Path, last: str | None = None) -> Path:
    """The most rows: ``time_s counts``, short cells (~3.4 million rows)."""
    head = _ecsv_head(["time_s", "counts"], {"time_s": "float64"})
    return fill(path, head, (f"{i} {i % 10}\n" for i in range(10**9)), last)


def ecsv_wide(path: Path, last: str | None = None) -> Path:
    """The most cells: 200 one-digit series columns (~16 million cells)."""
    names = ["time_s", "counts", *(f"s{k}" for k in range(200))]
    head = _ecsv_head(names, {"time_s": "float64"})
    cells = " ".join(["1"] * 201)
    return fill(path, head, (f"{i} {cells}\n" for i in range(10**9)), last)


def ecsv_wide_bad(path: Path) -> Path:
    """ecsv_wide with an elevation of 1e308 on its last line."""
    names = ["time_s", "counts", "elevation_deg", *(f"s{k}" for k in range(199))]
    head = _ecsv_head(names, {"time_s": "float64", "elevation_deg": "float64"})
    cells = " ".join(["1"] * 201)
    last = f"{10**8} 1 1e308 " + " ".join(["1"] * 199) + "\n"
    return fill(path, head, (f"{i} {cells}\n" for i in range(10**9)), last)


# ------------------------------------------------------------------------ plain CSV


def csv_seconds(path: Path, last: str | None = None) -> Path:
    """The most rows: ``time,counts`` in seconds (~3.6 million rows)."""
    return fill(path, "time,counts\n", (f"{i},{i % 10}\n" for i in range(10**9)), last)


def csv_iso(path: Path, last: str | None = None) -> Path:
    """ISO-8601 times (each parsed): ~1.3 million rows."""
    t0 = 1.7e9

    def rows() -> Iterator[str]:
        for i in range(10**9):
            stamp = datetime.fromtimestamp(t0 + i / 10, tz=timezone.utc)
            yield stamp.strftime("%Y-%m-%dT%H:%M:%S.%f")[:-5] + "Z," + str(i % 10) + "\n"

    return fill(path, "time,counts\n", rows(), last)


def csv_optional(path: Path, last: str | None = None) -> Path:
    """Magnitudes with every optional column (each converted and checked)."""
    head = "time,mag,mag_err,range_km,phase_angle_deg\n"
    return fill(path, head, (f"{i},7.{i % 10},0.1,900,45\n" for i in range(10**9)), last)


# ------------------------------------------------------------------------------ MMT

MMT_HEAD = (
    "# satellite: 51722 STARLINK-3535 / US\n"
    "# Date Time StdMag Mag Filter Penumbra Distance Phase Channel Track\n"
)


def _stamp(t: float) -> str:
    return datetime.fromtimestamp(t, tz=timezone.utc).strftime("%Y-%m-%d %H:%M:%S.%f")


def _mmt_rows(cameras: int, tracks: int = 1) -> Iterator[str]:
    """Epochs 0.1 s apart; each recorded by ``cameras`` cameras 1 ms apart, the
    zero points 0.01 mag apart (every epoch a hand-over: all merged)."""
    for i in range(10**9):
        t = 1.65e9 + i / 10
        for c in range(cameras):
            mag = 6 + 0.01 * c + 0.1 * (i % 7)
            track = 20416355 + i % tracks
            yield (
                f"{_stamp(t + c / 1000)} {mag + 1:.3f} {mag:.5f} Clear 0 597.555 94.476 "
                f"{c} {track}\n"
            )


def mmt_one_camera(path: Path) -> Path:
    """One track, one camera: ~420,000 rows, no merge."""
    return fill(path, MMT_HEAD, _mmt_rows(1))


def mmt_32_cameras(path: Path) -> Path:
    """One track, every epoch seen by 32 cameras (the most merged): all merged."""
    return fill(path, MMT_HEAD, _mmt_rows(32))


def mmt_conflict_last(path: Path) -> Path:
    """Two cameras per epoch; the last row repeats a camera's epoch with another magnitude."""
    rows = list(_take(_mmt_rows(2), 2))
    last = rows[0].replace(" 6.00000 ", " 9.00000 ")
    head = MMT_HEAD + rows[0] + rows[1]
    return fill(path, head, _skip(_mmt_rows(2), 2), last)


def _take(it: Iterator[str], n: int) -> Iterator[str]:
    for _ in range(n):
        yield next(it)


def _skip(it: Iterator[str], n: int) -> Iterator[str]:
    for _ in range(n):
        next(it)
    return it


# ----------------------------------------------------------------------------- CARA

CARA_HEAD = (
    "date_utc,mmt_sat_id,mmt_track_id,mmt_channel,filter,penumbra_flag,range_km,"
    "phase_angle_deg,mag_observed,mag_std_mmt\n"
)


def _cara_rows(tracks: int, cameras: int = 1) -> Iterator[str]:
    for i in range(10**9):
        t = 1.61e9 + i / 10
        for c in range(cameras):
            mag = 7 + 0.01 * c + 0.1 * (i % 7)
            yield (
                f"{_stamp(t + c / 1000)},6985,{18919943 + i % tracks},{c + 1},Clear,0,"
                f"1378.575,37.06,{mag:.5f},{mag - 0.1:.3f}\n"
            )


def cara_one_track(path: Path) -> Path:
    """One track, nine cameras at every epoch (all merged)."""
    return fill(path, CARA_HEAD, _cara_rows(1, cameras=9))


def cara_most_tracks(path: Path) -> Path:
    """MAX_TRACKS tracks (the most a file may hold), ~40 rows each."""
    from rsolc.recordings.tracks import MAX_TRACKS

    return fill(path, CARA_HEAD, _cara_rows(MAX_TRACKS))


def cara_track_per_row(path: Path) -> Path:
    """A track per row (~420,000 tracks): refused at the track after MAX_TRACKS."""
    return fill(path, CARA_HEAD, _cara_rows(10**9))


def cara_range_last(path: Path) -> Path:
    """One camera; a range of 1e308 on the last line."""
    last = f"{_stamp(2e9)},6985,18919943,1,Clear,0,1e308,37.06,7.1,7.0\n"
    return fill(path, CARA_HEAD, _cara_rows(1), last)


def over_the_limit(path: Path) -> Path:
    """One byte over the limit (sparse): refused on its size."""
    with path.open("wb") as f:
        f.truncate(CAP + 1)
    return path


# --------------------------------------------------------------------------- cases

CASES: list[tuple[str, str, Callable[[Path], Path]]] = [
    ("ECSV", "accepted: 3.4 M rows of time_s, counts", lambda p: ecsv_long(p)),
    ("ECSV", "accepted: 202 columns, 16 M cells", lambda p: ecsv_wide(p)),
    ("ECSV", "refused: 16 M cells, elevation 1e308 on the last line", ecsv_wide_bad),
    (
        "ECSV",
        "refused: 3.4 M rows, negative counts on the last line",
        lambda p: ecsv_long(p, f"{10**9} -5\n"),
    ),
    ("plain CSV", "accepted: 3.6 M rows, seconds", lambda p: csv_seconds(p)),
    ("plain CSV", "accepted: 1.3 M rows, ISO-8601 times", lambda p: csv_iso(p)),
    ("plain CSV", "accepted: mag + every optional column", lambda p: csv_optional(p)),
    (
        "plain CSV",
        "refused: 3.6 M rows, negative count on the last line",
        lambda p: csv_seconds(p, f"{10**9},-1\n"),
    ),
    (
        "plain CSV",
        "refused: 1.3 M ISO rows, time out of order on the last line",
        lambda p: csv_iso(p, "2000-01-01T00:00:00Z,1\n"),
    ),
    ("plain CSV", "refused: one byte over the limit", over_the_limit),
    ("MMT native", "accepted: one camera", mmt_one_camera),
    ("MMT native", "accepted: 32 cameras at every epoch, all merged", mmt_32_cameras),
    ("MMT native", "refused: conflicting magnitudes on the last line", mmt_conflict_last),
    ("CARA CSV", "accepted: one track, 9 cameras at every epoch", cara_one_track),
    ("CARA CSV", "accepted: 10,000 tracks (the most), ~40 rows each", cara_most_tracks),
    ("CARA CSV", "refused: a track per row (420,000 tracks)", cara_track_per_row),
    ("CARA CSV", "refused: range 1e308 on the last line", cara_range_last),
]


def measure(path: str) -> dict[str, Any]:
    res = subprocess.run(
        [sys.executable, "-c", CHILD, path], capture_output=True, text=True, check=False
    )
    if res.returncode != 0:
        raise SystemExit(f"the child failed on {path}: {res.stderr[-2000:]}")
    out: dict[str, Any] = json.loads(res.stdout)
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=(__doc__ or "").splitlines()[0])
    ap.add_argument("--only", help="run the cases whose reader or description holds this")
    ap.add_argument("--json", action="store_true")
    args = ap.parse_args()
    rows: list[dict[str, Any]] = [{"reader": "(import only)", "case": "", **measure("-")}]
    with tempfile.TemporaryDirectory() as tmp:
        for k, (reader, case, make) in enumerate(CASES):
            if args.only and args.only not in reader and args.only not in case:
                continue
            path = make(Path(tmp, f"case_{k}"))
            size = path.stat().st_size
            rows.append({"reader": reader, "case": case, "mib": size / 2**20, **measure(str(path))})
            path.unlink()
    if args.json:
        print(json.dumps({"machine": machine(), "cap_mib": CAP / 2**20, "cases": rows}, indent=2))
        return
    print(f"{machine()}; limit {CAP / 2**20:g} MiB")
    print("| reader | case | file MiB | seconds | peak RSS MiB | result |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        mib = f"{r['mib']:.1f}" if "mib" in r else "–"
        print(
            f"| {r['reader']} | {r['case']} | {mib} | {r['seconds']:.2f} | "
            f"{r['peak_rss_mib']:.0f} | {r.get('result', '')} |"
        )


if __name__ == "__main__":
    main()
