"""Observed photometry (issue 14): magnitude CSVs, MMT tracks, curves of any
length, batch robustness and the out-of-distribution flags of classify."""

from __future__ import annotations

import json
import math
from pathlib import Path
from typing import Any

import numpy as np
import pytest

from rsolc.errors import InputError
from rsolc.ml.classifier import candidate_classifiers, load_classifier
from rsolc.paths import data_path, model_path
from rsolc.recordings import read_recording, read_tracks
from rsolc.recordings.photometry import (
    MAG_ZERO_POINT,
    counts_to_magnitude,
    magnitude_to_counts,
)

from .harness import run

REAL = data_path("real") / "mmt_cara_tracks.csv"
MMT_HEADER = (
    "# satellite: 51722 STARLINK-3535 / US\n# catalogue: 1 NORAD\n#\n"
    "# Date Time StdMag Mag Filter Penumbra Distance Phase Channel Track\n"
)


def write(path: Path, text: str) -> Path:
    path.write_text(text, encoding="utf-8")
    return path


def _mag_csv(path: Path, t: Any, mag: Any, extra: str = "") -> Path:
    rows = "".join(f"{ti:.3f},{m}\n" for ti, m in zip(t, mag, strict=True))
    return write(path, f"time,mag{extra}\n" + rows)


def _mmt_rows(t0: float, t: Any, mag: Any, channel: Any, track: str = "20416355") -> str:
    from datetime import datetime, timezone

    out = []
    for ti, m, ch in zip(t, mag, channel, strict=True):
        stamp = datetime.fromtimestamp(t0 + ti, tz=timezone.utc).strftime("%Y-%m-%d %H:%M:%S.%f")
        out.append(f"{stamp} {m + 1:.3f} {m:.5f} Clear 0 597.555 94.476 {ch} {track}\n")
    return "".join(out)


# --------------------------------------------------------------------- magnitudes


def test_magnitude_round_trip_and_zero_point() -> None:
    m = np.array([MAG_ZERO_POINT, 20.0, 7.5, np.nan])
    c = magnitude_to_counts(m)
    assert c[0] == pytest.approx(1.0)
    assert c[1] == pytest.approx(100.0)  # 5 mag brighter: 100 times the flux
    np.testing.assert_allclose(counts_to_magnitude(c)[:3], m[:3], rtol=0, atol=1e-12)
    assert math.isnan(c[3])


def test_mag_csv_gives_flux_sentinels_are_gaps(tmp_path: Path) -> None:
    t = np.arange(10) / 10
    mag = ["7.0", "7.5", "99.999", "", "nan", "8.0", "99.99", "7.2", "7.1", "7.3"]
    rec = read_recording(_mag_csv(tmp_path / "m.csv", t, mag))
    gaps = np.isnan(rec.counts)
    assert gaps.tolist() == [False, False, True, True, True, False, True, False, False, False]
    assert rec.counts[0] == pytest.approx(10 ** (-0.4 * (7.0 - MAG_ZERO_POINT)))
    assert rec.series["magnitude"][1] == 7.5
    assert rec.meta["counts_from"] == "magnitude"


def test_mag_err_and_counts_err_are_kept(tmp_path: Path) -> None:
    p = write(tmp_path / "e.csv", "time,mag,mag_err\n0,7.0,0.1\n0.1,7.1,0.2\n")
    rec = read_recording(p)
    np.testing.assert_allclose(rec.series["magnitude_err"], [0.1, 0.2])
    # σ_flux = 0.4 ln10 × flux × σ_mag
    flux = magnitude_to_counts(np.array([7.0]))[0]
    assert rec.series["counts_err"][0] == pytest.approx(0.4 * math.log(10) * flux * 0.1)
    p = write(tmp_path / "c.csv", "time,counts,counts_err\n0,100,10\n0.1,120,11\n")
    np.testing.assert_allclose(read_recording(p).series["counts_err"], [10, 11])


@pytest.mark.parametrize(
    ("text", "where", "fragment"),
    [
        ("time,mag\n0,7\n0.1,bright\n", ":3:5:", "mag: expected a magnitude"),
        ("time,mag\n0,7\n0.1,-45\n", ":3:5:", "brighter than anything"),
        ("time,flux\n0,7\n", ":1:", "missing column 'counts' (or 'mag')"),
        ("time,mag,mag\n0,7,7\n", ":1:", "column 'mag' appears twice"),
    ],
)
def test_mag_csv_errors_name_line_and_column(
    tmp_path: Path, text: str, where: str, fragment: str
) -> None:
    p = write(tmp_path / "bad.csv", text)
    with pytest.raises(InputError) as err:
        read_recording(p)
    assert str(err.value).startswith(f"{p}{where}"), str(err.value)
    assert fragment in str(err.value)


# ------------------------------------------------------------------------- MMT


def test_mmt_native_reads_header_and_merges_channels(tmp_path: Path) -> None:
    t = np.round(np.arange(30) / 10, 3)
    mag = 6.0 + 0.1 * np.sin(t)
    body = _mmt_rows(1.65e9, t, mag, [8] * 30)
    # A hand-over: channel 3 records epochs 10..19 again, 1 ms later and 0.2 mag fainter.
    body += _mmt_rows(1.65e9, t[10:20] + 0.001, mag[10:20] + 0.2, [3] * 10)
    p = write(tmp_path / "sat.txt", MMT_HEADER + body)
    rec = read_recording(p)
    assert rec.meta["norad"] == 51722 and rec.meta["satellite"] == "STARLINK-3535"
    assert rec.meta["track"] == "20416355" and rec.meta["channels"] == [3, 8]
    assert rec.n_samples == 30  # one sample per epoch
    merged = np.flatnonzero(rec.series["n_channels"] == 2)
    assert merged.tolist() == list(range(10, 20))
    # Ten shared epochs fix camera 3's zero point (0.2 mag fainter); the merged
    # flux is then the mean of two equal fluxes.
    assert rec.meta["channel_offsets_mag"] == {"3": pytest.approx(0.2, abs=1e-4)}
    np.testing.assert_allclose(rec.counts, magnitude_to_counts(mag), rtol=1e-5)  # 5 decimals
    assert rec.series["range_km"][0] == pytest.approx(597.555)
    # --channel keeps one camera.
    only3 = read_recording(p, channel=3)
    assert only3.n_samples == 10
    np.testing.assert_allclose(only3.series["magnitude"], mag[10:20] + 0.2, atol=1e-5)


def test_mmt_native_errors_name_line_and_column(tmp_path: Path) -> None:
    row = _mmt_rows(1.65e9, [0.0], [6.0], [8])
    bad = row.replace("Clear 0 597.555", "Clear 0 far")
    p = write(tmp_path / "bad.txt", MMT_HEADER + row + bad)
    with pytest.raises(InputError, match=r"bad\.txt:6:\d+: Distance: expected a number"):
        read_recording(p)
    p = write(tmp_path / "short.txt", MMT_HEADER + row + row.rsplit(" ", 1)[0] + "\n")
    with pytest.raises(InputError, match=r"short\.txt:6: expected 10 whitespace-separated"):
        read_recording(p)
    rows = _mmt_rows(1.65e9, [0.0, 0.1, 0.2], [99.999, -99.0, 99.99], [8] * 3)
    p = write(tmp_path / "sentinel.txt", MMT_HEADER + rows)
    with pytest.raises(InputError, match="counts are all NaN"):  # read, but all gaps
        read_recording(p)


def test_cara_table_one_recording_per_track() -> None:
    recs = read_tracks(REAL)
    assert [r.meta["track"] for r in recs if not isinstance(r, Exception)] == [
        "18919943",
        "18905819",
        "18909113",
        "18909283",
    ]
    one = read_recording(REAL, track="18905819")
    assert one.meta["source_format"] == "cara-mmt" and one.meta["mmt_sat_id"] == "7842"
    assert np.all(np.diff(one.time_s) > 0)
    assert 60 < one.time_s[-1] < 70
    assert {"range_km", "phase_angle_deg", "magnitude", "std_magnitude"} <= set(one.series)
    with pytest.raises(InputError, match="holds 4 tracks"):
        read_recording(REAL)
    with pytest.raises(InputError, match="no track '1'; the file holds 18919943"):
        read_recording(REAL, track="1")
    with pytest.raises(InputError, match="no samples from channel 6"):
        read_tracks(REAL, channel=6)


def test_track_options_refused_for_single_curve_files(tmp_path: Path) -> None:
    p = _mag_csv(tmp_path / "m.csv", np.arange(5) / 10, [7] * 5)
    with pytest.raises(InputError, match="--track applies to MMT track files"):
        read_recording(p, track="3")


# ------------------------------------------------------------- any length, classify


def _counts_curve(duration_s: float, rate_hz: float = 10.0, seed: int = 0) -> Any:
    rng = np.random.default_rng(seed)
    t = np.arange(0, duration_s + 1e-9, 1 / rate_hz)
    c = 2000 + 800 * np.sin(2 * np.pi * t / 7.0) ** 2 + rng.normal(0, 40, t.size)
    return t, c


def _recording(t: Any, c: Any) -> Any:
    from rsolc.recordings import Recording

    return Recording(time_s=np.asarray(t), counts=np.asarray(c))


def test_windows_by_length() -> None:
    clf = load_classifier(model_path("rsolc.keras"))
    assert clf.preprocessing.channels[1] == "mask"
    t, c = _counts_curve(30)
    rec = _recording(t, c)
    rec.series.update(
        {
            k: np.full(t.size, v)
            for k, v in (
                ("elevation_deg", 40.0),
                ("range_km", 900.0),
                ("phase_angle_deg", 60.0),
                ("snr", 20.0),
            )
        }
    )
    short = clf.prepare_windows(rec)
    assert short.x.shape[0] == 1 and short.lengths.tolist() == [301]
    assert np.all(short.x[0, 301:, 1] == 0) and np.all(short.x[0, :301, 1] == 1)
    clf = candidate_classifiers()[-1]  # the model plain files get
    long = clf.prepare_windows(_recording(*_counts_curve(300)))
    # 300 s in 120 s windows overlapping by half: starts 0, 60, 120, 180.
    np.testing.assert_allclose(long.starts_s, [0, 60, 120, 180], atol=0.2)
    with pytest.raises(InputError, match=r"spans 15\.0 s; classify needs at least 20 s"):
        clf.prepare_windows(_recording(*_counts_curve(15)))
    with pytest.raises(InputError, match="at most 600 s"):
        clf.prepare_windows(_recording(*_counts_curve(700, rate_hz=2)))


def test_coarser_cadence_is_resampled_and_holes_are_masked() -> None:
    clf = load_classifier(model_path("paper.keras"))
    t, c = _counts_curve(120, rate_hz=1.0)
    x = clf.prepare_windows(_recording(t, c))
    assert x.x.shape == (1, 1200, 1) and np.all(np.isfinite(x.x))
    from rsolc.ml.preprocess import Preprocessing, resample

    pre = Preprocessing()
    t10, c10 = _counts_curve(120)
    hole = (t10 > 50) & (t10 < 60)
    r = resample(t10[~hole], c10[~hole], pre)
    # Samples at 50.0 and 60.0 s remain; grid points farther than 0.075 s are gaps.
    assert np.flatnonzero(np.isnan(r)).tolist() == list(range(501, 600))
    # Sampled at 100 Hz: the mean of each 0.1 s cell.
    t100 = np.arange(12000) / 100.0
    c100 = np.arange(12000, dtype=float)
    r = resample(t100, c100, pre)
    assert r[5] == pytest.approx(np.mean(c100[45:55]))
    assert np.isnan(resample(t100[t100 < 60], c100[t100 < 60], pre)[700])


def test_time_symmetric_prediction_matches_training_placement() -> None:
    """A short recording reversed is what training shows a reversed, then
    cropped curve: the recording played backwards from the start, the rest
    masked and held at its last value (prepare's gap filling)."""
    from rsolc.ml.classifier import mirrored_labels
    from rsolc.ml.preprocess import prepare

    clf = load_classifier(model_path("rsolc.keras"))
    assert clf.time_symmetric
    pre = clf.preprocessing
    rng = np.random.default_rng(3)
    k = 300
    raw = {name: np.full((1, pre.length), np.nan) for name in ("counts", *pre.ancillary)}
    for a in raw.values():
        a[0, :k] = rng.uniform(10, 100, k)
    src = {
        "elevation": "elevation_deg",
        "log_range": "range_km",
        "phase_angle": "phase_angle_deg",
        "log_snr": "snr",
    }

    def made(rows: dict[str, Any]) -> Any:
        return prepare(rows["counts"], pre, {src[n]: rows[n] for n in pre.ancillary})

    back = {n: a.copy() for n, a in raw.items()}
    for a in back.values():
        a[0, :k] = a[0, k - 1 :: -1]
    p = clf.probabilities(made(raw), lengths=np.array([k]))
    expect = 0.5 * (
        clf.forward(made(raw)) + clf.forward(made(back))[:, mirrored_labels(clf.class_names)]
    )
    np.testing.assert_allclose(p, expect, rtol=1e-9, atol=1e-12)


def test_classify_real_tracks_one_result_per_track_with_flags() -> None:
    res = run("classify", str(REAL), "--json", "-")
    assert res.returncode == 0, res.stderr
    rows = json.loads(res.stdout)
    assert [r["track"] for r in rows] == ["18919943", "18905819", "18909113", "18909283"]
    for r in rows:
        assert r["class"] in r["probabilities"]
        assert abs(sum(r["probabilities"].values()) - 1) < 1e-9
        assert isinstance(r["unlike_training"], bool)
        assert all(set(f) == {"flag", "reason"} for f in r["flags"])
    # 5-8 mag satellites are far brighter than the 1.5U CubeSat of the training data.
    assert all(any(f["flag"] == "brightness" for f in r["flags"]) for r in rows)
    assert rows[0]["windows"][0]["start_s"] == 0 and len(rows[0]["windows"]) == 2
    text = run("classify", str(REAL), "--track", "18905819")
    assert text.returncode == 0, text.stderr
    assert "#18905819" in text.stdout and "unlike the training data: brightness" in text.stdout


def test_classify_batch_reports_bad_files_and_goes_on(tmp_path: Path) -> None:
    t, c = _counts_curve(60)
    good = write(
        tmp_path / "good.csv",
        "time,counts\n" + "".join(f"{a:.1f},{b:.1f}\n" for a, b in zip(t, c, strict=True)),
    )
    bad = write(tmp_path / "bad.csv", "time,counts\n0,1\n0,2\n")
    short = write(
        tmp_path / "short.csv",
        "time,counts\n"
        + "".join(f"{a:.1f},{b:.1f}\n" for a, b in zip(t[:150], c[:150], strict=True)),
    )
    res = run("classify", str(bad), str(good), str(short), "--json", "-")
    assert res.returncode == 2
    rows = json.loads(res.stdout)
    assert [r["file"] for r in rows] == [str(bad), str(good), str(short)]
    assert "duplicated time" in rows[0]["error"] and str(bad) in rows[0]["error"]
    assert rows[1]["class"] in rows[1]["probabilities"]
    assert "classify needs at least 20 s" in rows[2]["error"]
    text = run("classify", str(bad), str(good))
    assert text.returncode == 2
    assert text.stderr.count("\n") == 1 and "bad.csv:3: duplicated time" in text.stderr
    assert "good.csv" in text.stdout and "Traceback" not in text.stderr


def test_cadence_far_from_the_model_is_flagged(tmp_path: Path) -> None:
    t, c = _counts_curve(120, rate_hz=1.0)
    p = write(
        tmp_path / "slow.csv",
        "time,counts\n" + "".join(f"{a:.1f},{b:.1f}\n" for a, b in zip(t, c, strict=True)),
    )
    rows = json.loads(run("classify", str(p), "--json", "-").stdout)
    assert rows[0]["unlike_training"]
    assert any(f["flag"] == "cadence" and "every 1 s" in f["reason"] for f in rows[0]["flags"])


def test_mmt_cameras_offsets_are_removed_before_merging(tmp_path: Path) -> None:
    t = np.round(np.arange(60) / 10, 3)
    mag = 6.0 + 0.2 * np.sin(t)
    # Camera 8 for the first 40 epochs, camera 3 (0.3 mag fainter zero point)
    # from epoch 30: ten shared epochs at the hand-over.
    body = _mmt_rows(1.65e9, t[:40], mag[:40], [8] * 40)
    body += _mmt_rows(1.65e9, t[30:] + 0.001, mag[30:] + 0.3, [3] * 30)
    rec = read_recording(write(tmp_path / "h.txt", MMT_HEADER + body))
    assert rec.meta["channel_offsets_mag"] == {"3": pytest.approx(0.3, abs=1e-4)}
    np.testing.assert_allclose(rec.series["magnitude"], mag, atol=2e-5)  # no step
    assert rec.series["n_channels"].tolist() == [1] * 30 + [2] * 10 + [1] * 20


def test_mmt_filters_are_separate_recordings(tmp_path: Path) -> None:
    t = np.round(np.arange(20) / 10, 3)
    rows = _mmt_rows(1.65e9, t, 6 + 0 * t, [8] * 20)
    body = rows + rows.replace(" Clear ", " V ").replace(".000000 ", ".050000 ")
    recs = read_tracks(write(tmp_path / "f.txt", MMT_HEADER + body))
    assert [r.meta["track"] for r in recs] == ["20416355-Clear", "20416355-V"]
    assert [r.meta["filter"] for r in recs] == ["Clear", "V"]


def test_a_bad_track_is_its_own_error_row(tmp_path: Path) -> None:
    good = _mmt_rows(
        1.65e9,
        np.round(np.arange(300) / 10, 3),
        6 + 0.3 * np.sin(np.arange(300) / 7),
        [8] * 300,
        track="1",
    )
    short = _mmt_rows(
        1.65e9 + 100,
        np.round(np.arange(50) / 10, 3),
        6 + 0.1 * np.sin(np.arange(50)),
        [8] * 50,
        track="2",
    )

    p = write(tmp_path / "two.txt", MMT_HEADER + good + short)
    res = run("classify", str(p), "--json", "-")
    assert res.returncode == 2
    rows = json.loads(res.stdout)
    assert rows[0]["track"] == "1" and "class" in rows[0]
    assert rows[1] == {"file": str(p), "track": "2", "error": rows[1]["error"]}
    assert "track 2: the recording spans 4.9 s; classify needs at least 20 s" in rows[1]["error"]
    text = run("classify", str(p))
    assert f"{p}: track 2: the recording spans" in text.stderr
