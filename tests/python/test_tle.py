"""TLE files: 2- and 3-line sets, checksums, errors naming the line, nearest epochs."""

from __future__ import annotations

import random
from datetime import datetime, timezone
from pathlib import Path

import numpy as np
import pytest

from rsolc.errors import InputError
from rsolc.geometry.tle import (
    check_coverage,
    coverage_gap,
    nearest,
    read_tles,
    select_object,
    tle_checksum,
)

from .conftest import DATA

SHIPPED = DATA / "tle" / "cryosat2_2010_2022.tle"

# The first three CryoSat-2 sets of the shipped history.
SETS = [
    (
        "1 36508U 10013A   10113.09757437  .00000003  00000-0  00000+0 0  9997",
        "2 36508 092.0235 290.3298 0011640 225.8394 134.1864 14.52134196  2109",
    ),
    (
        "1 36508U 10013A   10114.13121031  .00000003  00000-0  00000+0 0  9998",
        "2 36508 092.0234 290.5797 0011797 221.5461 138.4854 14.52134498  2252",
    ),
    (
        "1 36508U 10013A   10117.92120859 +.00000003 +00000-0 +00000-0 0  9996",
        "2 36508 092.0226 291.4966 0012238 206.4690 153.5918 14.52135660002800",
    ),
]
ISS = (
    "1 25544U 98067A   08264.51782528 -.00002182  00000-0 -11606-4 0  2927",
    "2 25544  51.6416 247.4627 0006703 130.5360 325.0288 15.72125391563537",
)


def write(tmp_path: Path, text: str, name: str = "t.tle") -> Path:
    p = tmp_path / name
    p.write_bytes(text.encode("ascii"))
    return p


def two_line(sets: list[tuple[str, str]] = SETS) -> str:
    return "".join(f"{a}\n{b}\n" for a, b in sets)


def test_checksum_counts_digits_and_minus_signs() -> None:
    assert tle_checksum(ISS[0]) == 7
    assert tle_checksum(ISS[1]) == 7
    assert tle_checksum("1 -" + " " * 65) == 2  # '1' and one '-'
    for a, b in SETS:
        assert tle_checksum(a) == int(a[68])
        assert tle_checksum(b) == int(b[68])


def test_two_line_sets(tmp_path: Path) -> None:
    tles = read_tles(write(tmp_path, two_line()))
    assert len(tles) == 3
    first = tles[0]
    assert first.name is None
    assert first.norad_id == 36508
    assert first.line_number == 1
    assert [t.line_number for t in tles] == [1, 3, 5]
    assert first.line1 == SETS[0][0] and first.line2 == SETS[0][1]
    # 2010 day 113.09757437 = 23 April 02:20:30.425568 UTC.
    assert first.epoch == datetime(2010, 4, 23, 2, 20, 30, 425568, tzinfo=timezone.utc)
    sat = first.satrec()
    jd_unix = (sat.jdsatepoch - 2440587.5 + sat.jdsatepochF) * 86400.0
    assert first.epoch_unix == pytest.approx(jd_unix, abs=1e-4)
    assert first.source == str(tmp_path / "t.tle")


def test_three_line_sets_with_and_without_zero_prefix(tmp_path: Path) -> None:
    text = (
        f"0 CRYOSAT 2\n{SETS[0][0]}\n{SETS[0][1]}\n"
        f"CRYOSAT 2\n{SETS[1][0]}\n{SETS[1][1]}\n"
        f"{SETS[2][0]}\n{SETS[2][1]}\n"  # 2-line sets may be mixed in
    )
    tles = read_tles(write(tmp_path, text))
    assert [t.name for t in tles] == ["CRYOSAT 2", "CRYOSAT 2", None]
    assert [t.line_number for t in tles] == [2, 5, 7]


def test_blank_lines_crlf_and_trailing_spaces(tmp_path: Path) -> None:
    text = "\r\n\r\n" + "".join(f"{a}   \r\n\r\n{b}\r\n\r\n" for a, b in SETS)
    tles = read_tles(write(tmp_path, text))
    assert [t.line_number for t in tles] == [3, 7, 11]
    assert tles[0].line1 == SETS[0][0]


def test_sorted_by_epoch_and_duplicates_dropped(tmp_path: Path) -> None:
    shuffled = [SETS[2], SETS[0], SETS[1], SETS[0]]
    tles = read_tles(write(tmp_path, two_line(shuffled)))
    assert [t.line1 for t in tles] == [s[0] for s in SETS]
    assert [t.line_number for t in tles] == [3, 5, 1]


def test_shipped_history_reads() -> None:
    tles = read_tles(SHIPPED)
    assert len(tles) == 4310
    assert {t.norad_id for t in tles} == {36508}
    assert tles[0].epoch.year == 2010 and tles[-1].epoch.year == 2022
    assert np.all(np.diff([t.epoch_unix for t in tles]) > 0)


def corrupt(line: str, col: int, char: str) -> str:
    return line[: col - 1] + char + line[col:]


def test_bad_checksum_names_file_and_line(tmp_path: Path) -> None:
    bad = corrupt(SETS[1][1], 20, "9")  # RAAN 290.5797 -> 299.5797
    sets = [SETS[0], (SETS[1][0], bad), SETS[2]]
    p = write(tmp_path, two_line(sets))
    with pytest.raises(InputError) as err:
        read_tles(p)
    message = str(err.value)
    assert message.startswith(f"{p}:4:69: ")
    assert "checksum" in message
    assert "\n" not in message
    assert err.value.line == 4


@pytest.mark.parametrize(
    ("text", "line", "pattern"),
    [
        (SETS[0][0][:60] + "\n" + SETS[0][1] + "\n", 1, "60 columns, expected at least 69"),
        (SETS[0][0] + "\n", 1, "expected line 2 after it"),
        (SETS[0][1] + "\n", 1, "line 2 without a line 1"),
        (SETS[0][0] + "\n" + SETS[1][0] + "\n" + SETS[1][1] + "\n", 2, "expected TLE line 2"),
        ("NAME\nOTHER\n" + two_line(), 2, "expected TLE line 1 after the name line"),
        ("JUST A NAME\n", 1, "at the end of the file"),
        (SETS[0][0] + "\n" + ISS[1] + "\n", 2, "catalogue number 25544 differs"),
        (corrupt(SETS[0][0], 21, "x") + "\n" + SETS[0][1] + "\n", 1, "checksum|bad epoch"),
    ],
)
def test_structure_errors_name_the_line(tmp_path: Path, text: str, line: int, pattern: str) -> None:
    p = write(tmp_path, text)
    with pytest.raises(InputError, match=pattern) as err:
        read_tles(p)
    assert err.value.path == str(p)
    assert err.value.line == line


def test_bad_epoch_with_valid_checksum(tmp_path: Path) -> None:
    line = corrupt(SETS[0][0], 21, "9")  # day 913
    line = line[:68] + str(tle_checksum(line))
    p = write(tmp_path, f"{line}\n{SETS[0][1]}\n")
    with pytest.raises(InputError, match="day of year") as err:
        read_tles(p)
    assert (err.value.line, err.value.column) == (1, 21)


def test_empty_and_missing_files(tmp_path: Path) -> None:
    with pytest.raises(InputError, match="no TLE sets"):
        read_tles(write(tmp_path, "\n\n"))
    with pytest.raises(InputError, match="cannot read file"):
        read_tles(tmp_path / "missing.tle")
    p = tmp_path / "bin.tle"
    p.write_bytes(b"\n\xff\xfe\n")
    with pytest.raises(InputError, match="ASCII") as err:
        read_tles(p)
    assert err.value.line == 2


def test_alpha5_catalogue_numbers(tmp_path: Path) -> None:
    def alpha(line: str) -> str:
        out = line[:2] + "A0001" + line[7:68]
        return out + str(tle_checksum(out))

    tles = read_tles(write(tmp_path, f"{alpha(SETS[0][0])}\n{alpha(SETS[0][1])}\n"))
    assert tles[0].norad_id == 100001


def test_select_object(tmp_path: Path) -> None:
    tles = read_tles(write(tmp_path, two_line([SETS[0], ISS])))
    with pytest.raises(InputError, match="2 objects"):
        select_object(tles)
    assert [t.norad_id for t in select_object(tles, 25544)] == [25544]
    with pytest.raises(InputError, match="no TLE sets for catalogue number 1"):
        select_object(tles, 1)


def test_nearest_epoch_and_gap() -> None:
    day = 86400.0
    epochs = np.array([0.0, 10.0, 20.0]) * day
    idx, gap = nearest(epochs, np.array([-2.0, 4.9, 5.0, 5.1, 19.0, 30.0]) * day)
    assert idx.tolist() == [0, 0, 0, 1, 2, 2]
    np.testing.assert_allclose(gap, [2.0, 4.9, 5.0, 4.9, 1.0, 10.0])


def test_nearest_on_tle_objects(tmp_path: Path) -> None:
    tles = read_tles(write(tmp_path, two_line()))
    t = np.array([tles[1].epoch_unix + 60.0, tles[2].epoch_unix - 1.0])
    idx, gap = nearest(tles, t)
    assert idx.tolist() == [1, 2]
    np.testing.assert_allclose(gap * 86400.0, [60.0, 1.0], rtol=1e-6)


def test_coverage_gap_finds_the_worst_time() -> None:
    day = 86400.0
    epochs = np.array([0.0, 2.0, 10.0]) * day
    gap, worst = coverage_gap(epochs, 0.0, 9.0 * day)
    assert gap == pytest.approx(4.0)
    assert worst == pytest.approx(6.0 * day)
    gap, worst = coverage_gap(epochs, -3.0 * day, 1.0 * day)
    assert (gap, worst) == (pytest.approx(3.0), pytest.approx(-3.0 * day))


def test_far_request_message_gives_the_gap_in_days(tmp_path: Path) -> None:
    tles = read_tles(write(tmp_path, two_line()))
    last = tles[-1].epoch_unix
    assert check_coverage(tles, tles[0].epoch_unix, last) is None
    far = last + 12.25 * 86400.0
    message = check_coverage(tles, far, raise_error=False)
    assert message is not None
    assert "12.25 days from the nearest TLE epoch" in message
    assert "at most 3 days" in message
    with pytest.raises(InputError, match=r"12\.25 days") as err:
        check_coverage(tles, last, far)
    assert str(err.value).startswith(str(tmp_path / "t.tle"))
    assert "\n" not in str(err.value)
    # A looser threshold accepts it.
    assert check_coverage(tles, far, max_gap_days=13.0) is None


def test_gap_inside_the_history_is_found(tmp_path: Path) -> None:
    tles = read_tles(write(tmp_path, two_line()))
    # SETS[1] -> SETS[2] is 3.79 days apart: the middle is 1.9 days from both.
    assert (
        check_coverage(
            tles, tles[0].epoch_unix, tles[-1].epoch_unix, max_gap_days=1.5, raise_error=False
        )
        is not None
    )


def test_random_order_files_read_identically(tmp_path: Path) -> None:
    lines = SHIPPED.read_text(encoding="ascii").splitlines()
    pairs = [(lines[i], lines[i + 1]) for i in range(0, 200, 2)]
    random.Random(1).shuffle(pairs)
    tles = read_tles(write(tmp_path, two_line(pairs)))
    reference = read_tles(write(tmp_path, two_line(sorted(pairs)), "sorted.tle"))
    assert [t.line1 for t in tles] == [t.line1 for t in reference]
