"""The structure and values of a dataset file, checked before and after reading it.

:func:`dataset_layout` checks what the file declares (nothing is read but
attributes): the ``format`` attribute, ``counts`` (N, T) numeric, ``labels``
(N,) integer, ``split`` (N,), ``time_s`` (T,), every ``meta/*`` with leading
dimension N and every ``series/*`` (N, T), no group inside ``meta/`` or
``series/``, against the limits below.
:func:`read_rows` reads the arrays (all curves or a slice of them),
:func:`read_header` the attributes (``class_names``, ``config`` as a
:class:`SimulationConfig`, the JSON attributes) and :func:`check_values` the
values read. Every failure is an :class:`InputError` naming the file and the
path inside it (docs/formats.md, "Reading HDF5 files").
"""

from __future__ import annotations

import math
import re
from collections.abc import Mapping
from dataclasses import dataclass, fields
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.dataset.draws import SimulationConfig
from rsolc.errors import InputError
from rsolc.hdf5 import INTEGER, NUMERIC, Hdf5File, parse_json
from rsolc.physics.registry import effects_from_json

#: Curves in a dataset, and samples per curve (``rsolc simulate`` writes no more).
MAX_CURVES = 1_000_000
MAX_SAMPLES = 1_000_000
#: Largest digital count (an ADC of at most 32 bits).
MAX_COUNT = 2**32 - 1
#: Class names a dataset may declare, and their length.
MAX_CLASSES = 64
MAX_NAME_CHARS = 64
#: Nesting of the JSON attributes.
MAX_JSON_DEPTH = 32

FORMAT = "rsolc-dataset"
FORMAT_VERSION = 1

#: Known ``meta/*`` arrays: dtype kinds and the shape after the curve axis.
META_TYPES: dict[str, tuple[str, tuple[int, ...]]] = {
    "curve_index": (INTEGER, ()),
    "kind": ("S", ()),
    "omega0_deg_s": ("f", ()),
    "half_life_s": ("f", ()),
    "period_s": ("f", ()),
    "alpha_deg_s2": ("f", ()),
    "axis": ("f", (3,)),
    "initial_orientation": ("f", (3, 3)),
    "pass_id": (INTEGER, ()),
    "window_offset_s": ("f", ()),
    "t0_unix": ("f", ()),
    "tle_epoch_unix": ("f", ()),
    "peak_snr": ("f", ()),
    "n_magnitude_peaks": (INTEGER, ()),
    "min_elevation_deg": ("f", ()),
    "max_elevation_deg": ("f", ()),
}

#: Groups that hold datasets only (no group inside them).
_FLAT_GROUPS = ("meta", "series")

#: JSON attributes holding an object of names to single-line text.
_NAME_MAPS = ("inputs", "input_sha256")
_NAME = re.compile(r"[A-Za-z0-9_.-]{1,64}")
_CONTROL = re.compile(r"[\x00-\x1f\x7f]")


@dataclass(frozen=True)
class Layout:
    """What a dataset file declares: N curves of T samples, and the arrays to read."""

    n: int
    t: int
    names: tuple[str, ...]


@dataclass(frozen=True)
class Header:
    """A dataset's attributes, decoded and checked."""

    attrs: dict[str, Any]
    class_names: tuple[str, ...]
    config: SimulationConfig


# --------------------------------------------------------------------------- structure


def dataset_layout(h: Hdf5File) -> Layout:
    """Check the datasets a file declares (types, shapes, limits); read nothing but attributes.

    Raises
    ------
    InputError
        Not an rsolc dataset, or a dataset missing or of the wrong type or shape.
    """
    if h.attr("format", None) != FORMAT:
        raise h.error("not an rsolc dataset (no format attribute)")
    version = h.attr("format_version", FORMAT_VERSION)
    if not isinstance(version, (int, np.integer)) or isinstance(version, (bool, np.bool_)):
        raise h.error(f"format_version is {version!r}; expected an integer", "@format_version")
    if int(version) > FORMAT_VERSION:
        raise h.error(
            f"dataset format {int(version)} is newer than this rsolc reads ({FORMAT_VERSION})",
            "@format_version",
        )
    counts = h.dataset("counts", kinds="iuf", ndim=2)
    n, t = (int(x) for x in counts.shape)
    if not 1 <= n <= MAX_CURVES:
        raise h.error(f"holds {n} curves; expected 1 to {MAX_CURVES}", "counts")
    if not 2 <= t <= MAX_SAMPLES:
        raise h.error(f"holds {t} samples per curve; expected 2 to {MAX_SAMPLES}", "counts")
    h.dataset("labels", kinds=INTEGER, shape=(n,))
    h.dataset("split", kinds="biu", shape=(n,))
    h.dataset("time_s", kinds="iuf", shape=(t,))
    names = ["counts", "labels", "split", "time_s"]
    _check_no_nested_groups(h)
    for name in h.names("meta/"):
        _check_meta(h, name, n)
        names.append(name)
    for name in h.names("series/"):
        if "/" in name[len("series/") :]:
            raise h.error("nested groups are not part of the dataset format", name)
        h.dataset(name, kinds="iuf", shape=(n, t))
        names.append(name)
    return Layout(n=n, t=t, names=tuple(names))


def _check_no_nested_groups(h: Hdf5File) -> None:
    """``meta/`` and ``series/`` hold datasets only: a group inside either (empty or
    not) is refused."""
    for group in sorted(h.groups):
        top, sep, _ = group.partition("/")
        if sep and top in _FLAT_GROUPS:
            raise h.error(
                f"is a group inside {top}/; nested groups are not part of the dataset format",
                group,
            )


def _check_meta(h: Hdf5File, name: str, n: int) -> None:
    key = name[len("meta/") :]
    if "/" in key:
        raise h.error("nested groups are not part of the dataset format", name)
    kinds, tail = META_TYPES.get(key, (NUMERIC + "S", None))
    if tail is None:
        ds = h.dataset(name, kinds=kinds)
        if len(ds.shape) < 1 or ds.shape[0] != n:
            raise h.error(f"has shape {ds.shape}; expected one value per curve ({n}, ...)", name)
    else:
        h.dataset(name, kinds=kinds, shape=(n, *tail))


# --------------------------------------------------------------------------- reading


def read_rows(h: Hdf5File, layout: Layout, rows: slice | None = None) -> dict[str, NDArray[Any]]:
    """The arrays of ``layout``: every curve, or the curves ``rows`` (``time_s`` whole)."""
    out: dict[str, NDArray[Any]] = {}
    for name in layout.names:
        selection = Ellipsis if rows is None or name == "time_s" else rows
        out[name] = h.read(name, selection, kinds=NUMERIC + "S")
    return out


def read_header(h: Hdf5File, layout: Layout) -> Header:
    """The file's attributes, decoded; ``class_names``, ``config`` and the JSON ones checked."""
    attrs = h.attrs()
    class_names = _class_names(h, attrs.get("class_names"))
    config = _config(h, attrs.get("config"), layout)
    if "effects" in attrs:
        effects = _json(h, attrs["effects"], "effects")
        try:
            effects_from_json(effects, where="effects")
        except InputError as exc:
            raise h.error(exc.message, "@effects") from None
    for key in _NAME_MAPS:
        if key in attrs:
            _name_map(h, _json(h, attrs[key], key), key, multiline=False)
    if "profiles" in attrs:
        _name_map(h, _json(h, attrs["profiles"], "profiles"), "profiles", multiline=True)
    return Header(attrs=attrs, class_names=class_names, config=config)


def _json(h: Hdf5File, value: Any, key: str) -> Any:
    if not isinstance(value, str):
        raise h.error(f"has type {type(value).__name__}; expected JSON text", "@" + key)
    data = parse_json(value, lambda msg: h.error(msg, "@" + key))
    _check_plain(h, data, key, 0)
    return data


def _check_plain(h: Hdf5File, value: Any, key: str, depth: int) -> None:
    """JSON nested at most MAX_JSON_DEPTH deep, with finite numbers."""
    if depth > MAX_JSON_DEPTH:
        raise h.error(f"JSON nested deeper than {MAX_JSON_DEPTH}", "@" + key)
    if isinstance(value, dict):
        for item in value.values():
            _check_plain(h, item, key, depth + 1)
    elif isinstance(value, list):
        for item in value:
            _check_plain(h, item, key, depth + 1)
    elif isinstance(value, float) and not math.isfinite(value):
        raise h.error(f"holds the number {value}; expected finite numbers", "@" + key)


def _name_map(h: Hdf5File, value: Any, key: str, *, multiline: bool) -> None:
    if not isinstance(value, dict):
        raise h.error("expected a JSON object of names to text", "@" + key)
    for name, text in value.items():
        if not _NAME.fullmatch(name):
            raise h.error(f"bad name {name[:40]!r}; expected letters, digits, _ . -", "@" + key)
        if not isinstance(text, str):
            raise h.error(f"{name}: expected text, got {type(text).__name__}", "@" + key)
        if not multiline and (len(text) > 4096 or _CONTROL.search(text)):
            raise h.error(f"{name}: expected one line of text", "@" + key)


def _class_names(h: Hdf5File, raw: Any) -> tuple[str, ...]:
    if raw is None:
        raise h.error("missing attribute", "@class_names")
    values = raw.tolist() if isinstance(raw, np.ndarray) and raw.ndim == 1 else None
    if not values or not all(isinstance(v, (bytes, str)) for v in values):
        raise h.error("expected a 1-D array of class names (bytes)", "@class_names")
    try:
        names = tuple(v.decode("utf-8") if isinstance(v, bytes) else v for v in values)
    except UnicodeDecodeError:
        raise h.error("class names are not UTF-8", "@class_names") from None
    if len(names) > MAX_CLASSES or len(set(names)) != len(names):
        raise h.error(f"expected 1 to {MAX_CLASSES} distinct class names", "@class_names")
    for name in names:
        if not name or len(name) > MAX_NAME_CHARS or _CONTROL.search(name):
            raise h.error(f"bad class name {name[:40]!r}", "@class_names")
    return names


def _config(h: Hdf5File, raw: Any, layout: Layout) -> SimulationConfig:
    if raw is None:
        raise h.error("missing attribute", "@config")
    data = _json(h, raw, "config")
    if not isinstance(data, dict):
        raise h.error("expected a JSON object (a SimulationConfig)", "@config")
    try:
        cfg = SimulationConfig.from_json(raw)
        _check_numbers(cfg)
        n_samples = cfg.n_samples
    except InputError as exc:
        raise h.error(f"not a valid configuration: {exc.message}", "@config") from None
    except (ValueError, TypeError, KeyError, AttributeError, OverflowError) as exc:
        message = f"{type(exc).__name__}: {' '.join(str(exc).split())}"[:200]
        raise h.error(f"not a valid configuration ({message})", "@config") from None
    if (cfg.n_curves, n_samples) != (layout.n, layout.t):
        raise h.error(
            f"describes {cfg.n_curves} curves of {n_samples} samples; "
            f"counts holds {layout.n} of {layout.t}",
            "@config",
        )
    return cfg


def _check_numbers(cfg: SimulationConfig) -> None:
    """The configuration's numbers are numbers (JSON would let any type through)."""
    for obj in (cfg, cfg.ranges):
        for f in fields(obj):
            value = getattr(obj, f.name)
            if f.type in ("int", "float") and (
                isinstance(value, bool) or not isinstance(value, (int, float))
            ):
                raise TypeError(f"{f.name} = {value!r}: expected a number")
            if f.type == "int" and not isinstance(value, int):
                raise TypeError(f"{f.name} = {value!r}: expected an integer")


# --------------------------------------------------------------------------- values


def check_values(path: Path, arrays: Mapping[str, NDArray[Any]], n_classes: int) -> None:
    """The values of arrays read by :func:`read_rows` (all curves or some).

    ``counts`` finite in [0, MAX_COUNT]; ``labels`` indices into the class
    names; ``split`` 0 or 1; ``time_s`` finite and increasing; ``meta/*``
    finite numbers or one-line UTF-8 text; ``series/*`` free of NaN and, but
    for ``magnitude`` (+inf where no light arrives), finite.
    """

    def fail(message: str, name: str) -> InputError:
        return InputError(message, path=path, key="/" + name)

    counts = arrays["counts"]
    if counts.size and not (counts.min() >= 0 and counts.max() <= MAX_COUNT):
        raise fail(f"counts must be finite and in [0, {MAX_COUNT}]", "counts")
    check_labels(path, arrays["labels"], arrays["split"], n_classes)
    time_s = arrays["time_s"]
    if not (np.isfinite(time_s).all() and (np.diff(time_s) > 0).all()):
        raise fail("time_s must be finite and increasing", "time_s")
    for name, values in arrays.items():
        if name.startswith("meta/"):
            _check_meta_values(values, name, fail)
        elif name.startswith("series/"):
            _check_series_values(values, name, fail)


def check_labels(path: Path, labels: NDArray[Any], split: NDArray[Any], n_classes: int) -> None:
    """``labels`` index the class names; ``split`` is 0 or 1."""
    if labels.size and not (labels.min() >= 0 and labels.max() < n_classes):
        raise InputError(
            f"labels must index the {n_classes} class names (0..{n_classes - 1})",
            path=path,
            key="/labels",
        )
    if split.size and not np.isin(split, (0, 1)).all():
        raise InputError("split must be 0 (train) or 1 (test)", path=path, key="/split")


def _check_meta_values(values: NDArray[Any], name: str, fail: Any) -> None:
    if values.dtype.kind == "f" and not np.isfinite(values).all():
        raise fail("holds non-finite values", name)
    if values.dtype.kind == "S":
        for item in values.reshape(-1).tolist():
            try:
                text = item.decode("utf-8")
            except UnicodeDecodeError:
                raise fail("holds text that is not UTF-8", name) from None
            if _CONTROL.search(text):
                raise fail("holds text with control characters", name)


def _check_series_values(values: NDArray[Any], name: str, fail: Any) -> None:
    if values.dtype.kind != "f":
        return
    if name == "series/magnitude":
        bad = np.isnan(values).any() or np.isneginf(values).any()
    else:
        bad = not np.isfinite(values).all()
    if bad:
        raise fail("holds non-finite values", name)


__all__ = [
    "MAX_COUNT",
    "MAX_CURVES",
    "MAX_SAMPLES",
    "Header",
    "Layout",
    "check_labels",
    "check_values",
    "dataset_layout",
    "read_header",
    "read_rows",
]
