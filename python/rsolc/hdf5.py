"""The one way rsolc opens an HDF5 file it reads (datasets, pass catalogues, shards).

:func:`open_hdf5` opens a file for reading only if it is a regular file that
starts with the HDF5 signature, refuses soft, external and user-defined
links, external storage, virtual datasets and objects carrying more than
:data:`MAX_ATTRIBUTES` attributes anywhere in it, and refuses a dataset that
declares more bytes than it can hold (shape x item size beyond
:data:`MAX_EXPANSION` times the bytes it occupies in the file, plus
:data:`EXPANSION_SLACK_BYTES`). What it yields, :class:`Hdf5File`, checks
each dataset's type and shape against what the reader expects before
reading it and each attribute's size before decoding it; every failure is
an :class:`~rsolc.errors.InputError` naming the file and the path inside it.
The limits are documented in docs/formats.md ("Reading HDF5 files").

h5py is imported inside the functions, so importing this module is cheap.
"""

from __future__ import annotations

import contextlib
import json
import os
import stat
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.reading import DuplicateKeyError, unique_keys

#: The 8 bytes every HDF5 file rsolc writes starts with.
SIGNATURE = b"\x89HDF\r\n\x1a\n"

#: A dataset may declare (shape x item size) at most this many times the bytes
#: it occupies in the file. LZF, the only filter rsolc writes, cannot compress
#: by more than about 90x (a run of equal bytes); a chunked dataset with no
#: chunks written, or a gzip "bomb", declares far more.
MAX_EXPANSION = 128
#: ... plus this much, so that tiny and empty datasets are never refused.
EXPANSION_SLACK_BYTES = 1 << 20
#: Links (groups and datasets) a file may hold.
MAX_OBJECTS = 10_000
#: Attributes one object may carry, and the declared size of one attribute.
MAX_ATTRIBUTES = 256
MAX_ATTRIBUTE_BYTES = 16 << 20
#: Dimensions of a dataset.
MAX_RANK = 4

#: numpy dtype kinds of numbers (bool, signed, unsigned, float).
NUMERIC = "biuf"
INTEGER = "iu"

_MISSING: Any = object()


def _where(name: str) -> str:
    return "/" + name.lstrip("/")


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


def _n_bytes(shape: Sequence[int], itemsize: int) -> int:
    total = int(itemsize)
    for n in shape:
        total *= int(n)
    return total


def is_hdf5(path: str | Path) -> bool:
    """Whether ``path`` is a regular file that starts with the HDF5 signature."""
    try:
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC)
    except OSError:
        return False
    try:
        return stat.S_ISREG(os.fstat(fd).st_mode) and os.read(fd, len(SIGNATURE)) == SIGNATURE
    except OSError:
        return False
    finally:
        os.close(fd)


def _check_file(path: Path, fail: Any) -> os.stat_result:
    """The file's stat if it is a regular file with the HDF5 signature."""
    try:
        # O_NONBLOCK: opening a FIFO must not wait for a writer.
        fd = os.open(path, os.O_RDONLY | os.O_NONBLOCK | os.O_CLOEXEC | os.O_NOCTTY)
    except FileNotFoundError:
        raise fail("file not found") from None
    except OSError as exc:
        raise fail(f"cannot open file: {exc.strerror or _one_line(exc)}") from None
    try:
        st = os.fstat(fd)
        if not stat.S_ISREG(st.st_mode):
            kind = "a directory" if stat.S_ISDIR(st.st_mode) else "a device, FIFO or socket"
            raise fail(f"not a regular file ({kind})")
        try:
            head = os.read(fd, len(SIGNATURE))
        except OSError as exc:
            raise fail(f"cannot read file: {exc.strerror or _one_line(exc)}") from None
    finally:
        os.close(fd)
    if head != SIGNATURE:
        raise fail("not an HDF5 file (no HDF5 signature)")
    return st


class Hdf5File:
    """An HDF5 file opened by :func:`open_hdf5`: checked reads of its datasets and attributes.

    Parameters
    ----------
    file : h5py.File
        Open for reading; its links have been checked.
    path : Path
        The file, for messages.
    datasets : dict
        Every dataset of the file by its path (no leading slash).
    groups : set of str
        Every group's path (no leading slash).
    """

    def __init__(self, file: Any, path: Path, datasets: dict[str, Any], groups: set[str]) -> None:
        self.file = file
        self.path = path
        self.datasets = datasets
        self.groups = groups

    # -- errors
    def error(self, message: str, name: str | None = None) -> InputError:
        """An InputError naming the file and, if given, the path ``name`` inside it."""
        return InputError(message, path=self.path, key=None if name is None else _where(name))

    # -- datasets
    def has(self, name: str) -> bool:
        """Whether the file holds a dataset ``name``."""
        return name in self.datasets

    def names(self, group: str) -> list[str]:
        """Paths of the datasets directly or indirectly under ``group`` (e.g. ``"meta/"``)."""
        prefix = group.rstrip("/") + "/"
        return sorted(n for n in self.datasets if n.startswith(prefix))

    def dataset(
        self,
        name: str,
        *,
        kinds: str = NUMERIC,
        ndim: int | None = None,
        shape: Sequence[int | None] | None = None,
    ) -> Any:
        """Dataset ``name``, after checking its type and shape (nothing is read).

        Parameters
        ----------
        name : str
            Path inside the file.
        kinds : str
            numpy dtype kinds accepted (``"biuf"`` numbers, ``"S"`` bytes).
        ndim : int, optional
            Required number of dimensions.
        shape : sequence, optional
            Required shape; ``None`` entries accept any length.

        Raises
        ------
        InputError
            Missing, not a dataset, another type or shape.
        """
        ds = self.datasets.get(name)
        if ds is None:
            what = "a group, not a dataset" if name in self.groups else "missing"
            raise self.error(f"{what}; expected a dataset", name)
        dtype = ds.dtype
        if dtype.kind not in kinds or dtype.fields is not None or dtype.subdtype is not None:
            raise self.error(f"has type {_describe(dtype)}; expected {_kinds(kinds)}", name)
        if shape is not None:
            ndim = len(shape)
        if ndim is not None and len(ds.shape) != ndim:
            raise self.error(f"has shape {ds.shape}; expected {ndim} dimension(s)", name)
        if shape is not None and any(
            want is not None and got != want for got, want in zip(ds.shape, shape, strict=True)
        ):
            expected = tuple("*" if s is None else s for s in shape)
            raise self.error(f"has shape {ds.shape}; expected {expected}", name)
        return ds

    def read(
        self,
        name: str,
        selection: Any = Ellipsis,
        *,
        kinds: str = NUMERIC,
        ndim: int | None = None,
        shape: Sequence[int | None] | None = None,
    ) -> NDArray[Any]:
        """The values of dataset ``name`` (or ``selection`` of them), checked as :meth:`dataset`."""
        ds = self.dataset(name, kinds=kinds, ndim=ndim, shape=shape)
        try:
            value = ds[selection]
        except (OSError, ValueError, TypeError, KeyError, IndexError, RuntimeError) as exc:
            raise self.error(f"cannot read: {_one_line(exc)}", name) from None
        return np.asarray(value)

    # -- attributes
    def attr(self, name: str, default: Any = _MISSING, *, on: str = "/") -> Any:
        """Attribute ``name`` of object ``on``, bytes decoded to str; its size checked first."""
        obj = self.file[on]
        where = f"{on.rstrip('/')}/@{name}".lstrip("/")
        try:
            aid = obj.attrs.get_id(name)
        except (KeyError, OSError):
            if default is _MISSING:
                raise self.error("missing attribute", where) from None
            return default
        try:
            declared = max(_n_bytes(aid.shape or (), aid.dtype.itemsize), aid.get_storage_size())
        except (OSError, ValueError, TypeError, RuntimeError) as exc:
            raise self.error(f"cannot read attribute: {_one_line(exc)}", where) from None
        if declared > MAX_ATTRIBUTE_BYTES:
            raise self.error(
                f"attribute declares {declared} bytes (at most {MAX_ATTRIBUTE_BYTES})", where
            )
        try:
            value = obj.attrs[name]
        except (OSError, ValueError, TypeError, KeyError, RuntimeError) as exc:
            raise self.error(f"cannot read attribute: {_one_line(exc)}", where) from None
        if isinstance(value, bytes):
            try:
                value = value.decode("utf-8")
            except UnicodeDecodeError:
                raise self.error("attribute is not UTF-8 text", where) from None
        if isinstance(value, str) and len(value) > MAX_ATTRIBUTE_BYTES:
            raise self.error(f"attribute is longer than {MAX_ATTRIBUTE_BYTES} bytes", where)
        return value

    def attrs(self, on: str = "/") -> dict[str, Any]:
        """Every attribute of object ``on``, as :meth:`attr` reads them."""
        return {name: self.attr(name, on=on) for name in self.file[on].attrs}


def parse_json(text: str, fail: Any) -> Any:
    """``json.loads(text)``; a syntax error, a key given twice in one object or
    too deep nesting is ``fail(message)``."""
    try:
        return json.loads(text, object_pairs_hook=unique_keys)
    except RecursionError:
        raise fail("JSON nested too deeply") from None
    except DuplicateKeyError as exc:
        raise fail(str(exc)) from None
    except ValueError as exc:
        raise fail(f"not valid JSON ({_one_line(exc)})") from None


def _describe(dtype: np.dtype[Any]) -> str:
    if dtype.kind == "O":
        return "variable-length (strings or objects)"
    if dtype.fields is not None:
        return "compound"
    if dtype.kind == "S":
        return "bytes (strings)"
    return str(dtype)


def _kinds(kinds: str) -> str:
    names = {"b": "bool", "i": "integer", "u": "unsigned", "f": "float", "S": "bytes"}
    return " or ".join(names.get(k, k) for k in kinds)


def _scan(f: Any, path: Path) -> tuple[dict[str, Any], set[str]]:
    """Every dataset and group of ``f``; refuses links other than hard links, files
    with more than :data:`MAX_OBJECTS` of them, and an object (group, dataset or
    named datatype) with more than :data:`MAX_ATTRIBUTES` attributes."""
    import h5py

    links: list[tuple[str, Any]] = []

    def visit(name: str, link: Any) -> bool | None:
        links.append((name, link))
        return True if len(links) > MAX_OBJECTS else None

    try:
        f.visititems_links(visit)
    except (OSError, RuntimeError, ValueError, KeyError) as exc:
        raise InputError(f"not a readable HDF5 file ({_one_line(exc)})", path=path) from None
    if len(links) > MAX_OBJECTS:
        raise InputError(f"holds more than {MAX_OBJECTS} objects", path=path)
    datasets: dict[str, Any] = {}
    groups: set[str] = set()
    for name, link in links:
        where = _where(name)
        if isinstance(link, h5py.SoftLink):
            raise InputError(f"soft link to {link.path!r}; refused", path=path, key=where)
        if isinstance(link, h5py.ExternalLink):
            raise InputError(f"external link to {link.filename!r}; refused", path=path, key=where)
        if not isinstance(link, h5py.HardLink):
            raise InputError("user-defined link; refused", path=path, key=where)
        try:
            obj = f[name]
            n_attrs = len(obj.attrs)
        except (OSError, KeyError, ValueError, RuntimeError) as exc:
            raise InputError(f"cannot open: {_one_line(exc)}", path=path, key=where) from None
        if n_attrs > MAX_ATTRIBUTES:
            raise InputError(
                f"carries {n_attrs} attributes (at most {MAX_ATTRIBUTES} per object); refused",
                path=path,
                key=where,
            )
        if isinstance(obj, h5py.Dataset):
            _check_storage(obj, path, where)
            datasets[name] = obj
        elif isinstance(obj, h5py.Group):
            groups.add(name)
    return datasets, groups


def _check_storage(ds: Any, path: Path, where: str) -> None:
    """Refuse external storage, virtual datasets and declared sizes the file cannot hold."""
    try:
        external = ds.external or ds.id.get_create_plist().get_external_count() > 0
        virtual = ds.is_virtual
        shape = ds.shape
        itemsize = ds.dtype.itemsize
        stored = ds.id.get_storage_size()
    except (OSError, ValueError, TypeError, RuntimeError) as exc:
        raise InputError(f"cannot read: {_one_line(exc)}", path=path, key=where) from None
    if external:
        raise InputError(
            "uses external storage (data in another file); refused", path=path, key=where
        )
    if virtual:
        raise InputError(
            "is a virtual dataset (data in other files); refused", path=path, key=where
        )
    if shape is None:
        raise InputError("has an empty (null) dataspace", path=path, key=where)
    if len(shape) > MAX_RANK:
        raise InputError(f"has {len(shape)} dimensions (at most {MAX_RANK})", path=path, key=where)
    declared = _n_bytes(shape, itemsize)
    if declared > MAX_EXPANSION * stored + EXPANSION_SLACK_BYTES:
        raise InputError(
            f"declares shape {shape} ({declared} bytes) but stores {stored} bytes "
            f"in the file (at most {MAX_EXPANSION}x that plus {EXPANSION_SLACK_BYTES >> 20} "
            "MiB); refused",
            path=path,
            key=where,
        )


@contextlib.contextmanager
def open_hdf5(path: str | Path, *, what: str | None = None) -> Iterator[Hdf5File]:
    """Open an HDF5 file for reading, with the checks of this module.

    Parameters
    ----------
    path : str or Path
        The file.
    what : str, optional
        What the file should be (``"pass catalogue"``); messages about the
        file itself then read ``cannot read <what>: ...``.

    Yields
    ------
    Hdf5File

    Raises
    ------
    InputError
        Missing, not a regular file, not HDF5, unreadable, or holding a link,
        external storage, a virtual dataset or a declared size refused above.
    """
    import h5py

    p = Path(path)
    prefix = f"cannot read {what}: " if what else ""

    def fail(message: str) -> InputError:
        return InputError(prefix + message, path=p)

    st = _check_file(p, fail)
    try:
        f = h5py.File(p, "r")
    except (OSError, ValueError, RuntimeError) as exc:
        raise fail(f"not a readable HDF5 file ({_one_line(exc)})") from None
    with f:
        try:
            now = os.fstat(f.id.get_vfd_handle())
        except (OSError, ValueError, TypeError, RuntimeError):
            now = st
        if (now.st_dev, now.st_ino) != (st.st_dev, st.st_ino):
            raise fail("the file was replaced while being opened")
        n_attrs = len(f.attrs)
        if n_attrs > MAX_ATTRIBUTES:
            raise fail(
                f"the root group carries {n_attrs} attributes "
                f"(at most {MAX_ATTRIBUTES} per object); refused"
            )
        datasets, groups = _scan(f, p)
        yield Hdf5File(f, p, datasets, groups)


__all__ = [
    "EXPANSION_SLACK_BYTES",
    "MAX_ATTRIBUTES",
    "MAX_ATTRIBUTE_BYTES",
    "MAX_EXPANSION",
    "MAX_OBJECTS",
    "SIGNATURE",
    "Hdf5File",
    "is_hdf5",
    "open_hdf5",
    "parse_json",
]
