"""Writing outputs safely: the one way rsolc publishes a file.

Every output is checked before any work (:func:`check_output`): it is a
regular file or does not exist, its directory exists and takes a new file,
``--overwrite`` is needed to replace it, and it is none of the command's
own inputs. Everything is then written to a temporary file beside the
target and renamed into place (:func:`atomic_output`), so an interrupted or
failed run never leaves a half-written output nor a temporary file, and a
failure to write is one :class:`InputError` naming the path.
"""

from __future__ import annotations

import contextlib
import errno
import hashlib
import os
import stat
import tempfile
from collections.abc import Iterable, Iterator
from pathlib import Path
from typing import TypeAlias

from rsolc.errors import InputError

PLOT_SUFFIXES = (".png", ".pdf")

#: Errors of a write that say the disk, not the path, is the problem.
_FULL = frozenset({errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EROFS})

_KINDS = (
    (stat.S_ISDIR, "a directory"),
    (stat.S_ISCHR, "a character device"),
    (stat.S_ISBLK, "a block device"),
    (stat.S_ISFIFO, "a FIFO (named pipe)"),
    (stat.S_ISSOCK, "a socket"),
)


def _kind(mode: int) -> str:
    for test, name in _KINDS:
        if test(mode):
            return name
    return "not a regular file"


def _directory_of(path: Path) -> Path:
    return path.parent if str(path.parent) else Path(".")


def _identity(path: str | os.PathLike[str]) -> tuple[int, int] | None:
    """Device and inode of what ``path`` names (links followed), None if nothing."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return None
    return st.st_dev, st.st_ino


def _resolved(path: str | os.PathLike[str]) -> str | None:
    try:
        return os.path.realpath(path)
    except (OSError, ValueError):
        return None


def same_file(a: str | os.PathLike[str], b: str | os.PathLike[str]) -> bool:
    """Whether two paths are one file: the same device and inode when both exist
    (through symbolic and hard links), else the same path once symbolic links
    are resolved (a file that is gone, or not written yet, is still that path)."""
    ia, ib = _identity(a), _identity(b)
    if ia is not None and ib is not None:
        return ia == ib
    ra = _resolved(a)
    return ra is not None and ra == _resolved(b)


class NamedInput:
    """An input path and what it is, for messages: ``Path(x)`` and ``os.fspath(x)``
    give the path, ``str(x)`` says ``WHAT PATH`` (``rec.ecsv: meta.site.path /x.toml``)."""

    def __init__(self, path: str | os.PathLike[str], what: str) -> None:
        self.path = os.fspath(path)
        self.what = what

    def __fspath__(self) -> str:
        return self.path

    def __str__(self) -> str:
        return f"{self.what} {self.path}"

    def __repr__(self) -> str:
        return f"NamedInput({self.path!r}, {self.what!r})"


#: An input of a command, as the output checks take it.
InputPath: TypeAlias = "str | os.PathLike[str] | None"


def _reason(exc: OSError) -> str:
    return exc.strerror or str(exc) or type(exc).__name__


def check_not_input(target: str | Path, inputs: Iterable[InputPath]) -> None:
    """Refuse an output that is one of ``inputs`` (:func:`same_file`: hard and
    symbolic links included, and inputs that are gone); None entries are skipped.
    No flag overrides this."""
    for source in inputs:
        if source is not None and same_file(target, source):
            named = "" if str(source) == str(target) else f" ({source})"
            raise InputError(
                f"output is also an input of this command{named}; choose another output",
                path=target,
            )


def _check_target(target: Path, overwrite: bool, inputs: Iterable[InputPath]) -> None:
    """Refuse a non-regular target, one of the inputs, or (without overwrite) an existing one."""
    try:
        st = target.stat()
    except FileNotFoundError:
        check_not_input(target, inputs)  # an input that is gone is still not an output
        return
    except NotADirectoryError:
        raise InputError(
            "output directory is not a directory", path=_directory_of(target)
        ) from None
    except OSError as exc:
        raise InputError(f"cannot use this output: {_reason(exc)}", path=target) from None
    if not stat.S_ISREG(st.st_mode):
        raise InputError(
            f"output is {_kind(st.st_mode)}, not a regular file; it is not replaced", path=target
        )
    check_not_input(target, inputs)
    if not overwrite:
        raise InputError("output exists; pass --overwrite to replace it", path=target)


def _check_directory(directory: Path, *, probe: bool) -> None:
    """The directory exists and a new file can be made in it."""
    if not directory.exists():
        raise InputError("output directory does not exist", path=directory)
    if not directory.is_dir():
        raise InputError("output directory is not a directory", path=directory)
    if not os.access(directory, os.W_OK | os.X_OK):
        raise InputError("output directory is not writable", path=directory)
    if probe:
        # Permission bits do not tell about read-only mounts, /proc or root.
        try:
            fd, name = tempfile.mkstemp(prefix=".rsolc-probe-", suffix=".tmp", dir=directory)
        except OSError as exc:
            raise InputError(
                f"cannot write in the output directory: {_reason(exc)}", path=directory
            ) from None
        os.close(fd)
        with contextlib.suppress(OSError):
            os.unlink(name)


def check_output(
    path: str | Path,
    *,
    overwrite: bool,
    inputs: Iterable[InputPath] = (),
    probe: bool = True,
) -> None:
    """Refuse an output that must not be written, before any work.

    Parameters
    ----------
    path : str or Path
        The output about to be written.
    overwrite : bool
        Whether an existing (regular) ``path`` may be replaced.
    inputs : iterable of path or None
        The command's own inputs; ``path`` must be none of them, whatever
        ``overwrite`` says (:func:`same_file`: hard links and symbolic links
        included, and an input that is gone). None entries are skipped.
    probe : bool
        Create and remove a temporary file in the directory, which catches
        read-only mounts, ``/proc`` and the like that permission bits miss.

    Raises
    ------
    InputError
        ``path`` is a directory, device, FIFO or socket; it exists and
        ``overwrite`` is False; it is one of ``inputs``; its directory does
        not exist or cannot be written.
    """
    target = Path(path)
    if not str(path):
        raise InputError("the output path is empty")
    _check_target(target, overwrite, inputs)
    _check_directory(_directory_of(target), probe=probe)


def check_output_dir(
    path: str | Path, *, files: Iterable[str] = (), inputs: Iterable[InputPath] = ()
) -> None:
    """Refuse an output directory that cannot take the files a command writes there.

    Parameters
    ----------
    path : str or Path
        A directory that exists or will be made (with its parents).
    files : iterable of str
        Names of the files the command writes in it, always replaced; each
        must be a regular file or missing, and none of ``inputs``.
    inputs : iterable of path or None
        The command's own inputs (as :func:`check_output`).

    Raises
    ------
    InputError
        ``path`` exists and is not a directory; its nearest existing
        ancestor cannot be written; one of ``files`` is not a regular file.
    """
    directory = Path(path)
    if directory.exists() and not directory.is_dir():
        raise InputError("output directory is not a directory", path=directory)
    base = directory
    while not base.exists() and base != base.parent:
        base = base.parent
    _check_directory(base, probe=True)
    inputs = tuple(inputs)
    for name in files:
        if base == directory:
            check_output(directory / name, overwrite=True, inputs=inputs, probe=False)
        else:  # not made yet: nothing there, but a link could name an input
            check_not_input(directory / name, inputs)


def check_new_output(
    path: str | Path, overwrite: bool, *, inputs: Iterable[InputPath] = ()
) -> None:
    """:func:`check_output` under its first name (``overwrite`` positional)."""
    check_output(path, overwrite=overwrite, inputs=inputs)


def check_distinct_outputs(*paths: str | Path | None) -> None:
    """Refuse two outputs of one command that name the same file (:func:`same_file`)."""
    seen: list[str | Path] = []
    for p in paths:
        if p is None:
            continue
        for earlier in seen:
            if same_file(p, earlier):
                raise InputError(f"the same file is given for two outputs ({earlier})", path=p)
        seen.append(p)


def check_plot_suffix(path: str | Path) -> None:
    """Refuse a figure output whose suffix is neither .png nor .pdf.

    Parameters
    ----------
    path : str or Path
        The figure about to be written.

    Raises
    ------
    InputError
        The suffix (case-insensitive) is not .png or .pdf.
    """
    p = Path(path)
    if p.suffix.lower() not in PLOT_SUFFIXES:
        raise InputError(
            f"plot output must end in .png or .pdf, got {p.suffix or 'no suffix'!r}", path=p
        )


def _write_error(exc: OSError, tmp: Path) -> bool:
    """Whether an error of the writing block is about the output (not an input)."""
    about_tmp = exc.filename is not None and os.fsdecode(exc.filename) == str(tmp)
    return about_tmp or exc.errno in _FULL


@contextlib.contextmanager
def atomic_output(path: str | Path, *, overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary path; on success rename it to ``path``.

    Parameters
    ----------
    path : str or Path
        The final output; checked by :func:`check_output` (a regular file or
        nothing, in a directory that exists).
    overwrite : bool
        If False, an existing ``path`` is an InputError (before any work).

    Yields
    ------
    Path
        Where to write. It is removed if the block raises.

    Raises
    ------
    InputError
        The output is refused, or the temporary file cannot be made, written
        or renamed (disk full, read-only, permission): one line naming the path.
    """
    target = Path(path)
    check_output(target, overwrite=overwrite, probe=False)
    directory = _directory_of(target)
    try:
        fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    except OSError as exc:
        raise InputError(
            f"cannot write in the output directory: {_reason(exc)}", path=directory
        ) from None
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        # mkstemp makes the file owner-only; give it the usual 0666 & ~umask.
        umask = os.umask(0)
        os.umask(umask)
        tmp.chmod(0o666 & ~umask)
        yield tmp
        try:
            os.replace(tmp, target)
        except OSError as exc:
            raise InputError(f"cannot write the output: {_reason(exc)}", path=target) from None
    except OSError as exc:
        if not _write_error(exc, tmp):
            raise
        raise InputError(f"cannot write the output: {_reason(exc)}", path=target) from None
    finally:
        with contextlib.suppress(OSError):
            tmp.unlink(missing_ok=True)


def sha256_file(path: str | Path) -> str:
    """SHA-256 of a file's bytes, read in 1 MiB chunks."""
    h = hashlib.sha256()
    with Path(path).open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
