"""The HDF5 dataset store: a typed :class:`Dataset` read from a file, one row
of it, and one curve of it as a recording (docs/formats.md).

h5py is imported inside the functions, so importing this module is cheap.
"""

from __future__ import annotations

import json
import math
from collections.abc import Iterator, Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.dataset.checks import (
    check_labels,
    check_values,
    dataset_layout,
    read_header,
    read_rows,
)
from rsolc.dataset.draws import SimulationConfig
from rsolc.errors import InputError
from rsolc.hdf5 import SIGNATURE, is_hdf5, open_hdf5
from rsolc.physics.registry import EffectSetting, effects_from_json, effects_to_json
from rsolc.recordings.attitude import attitude_metadata
from rsolc.recordings.layout import column_unit, plain_value
from rsolc.recordings.model import Recording
from rsolc.recordings.read import read_recording
from rsolc.vocabulary import CLASS_NAMES, SERIES

_SERIES_ORDER = SERIES
_CLASS_NAMES = CLASS_NAMES

#: Groups of per-curve arrays in a dataset file.
SERIES_GROUP = "series/"
META_GROUP = "meta/"


@dataclass(frozen=True, eq=False)
class Dataset(Mapping[str, Any]):
    """A dataset written by ``rsolc simulate``, in memory.

    The typed attributes are the way to read it; it is also a read-only
    mapping of the file's array paths (``"counts"``, ``"series/snr"``,
    ``"meta/kind"``) plus ``"attrs"``, ``"class_names"`` and ``"config"``,
    which is what :func:`dataset_curve` and the plots take.

    Attributes
    ----------
    arrays : dict
        Every array of the file by its HDF5 path.
    attrs : dict
        The file's attributes, decoded.
    class_names : tuple of str
    config : SimulationConfig
    path : Path or None
    """

    arrays: dict[str, NDArray[Any]]
    attrs: dict[str, Any] = field(default_factory=dict)
    class_names: tuple[str, ...] = CLASS_NAMES
    config: SimulationConfig | None = None
    path: Path | None = None

    # -- typed access
    @property
    def counts(self) -> NDArray[Any]:
        """Digital counts, (N, T)."""
        return self.arrays["counts"]

    @property
    def labels(self) -> NDArray[Any]:
        """Class index of each curve, (N,)."""
        return self.arrays["labels"]

    @property
    def split(self) -> NDArray[Any]:
        """0 = train, 1 = test, (N,)."""
        return self.arrays["split"]

    @property
    def time_s(self) -> NDArray[Any]:
        """Sample times since each curve starts, (T,)."""
        return self.arrays["time_s"]

    @property
    def n_curves(self) -> int:
        """Number of curves N."""
        return int(self.counts.shape[0])

    @property
    def effects(self) -> tuple[EffectSetting, ...]:
        """The optional physics the curves were simulated with."""
        if "effects" in self.attrs:
            return effects_from_json(json.loads(_text(self.attrs["effects"])), where="effects")
        return () if self.config is None else self.config.effects

    @property
    def series_names(self) -> tuple[str, ...]:
        """Names of the per-sample series (without the ``series/`` prefix)."""
        n = len(SERIES_GROUP)
        return tuple(k[n:] for k in self.arrays if k.startswith(SERIES_GROUP))

    def has_series(self, name: str) -> bool:
        """Whether the dataset stores series ``name``."""
        return SERIES_GROUP + name in self.arrays

    def series(self, name: str) -> NDArray[Any]:
        """Per-sample series ``name`` of every curve, (N, T)."""
        if not self.has_series(name):
            raise InputError(f"the dataset has no series {name!r}", path=self.path)
        return self.arrays[SERIES_GROUP + name]

    def meta(self, name: str) -> NDArray[Any]:
        """Per-curve metadata ``name``, (N,) or (N, ...)."""
        key = META_GROUP + name
        if key not in self.arrays:
            raise InputError(f"the dataset has no metadata {name!r}", path=self.path)
        return self.arrays[key]

    # -- the mapping view
    def _extra(self) -> dict[str, Any]:
        return {"attrs": self.attrs, "class_names": self.class_names, "config": self.config}

    def __getitem__(self, key: str) -> Any:
        if key in self.arrays:
            return self.arrays[key]
        return self._extra()[key]

    def __iter__(self) -> Iterator[str]:
        yield from self.arrays
        yield from self._extra()

    def __len__(self) -> int:
        return len(self.arrays) + 3


def write_dataset_attrs(out: Any, cfg: SimulationConfig, attrs: Mapping[str, Any]) -> None:
    """The attributes every dataset file carries (config, effects, and ``attrs``)."""
    for key, value in attrs.items():
        out.attrs[key] = value
    out.attrs["config"] = cfg.to_json()
    out.attrs["effects"] = json.dumps(effects_to_json(cfg.effects))


def read_dataset(path: str | Path) -> Dataset:
    """Load a dataset file into memory (arrays and decoded attributes).

    The file is opened with :func:`rsolc.hdf5.open_hdf5` and its structure
    checked (:mod:`rsolc.dataset.checks`, docs/formats.md) before any array
    is read; the values are checked after.

    Raises
    ------
    InputError
        Not a readable rsolc dataset, naming the file and the path inside it.
    """
    p = Path(path)
    with open_hdf5(p) as h:
        layout = dataset_layout(h)
        arrays = read_rows(h, layout)
        header = read_header(h, layout)
    check_values(p, arrays, len(header.class_names))
    return Dataset(
        arrays=arrays,
        attrs=header.attrs,
        class_names=header.class_names,
        config=header.config,
        path=p,
    )


def _curve_series(data: Mapping[str, Any], index: int) -> dict[str, NDArray[np.float64]]:
    """The ``series/*`` of curve ``index``: simulator order, then the ``area_*``, then the rest."""
    found = [k[len("series/") :] for k in data if k.startswith("series/")]
    order = [k for k in _SERIES_ORDER if k in found]
    order += [k for k in found if k.startswith("area_") and k not in order]
    order += [k for k in found if k not in order]
    return {k: np.asarray(data[f"series/{k}"][index], dtype=np.float64) for k in order}


def _text(value: Any) -> str:
    """An attribute as text (bytes decoded as UTF-8)."""
    return value.decode("utf-8") if isinstance(value, bytes) else str(value)


def _json_attr(attrs: Mapping[str, Any], key: str) -> Any:
    """The JSON an attribute holds, or None where it is absent or not JSON."""
    raw = attrs.get(key)
    if raw is None:
        return None
    try:
        return json.loads(_text(raw))
    except json.JSONDecodeError:
        return None


def dataset_curve(data: Mapping[str, Any], index: int) -> Recording:
    """Curve ``index`` of a dataset loaded by :func:`rsolc.dataset.jobs.read_dataset`.

    Parameters
    ----------
    data : mapping
        read_dataset's dict: ``counts`` (N, T), ``labels`` (N,), ``time_s``
        (T,), ``series/*`` and ``meta/*`` arrays, ``attrs``.
    index : int
        The curve, 0 <= index < N.

    Returns
    -------
    Recording
        Counts, the ``series/*`` of that curve (simulator order, then the
        ``area_*``) and meta in the recording layout of docs/formats.md:
        ``class``, ``maneuver`` (kind and parameters), ``axis``,
        ``initial_orientation``, ``pass_id``, ``t0_unix``, the summary values,
        ``split``, ``config`` and the input files (path, SHA-256 and, for
        the profiles, their text as lists of lines), as far as the dataset
        holds them.

    Raises
    ------
    InputError
        If ``index`` is out of range.
    """
    counts_all = np.asarray(data["counts"])
    n = int(counts_all.shape[0])
    if not 0 <= index < n:
        raise InputError(
            f"--index {index} is out of range: the dataset has {n} curves (0..{n - 1})"
        )
    time_s = np.asarray(data["time_s"], dtype=np.float64)
    series = _curve_series(data, index)

    attrs: Mapping[str, Any] = data.get("attrs", {})
    names = data.get("class_names")
    if names is None:
        names = attrs.get("class_names", _CLASS_NAMES)
    class_names = tuple(_text(c) for c in names)

    def get(name: str) -> Any:
        key = f"meta/{name}"
        return None if key not in data else plain_value(np.asarray(data[key])[index], f"[{name!r}]")

    meta: dict[str, Any] = {}
    if "labels" in data:
        label = int(np.asarray(data["labels"])[index])
        meta["class"] = class_names[label] if 0 <= label < len(class_names) else str(label)
    config = _json_attr(attrs, "config")
    meta.update(attitude_metadata(get, config))
    for key in (
        "pass_id",
        "window_offset_s",
        "t0_unix",
        "tle_epoch_unix",
        "curve_index",
        "peak_snr",
        "n_magnitude_peaks",
        "min_elevation_deg",
        "max_elevation_deg",
    ):
        value = get(key)
        if value is not None:
            meta[key] = value
    if "split" in data:
        meta["split"] = "test" if int(np.asarray(data["split"])[index]) == 1 else "train"
    meta["dataset_index"] = index
    if isinstance(config, dict):
        meta["config"] = config
    effects = _json_attr(attrs, "effects")
    if effects is None and isinstance(config, dict):
        effects = config.get("effects")
    meta["effects"] = effects if isinstance(effects, list) else []
    meta.update(_input_meta(attrs))
    return Recording(
        time_s=time_s,
        counts=np.asarray(counts_all[index], dtype=np.float64),
        series=series,
        meta=meta,
        units={k: u for k in ("time_s", "counts", *series) if (u := column_unit(k))},
    )


def _input_meta(attrs: Mapping[str, Any]) -> dict[str, Any]:
    """``mesh``, ``materials``, ``telescope``, ``site``, ``passes``: path, SHA-256
    and (profiles) the text as lines, from a dataset's attributes."""
    paths = _json_attr(attrs, "inputs")
    digests = _json_attr(attrs, "input_sha256")
    texts = _json_attr(attrs, "profiles")
    out: dict[str, Any] = {}
    keys: list[str] = []
    for source in (paths, digests, texts):
        if isinstance(source, dict):
            keys += [str(k) for k in source if str(k) not in keys]
    for key in keys:
        entry: dict[str, Any] = {}
        if isinstance(paths, dict) and key in paths:
            entry["path"] = str(paths[key])
        if isinstance(digests, dict) and key in digests:
            entry["sha256"] = str(digests[key])
        if isinstance(texts, dict) and key in texts:
            entry["toml"] = str(texts[key]).splitlines()
        # The TLE file goes under "tle_file": "tle" holds the element set used.
        out["tle_file" if key == "tle" else key] = entry
    return out


def load_curve(
    path: str | Path,
    index: int = 0,
    *,
    min_samples: int = 2,
    track: str | None = None,
    channel: int | None = None,
) -> Recording:
    """One curve from a file: curve ``index`` of a dataset (HDF5) or a recording.

    Parameters
    ----------
    path : str or Path
        A dataset written by ``rsolc simulate`` (recognised by the HDF5
        signature), or an ECSV / plain CSV recording (:func:`read_recording`).
    index : int
        The curve in a dataset; ignored for a recording.
    min_samples, track, channel
        Passed to :func:`read_recording` (a recording only).

    Returns
    -------
    Recording
        For a dataset, :func:`dataset_curve` of that curve (only its row is
        read from the file) with ``source`` set.

    Raises
    ------
    InputError
        A missing or unreadable file, a file that is not an rsolc dataset or
        recording, an index out of range.
    """
    p = Path(path)
    if not p.is_file():
        raise InputError("file not found" if not p.exists() else "not a file", path=p)
    with p.open("rb") as fh:
        head = fh.read(len(SIGNATURE))
    if head != SIGNATURE:
        return read_recording(p, min_samples=min_samples, track=track, channel=channel)
    if track is not None or channel is not None:
        raise InputError("--track and --channel apply to MMT track files, not datasets", path=p)
    rec = dataset_curve(_dataset_row(p, index), 0)
    rec.meta["dataset_index"] = index
    rec.source = p
    return rec


def _dataset_row(path: Path, index: int) -> dict[str, Any]:
    """Curve ``index`` of a dataset as read_dataset's dict with one curve (N = 1)."""
    with open_hdf5(path) as h:
        layout = dataset_layout(h)
        if not 0 <= index < layout.n:
            n = layout.n
            raise InputError(
                f"--index {index} is out of range: the dataset has {n} curves (0..{n - 1})",
                path=path,
            )
        row: dict[str, Any] = read_rows(h, layout, slice(index, index + 1))
        header = read_header(h, layout)
        # Every curve's label and split (N bytes each), not only this one's.
        labels, split = h.read("labels"), h.read("split")
    check_values(path, row, len(header.class_names))
    check_labels(path, labels, split, len(header.class_names))
    row["attrs"] = header.attrs
    row["class_names"] = header.class_names
    return row


def export_curve(
    dataset: str | Path, index: int, output: str | Path, *, overwrite: bool = False
) -> Path:
    """Write curve ``index`` of a dataset as an ECSV recording (docs/formats.md).

    Besides the per-sample columns, the metadata holds what it takes to
    simulate the curve again: the maneuver, axis, initial orientation, pass
    and window, the TLE set the pass was propagated from, and the profiles,
    mesh and material table by path, SHA-256 and (profiles) content.

    Raises
    ------
    InputError
        ``dataset`` is not an rsolc dataset (an ECSV, say), is damaged, or its
        TLE file cannot be found.
    """
    from rsolc.geometry.catalog import read_tle_bytes
    from rsolc.geometry.tle import read_tles

    p = Path(dataset)
    if p.is_file() and not is_hdf5(p):
        raise InputError(
            "not an rsolc dataset (export-curve takes an HDF5 file written by rsolc simulate)",
            path=p,
        )
    row = _dataset_row(p, index)
    rec = dataset_curve(row, 0)
    rec.meta["dataset_index"] = index
    rec.source = p
    tle_path = json.loads(row["attrs"].get("inputs", "{}")).get("tle")  # checked: str -> str
    epoch = float(rec.meta.get("tle_epoch_unix", float("nan")))
    if tle_path and Path(tle_path).is_file() and math.isfinite(epoch):
        read_tle_bytes(tle_path)  # a regular file of bounded size, or a one-line error
        match = [t for t in read_tles(tle_path) if abs(t.epoch_unix - epoch) < 1e-3]
        if match:
            t = match[0]
            rec.meta["tle"] = {
                "name": t.name,
                "norad_id": t.norad_id,
                "line1": t.line1,
                "line2": t.line2,
                "epoch_unix": t.epoch_unix,
            }
    if "tle" not in rec.meta:
        raise InputError(
            "cannot find the TLE set of this curve's pass (the TLE file "
            f"{tle_path!r} is missing or changed)",
            path=dataset,
        )
    return rec.write(output, overwrite=overwrite)


__all__ = ["Dataset", "dataset_curve", "export_curve", "load_curve", "read_dataset"]
