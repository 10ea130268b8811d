"""The shard folder of a dataset run, ``OUTPUT.parts/``: one writer, resumable, checked.

* ``lock``: held with ``fcntl.flock`` for the whole run (:func:`output_lock`);
  a second run writing the same output is refused at once.
* ``job.json``: what the shards were computed for; a folder whose ``job.json``
  describes another job, or is damaged, is emptied (:func:`open_parts`).
* ``shard-<first>.h5`` with ``shard-<first>.h5.sha256``: a finished shard and
  the SHA-256 of its bytes, written before the shard is renamed into place;
  on resume a shard whose checksum is missing or differs is removed and
  computed again (:func:`verify_shards`).
* Temporary files (``.NAME.XXXXXXXX.tmp``) left in the folder and beside the
  output by a killed run are removed on resume (:func:`remove_stale_temporaries`).
* A run that fails leaves only what its rerun needs (:func:`settle_failed_run`):
  its finished shards, their checksums and ``job.json``; with no shard
  finished, nothing (the folder is removed with the lock).

docs/formats.md ("One writer per output; damaged state") describes it.
"""

from __future__ import annotations

import contextlib
import errno
import fcntl
import json
import os
import re
import shutil
import stat
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

from rsolc.errors import InputError
from rsolc.fileio import atomic_output, sha256_file

LOCK_NAME = "lock"
JOB_NAME = "job.json"
CHECKSUM_SUFFIX = ".sha256"
#: job.json is a few hundred bytes; a larger one is damage.
MAX_JOB_BYTES = 1 << 20

Say = Callable[[str], None]


def parts_dir(output: Path) -> Path:
    """``OUTPUT.parts`` beside the output."""
    return output.with_name(output.name + ".parts")


def _check_folder(parts: Path) -> None:
    if parts.is_symlink() or (parts.exists() and not parts.is_dir()):
        raise InputError(
            "exists and is not a folder (rsolc keeps a run's shards there); remove it",
            path=parts,
        )


def _same_file(fd: int, path: Path) -> bool:
    try:
        now = path.stat()
    except OSError:
        return False
    held = os.fstat(fd)
    return (held.st_dev, held.st_ino) == (now.st_dev, now.st_ino)


def _acquire(parts: Path, output: Path) -> int:
    """A descriptor of ``parts/lock`` holding an exclusive flock."""
    lock = parts / LOCK_NAME
    for _ in range(20):
        parts.mkdir(exist_ok=True)
        try:
            fd = os.open(lock, os.O_RDWR | os.O_CREAT | os.O_CLOEXEC | os.O_NOFOLLOW, 0o644)
        except FileNotFoundError:
            continue  # the folder was removed by the run that just finished
        except OSError as exc:
            raise InputError(f"cannot create the lock file: {exc.strerror}", path=lock) from None
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError as exc:
            os.close(fd)
            if exc.errno in (errno.EWOULDBLOCK, errno.EAGAIN):
                raise InputError(
                    f"another rsolc run is writing this output (it holds {lock}); "
                    "wait for it to finish or choose another output",
                    path=output,
                ) from None
            raise InputError(f"cannot lock: {exc.strerror}", path=lock) from None
        if _same_file(fd, lock):
            return fd
        os.close(fd)  # locked a lock file that its run has just removed: take the new one
    raise InputError("cannot take the lock (its folder keeps changing)", path=lock)


@contextlib.contextmanager
def output_lock(output: Path) -> Iterator[Path]:
    """Hold ``OUTPUT.parts/lock`` (flock) while the block runs; yield the folder.

    On leaving, the lock file is removed, and the folder too if nothing else
    is left in it (an interrupted run keeps its shards there).

    Raises
    ------
    InputError
        Another process holds the lock, or ``OUTPUT.parts`` is not a folder.
    """
    parts = parts_dir(output)
    _check_folder(parts)
    fd = _acquire(parts, output)
    try:
        yield parts
    finally:
        with contextlib.suppress(OSError):
            if _same_file(fd, parts / LOCK_NAME):
                (parts / LOCK_NAME).unlink()
        os.close(fd)
        with contextlib.suppress(OSError):
            parts.rmdir()


_TMP = re.compile(r"\.(?P<name>.+)\.[A-Za-z0-9_]+\.tmp")


def remove_stale_temporaries(output: Path, parts: Path) -> list[Path]:
    """Remove what atomic_output leaves when a run is killed: ``.NAME.XXXX.tmp`` files in
    ``parts`` and, for the output itself, beside it. Only while holding the lock."""
    stale: list[Path] = []
    for entry in parts.iterdir():
        if _TMP.fullmatch(entry.name):
            stale.append(entry)
    for entry in output.parent.iterdir() if str(output.parent) else Path(".").iterdir():
        m = _TMP.fullmatch(entry.name)
        if m and m.group("name") == output.name:
            stale.append(entry)
    for entry in stale:
        with contextlib.suppress(OSError):
            entry.unlink()
    return stale


def clear_parts(parts: Path) -> None:
    """Remove everything in ``parts`` but the lock."""
    for entry in parts.iterdir():
        if entry.name == LOCK_NAME:
            continue
        if entry.is_dir() and not entry.is_symlink():
            shutil.rmtree(entry)
        else:
            entry.unlink()


def _read_job(job_file: Path) -> Any:
    """The JSON in ``job_file``, or None if it is damaged (not a small regular file of JSON)."""
    try:
        st = job_file.lstat()
        if not stat.S_ISREG(st.st_mode) or st.st_size > MAX_JOB_BYTES:
            return None
        return json.loads(job_file.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, ValueError, RecursionError):
        return None


def open_parts(parts: Path, job: dict[str, Any], say: Say) -> None:
    """Keep ``parts`` for resuming if its ``job.json`` describes ``job``, else empty it;
    then write ``job.json``."""
    job_file = parts / JOB_NAME
    if job_file.exists() or job_file.is_symlink():
        previous = _read_job(job_file)
        if previous != job:
            if previous is None:
                say(f"{job_file} is damaged: starting this run's shards afresh")
            # Another job's leftovers: its shards would not match this run.
            clear_parts(parts)
    if not job_file.exists():
        with atomic_output(job_file) as tmp:
            tmp.write_text(json.dumps(job, indent=2), encoding="utf-8")


def settle_failed_run(
    output: Path, parts: Path, job: dict[str, Any], shards: list[Path]
) -> int | None:
    """Leave of a failed run only what rerunning it needs. Only while holding the lock.

    If ``parts/job.json`` describes ``job`` (the run had taken the folder over):
    temporary files, shards without their checksum and checksums without their
    shard are removed; then, if no shard of ``shards`` is finished, everything
    but the lock is removed too (``job.json``), so that the folder goes with the
    lock (:func:`output_lock`). A folder holding another job's files is left
    as it is (the run failed before :func:`open_parts` emptied it).

    Returns
    -------
    int or None
        The number of finished shards kept (0: the folder goes), or None when
        the folder is not this job's.
    """
    if _read_job(parts / JOB_NAME) != job:
        return None
    remove_stale_temporaries(output, parts)
    kept = 0
    for shard in shards:
        record = checksum_path(shard)
        finished = shard.is_file() and not shard.is_symlink() and record.is_file()
        if finished:
            kept += 1
            continue
        for path in (shard, record):
            with contextlib.suppress(OSError):
                if path.exists() or path.is_symlink():
                    _remove(path)
    if kept == 0:
        clear_parts(parts)
    return kept


def checksum_path(shard: Path) -> Path:
    """Where the SHA-256 of ``shard`` is kept."""
    return shard.with_name(shard.name + CHECKSUM_SUFFIX)


def write_checksum(shard: Path, digest: str) -> None:
    """Record ``digest`` (hex SHA-256) as the checksum of ``shard``, atomically."""
    with atomic_output(checksum_path(shard)) as tmp:
        tmp.write_text(f"{digest}  {shard.name}\n", encoding="ascii")


def _damage(shard: Path) -> str | None:
    """Why ``shard`` cannot be reused, or None."""
    if not stat.S_ISREG(shard.lstat().st_mode):
        return "not a regular file"
    record = checksum_path(shard)
    try:
        if not stat.S_ISREG(record.lstat().st_mode) or record.stat().st_size > 1024:
            return "its checksum file is damaged"
        want = record.read_text(encoding="ascii").split()[:1]
    except FileNotFoundError:
        return "no checksum recorded"
    except (OSError, UnicodeDecodeError):
        return "its checksum file is damaged"
    try:
        got = sha256_file(shard)
    except OSError as exc:
        return f"unreadable ({exc.strerror})"
    return None if want == [got] else "checksum mismatch (truncated or changed)"


def _remove(path: Path) -> None:
    if path.is_dir() and not path.is_symlink():
        shutil.rmtree(path)
    else:
        path.unlink(missing_ok=True)


def verify_shards(shards: list[Path], say: Say) -> None:
    """Remove every shard of ``shards`` on disk whose checksum is missing or wrong (it is
    then computed again), with a note; and checksum files without their shard."""
    for shard in shards:
        if not (shard.exists() or shard.is_symlink()):
            checksum_path(shard).unlink(missing_ok=True)
            continue
        reason = _damage(shard)
        if reason is not None:
            say(f"{shard} is damaged ({reason}): computing it again")
            _remove(shard)
            _remove(checksum_path(shard))


__all__ = [
    "checksum_path",
    "clear_parts",
    "open_parts",
    "output_lock",
    "parts_dir",
    "remove_stale_temporaries",
    "settle_failed_run",
    "verify_shards",
    "write_checksum",
]
