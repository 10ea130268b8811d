"""Writing outputs safely: the one way rsolc publishes a file.

Everything is written to a temporary file beside the target and renamed
into place, so an interrupted run never leaves a half-written output.
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import tempfile
from collections.abc import Iterator
from pathlib import Path

from rsolc.errors import InputError

PLOT_SUFFIXES = (".png", ".pdf")


def check_new_output(path: str | Path, overwrite: bool) -> None:
    """Refuse to replace an existing output unless asked to.

    Parameters
    ----------
    path : str or Path
        The output about to be written.
    overwrite : bool
        Whether an existing ``path`` may be replaced.

    Raises
    ------
    InputError
        ``path`` exists and ``overwrite`` is False.
    """
    if not overwrite and Path(path).exists():
        raise InputError("output exists; pass --overwrite to replace it", path=path)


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


@contextlib.contextmanager
def atomic_output(path: str | Path, *, overwrite: bool = True) -> Iterator[Path]:
    """Yield a temporary path; on success rename it to ``path``.

    Parameters
    ----------
    path : str or Path
        The final output.
    overwrite : bool
        If False, an existing ``path`` is an InputError (before any work).

    Yields
    ------
    Path
        Where to write. It is removed if the block raises.
    """
    target = Path(path)
    check_new_output(target, overwrite)
    directory = target.parent if str(target.parent) else Path(".")
    if not directory.is_dir():
        raise InputError("output directory does not exist", path=directory)
    fd, tmp_name = tempfile.mkstemp(prefix=f".{target.name}.", suffix=".tmp", dir=directory)
    os.close(fd)
    tmp = Path(tmp_name)
    # mkstemp makes the file owner-only; give it the usual 0666 & ~umask.
    umask = os.umask(0)
    os.umask(umask)
    tmp.chmod(0o666 & ~umask)
    try:
        yield tmp
        os.replace(tmp, target)
    finally:
        if tmp.exists():
            tmp.unlink()


def sha256_file(path: str | Path) -> str:
    """SHA-256 of a file's bytes, read in 1 MiB chunks."""
    h = hashlib.sha256()
    with Path(path).open("rb") as fh:
        for chunk in iter(lambda: fh.read(1 << 20), b""):
            h.update(chunk)
    return h.hexdigest()
