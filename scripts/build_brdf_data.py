#!/usr/bin/env python3
"""Build the BRDF measurement sets shipped in data/brdf/.

Writes, in rsolc's standard BRDF CSV (docs/formats.md):

* three real laboratory scans, converted from the LUMOS format of
  ``shared/data/real/brdf`` (MIT-licensed copies only; the unlicensed
  Starlink Gen-2 files are not shipped):

  - ``starlink_v15_chassis.csv``, ``starlink_v15_solar_array.csv``:
    Scatterworks scans (532 nm) of the Starlink v1.5 chassis and
    solar-array backsheet (github.com/Forrest-Fankhauser/satellite-optical-brightness);
  - ``merl_aluminum_inplane.csv``: the in-plane slice of the MERL
    "aluminium" measurement shipped with LUMOS (github.com/Forrest-Fankhauser/lumos-sat);

  with their licence files copied beside them;

* three SYNTHETIC measurement sets made from the Beard–Maxwell parameters
  of Table 2 of Badura, Valenta & Gunter (the paper's own data cannot be
  obtained here), at plausible geometries of each material's instrument
  (Table 1) and with the paper's geometry counts:

  - ``synthetic_white_paint.csv`` (1500 rows, 3-D goniometer);
  - ``synthetic_aluminum.csv`` (300 rows, spectrometer + lamp);
  - ``synthetic_solar_panel.csv`` (160 rows, turntable + semicircle track).

Real data: conversion by ``rsolc.reflectance.measurements.read_lumos`` (θ = |phi|,
φ = theta + 180° where phi < 0, mod 360°). Dropped: rows at zenith 90°
(cos θr = 0; a bad row in the standard format) and, at |phi_o| >= 88°, rows
that carry the Scatterworks placeholder 1e-4 sr^-1 (no measurement).
Everything else is kept as measured.

Synthetic data: truth = ``rsolc.reference.beard_maxwell`` (surface normal
+z); noise = ``max(0, truth * (1 + 0.03 e1) + 1e-4 e2)`` with e1, e2
independent standard normals per row, drawn from
``rsolc.rng.generator(SEED, index, NOISE_STREAM)``.

The script is deterministic and idempotent: it writes the same bytes on
every run (atomically), reads every file back with
``read_standard_csv`` (strict) and checks the noise-free truth against the
ERRATA check values. The source files are identified by SHA-256; a changed
source is an error.

Usage:
    python scripts/build_brdf_data.py            # write data/brdf/*, print a summary
    python scripts/build_brdf_data.py --check    # exit 1 if the files on disk are stale
    python scripts/build_brdf_data.py --out-dir DIR --source-dir DIR
"""

from __future__ import annotations

import argparse
import hashlib
import math
import shutil
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rsolc.reference import beard_maxwell
from rsolc.reflectance.materials import PARAMETER_NAMES, load_material_table
from rsolc.reflectance.measurements import (
    BrdfMeasurements,
    read_lumos,
    read_standard_csv,
    write_standard_csv,
)
from rsolc.rng import generator

F64 = NDArray[np.float64]

SCRIPT = "scripts/build_brdf_data.py"
REPO = Path(__file__).resolve().parent.parent
DEFAULT_OUT = REPO / "data" / "brdf"
DEFAULT_SOURCE = REPO.parent / "shared" / "data" / "real" / "brdf"
MATERIALS_TOML = REPO / "data" / "materials.toml"

# --------------------------------------------------------------------------
# Real scans.
# --------------------------------------------------------------------------
#: The Scatterworks files write 1e-4 sr^-1 where there is no measurement.
PLACEHOLDER = 1e-4
#: Placeholder rows are dropped only this close to grazing (|phi_o| >= 88°).
PLACEHOLDER_MIN_ZENITH_DEG = 88.0

SOB_REPO = "github.com/Forrest-Fankhauser/satellite-optical-brightness"
SOB_COMMIT = "c6a0011887d3fd09c29c5e300b2ebcfd76a6adb6"
SOB_LICENSE = "LICENSE_satellite-optical-brightness_MIT.txt"
SOB_CITATION = (
    "F. Fankhauser, J. A. Tyson, J. Askari (2023), Satellite Optical Brightness, arXiv:2305.11123"
)
LUMOS_REPO = "github.com/Forrest-Fankhauser/lumos-sat"
LUMOS_COMMIT = "68422520899d428066914ddc2f401be105eb7c01"
LUMOS_LICENSE = "LICENSE_lumos-sat_MIT.txt"
MERL_CITATION = (
    "W. Matusik, H. Pfister, M. Brand, L. McMillan (2003), A Data-Driven Reflectance Model, "
    "ACM Transactions on Graphics 22(3), 759-769"
)
CC_BY_SA = "https://creativecommons.org/licenses/by-sa/4.0/"


@dataclass(frozen=True)
class RealSet:
    """One real scan: where it comes from and what it is."""

    out: str
    source: str  # path under the source folder
    repo: str
    commit: str
    repo_path: str
    sha256: str
    licence_file: str
    description: tuple[str, ...]
    licence: tuple[str, ...]
    citation: tuple[str, ...]


REAL_SETS = (
    RealSet(
        out="starlink_v15_chassis.csv",
        source="starlink_v15_scatterworks/chassis_brdf.csv",
        repo=SOB_REPO,
        commit=SOB_COMMIT,
        repo_path="data/chassis_brdf.csv",
        sha256="a570684e8c23455d23006b17d83d32a7e4ed43b3fd3794e44e2f5dfd1563ae65",
        licence_file=SOB_LICENSE,
        description=(
            "REAL laboratory BRDF: Starlink v1.5 chassis, nadir face (with reflective",
            "stickers), measured by Scatterworks at 532 nm; in-plane scan, incidence zenith",
            "5, 41.4, 60, 75 deg, outgoing zenith in 1 deg steps. On the satellite: area",
            "3.64 m^2, normal (0, 0, -1) (nadir) in the frame of Fankhauser et al. 2023.",
        ),
        licence=(
            "MIT, Copyright (c) 2023 Forrest Fankhauser: see " + SOB_LICENSE + " beside this file.",
        ),
        citation=(SOB_CITATION,),
    ),
    RealSet(
        out="starlink_v15_solar_array.csv",
        source="starlink_v15_scatterworks/solar_array_brdf.csv",
        repo=SOB_REPO,
        commit=SOB_COMMIT,
        repo_path="data/solar_array_brdf.csv",
        sha256="0081c9317271e9f482e0378cd34c5429555972c8ce3d3bb2c8868e07d3ed2991",
        licence_file=SOB_LICENSE,
        description=(
            "REAL laboratory BRDF: Starlink v1.5 solar array, back side (backsheet),",
            "measured by Scatterworks at 532 nm; in-plane scan, incidence zenith",
            "5, 41.4, 60, 75 deg, outgoing zenith in 1 deg steps. On the satellite: area",
            "22.68 m^2, normal (0, 1, 0) in the frame of Fankhauser et al. 2023.",
        ),
        licence=(
            "MIT, Copyright (c) 2023 Forrest Fankhauser: see " + SOB_LICENSE + " beside this file.",
        ),
        citation=(SOB_CITATION,),
    ),
    RealSet(
        out="merl_aluminum_inplane.csv",
        source="merl_aluminum_inplane/aluminum_brdf.csv",
        repo=LUMOS_REPO,
        commit=LUMOS_COMMIT,
        repo_path="examples/aluminum_brdf.csv",
        sha256="b6cbeb153b28fa006f96828d32e83245062a93b89323ae7c0579160043ba80c9",
        licence_file=LUMOS_LICENSE,
        description=(
            "REAL measured BRDF: in-plane slice of the MERL BRDF database's 'aluminium'",
            "(visible band, as LUMOS ships it); incidence zenith 11.25 to 78.75 deg in",
            "11.25 deg steps, outgoing zenith -89.3..89.3 deg in 0.703 deg steps.",
        ),
        licence=(
            "The file: MIT, Copyright (c) 2023 Forrest Fankhauser (LUMOS): see " + LUMOS_LICENSE,
            "beside this file. The data: derived from the MERL BRDF database, which MERL",
            "re-released under CC BY-SA 4.0 (" + CC_BY_SA + "; 2023; the original",
            "2006 terms were research use). This converted file is therefore offered under",
            "CC BY-SA 4.0 as well: attribute Matusik et al. (below) and MERL, keep this notice,",
            "and share adaptations under the same licence. Changes made here: format conversion",
            "only (see Conversion).",
        ),
        citation=(MERL_CITATION, "LUMOS: " + LUMOS_REPO + " (F. Fankhauser)"),
    ),
)

# --------------------------------------------------------------------------
# Synthetic sets.
# --------------------------------------------------------------------------
#: Seed of the synthetic measurement noise (fixed; change it and the files change).
SEED = 20240501
#: Stream name of the noise in rsolc.rng.generator.
NOISE_STREAM = "synthetic-brdf-noise"
#: Multiplicative noise, relative rms (3 %).
NOISE_RELATIVE = 0.03
#: Additive detector floor, rms (sr^-1).
NOISE_FLOOR = 1e-4

#: Table 2 of the paper as printed (order of PARAMETER_NAMES); checked
#: against data/materials.toml so the truth cannot drift from the table.
TABLE_2 = {
    "white_paint": (1.99, 1.63, 0.15, 0.02, 0.06, 0.06, 0.02, 0.08),
    "aluminum": (3.75, 4.47, 0.15, 0.13, 0.04, 0.01, 0.004, 0.003),
    "solar_panel": (2.88, 0.21, 0.16, 0.07, 0.04, 0.003, 0.05, 0.004),
}

#: ERRATA check values (sr^-1) of the noise-free truth:
#: (material, theta_i, phi_i, theta_r, phi_r, expected, tolerance).
CHECKS = (
    ("white_paint", 10.0, 0.0, 10.0, 180.0, 0.276, 0.0005),
    ("aluminum", 10.0, 0.0, 10.0, 0.0, 0.037, 0.0005),
    ("aluminum", 10.0, 0.0, 10.0, 180.0, 0.080, 0.0005),
)


def _in_plane(theta_i: float, phi_i: float, signed: F64) -> tuple[F64, F64]:
    """Detector positions in the plane of incidence, signed zenith in degrees.

    Positive = forward (specular) side, phi_r = phi_i + 180; negative =
    source side, phi_r = phi_i. Returns theta_r, phi_r.
    """
    phi_r = np.where(signed > 0, phi_i + 180.0, phi_i) % 360.0
    return np.abs(signed), phi_r


def _cross_plane(phi_i: float, signed: F64) -> tuple[F64, F64]:
    """Detector positions in the plane through the normal perpendicular to
    the plane of incidence: phi_r = phi_i + 90 (positive) or + 270."""
    phi_r = np.where(signed > 0, phi_i + 90.0, phi_i + 270.0) % 360.0
    return np.abs(signed), phi_r


def _stack(rows: list[tuple[float, float, F64, F64]]) -> tuple[F64, F64, F64, F64]:
    """Concatenate per-incidence blocks (theta_i, phi_i, theta_r[], phi_r[])."""
    ti = np.concatenate([np.full(r[2].shape[0], r[0]) for r in rows])
    pi = np.concatenate([np.full(r[2].shape[0], r[1]) for r in rows])
    tr = np.concatenate([r[2] for r in rows])
    pr = np.concatenate([r[3] for r in rows])
    return ti, pi, tr, pr


# White paint (Cornell gonioreflectometer, 3-D): five incidence directions,
# the sample rotated in azimuth between them; detector over the hemisphere on
# 10 zenith rings x 30 azimuths (12 deg steps, so the plane of incidence,
# with the specular and the backscatter direction, is sampled).
WP_INCIDENCE = ((10.0, 0.0), (20.0, 72.0), (30.0, 144.0), (50.0, 216.0), (70.0, 288.0))
WP_RINGS = (5.0, 10.0, 20.0, 30.0, 40.0, 50.0, 60.0, 70.0, 75.0, 80.0)
WP_DPHI_STEP = 12.0

# Aluminium (ASD FieldSpec 4 + 250 W halogen lamp with parabolic mirror):
# lamp at five incidences in the plane phi_i = 0; fibre optic scanned in the
# plane of incidence (40 positions, -78..78 deg in 4 deg steps) and in the
# perpendicular plane (20 positions, +-8..80 deg in 8 deg steps).
AL_INCIDENCE = (10.0, 26.0, 42.0, 58.0, 74.0)
AL_PLANE = np.arange(-78.0, 78.5, 4.0)
AL_CROSS = np.concatenate([-np.arange(80.0, 7.5, -8.0), np.arange(8.0, 80.5, 8.0)])

# Solar panel (solar simulator, sample on a turntable, illuminometer on a
# semicircular track): the turntable sets the incidence (10, 30, 50, 70 deg),
# the track positions the detector in the plane of incidence (40 positions,
# -78..78 deg in 4 deg steps).
SP_INCIDENCE = (10.0, 30.0, 50.0, 70.0)
SP_TRACK = np.arange(-78.0, 78.5, 4.0)


def white_paint_geometry() -> tuple[F64, F64, F64, F64]:
    rings = np.repeat(np.array(WP_RINGS), int(360 / WP_DPHI_STEP))
    dphi = np.tile(np.arange(0.0, 360.0, WP_DPHI_STEP), len(WP_RINGS))
    rows = [(ti, pi, rings, (pi + dphi) % 360.0) for ti, pi in WP_INCIDENCE]
    return _stack(rows)


def aluminum_geometry() -> tuple[F64, F64, F64, F64]:
    rows = []
    for ti in AL_INCIDENCE:
        tr_a, pr_a = _in_plane(ti, 0.0, AL_PLANE)
        tr_b, pr_b = _cross_plane(0.0, AL_CROSS)
        rows.append((ti, 0.0, np.concatenate([tr_a, tr_b]), np.concatenate([pr_a, pr_b])))
    return _stack(rows)


def solar_panel_geometry() -> tuple[F64, F64, F64, F64]:
    rows = [(ti, 0.0, *_in_plane(ti, 0.0, SP_TRACK)) for ti in SP_INCIDENCE]
    return _stack(rows)


@dataclass(frozen=True)
class SyntheticSet:
    """One synthetic measurement set."""

    out: str
    material: str
    index: int  # curve_index of rsolc.rng.generator
    rows: int  # the paper's N_m (Table 1)
    geometry: str
    instrument: tuple[str, ...]
    layout: tuple[str, ...]


SYNTHETIC_SETS = (
    SyntheticSet(
        out="synthetic_white_paint.csv",
        material="white_paint",
        index=0,
        rows=1500,
        geometry="white_paint_geometry",
        instrument=(
            "Stands in for: Cornell Bidirectional Reflectance database, glossy car paint,",
            "custom goniometer (ASTM E1392-96) with a Photometrics PXL1300L CCD camera, 400-700 nm",
            "(paper Table 1: 1500 geometries; ref. [38]).",
        ),
        layout=(
            "3-D goniometer: 5 incidence directions (theta_i, phi_i) = "
            + ", ".join(f"({t:g}, {p:g})" for t, p in WP_INCIDENCE)
            + " deg",
            "(the sample turned in azimuth between them); for each, the detector on 10",
            "zenith rings theta_r = "
            + ", ".join(f"{r:g}" for r in WP_RINGS)
            + " deg x 30 azimuths",
            "phi_r = phi_i + 0, 12, ..., 348 deg (includes the specular phi_i + 180 and the",
            "backscatter phi_i). Rows ordered by incidence, ring, azimuth.",
        ),
    ),
    SyntheticSet(
        out="synthetic_aluminum.csv",
        material="aluminum",
        index=1,
        rows=300,
        geometry="aluminum_geometry",
        instrument=(
            "Stands in for: aluminium 6061-T6 (surface treatment not stated), ASD FieldSpec 4",
            "spectrometer with a 250 W halogen lamp at the focus of a 15 cm parabolic mirror",
            "(paper Table 1: 300 geometries; refs. [3], [4]).",
        ),
        layout=(
            "Lamp at 5 incidences theta_i = "
            + ", ".join(f"{t:g}" for t in AL_INCIDENCE)
            + " deg, phi_i = 0; for each, the fibre",
            "optic at 40 positions in the plane of incidence (signed zenith -78..78 deg,",
            "4 deg steps; positive = forward, phi_r = 180; negative = source side, phi_r = 0)",
            "and 20 in the perpendicular plane (theta_r = 8..80 deg, 8 deg steps, at",
            "phi_r = 90 and 270).",
        ),
    ),
    SyntheticSet(
        out="synthetic_solar_panel.csv",
        material="solar_panel",
        index=2,
        rows=160,
        geometry="solar_panel_geometry",
        instrument=(
            "Stands in for: silicon solar panel (cover glass, EVA, cells, back glass), solar",
            "simulator, sample on a turntable, TES-1339 illuminometer on a semicircular track,",
            "400-700 nm (paper Table 1: 160 geometries; ref. [29]).",
        ),
        layout=(
            "Turntable sets 4 incidences theta_i = "
            + ", ".join(f"{t:g}" for t in SP_INCIDENCE)
            + " deg, phi_i = 0; for each, the",
            "illuminometer at 40 track positions in the plane of incidence (signed zenith",
            "-78..78 deg, 4 deg steps; positive = forward, phi_r = 180; negative = source side,",
            "phi_r = 0).",
        ),
    ),
)


# --------------------------------------------------------------------------
# Building.
# --------------------------------------------------------------------------
def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _source_comments(path: Path) -> list[str]:
    lines = []
    for raw in path.read_text(encoding="utf-8").splitlines():
        if raw.startswith("#"):
            text = raw[1:].rstrip()
            lines.append("  |" + text)
    return lines


def _fmt_pairs(pairs: list[tuple[float, float]]) -> str:
    return ", ".join(f"({a:g}, {b:g})" for a, b in pairs)


def build_real(spec: RealSet, source_dir: Path, out_dir: Path) -> dict[str, object]:
    """Convert one LUMOS scan; return its summary."""
    src = source_dir / spec.source
    digest = _sha256(src)
    if digest != spec.sha256:
        msg = f"{src}: SHA-256 {digest} is not the recorded {spec.sha256}; update {SCRIPT}"
        raise SystemExit(msg)
    raw = np.loadtxt(src, comments="#", dtype=np.float64, ndmin=2)
    n_source = raw.shape[0]
    meas = read_lumos(src, drop_bad=True)
    if set(meas.dropped) - {"theta_r"}:
        raise SystemExit(f"{src}: unexpected bad rows {meas.dropped}")
    # Rows the reader dropped: outgoing zenith 90 deg (cos theta_r = 0).
    at_90 = np.abs(raw[:, 2]) >= 90.0
    if int(at_90.sum()) != meas.dropped.get("theta_r", 0) or np.any(np.abs(raw[:, 0]) >= 90.0):
        raise SystemExit(f"{src}: zenith-90 rows do not match the reader's count {meas.dropped}")
    placeholder_raw = (np.abs(raw[:, 2]) >= PLACEHOLDER_MIN_ZENITH_DEG) & (raw[:, 4] == PLACEHOLDER)
    placeholder = (meas.theta_r >= PLACEHOLDER_MIN_ZENITH_DEG) & (meas.brdf == PLACEHOLDER)
    kept = meas.subset(~placeholder)
    n_90 = int(at_90.sum())
    n_90_placeholder = int((at_90 & placeholder_raw).sum())
    n_placeholder = int(placeholder.sum())
    if n_placeholder != int((placeholder_raw & ~at_90).sum()):
        raise SystemExit(f"{src}: placeholder count mismatch")
    elsewhere = int(((raw[:, 4] == PLACEHOLDER) & ~placeholder_raw).sum())

    header = [
        *spec.description,
        f"Converted by {SCRIPT} from the source below; do not edit by hand.",
        "",
        f"Source repository: {spec.repo}",
        f"Source commit:     {spec.commit}",
        f"Source path:       {spec.repo_path}",
        f"Source SHA-256:    {spec.sha256}",
        "Licence: " + spec.licence[0],
        *("  " + line for line in spec.licence[1:]),
        "Cite: " + spec.citation[0],
        *("  " + line for line in spec.citation[1:]),
        "",
        "Conversion: the source is LUMOS format, 'phi_i theta_i phi_o theta_o brdf' with phi the",
        "ZENITH and theta the AZIMUTH angle (deg) and negative phi_o on the source's side of the",
        "plane. Here (rsolc standard, both directions pointing away from the surface):",
        "theta = |phi|, phi = theta (+180 where phi < 0), mod 360"
        " (rsolc.reflectance.measurements.read_lumos).",
        f"The source's theta_i = {raw[0, 1]:g} becomes phi_i = {meas.phi_i[0]:g}; the specular"
        " side (phi_o > 0)",
        "has phi_r = 0 (= phi_i + 180), the source side (phi_o < 0) phi_r = 180 (= phi_i,",
        "backscatter).",
        "BRDF values (sr^-1) are copied unchanged.",
        "",
        f"Rows: {n_source} in the source, {len(kept)} here, {n_source - len(kept)} dropped:",
    ]
    if n_90:
        pairs = [(a, b) for a, b in zip(raw[at_90, 0], raw[at_90, 2], strict=True)]
        header += [
            f"- {n_90} at outgoing zenith |phi_o| = 90 deg (cos theta_r = 0, which Beard-Maxwell",
            "  divides by; a bad row in the standard format), "
            f"{n_90_placeholder} of them carrying the 1e-4 placeholder;",
            "  (phi_i, phi_o) = " + _fmt_pairs(pairs) + ".",
        ]
    if n_placeholder:
        pairs = [
            (a, b)
            for a, b in zip(
                raw[placeholder_raw & ~at_90, 0], raw[placeholder_raw & ~at_90, 2], strict=True
            )
        ]
        header += [
            f"- {n_placeholder} at |phi_o| >= {PLACEHOLDER_MIN_ZENITH_DEG:g} deg whose brdf is"
            f" exactly {PLACEHOLDER:g} sr^-1,",
            "  the source's placeholder for 'no measurement' near grazing (not a measured value);",
            "  (phi_i, phi_o) = " + _fmt_pairs(pairs) + ".",
        ]
    if n_90 == 0 and n_placeholder == 0:
        header += ["- none: no zenith-90 rows and no 1e-4 placeholders in the source."]
    header += [
        f"Everything else is kept as measured ({elsewhere} rows elsewhere carry exactly 1e-4).",
        "",
        "The source file's own comments:",
        *_source_comments(src),
    ]
    write_standard_csv(kept, out_dir / spec.out, header="\n".join(header))
    shutil.copyfile(src.parent / spec.licence_file, out_dir / spec.licence_file)
    return {
        "file": spec.out,
        "rows": len(kept),
        "source_rows": n_source,
        "dropped": {"zenith 90": n_90, "1e-4 placeholder": n_placeholder},
        "max": float(kept.brdf.max()),
    }


def table_2_params(name: str) -> F64:
    """Table 2 parameters of a material, checked against data/materials.toml."""
    table = load_material_table(MATERIALS_TOML)
    shipped = table.materials[table.index(name)].to_array()
    truth = np.array(TABLE_2[name], dtype=np.float64)
    if not np.array_equal(shipped, truth):
        msg = f"{MATERIALS_TOML}: {name} is {shipped.tolist()}, Table 2 says {truth.tolist()}"
        raise SystemExit(msg)
    return truth


def _unit(theta_deg: F64, phi_deg: F64) -> F64:
    t, p = np.radians(theta_deg), np.radians(phi_deg)
    return np.column_stack([np.sin(t) * np.cos(p), np.sin(t) * np.sin(p), np.cos(t)])


def truth_brdf(params: F64, ti: F64, pi: F64, tr: F64, pr: F64) -> F64:
    """Noise-free Beard–Maxwell at the geometries (normal +z), sr^-1."""
    return beard_maxwell(params, np.array([0.0, 0.0, 1.0]), _unit(ti, pi), _unit(tr, pr))


def build_synthetic(spec: SyntheticSet, out_dir: Path) -> dict[str, object]:
    """Make one synthetic set; return its summary."""
    params = table_2_params(spec.material)
    ti, pi, tr, pr = globals()[spec.geometry]()
    if ti.shape[0] != spec.rows:
        raise SystemExit(f"{spec.out}: geometry has {ti.shape[0]} rows, Table 1 says {spec.rows}")
    if not (np.all((ti >= 0) & (ti <= 80)) and np.all((tr >= 0) & (tr <= 80))):
        raise SystemExit(f"{spec.out}: zenith angles outside [0, 80] deg")
    truth = truth_brdf(params, ti, pi, tr, pr)
    rng = generator(SEED, spec.index, NOISE_STREAM)
    e_mult = rng.standard_normal(spec.rows)
    e_add = rng.standard_normal(spec.rows)
    noisy = np.maximum(0.0, truth * (1.0 + NOISE_RELATIVE * e_mult) + NOISE_FLOOR * e_add)
    meas = BrdfMeasurements(
        theta_i=ti, phi_i=pi, theta_r=tr, phi_r=pr, brdf=noisy, weight=np.ones(spec.rows)
    )
    values = ", ".join(f"{n} = {v:g}" for n, v in zip(PARAMETER_NAMES, params, strict=True))
    checks = [
        f"  theta_i = {c[1]:g}, phi_i = {c[2]:g}, theta_r = {c[3]:g}, phi_r = {c[4]:g}: "
        f"{float(truth_brdf(params, *(np.array([x]) for x in c[1:5]))[0]):.4f} sr^-1"
        for c in CHECKS
        if c[0] == spec.material
    ]
    if not checks:
        spec_10 = truth_brdf(params, *(np.array([x]) for x in (10.0, 0.0, 10.0, 180.0)))[0]
        back_10 = truth_brdf(params, *(np.array([x]) for x in (10.0, 0.0, 10.0, 0.0)))[0]
        checks = [
            f"  theta_i = theta_r = 10, specular: {float(spec_10):.4f} sr^-1; backscatter: "
            f"{float(back_10):.4f} sr^-1"
        ]
    header = [
        "SYNTHETIC — generated from Table 2 of Badura et al., not measured",
        f"Material: {spec.material} (Badura, Valenta & Gunter, Table 2); made by {SCRIPT};",
        "do not edit by hand. The paper's own measurements cannot be obtained here.",
        *spec.instrument,
        "",
        "Truth: Beard-Maxwell BRDF (paper Eq. 7 read with shared/reference/ERRATA.md;",
        "docs/physics.md section 1), rsolc.reference.beard_maxwell, surface normal +z, with the",
        "Table 2 parameters (order n, k, sigma, psi, omega, B, rho_d, rho_v):",
        "  " + values,
        "Noise-free truth at reference geometries (ERRATA check values):",
        *checks,
        "",
        f"Geometry ({spec.rows} rows = the paper's N_m; all zenith angles in [0, 80] deg):",
        *spec.layout,
        "",
        "Noise model, independent per row:",
        f"  brdf = max(0, truth * (1 + {NOISE_RELATIVE:g} e1) + {NOISE_FLOOR:g} e2),",
        "e1, e2 ~ N(0, 1):",
        f"{100 * NOISE_RELATIVE:g} % rms multiplicative (calibration/speckle) plus a"
        f" {NOISE_FLOOR:g} sr^-1 rms",
        "additive detector floor, clipped at >= 0.",
        f"Random numbers: rsolc.rng.generator(seed={SEED}, curve_index={spec.index},",
        f'stream="{NOISE_STREAM}"); e1 = its first {spec.rows} standard normals, e2 the next'
        f" {spec.rows}.",
        "Angles in degrees, BRDF in sr^-1, both directions pointing away from the surface;",
        "specular is phi_r = phi_i + 180, backscatter phi_r = phi_i (docs/formats.md).",
    ]
    write_standard_csv(meas, out_dir / spec.out, header="\n".join(header))
    return {
        "file": spec.out,
        "rows": spec.rows,
        "source_rows": spec.rows,
        "dropped": {},
        "max": float(noisy.max()),
        "max_truth": float(truth.max()),
    }


def check_truth() -> list[str]:
    """The ERRATA check values of the noise-free truth."""
    out = []
    for name, t_i, p_i, t_r, p_r, expected, tol in CHECKS:
        params = table_2_params(name)
        value = float(truth_brdf(params, *(np.array([x]) for x in (t_i, p_i, t_r, p_r)))[0])
        if not math.isclose(value, expected, abs_tol=tol):
            raise SystemExit(f"{name} at {t_i:g}/{t_r:g}: {value:.4f} sr^-1, ERRATA {expected}")
        kind = "specular" if (p_r - p_i) % 360 == 180 else "backscatter"
        out.append(f"  {name} theta = {t_i:g}/{t_r:g} {kind}: {value:.4f} (ERRATA {expected:.3f})")
    return out


def build(source_dir: Path, out_dir: Path) -> list[dict[str, object]]:
    """Write every file into out_dir; return the summaries."""
    if not source_dir.is_dir():
        raise SystemExit(f"{source_dir}: no such folder (the real scans; see --source-dir)")
    out_dir.mkdir(parents=True, exist_ok=True)
    summaries = [build_real(s, source_dir, out_dir) for s in REAL_SETS]
    summaries += [build_synthetic(s, out_dir) for s in SYNTHETIC_SETS]
    for name in outputs():
        # Shipped data are world-readable (the atomic writer's temporary file is 0600).
        (out_dir / name).chmod(0o644)
    for s in summaries:
        back = read_standard_csv(out_dir / str(s["file"]))  # strict: must be clean
        if len(back) != s["rows"]:
            raise SystemExit(f"{s['file']}: read back {len(back)} rows, wrote {s['rows']}")
    return summaries


def outputs() -> list[str]:
    names = [s.out for s in REAL_SETS] + [s.out for s in SYNTHETIC_SETS]
    return names + sorted({s.licence_file for s in REAL_SETS})


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=(__doc__ or "").split("\n\n")[0])
    ap.add_argument("--out-dir", type=Path, default=DEFAULT_OUT, help="output folder")
    ap.add_argument("--source-dir", type=Path, default=DEFAULT_SOURCE, help="real scans folder")
    ap.add_argument(
        "--check",
        action="store_true",
        help="do not write; exit 1 if the files on disk differ from what the script makes",
    )
    args = ap.parse_args(argv)
    truth_lines = check_truth()
    if args.check:
        with tempfile.TemporaryDirectory() as tmp:
            build(args.source_dir, Path(tmp))
            stale = [
                n
                for n in outputs()
                if not (args.out_dir / n).is_file()
                or (args.out_dir / n).read_bytes() != (Path(tmp) / n).read_bytes()
            ]
        for n in stale:
            print(f"out of date: {args.out_dir / n}", file=sys.stderr)
        return 1 if stale else 0
    summaries = build(args.source_dir, args.out_dir)
    print(f"wrote {len(outputs())} files to {args.out_dir}")
    print(f"{'file':<32} {'rows':>5} {'dropped':>8}  {'max BRDF (sr^-1)':>16}  why dropped")
    for s in summaries:
        dropped = dict(s["dropped"])  # type: ignore[call-overload]
        why = ", ".join(f"{v} {k}" for k, v in dropped.items() if v) or "-"
        print(
            f"{s['file']!s:<32} {s['rows']:>5} {sum(dropped.values()):>8}  {s['max']:>16.6g}  {why}"
        )
    print("noise-free truth at the ERRATA geometries:")
    print("\n".join(truth_lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
