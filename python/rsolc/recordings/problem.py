"""A recording becomes a fit problem: its geometry from the TLE and site (the
metadata's or the user's) at its own UTC times, its satellite and telescope
from the files its metadata names (or the user's, or the shipped defaults),
the attitude it carries, and the best fit written back as a recording.

This is the one step both ``rsolc fit-curve`` and ``rsolc diagnose`` take.

The files the metadata names are inputs like any other (docs/formats.md,
"Errors, exit status and outputs"): a regular file within the size limit of
its kind, its SHA-256 streamed and compared with the recorded one before it
is used. One the recording cannot have is never replaced silently: a
profile's embedded copy, or a shipped file with the recorded SHA-256, stands
in with a warning; otherwise it is an error naming the key and the path.
"""

from __future__ import annotations

import math
import os
import stat
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any, TypeAlias, TypeVar

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.fit.curve import CurveData, CurveProblem, FitCurveReport, FitResult, best_model
from rsolc.physics.registry import EffectSetting
from rsolc.reading import LIMITS, MIB, printable, sha256_of
from rsolc.recordings.attitude import ATTITUDE_KEYS, recording_attitude
from rsolc.reports import jsonable

if TYPE_CHECKING:
    from rsolc.geometry.tle import Tle

F64 = NDArray[np.float64]
T = TypeVar("T")


#: A TLE further than this from the recording draws a warning.
TLE_WARN_DAYS = 30.0

#: The profiles a recording's metadata may carry (``meta.KEY``: path, sha256 and
#: the text as lines, ``toml``), and the files the shipped ones are, by key.
PROFILES = ("site", "telescope", "materials")
_SHIPPED = {
    "site": ("site_atlanta.toml",),
    "telescope": ("telescope.toml",),
    "materials": ("materials.toml",),
    "mesh": ("meshes/range_a_1p5u.obj", "meshes/box_wing.obj"),
}

Warn: TypeAlias = "Callable[[str], None] | None"


def named_files(meta: Any) -> list[tuple[str, str]]:
    """``(key, path)`` of every file a recording's metadata names (``meta.KEY.path``:
    site, telescope, materials, mesh, tle_file, passes), whether or not it still
    exists: a command reading the recording writes over none of them."""
    if not isinstance(meta, dict):
        return []
    return [
        (str(key), entry["path"])
        for key, entry in meta.items()
        if isinstance(entry, dict) and isinstance(entry.get("path"), str) and entry["path"]
    ]


@dataclass(frozen=True)
class _Source:
    """A file to load, and what its messages name instead of a temporary copy."""

    path: str
    shown: str | None = None


def _entry(meta: dict[str, Any], key: str, where: str) -> dict[str, Any] | None:
    """``meta.KEY`` checked: absent (None) or a mapping whose path, sha256 and
    toml are of the types rsolc writes."""
    entry = meta.get(key)
    if entry is None:
        return None
    if not isinstance(entry, dict):
        raise InputError(
            f"expected a mapping (path, sha256), got {type(entry).__name__}",
            path=where,
            key=f"meta.{key}",
        )
    for name in ("path", "sha256", "toml"):
        value = entry.get(name)
        if name == "toml":
            ok = isinstance(value, list) and all(isinstance(x, str) for x in value)
        else:
            ok = isinstance(value, str) and value != ""
        if name in entry and not ok:
            raise InputError(
                f"not a usable {'list of lines' if name == 'toml' else 'string'}",
                path=where,
                key=f"meta.{key}.{name}",
            )
    return entry


def _unusable(path: str, digest: str | None, key: str, limit: int) -> str | None:
    """Why the file ``meta.KEY.path`` names cannot be used as the recording's
    (None: it can): gone, not a regular file, over ``limit`` bytes, unreadable,
    or not the file it was (its SHA-256, streamed within ``limit``)."""
    shown = f"meta.{key}.path {printable(path)}"
    try:
        st = os.stat(path)
    except FileNotFoundError:
        return f"{shown} is gone"
    except (OSError, ValueError) as exc:
        reason = exc.strerror if isinstance(exc, OSError) and exc.strerror else "invalid path"
        return f"{shown} cannot be examined: {reason}"
    if not stat.S_ISREG(st.st_mode):
        return f"{shown} is not a regular file"
    if st.st_size > limit:
        return (
            f"{shown} is too large: {st.st_size / MIB:.4g} MiB (the limit is {limit / MIB:.4g} MiB)"
        )
    try:
        actual = sha256_of(path, limit, what=shown)
    except InputError as exc:
        return exc.message
    if digest is not None and actual != digest.lower():
        return f"{shown} has changed (its SHA-256 is not the recorded meta.{key}.sha256)"
    return None


def _shipped_copy(key: str, digest: str | None) -> str | None:
    """The shipped file of this kind whose SHA-256 is ``digest``, if one is."""
    from rsolc.paths import data_path

    if digest is None:
        return None
    for name in _SHIPPED.get(key, ()):
        candidate = data_path(name)
        try:
            if sha256_of(candidate, LIMITS["mesh"]) == digest.lower():
                return str(candidate)
        except InputError:
            continue
    return None


def _named(meta: dict[str, Any], key: str, where: str, tmp: str, warn: Warn) -> _Source | None:
    """The file that stands for ``meta.KEY``: the one it names if it is still that
    file; else (a warning naming it) the copy the metadata carries, or a shipped
    file with the recorded SHA-256; else an error naming the key and the path.
    None: the metadata names no such file."""
    entry = _entry(meta, key, where)
    if entry is None:
        return None
    path, digest = entry.get("path"), entry.get("sha256")
    lines = entry.get("toml") if key in PROFILES else None  # meshes are never embedded
    limit = LIMITS["toml" if key in PROFILES else "mesh"]
    why = None if path is None else _unusable(path, digest, key, limit)
    if path is not None and why is None:
        return _Source(path)
    if why is None:
        why = f"meta.{key} names no file"
    if lines is not None:
        if path is not None and warn is not None:
            warn(f"{where}: {why}; using the copy embedded in the recording")
        copy = Path(tmp) / f"{key}.toml"
        copy.write_text("\n".join(lines) + "\n", encoding="utf-8")
        return _Source(str(copy), f"{where} (meta.{key})")
    shipped = _shipped_copy(key, digest)
    if shipped is not None:
        if warn is not None:
            warn(f"{where}: {why}; using the shipped {shipped}, which has the recorded SHA-256")
        return _Source(shipped)
    hint = "meshes are not embedded in recordings: " if key == "mesh" else ""
    raise InputError(f"{why}; {hint}pass --{key}", path=where)


def _load(load: Callable[[str], T], source: _Source, tmp: str) -> T:
    """``load(source.path)``, its messages naming the recording, never a temporary copy."""
    try:
        return load(source.path)
    except InputError as exc:
        if source.shown is None or exc.path is None or not exc.path.startswith(tmp):
            raise
        rest = os.path.relpath(exc.path, tmp)
        shown = source.shown if exc.path == source.path else f"{source.shown[:-1]}: {rest})"
        raise InputError(
            exc.message, path=shown, line=exc.line, column=exc.column, key=exc.key
        ) from None


def _given_tles(tle: str, norad: int | None) -> list[Tle]:
    """The sets of ``--tle`` for ``--norad`` (the only object it holds without one)."""
    from rsolc.geometry.tle import read_tles, select_object

    tles = read_tles(tle)
    try:
        return select_object(tles, norad)
    except InputError as exc:
        if norad is not None:
            raise InputError(f"--norad {norad}: {exc.message}", path=tle) from None
        raise InputError(f"{exc.message} with --norad", path=tle) from None


def _metadata_tle(meta: dict[str, Any], norad: int | None, where: str) -> list[Tle] | None:
    """The element set ``meta.tle`` carries, parsed in memory (None: it carries none)."""
    from rsolc.geometry.tle import _parse_set

    entry = meta.get("tle")
    if entry is None:
        return None
    if not isinstance(entry, dict):
        raise InputError(
            f"expected a mapping (line1, line2), got {type(entry).__name__}",
            path=where,
            key="meta.tle",
        )
    lines = []
    for n in (1, 2):
        text = entry.get(f"line{n}")
        if not isinstance(text, str) or not text.isascii():
            raise InputError(
                f"expected TLE line {n} as ASCII text", path=where, key=f"meta.tle.line{n}"
            )
        lines.append(text.rstrip())
    name = entry.get("name") if isinstance(entry.get("name"), str) else None
    try:
        tle = _parse_set(name, lines[0], 1, lines[1], 2, Path(f"{where} (meta.tle)"))
    except InputError as exc:
        raise InputError(exc.message, path=where, key=f"meta.tle.line{exc.line or 1}") from None
    if norad is not None and tle.norad_id != norad:
        raise InputError(
            f"--norad {norad}: the recording's TLE (meta.tle) is of catalogue number "
            f"{tle.norad_id}; pass --tle with sets of {norad}",
            path=where,
        )
    return [tle]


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
    warn: Warn = None,
) -> CurveProblem:
    """The fit problem of a recording (rsolc.recordings.Recording): its
    geometry from the TLE and site (the metadata's, or those given, which win)
    at its own UTC sample times, its satellite and telescope.

    A file the metadata names (``meta.site.path`` ...) is used if it is still a
    regular file within its size limit with the recorded SHA-256 (streamed);
    if not, a profile's embedded copy or a shipped file with that SHA-256
    stands in, with a warning (``warn``) naming both; else it is an error
    naming the key and the path (a mesh: pass --mesh). Messages name the
    recording (``RECORDING (meta.site)`` for its embedded copy), never a
    temporary file.

    Raises
    ------
    InputError
        What the geometry needs is missing (one line naming each), a file the
        metadata names cannot be had, fewer than MIN_SAMPLES valid samples,
        or the satellite is not above the site.
    """
    where = str(recording.source) if recording.source is not None else "the recording"
    try:
        return _problem(
            recording,
            where,
            {"site": site, "telescope": telescope, "mesh": mesh, "materials": materials},
            tle,
            norad,
            effects,
            threads,
            warn,
        )
    except InputError as exc:
        if exc.path is not None:
            raise
        raise InputError(exc.message, path=where, key=exc.key) from None


def _problem(
    recording: Any,
    where: str,
    given: dict[str, str | None],
    tle: str | None,
    norad: int | None,
    effects: Sequence[EffectSetting],
    threads: int,
    warn: Warn,
) -> CurveProblem:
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

        def source(key: str, default: str | None) -> _Source | None:
            chosen = given[key]
            if chosen is not None:
                return _Source(chosen)
            named = _named(meta, key, where, tmp, warn)
            return named if named is not None or default is None else _Source(default)

        site_source = source("site", None)
        if site_source is None:
            missing.append("a site: pass --site")
        tles = _given_tles(tle, norad) if tle is not None else _metadata_tle(meta, norad, where)
        if tles is None:
            missing.append("no TLE: pass --tle, or use an ECSV written by rsolc")
        if missing:
            raise InputError(
                "cannot compute the recording's geometry: " + "; ".join(missing), path=where
            )
        assert site_source is not None and tles is not None and isinstance(t0, (int, float))
        tel = source("telescope", str(data_path(DEFAULT_TELESCOPE)))
        mat = source("materials", str(data_path(DEFAULT_MATERIALS)))
        mesh = source("mesh", str(data_path(DEFAULT_MESH)))
        assert tel is not None and mat is not None and mesh is not None
        site_profile = _load(load_site, site_source, tmp)
        telescope = _load(load_telescope, tel, tmp)
        table = _load(load_material_table, mat, tmp)
        model = load_satellite(mesh.path, table)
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
    return CurveProblem(model, telescope, site_profile, geometry, data, tuple(effects), threads)


def fitted_recording(
    problem: CurveProblem,
    result: FitResult,
    source_meta: dict[str, Any],
    report: FitCurveReport,
) -> tuple[dict[str, F64], dict[str, Any]]:
    """Series and metadata of the best-fit expected curve as a recording: counts
    = the model (float DN, at least 0), ``sigma_dn``, ``residual_sigma`` (recording − model)/σ;
    metadata: the recording's geometry inputs, and the fit (``fit``) with the
    fitted maneuver, axis and orientation under the keys recordings use."""
    model, sigma = best_model(problem, result)
    series = {
        "time_s": problem.data.time_s,
        # The expected recorded count: g μ − ½ clamped at the ADC's 0 (where the
        # signal is below half a count the floored draw is 0, never negative).
        "counts": np.maximum(model, 0.0),
        "sigma_dn": sigma,
        "residual_sigma": (problem.data.counts - model) / sigma,
    }
    doc = jsonable(report)
    keep = ("t0_unix", "tle", "tle_file", "site", "telescope", "mesh", "materials")
    meta = {k: source_meta[k] for k in keep if k in source_meta}
    meta.update(
        {
            "class": doc["class"],
            **{k: doc[k] for k in ATTITUDE_KEYS},
            "effects": doc["effects"],
            "fit": {k: v for k, v in doc.items() if k not in ("alternatives",)},
        }
    )
    return series, meta


__all__ = [
    "PROFILES",
    "TLE_WARN_DAYS",
    "fitted_recording",
    "named_files",
    "problem_from_recording",
    "recording_attitude",
]
