"""BRDF measurement files: the standard CSV and the LUMOS lab format.

Standard CSV (docs/formats.md): header ``theta_i,phi_i,theta_r,phi_r,brdf``
and an optional ``weight`` column; angles in degrees, BRDF in sr^-1; both
directions point away from the surface, s = (sin θi cos φi, sin θi sin φi,
cos θi) and o likewise, so the specular direction is φr = φi + 180° and
backscatter is φr = φi.

LUMOS (the real scans in shared/data/real/brdf): space-separated
``phi_i theta_i phi_o theta_o brdf`` where phi is the ZENITH angle and
theta the AZIMUTH, ``#`` comments; a negative phi_o lies on the source's
side of the plane.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.fileio import atomic_output
from rsolc.reading import LIMITS, read_text

STANDARD_COLUMNS = ("theta_i", "phi_i", "theta_r", "phi_r", "brdf")
#: Largest BRDF value accepted, sr^-1 (a mirror-like specular peak is ~1e5).
MAX_BRDF = 1e8
#: Largest weight accepted (weights are relative; this keeps Eq. 8 finite).
MAX_WEIGHT = 1e12
F64 = NDArray[np.float64]


@dataclass(frozen=True)
class BrdfMeasurements:
    """Measured BRDF values in the standard convention (degrees, sr^-1)."""

    theta_i: F64
    phi_i: F64
    theta_r: F64
    phi_r: F64
    brdf: F64
    weight: F64
    source: str = ""
    dropped: dict[str, int] = field(default_factory=dict)
    notes: tuple[str, ...] = ()

    def __len__(self) -> int:
        return int(self.brdf.shape[0])

    def directions(self) -> tuple[F64, F64]:
        """Unit vectors to the source and the detector, shape (N, 3) each."""
        return _unit(self.theta_i, self.phi_i), _unit(self.theta_r, self.phi_r)

    def subset(self, mask: NDArray[np.bool_]) -> BrdfMeasurements:
        """The rows where ``mask`` is true."""
        return replace(
            self,
            theta_i=self.theta_i[mask],
            phi_i=self.phi_i[mask],
            theta_r=self.theta_r[mask],
            phi_r=self.phi_r[mask],
            brdf=self.brdf[mask],
            weight=self.weight[mask],
        )


def _unit(theta_deg: F64, phi_deg: F64) -> F64:
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.ascontiguousarray(
        np.column_stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])
    )


def _numbers(
    text: str, path: Path, line: int, names: tuple[str, ...], sep: str | None
) -> list[float]:
    """Parse one data line; errors give the 1-based column of the bad field."""
    pattern = r"[^,]+" if sep == "," else r"\S+"
    fields = [(m.group(), m.start()) for m in re.finditer(pattern, text)]
    if len(fields) != len(names):
        raise InputError(
            f"expected {len(names)} values ({', '.join(names)}), got {len(fields)}",
            path=path,
            line=line,
        )
    values = []
    for name, (raw, start) in zip(names, fields, strict=True):
        part = raw.strip()
        try:
            values.append(float(part))
        except ValueError:
            column = start + (len(raw) - len(raw.lstrip())) + 1
            raise InputError(
                f"{name}: expected a number, got {part!r}", path=path, line=line, column=column
            ) from None
    return values


def _row_problem(row: NDArray[np.float64], names: tuple[str, ...]) -> tuple[str, str] | None:
    """(kind, message) of what is wrong with a row, or None: the kind counts
    dropped rows, the message names the value."""
    for name, value in zip(names, row, strict=True):
        if not math.isfinite(value):
            return f"non-finite {name}", f"{name} is not finite ({value})"
    for name, value in ((names[0], row[0]), (names[2], row[2])):
        if not 0.0 <= value < 90.0:
            return (
                f"{name} outside [0, 90)",
                f"{name} = {value:g} deg; zenith angles must be in [0, 90)",
            )
    if row[4] < 0.0:
        return "negative brdf", f"brdf = {row[4]:g} is negative"
    if row[4] > MAX_BRDF:
        return f"brdf above {MAX_BRDF:g}", f"brdf = {row[4]:g} sr^-1 is above {MAX_BRDF:g}"
    if len(row) > 5 and row[5] < 0.0:
        return "negative weight", f"weight = {row[5]:g} is negative"
    if len(row) > 5 and row[5] > MAX_WEIGHT:
        return f"weight above {MAX_WEIGHT:g}", f"weight = {row[5]:g} is above {MAX_WEIGHT:g}"
    return None


def _validate(
    rows: list[list[float]],
    lines: list[int],
    path: Path,
    drop_bad: bool,
    names: tuple[str, ...],
) -> tuple[NDArray[np.float64], dict[str, int]]:
    """Check every row; raise naming the first bad one, or drop and count."""
    data = np.array(rows, dtype=np.float64).reshape(-1, len(names))
    dropped: dict[str, int] = {}
    keep = np.ones(len(rows), dtype=bool)
    for i, row in enumerate(data):
        problem = _row_problem(row, names)
        if problem is None:
            continue
        kind, detail = problem
        if not drop_bad:
            raise InputError(
                f"{detail} (use --drop-bad to drop such rows)", path=path, line=lines[i]
            )
        dropped[kind] = dropped.get(kind, 0) + 1
        keep[i] = False
    return data[keep], dropped


def read_standard_csv(path: str | Path, *, drop_bad: bool = False) -> BrdfMeasurements:
    """Read the standard CSV (see the module docstring)."""
    p = Path(path)
    text = _read_text(p)
    header: tuple[str, ...] | None = None
    rows: list[list[float]] = []
    lines: list[int] = []
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if header is None:
            cols = tuple(c.strip() for c in line.split(","))
            if cols not in (STANDARD_COLUMNS, (*STANDARD_COLUMNS, "weight")):
                raise InputError(
                    f"header must be {','.join(STANDARD_COLUMNS)}[,weight], got {line!r}",
                    path=p,
                    line=number,
                )
            header = cols
            continue
        rows.append(_numbers(raw, p, number, header, ","))
        lines.append(number)
    if header is None or not rows:
        raise InputError("no measurements found", path=p)
    data, dropped = _validate(rows, lines, p, drop_bad, header)
    weight = data[:, 5] if len(header) == 6 else np.ones(data.shape[0])
    return _make(data, weight, p, dropped, ())


def read_lumos(path: str | Path, *, drop_bad: bool = False) -> BrdfMeasurements:
    """Read the LUMOS lab format and convert it to the standard convention.

    Leading header lines (``#``-marked or not) are skipped; the zenith
    ``phi`` and azimuth ``theta`` become θ = |phi| and φ = theta (+180° when
    phi < 0), reduced mod 360°.
    """
    p = Path(path)
    text = _read_text(p)
    rows: list[list[float]] = []
    lines: list[int] = []
    notes: list[str] = []
    names = ("phi_i", "theta_i", "phi_o", "theta_o", "brdf")
    for number, raw in enumerate(text.splitlines(), start=1):
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        first = line.split()[0]
        try:
            float(first)
        except ValueError:
            if rows:
                raise InputError(
                    f"expected 5 numbers ({' '.join(names)}), got {line!r}", path=p, line=number
                ) from None
            notes.append(f"line {number}: header without '#' skipped: {line!r}")
            continue
        rows.append(_numbers(raw, p, number, names, None))
        lines.append(number)
    if not rows:
        raise InputError("no measurements found", path=p)
    raw_rows = np.array(rows, dtype=np.float64)
    with np.errstate(invalid="ignore"):  # non-finite rows are reported by _validate
        converted = np.column_stack(
            [
                np.abs(raw_rows[:, 0]),
                np.mod(raw_rows[:, 1] + np.where(raw_rows[:, 0] < 0, 180.0, 0.0), 360.0),
                np.abs(raw_rows[:, 2]),
                np.mod(raw_rows[:, 3] + np.where(raw_rows[:, 2] < 0, 180.0, 0.0), 360.0),
                raw_rows[:, 4],
            ]
        )
    # Errors name both conventions: the standard column and the file's own.
    lumos_names = (
        "theta_i (LUMOS phi_i)",
        "phi_i (LUMOS theta_i)",
        "theta_r (LUMOS |phi_o|)",
        "phi_r (LUMOS theta_o)",
        "brdf",
    )
    data, dropped = _validate(converted.tolist(), lines, p, drop_bad, lumos_names)
    return _make(data, np.ones(data.shape[0]), p, dropped, tuple(notes))


def detect_format(path: str | Path) -> str:
    """``"csv"`` or ``"lumos"`` from the first line that is not a comment."""
    p = Path(path)
    for raw in _read_text(p).splitlines():
        line = raw.strip()
        if not line or line.startswith("#"):
            continue
        if line.replace(" ", "").startswith("theta_i,phi_i"):
            return "csv"
        return "lumos"
    raise InputError("no measurements found", path=p)


def read_measurements(
    path: str | Path, *, fmt: str = "auto", drop_bad: bool = False
) -> BrdfMeasurements:
    """Read a measurement file in either format (``fmt``: auto, csv, lumos)."""
    if fmt == "auto":
        fmt = detect_format(path)
    if fmt == "csv":
        return read_standard_csv(path, drop_bad=drop_bad)
    if fmt == "lumos":
        return read_lumos(path, drop_bad=drop_bad)
    raise InputError(f"unknown format {fmt!r}; expected auto, csv or lumos")


def write_standard_csv(meas: BrdfMeasurements, path: str | Path, header: str = "") -> None:
    """Write measurements as the standard CSV (atomically)."""
    table = np.column_stack([meas.theta_i, meas.phi_i, meas.theta_r, meas.phi_r, meas.brdf])
    cols = list(STANDARD_COLUMNS)
    if not np.all(meas.weight == 1.0):
        table = np.column_stack([table, meas.weight])
        cols.append("weight")
    comment = "".join(f"# {line}\n" for line in header.splitlines())
    with atomic_output(path) as tmp, tmp.open("w", encoding="utf-8") as fh:
        fh.write(comment + ",".join(cols) + "\n")
        np.savetxt(fh, table, delimiter=",", fmt="%.10g")


def _read_text(p: Path) -> str:
    return read_text(p, LIMITS["measurements"])


def _make(
    data: F64, weight: F64, path: Path, dropped: dict[str, int], notes: tuple[str, ...]
) -> BrdfMeasurements:
    if data.shape[0] == 0:
        raise InputError("no valid measurements left", path=path)
    return BrdfMeasurements(
        theta_i=np.ascontiguousarray(data[:, 0]),
        phi_i=np.ascontiguousarray(data[:, 1]),
        theta_r=np.ascontiguousarray(data[:, 2]),
        phi_r=np.ascontiguousarray(data[:, 3]),
        brdf=np.ascontiguousarray(data[:, 4]),
        weight=np.ascontiguousarray(weight, dtype=np.float64),
        source=str(path),
        dropped=dropped,
        notes=notes,
    )
