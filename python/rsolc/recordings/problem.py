"""A recording becomes a fit problem: its geometry from the TLE and site (the
metadata's or the user's) at its own UTC times, its satellite and telescope
from the files its metadata names (or the user's, or the shipped defaults),
the attitude it carries, and the best fit written back as a recording.

This is the one step both ``rsolc fit-curve`` and ``rsolc diagnose`` take.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.fit.curve import CurveData, CurveProblem, FitResult, best_model
from rsolc.physics.registry import EffectSetting
from rsolc.recordings.attitude import ATTITUDE_KEYS, recording_attitude

F64 = NDArray[np.float64]


#: A TLE further than this from the recording draws a warning.
TLE_WARN_DAYS = 30.0


def _embedded_file(meta: Any, key: str, directory: Any, suffix: str) -> str | None:
    """The path of a profile the metadata carries: its file if it still exists with
    the recorded checksum, else its embedded text written to ``directory``."""
    import hashlib
    from pathlib import Path

    entry = meta.get(key) if isinstance(meta, dict) else None
    if not isinstance(entry, dict):
        return None
    path = entry.get("path")
    digest = entry.get("sha256")
    if (
        isinstance(path, str)
        and Path(path).is_file()
        and isinstance(digest, str)
        and hashlib.sha256(Path(path).read_bytes()).hexdigest() == digest
    ):
        return path
    lines = entry.get("toml")
    if isinstance(lines, list) and all(isinstance(x, str) for x in lines):
        target = Path(directory) / f"{key}{suffix}"
        target.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return str(target)
    if isinstance(path, str) and Path(path).is_file():
        return path
    return None


def _recording_tles(
    meta: dict[str, Any], tle: str | None, norad: int | None, tmp: Any
) -> list[Any]:
    from pathlib import Path

    from rsolc.geometry.tle import read_tles, select_object

    if tle is not None:
        return select_object(read_tles(tle), norad)
    entry = meta.get("tle")
    if isinstance(entry, dict) and isinstance(entry.get("line1"), str):
        path = Path(tmp) / "recording.tle"
        path.write_text(f"{entry['line1']}\n{entry['line2']}\n", encoding="ascii")
        return read_tles(path)
    raise InputError("no TLE: pass --tle, or use an ECSV written by rsolc")


def problem_from_recording(
    recording: Any,
    *,
    tle: str | None = None,
    norad: int | None = None,
    site: str | None = None,
    telescope: str | None = None,
    mesh: str | None = None,
    materials: str | None = None,
    effects: Sequence[EffectSetting] = (),
    threads: int = 0,
    warn: Any = None,
) -> CurveProblem:
    """The fit problem of a recording (rsolc.recordings.Recording): its
    geometry from the TLE and site (the metadata's, or those given, which win)
    at its own UTC sample times, its satellite and telescope.

    Raises
    ------
    InputError
        What the geometry needs is missing (one line naming each), fewer than
        MIN_SAMPLES valid samples, or the satellite is not above the site.
    """
    import tempfile

    from rsolc.geometry.track import pass_geometry, track_fields
    from rsolc.paths import DEFAULT_MATERIALS, DEFAULT_MESH, DEFAULT_TELESCOPE, data_path
    from rsolc.radiometry.profiles import load_site, load_telescope
    from rsolc.reflectance.materials import load_material_table
    from rsolc.reflectance.satellite import load_satellite
    from rsolc.vocabulary import GEOMETRY_SERIES

    meta = recording.meta if isinstance(recording.meta, dict) else {}
    t0 = meta.get("t0_unix")
    missing = []
    if not isinstance(t0, (int, float)) or not math.isfinite(t0):
        missing.append("UTC times (a t_utc column or t0_unix in the metadata)")
    with tempfile.TemporaryDirectory() as tmp:
        site_path = site or _embedded_file(meta, "site", tmp, ".toml")
        if site_path is None:
            missing.append("a site: pass --site")
        tles = None
        try:
            tles = _recording_tles(meta, tle, norad, tmp)
        except InputError as exc:
            if "no TLE" not in str(exc):
                raise
            missing.append("no TLE: pass --tle, or use an ECSV written by rsolc")
        if missing:
            raise InputError("cannot compute the recording's geometry: " + "; ".join(missing))
        assert site_path is not None and tles is not None and isinstance(t0, (int, float))
        tel_path = (
            telescope
            or _embedded_file(meta, "telescope", tmp, ".toml")
            or str(data_path(DEFAULT_TELESCOPE))
        )
        mat_path = (
            materials
            or _embedded_file(meta, "materials", tmp, ".toml")
            or str(data_path(DEFAULT_MATERIALS))
        )
        mesh_path = (
            mesh or _embedded_file(meta, "mesh", tmp, ".obj") or str(data_path(DEFAULT_MESH))
        )
        site_profile = load_site(site_path)
        tel = load_telescope(tel_path)
        model = load_satellite(mesh_path, load_material_table(mat_path))
    t_unix = float(t0) + np.asarray(recording.time_s, dtype=np.float64)
    epochs = np.array([t.epoch_unix for t in tles])
    days = float(np.min(np.abs(epochs - float(np.mean(t_unix))))) / 86400.0
    if days > TLE_WARN_DAYS and warn is not None:
        warn(f"the nearest TLE epoch is {days:.1f} days from the recording")
    fields = track_fields(tles, site_profile, t_unix)
    geo = {k: fields[k][None] for k in (*GEOMETRY_SERIES, "sun_distance_km")}
    geometry = pass_geometry(
        np.asarray(recording.time_s, dtype=np.float64),
        fields["sun"][None],
        fields["observer"][None],
        fields["position_km"][None],
        geo,
    )
    data = CurveData(np.asarray(recording.time_s, dtype=np.float64), np.asarray(recording.counts))
    return CurveProblem(model, tel, site_profile, geometry, data, tuple(effects), threads)


def fitted_recording(
    problem: CurveProblem, result: FitResult, source_meta: dict[str, Any], report: dict[str, Any]
) -> tuple[dict[str, F64], dict[str, Any]]:
    """Series and metadata of the best-fit expected curve as a recording: counts
    = the model (float DN), ``sigma_dn``, ``residual_sigma`` (recording − model)/σ;
    metadata: the recording's geometry inputs, and the fit (``fit``) with the
    fitted maneuver, axis and orientation under the keys recordings use."""
    model, sigma = best_model(problem, result)
    series = {
        "time_s": problem.data.time_s,
        "counts": model,
        "sigma_dn": sigma,
        "residual_sigma": (problem.data.counts - model) / sigma,
    }
    keep = ("t0_unix", "tle", "tle_file", "site", "telescope", "mesh", "materials")
    meta = {k: source_meta[k] for k in keep if k in source_meta}
    meta.update(
        {
            "class": report["class"],
            **{k: report[k] for k in ATTITUDE_KEYS},
            "effects": report["effects"],
            "fit": {k: v for k, v in report.items() if k not in ("alternatives",)},
        }
    )
    return series, meta


__all__ = ["TLE_WARN_DAYS", "fitted_recording", "problem_from_recording", "recording_attitude"]
