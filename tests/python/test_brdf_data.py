"""BRDF measurement files: the standard CSV, the LUMOS lab format, bad rows."""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import pytest

from rsolc.errors import InputError
from rsolc.reflectance.measurements import (
    BrdfMeasurements,
    detect_format,
    read_lumos,
    read_measurements,
    read_standard_csv,
    write_standard_csv,
)

from .conftest import REPO, TEST_DATA

LUMOS_SMALL = TEST_DATA / "brdf" / "lumos_small.txt"
REAL_BRDF = REPO.parent / "shared" / "data" / "real" / "brdf"
CHASSIS = REAL_BRDF / "starlink_v15_scatterworks" / "chassis_brdf.csv"
MERL_ALUMINIUM = REAL_BRDF / "merl_aluminum_inplane" / "aluminum_brdf.csv"
HEADER = "theta_i,phi_i,theta_r,phi_r,brdf"
GOOD_ROWS = [f"10,0,{5 * i},180,0.1" for i in range(1, 11)]

# lumos_small.txt by line: the standard (theta_i, phi_i, theta_r, phi_r, brdf)
# each data line must become (worked out by hand from the LUMOS convention).
LUMOS_SMALL_EXPECTED = {
    5: (30.0, 180.0, 60.0, 180.0, 1.0e-2),  # phi_o < 0: source side, phi_r = phi_i
    6: (30.0, 180.0, 30.0, 180.0, 2.0e-2),  # backscatter
    7: (30.0, 180.0, 0.0, 0.0, 5.0e-2),
    8: (30.0, 180.0, 30.0, 0.0, 2.5),  # specular (tab-separated)
    9: (30.0, 180.0, 60.0, 0.0, 3.0e-2),
    12: (60.0, 180.0, 45.0, 180.0, 8.0e-3),  # theta_i = +180 instead of -180
    13: (60.0, 180.0, 60.0, 0.0, 9.0),  # specular
    14: (60.0, 180.0, 75.0, 0.0, 1.0),
    15: (20.0, 180.0, 20.0, 0.0, 0.4),  # phi_i < 0: azimuth turned by 180 deg; specular
}


def write(tmp_path: Path, name: str, lines: list[str]) -> Path:
    path = tmp_path / name
    path.write_text("\n".join(lines) + "\n", encoding="utf-8")
    return path


def table(meas: BrdfMeasurements) -> np.ndarray:
    return np.column_stack([meas.theta_i, meas.phi_i, meas.theta_r, meas.phi_r, meas.brdf])


# --- the standard CSV --------------------------------------------------------


def test_standard_csv_reads_values_comments_and_default_weights(tmp_path: Path) -> None:
    path = write(
        tmp_path, "m.csv", ["# a comment", "", HEADER, "10,20,30,200,0.5", "0,0,45.5,90,2e-3"]
    )
    meas = read_standard_csv(path)
    assert len(meas) == 2
    np.testing.assert_array_equal(table(meas), [[10, 20, 30, 200, 0.5], [0, 0, 45.5, 90, 2e-3]])
    np.testing.assert_array_equal(meas.weight, [1.0, 1.0])
    assert meas.dropped == {}
    assert meas.source == str(path)


def test_standard_csv_weight_column(tmp_path: Path) -> None:
    path = write(
        tmp_path, "m.csv", [HEADER + ",weight", "10,0,10,180,1.0,2.5", "20,0,20,180,1.0,0"]
    )
    np.testing.assert_array_equal(read_standard_csv(path).weight, [2.5, 0.0])


def test_directions_follow_the_documented_convention(tmp_path: Path) -> None:
    # s = (sin ti cos pi, sin ti sin pi, cos ti); specular is phi_r = phi_i + 180.
    path = write(tmp_path, "m.csv", [HEADER, "30,40,30,220,1", "60,0,60,0,1"])
    sun, obs = read_standard_csv(path).directions()
    t, p = np.radians(30.0), np.radians(40.0)
    np.testing.assert_allclose(sun[0], [np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])
    np.testing.assert_allclose(obs[0], [-sun[0, 0], -sun[0, 1], sun[0, 2]], atol=1e-15)
    np.testing.assert_allclose(obs[1], sun[1])  # backscatter: phi_r = phi_i
    np.testing.assert_allclose(np.linalg.norm(sun, axis=1), 1.0)


def test_write_then_read_round_trips(tmp_path: Path) -> None:
    path = write(
        tmp_path,
        "m.csv",
        [HEADER + ",weight", "10.125,0,33.3,180,0.123456789,2", *(f"{r},1" for r in GOOD_ROWS)],
    )
    meas = read_standard_csv(path)
    out = tmp_path / "copy.csv"
    write_standard_csv(meas, out, header="copied\nfor a test")
    text = out.read_text(encoding="utf-8")
    assert text.startswith("# copied\n# for a test\n" + HEADER + ",weight\n")
    again = read_standard_csv(out)
    np.testing.assert_allclose(table(again), table(meas), rtol=1e-9)
    np.testing.assert_array_equal(again.weight, meas.weight)


def test_write_omits_the_weight_column_when_all_weights_are_one(tmp_path: Path) -> None:
    meas = read_standard_csv(write(tmp_path, "m.csv", [HEADER, *GOOD_ROWS]))
    out = tmp_path / "copy.csv"
    write_standard_csv(meas, out)
    assert out.read_text(encoding="utf-8").splitlines()[0] == HEADER


# Each bad row sits on line 5 (header on line 1); the message must name what is wrong.
BAD_ROWS = [
    ("10,0,nan,180,0.1", "theta_r is not finite"),
    ("10,0,20,inf,0.1", "phi_r is not finite"),
    ("10,0,20,180,-inf", "brdf is not finite"),
    ("90,0,20,180,0.1", "theta_i = 90"),
    ("10,0,95,180,0.1", "theta_r = 95"),
    ("-5,0,20,180,0.1", "theta_i = -5"),
    ("10,0,20,180,-0.1", "brdf = -0.1 is negative"),
]


@pytest.mark.parametrize(("row", "message"), BAD_ROWS)
def test_bad_row_is_an_error_naming_the_line(tmp_path: Path, row: str, message: str) -> None:
    path = write(tmp_path, "bad.csv", [HEADER, *GOOD_ROWS[:3], row, *GOOD_ROWS[3:]])
    with pytest.raises(InputError, match=message) as info:
        read_standard_csv(path)
    assert info.value.path == str(path)
    assert info.value.line == 5
    assert str(info.value).startswith(f"{path}:5: ")
    assert "--drop-bad" in str(info.value)


def test_negative_weight_is_an_error(tmp_path: Path) -> None:
    path = write(tmp_path, "bad.csv", [HEADER + ",weight", "10,0,10,180,1,1", "10,0,20,180,1,-2"])
    with pytest.raises(InputError, match="weight = -2 is negative") as info:
        read_standard_csv(path)
    assert info.value.line == 3


def test_drop_bad_drops_and_counts(tmp_path: Path) -> None:
    bad = ["10,0,nan,180,0.1", "95,0,20,180,0.1", "10,0,20,180,-1", "10,0,89.5,180,1e-3"]
    path = write(tmp_path, "bad.csv", [HEADER, *GOOD_ROWS, *bad])
    meas = read_standard_csv(path, drop_bad=True)
    assert len(meas) == len(GOOD_ROWS) + 1  # 89.5 deg is still < 90
    assert sum(meas.dropped.values()) == 3
    assert len(meas.dropped) == 3  # counted by kind: non-finite, zenith, negative
    assert np.all(np.isfinite(table(meas)))
    assert np.all(meas.theta_i < 90) and np.all(meas.theta_r < 90) and np.all(meas.brdf >= 0)


def test_drop_bad_with_nothing_left_is_an_error(tmp_path: Path) -> None:
    path = write(tmp_path, "bad.csv", [HEADER, "10,0,nan,180,0.1", "95,0,20,180,0.1"])
    with pytest.raises(InputError, match="no valid measurements"):
        read_standard_csv(path, drop_bad=True)


def test_non_number_names_line_and_column(tmp_path: Path) -> None:
    path = write(tmp_path, "bad.csv", [HEADER, "10,0,abc,180,0.1"])
    with pytest.raises(InputError, match="theta_r: expected a number, got 'abc'") as info:
        read_standard_csv(path)
    assert (info.value.line, info.value.column) == (2, 6)


def test_non_number_column_counts_spaces_after_commas(tmp_path: Path) -> None:
    path = write(tmp_path, "bad.csv", [HEADER, "10, 0, abc, 180, 0.1"])
    with pytest.raises(InputError) as info:
        read_standard_csv(path)
    assert info.value.column == 8


@pytest.mark.parametrize(
    ("lines", "message", "line"),
    [
        ([HEADER, "10,0,180,0.1"], "expected 5 values", 2),
        ([HEADER, "10,0,20,180,0.1,1"], "expected 5 values", 2),
        (["theta_i,phi_i,theta_r,brdf", "10,0,20,0.1"], "header must be", 1),
        (["# only a comment"], "no measurements found", None),
        ([HEADER], "no measurements found", None),
    ],
)
def test_malformed_csv(tmp_path: Path, lines: list[str], message: str, line: int | None) -> None:
    path = write(tmp_path, "bad.csv", lines)
    with pytest.raises(InputError, match=message) as info:
        read_standard_csv(path)
    assert info.value.path == str(path)
    assert info.value.line == line


def test_missing_and_non_utf8_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="cannot read file"):
        read_measurements(tmp_path / "absent.csv")
    binary = tmp_path / "binary.csv"
    binary.write_bytes(b"\xff\xfe\x00garbage")
    with pytest.raises(InputError, match="not UTF-8"):
        read_measurements(binary)


# --- the LUMOS lab format ----------------------------------------------------


def test_lumos_fixture_converts_to_the_standard_convention() -> None:
    meas = read_lumos(LUMOS_SMALL)
    np.testing.assert_allclose(table(meas), list(LUMOS_SMALL_EXPECTED.values()), atol=1e-12)
    # The header line without '#' (line 4) is skipped, and said so.
    assert len(meas.notes) == 1 and meas.notes[0].startswith("line 4:")
    assert meas.dropped == {}
    np.testing.assert_array_equal(meas.weight, 1.0)


def test_lumos_specular_rows_point_along_the_mirror_direction() -> None:
    meas = read_lumos(LUMOS_SMALL)
    sun, obs = meas.directions()
    specular = [i for i, line in enumerate(LUMOS_SMALL_EXPECTED) if line in (8, 13, 15)]
    mirror = sun[specular] * np.array([-1.0, -1.0, 1.0])
    np.testing.assert_allclose(obs[specular], mirror, atol=1e-12)


def test_format_is_detected_and_read_measurements_dispatches(tmp_path: Path) -> None:
    csv = write(
        tmp_path, "m.csv", ["# comment", " theta_i, phi_i, theta_r, phi_r, brdf", *GOOD_ROWS]
    )
    assert detect_format(csv) == "csv"
    assert detect_format(LUMOS_SMALL) == "lumos"
    np.testing.assert_array_equal(
        table(read_measurements(LUMOS_SMALL)), table(read_lumos(LUMOS_SMALL))
    )
    np.testing.assert_array_equal(
        table(read_measurements(LUMOS_SMALL, fmt="lumos")), table(read_lumos(LUMOS_SMALL))
    )
    assert len(read_measurements(csv)) == len(GOOD_ROWS)
    with pytest.raises(InputError, match="header must be"):
        read_measurements(LUMOS_SMALL, fmt="csv")
    with pytest.raises(InputError, match="unknown format"):
        read_measurements(csv, fmt="xlsx")


@pytest.mark.parametrize(
    ("row", "message"),
    [
        ("30 -180 -90 0 1e-4", "zenith angles must be in"),  # |phi_o| = 90
        ("95 -180 30 0 1e-4", "zenith angles must be in"),
        ("30 -180 30 0 nan", "not finite"),
        ("30 -180 30 0 -1e-3", "negative"),
        ("30 -180 30 0", "expected 5 values"),
    ],
)
def test_lumos_bad_row_names_the_line(tmp_path: Path, row: str, message: str) -> None:
    lines = ["# comment", "phi_i theta_i phi_o theta_o brdf", "30 -180 10 0 0.1", row]
    path = write(tmp_path, "scan.txt", lines)
    with pytest.raises(InputError, match=message) as info:
        read_lumos(path)
    assert info.value.line == 4


def test_lumos_text_after_the_data_is_an_error(tmp_path: Path) -> None:
    path = write(tmp_path, "scan.txt", ["30 -180 10 0 0.1", "30 -180 20 0 0.1", "end of data"])
    with pytest.raises(InputError, match="expected 5 numbers") as info:
        read_lumos(path)
    assert info.value.line == 3


def test_lumos_non_number_names_the_column(tmp_path: Path) -> None:
    path = write(tmp_path, "scan.txt", ["30 -180 abc 0 0.1"])
    with pytest.raises(InputError, match="phi_o: expected a number") as info:
        read_lumos(path)
    assert (info.value.line, info.value.column) == (1, 9)


def test_lumos_infinite_azimuth_is_an_input_error_without_warnings(tmp_path: Path) -> None:
    path = write(tmp_path, "scan.txt", ["5 -180 30 0 0.1", "5 -180 30 inf 0.1"])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(InputError, match="not finite") as info:
            read_lumos(path)
    assert info.value.line == 2


# --- real LUMOS scans (shared/, skipped where absent) ------------------------


def data_lines(path: Path) -> list[tuple[int, list[float]]]:
    """(line number, values) of every numeric line, parsed independently of rsolc."""
    out = []
    for number, raw in enumerate(path.read_text(encoding="utf-8").splitlines(), start=1):
        parts = raw.split()
        if parts and not parts[0].startswith("#"):
            try:
                out.append((number, [float(v) for v in parts]))
            except ValueError:
                continue
    return out


@pytest.mark.skipif(not CHASSIS.exists(), reason="shared/data/real/brdf not present")
def test_lumos_real_scatterworks_chassis() -> None:
    rows = data_lines(CHASSIS)
    assert detect_format(CHASSIS) == "lumos"
    # |phi_o| = 90 rows are errors without --drop-bad, naming the first of them.
    first_bad = next(n for n, v in rows if abs(v[2]) >= 90.0)
    with pytest.raises(InputError, match="zenith angles") as info:
        read_measurements(CHASSIS)
    assert info.value.line == first_bad
    meas = read_measurements(CHASSIS, drop_bad=True)
    n_bad = sum(abs(v[0]) >= 90.0 or abs(v[2]) >= 90.0 for _, v in rows)
    assert n_bad > 0
    assert len(meas) == len(rows) - n_bad
    assert sum(meas.dropped.values()) == n_bad
    np.testing.assert_array_equal(np.unique(meas.theta_i), [5.0, 41.4, 60.0, 75.0])
    np.testing.assert_array_equal(np.unique(meas.phi_i), [180.0])  # -180 reduced mod 360
    assert set(np.unique(meas.phi_r)) == {0.0, 180.0}
    assert np.all(meas.brdf > 0)
    # The specular peak of each incidence sits at theta_r ~ theta_i, phi_r = phi_i + 180.
    for ti in np.unique(meas.theta_i):
        one = meas.subset(meas.theta_i == ti)
        peak = int(np.argmax(one.brdf))
        assert abs(one.theta_r[peak] - ti) <= 1.0
        assert one.phi_r[peak] == 0.0
        assert one.brdf[peak] > 1e3


@pytest.mark.skipif(not MERL_ALUMINIUM.exists(), reason="shared/data/real/brdf not present")
def test_lumos_real_merl_slice_with_plus_180_azimuth() -> None:
    meas = read_measurements(MERL_ALUMINIUM)
    assert len(meas) == len(data_lines(MERL_ALUMINIUM))
    np.testing.assert_array_equal(np.unique(meas.phi_i), [180.0])
    for ti in np.unique(meas.theta_i):
        one = meas.subset(meas.theta_i == ti)
        peak = int(np.argmax(one.brdf))
        assert abs(one.theta_r[peak] - ti) <= 1.0 and one.phi_r[peak] == 0.0
