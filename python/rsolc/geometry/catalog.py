"""The pass catalogue: per-sample geometry of the passes of one satellite over one site,
stored in HDF5 (see :mod:`rsolc.geometry.pass_search` for how passes are found)."""

from __future__ import annotations

import os
import stat
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rsolc.errors import InputError
from rsolc.fileio import atomic_output

F64 = NDArray[np.float64]
I64 = NDArray[np.int64]

#: Version of the catalogue file format and of the algorithm (part of the cache key).
#: 2: the satellite's geocentric position and the Sun's distance per sample
#: (the earth_shadow and earthshine effects need them).
FORMAT_VERSION = 2

#: Per-sample arrays of a catalogue, concatenated over passes.
SAMPLE_FIELDS = (
    "t_unix",
    "sun",
    "observer",
    "range_km",
    "elevation_deg",
    "azimuth_deg",
    "sun_altitude_deg",
    "illumination",
    "phase_angle_deg",
    "angular_rate_deg_s",
    "position_km",
    "sun_distance_km",
)
#: The per-sample fields that are 3-vectors (the others are scalars).
VECTOR_FIELDS = ("sun", "observer", "position_km")
#: Per-pass arrays of a catalogue.
PER_PASS_FIELDS = ("tle_index", "tle_epoch_unix", "norad_id")


# --------------------------------------------------------------------------- the catalogue


def _as(a: ArrayLike, dtype: type[np.generic]) -> NDArray[Any]:
    return np.ascontiguousarray(np.asarray(a, dtype=dtype))


@dataclass(frozen=True, eq=False)
class PassCatalog:
    """Passes of one satellite over one site: per-sample arrays, concatenated.

    Pass ``i`` holds samples ``offsets[i]:offsets[i + 1]``. Times are Unix
    seconds (UTC); vectors are unit vectors in GCRS; angles in degrees.

    Attributes
    ----------
    t_unix : ndarray (S,)
        Sample times.
    sun, observer : ndarray (S, 3)
        Unit vectors from the satellite to the Sun and to the observer, GCRS.
    range_km : ndarray (S,)
        Distance from the observer to the satellite.
    elevation_deg, azimuth_deg : ndarray (S,)
        The satellite at the site (AltAz, no refraction; azimuth from north
        through east).
    sun_altitude_deg : ndarray (S,)
        The Sun's altitude at the site.
    illumination : ndarray (S,)
        Visible fraction of the solar disc from the satellite, [0, 1]
        (:func:`illumination_fraction`): 1 sunlit, 0 in the umbra.
    phase_angle_deg : ndarray (S,)
        Angle between ``sun`` and ``observer``.
    angular_rate_deg_s : ndarray (S,)
        Apparent angular rate of the satellite across the site's sky
        (Earth-fixed frame, what a tracking mount follows).
    position_km : ndarray (S, 3)
        The satellite's geocentric position, GCRS.
    sun_distance_km : ndarray (S,)
        Distance from the satellite to the Sun.
    offsets : ndarray (P + 1,) of int64
        Pass boundaries.
    tle_index : ndarray (P,) of int64
        Index of each pass's TLE in the epoch-sorted list.
    tle_epoch_unix : ndarray (P,)
        That TLE's epoch.
    norad_id : ndarray (P,) of int64
        Catalogue number.
    metadata : dict
        Site, thresholds, steps, TLE digests, versions and counts
        (str, int or float values).
    """

    t_unix: F64
    sun: F64
    observer: F64
    range_km: F64
    elevation_deg: F64
    azimuth_deg: F64
    sun_altitude_deg: F64
    illumination: F64
    phase_angle_deg: F64
    angular_rate_deg_s: F64
    position_km: F64
    sun_distance_km: F64
    offsets: I64
    tle_index: I64
    tle_epoch_unix: F64
    norad_id: I64
    metadata: Mapping[str, str | int | float] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for name in (*SAMPLE_FIELDS, "tle_epoch_unix"):
            object.__setattr__(self, name, _as(getattr(self, name), np.float64))
        for name in ("offsets", "tle_index", "norad_id"):
            object.__setattr__(self, name, _as(getattr(self, name), np.int64))
        object.__setattr__(self, "metadata", dict(self.metadata))
        n = self.t_unix.shape[0]
        if self.t_unix.ndim != 1:
            raise ValueError("t_unix must be 1-D")
        for name in SAMPLE_FIELDS:
            shape = getattr(self, name).shape
            want = (n, 3) if name in VECTOR_FIELDS else (n,)
            if shape != want:
                raise ValueError(f"{name} has shape {shape}, expected {want}")
        p = self.offsets.shape[0] - 1
        if self.offsets.ndim != 1 or p < 0 or self.offsets[0] != 0 or self.offsets[-1] != n:
            raise ValueError("offsets must run from 0 to the number of samples")
        if np.any(np.diff(self.offsets) < 1):
            raise ValueError("offsets must increase (every pass has a sample)")
        for name in PER_PASS_FIELDS:
            if getattr(self, name).shape != (p,):
                raise ValueError(f"{name} must have one value per pass ({p})")

    @property
    def n_passes(self) -> int:
        """Number of passes."""
        return int(self.offsets.shape[0] - 1)

    @property
    def n_samples(self) -> int:
        """Number of samples, all passes together."""
        return int(self.t_unix.shape[0])

    def _slice(self, i: int) -> slice:
        if not -self.n_passes <= i < self.n_passes:
            raise IndexError(f"pass {i} out of range (catalogue has {self.n_passes})")
        i %= self.n_passes
        return slice(int(self.offsets[i]), int(self.offsets[i + 1]))

    def pass_arrays(self, i: int) -> dict[str, F64]:
        """The per-sample arrays of pass ``i`` (read-only views).

        Parameters
        ----------
        i : int
            Pass index (negative counts from the end).

        Returns
        -------
        dict
            One entry per name in :data:`SAMPLE_FIELDS`.
        """
        sl = self._slice(i)
        out: dict[str, F64] = {}
        for name in SAMPLE_FIELDS:
            view = getattr(self, name)[sl]
            view.flags.writeable = False
            out[name] = view
        return out

    def duration_s(self, i: int) -> float:
        """Time from the first to the last sample of pass ``i``, seconds."""
        sl = self._slice(i)
        return float(self.t_unix[sl.stop - 1] - self.t_unix[sl.start])

    def durations_s(self) -> F64:
        """:meth:`duration_s` of every pass."""
        if self.n_passes == 0:
            return np.zeros(0)
        return np.asarray(self.t_unix[self.offsets[1:] - 1] - self.t_unix[self.offsets[:-1]])

    def save(self, path: str | Path) -> Path:
        """Write the catalogue as HDF5, atomically.

        Layout: ``samples/<name>`` for :data:`SAMPLE_FIELDS`, ``passes/<name>``
        for :data:`PER_PASS_FIELDS`, ``offsets``; the metadata as attributes of
        the root (with ``format_version`` and ``kind = "rsolc pass catalogue"``).

        Parameters
        ----------
        path : str or Path
            The output file.

        Returns
        -------
        Path
            ``path``.
        """
        import h5py

        target = Path(path)
        with atomic_output(target) as tmp, h5py.File(tmp, "w") as f:
            f.attrs["kind"] = "rsolc pass catalogue"
            f.attrs["format_version"] = FORMAT_VERSION
            for key, value in self.metadata.items():
                f.attrs[f"meta/{key}"] = value
            for name in SAMPLE_FIELDS:
                f.create_dataset(f"samples/{name}", data=getattr(self, name))
            for name in PER_PASS_FIELDS:
                f.create_dataset(f"passes/{name}", data=getattr(self, name))
            f.create_dataset("offsets", data=self.offsets)
        return target

    @classmethod
    def load(cls, path: str | Path) -> PassCatalog:
        """Read a catalogue written by :meth:`save` (uses no astropy).

        Parameters
        ----------
        path : str or Path
            The HDF5 file.

        Returns
        -------
        PassCatalog

        Raises
        ------
        InputError
            The file cannot be read or is not a pass catalogue of this format.
        """
        from rsolc.hdf5 import open_hdf5

        p = Path(path)
        with open_hdf5(p, what="pass catalogue") as h:
            if h.attr("kind", None) != "rsolc pass catalogue":
                raise InputError("not an rsolc pass catalogue", path=p)
            version = h.attr("format_version", -1)
            if not isinstance(version, (int, np.integer)) or int(version) != FORMAT_VERSION:
                raise InputError(
                    f"pass catalogue format {version}, this rsolc reads "
                    f"{FORMAT_VERSION}; recompute it",
                    path=p,
                )
            metadata: dict[str, str | int | float] = {}
            for key, value in h.attrs().items():
                if key.startswith("meta/"):
                    metadata[key[5:]] = _attr_value(value)
            arrays = _read_arrays(h)
        try:
            return cls(metadata=metadata, **arrays)
        except ValueError as exc:
            raise InputError(f"inconsistent pass catalogue: {exc}", path=p) from None


def _read_arrays(h: Any) -> dict[str, Any]:
    """The catalogue's arrays (types and shapes checked before reading, values after)."""
    n_samples = h.dataset("samples/t_unix", kinds="iuf", ndim=1).shape[0]
    n_offsets = h.dataset("offsets", kinds="iu", ndim=1).shape[0]
    if n_offsets < 1:
        raise h.error("is empty; expected the P + 1 pass boundaries", "offsets")
    specs: dict[str, tuple[str, tuple[int, ...]]] = {
        f"samples/{name}": (
            "iuf",
            (n_samples, 3) if name in VECTOR_FIELDS else (n_samples,),
        )
        for name in SAMPLE_FIELDS
    }
    for name in PER_PASS_FIELDS:
        specs[f"passes/{name}"] = ("iuf" if name == "tle_epoch_unix" else "iu", (n_offsets - 1,))
    specs["offsets"] = ("iu", (n_offsets,))
    arrays: dict[str, Any] = {}
    for where, (kinds, shape) in specs.items():
        values = h.read(where, kinds=kinds, shape=shape)
        if values.dtype.kind == "f" and not np.isfinite(values).all():
            raise h.error("holds non-finite values", where)
        arrays[where.rsplit("/", 1)[-1]] = values
    if arrays["tle_index"].size and arrays["tle_index"].min() < 0:
        raise h.error("negative TLE index", "passes/tle_index")
    return arrays


def _attr_value(value: Any) -> str | int | float:
    if isinstance(value, bytes):
        return value.decode("utf-8")
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, bool):
        return int(value)
    if isinstance(value, (str, int, float)):
        return value
    return str(value)


# --------------------------------------------------------------------------- input files

#: Largest TLE file read (the shipped 12-year history of one satellite is 0.6 MB).
MAX_TLE_BYTES = 64 << 20


def read_tle_bytes(path: str | Path) -> bytes:
    """The bytes of a TLE file: a regular file of at most :data:`MAX_TLE_BYTES`.

    Raises
    ------
    InputError
        Missing, not a regular file (a FIFO, a device), too large or unreadable.
    """
    p = Path(path)
    try:
        fd = os.open(p, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError as exc:
        raise InputError(f"cannot read file: {exc.strerror}", path=p) from None
    with os.fdopen(fd, "rb") as fh:
        st = os.fstat(fh.fileno())
        if not stat.S_ISREG(st.st_mode):
            raise InputError("not a regular file", path=p)
        if st.st_size > MAX_TLE_BYTES:
            raise InputError(
                f"{st.st_size} bytes; a TLE file may have at most {MAX_TLE_BYTES}", path=p
            )
        try:
            return fh.read(MAX_TLE_BYTES + 1)
        except OSError as exc:
            raise InputError(f"cannot read file: {exc.strerror}", path=p) from None
