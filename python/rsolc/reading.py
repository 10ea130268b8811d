"""Reading input files safely: the one way rsolc reads a text or JSON file.

Every file a user hands rsolc (profiles, material tables and JSON,
recordings, BRDF measurements, model sidecars) is read here, so every
reader has the same guarantees (docs/formats.md, "Limits on input files"):

* only a **regular file** is opened; a directory, FIFO, device or socket is
  refused with one line after ``os.stat``, before anything is opened (and
  the file is opened with ``O_NONBLOCK`` and checked again with ``fstat``,
  so a path swapped for a FIFO in between cannot make a read hang);
* a **size limit** per kind of file (:data:`LIMITS`), checked on the
  stat and again by reading at most limit + 1 bytes;
* **text** is UTF-8 (a UTF-16 byte-order mark or an invalid byte is one
  line naming the line); a NUL byte is refused;
* **JSON** has no NaN or Infinity (unless asked), no number that overflows,
  no integer of more than :data:`MAX_INT_DIGITS` digits and no nesting
  deeper than :data:`MAX_DEPTH`; TOML likewise (:func:`parse_toml`).

Every failure is an :class:`~rsolc.errors.InputError` naming the file.
"""

from __future__ import annotations

import json
import math
import os
import re
import stat
from collections.abc import Callable
from pathlib import Path
from typing import Any

import tomllib

from rsolc.errors import InputError

KIB = 1 << 10
MIB = 1 << 20

#: Largest file of each kind that is read, in bytes.
LIMITS: dict[str, int] = {
    "toml": 1 * MIB,  # telescope, site, material table
    "json": 4 * MIB,  # material JSON, model sidecar
    "recording": 32 * MIB,  # ECSV or plain CSV light curve
    "measurements": 32 * MIB,  # standard BRDF CSV or LUMOS scan
    "tle": 64 * MIB,  # TLE history (the shipped 12 years: 0.6 MB)
    "mesh": 256 * MIB,  # OBJ, STL, PLY, glTF (read by assimp)
    "npz": 256 * MIB,  # exported network weights
}

#: Deepest nesting of lists and tables/objects accepted in JSON, TOML and YAML.
MAX_DEPTH = 32

#: Most decimal digits of an integer in JSON or TOML.
MAX_INT_DIGITS = 64

_KINDS = {
    stat.S_IFDIR: "a directory",
    stat.S_IFIFO: "a FIFO (named pipe)",
    stat.S_IFCHR: "a character device",
    stat.S_IFBLK: "a block device",
    stat.S_IFSOCK: "a socket",
}


def _size(n: int) -> str:
    if n >= MIB:
        return f"{n / MIB:.4g} MiB"
    if n >= KIB:
        return f"{n / KIB:.4g} KiB"
    return f"{n} bytes"


def _not_regular(mode: int, what: str, path: Path) -> InputError:
    kind = _KINDS.get(stat.S_IFMT(mode), "not a regular file")
    return InputError(f"cannot read {what}: {kind}, not a file", path=path)


def regular_file(path: str | Path, *, what: str = "file", limit: int | None = None) -> int:
    """Check that ``path`` is a regular file (following links) within ``limit``.

    Parameters
    ----------
    path : str or Path
    what : str
        What the file is, for messages (``"file"``, ``"recording"``).
    limit : int, optional
        Largest size accepted, bytes.

    Returns
    -------
    int
        The file's size in bytes.

    Raises
    ------
    InputError
        It does not exist, cannot be examined, is not a regular file (a
        directory, FIFO, device, socket) or is larger than ``limit``.
    """
    p = Path(path)
    try:
        st = os.stat(p)
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror}", path=p) from None
    except ValueError:  # an embedded NUL in the path
        raise InputError(f"cannot read {what}: invalid path", path=p) from None
    if not stat.S_ISREG(st.st_mode):
        raise _not_regular(st.st_mode, what, p)
    if limit is not None and st.st_size > limit:
        size, cap = _size(st.st_size), _size(limit)
        if size == cap:  # just over: the rounded sizes read alike
            size, cap = f"{st.st_size} bytes", f"{limit} bytes"
        raise InputError(f"{what} too large: {size} (the limit is {cap})", path=p)
    return int(st.st_size)


def read_bytes(path: str | Path, limit: int, *, what: str = "file") -> bytes:
    """The bytes of a regular file of at most ``limit`` bytes; never blocks.

    Raises
    ------
    InputError
        As :func:`regular_file`, or the read fails.
    """
    p = Path(path)
    regular_file(p, what=what, limit=limit)
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(p, flags)
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror}", path=p) from None
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):  # swapped since the stat
            raise _not_regular(mode, what, p)
        chunks: list[bytes] = []
        left = limit + 1
        while left > 0:
            chunk = os.read(fd, min(left, MIB))
            if not chunk:
                break
            chunks.append(chunk)
            left -= len(chunk)
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror}", path=p) from None
    finally:
        os.close(fd)
    data = b"".join(chunks)
    if len(data) > limit:
        raise InputError(f"{what} too large: more than {_size(limit)} (the limit)", path=p)
    return data


def sha256_of(path: str | Path, limit: int, *, what: str = "file") -> str:
    """SHA-256 of a regular file of at most ``limit`` bytes, streamed in 1 MiB
    chunks (never the whole file in memory); never blocks.

    Raises
    ------
    InputError
        As :func:`read_bytes`.
    """
    import hashlib

    p = Path(path)
    regular_file(p, what=what, limit=limit)
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(p, flags)
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror}", path=p) from None
    h = hashlib.sha256()
    seen = 0
    try:
        mode = os.fstat(fd).st_mode
        if not stat.S_ISREG(mode):  # swapped since the stat
            raise _not_regular(mode, what, p)
        while seen <= limit:
            chunk = os.read(fd, min(limit + 1 - seen, MIB))
            if not chunk:
                break
            h.update(chunk)
            seen += len(chunk)
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror}", path=p) from None
    finally:
        os.close(fd)
    if seen > limit:
        raise InputError(f"{what} too large: more than {_size(limit)} (the limit)", path=p)
    return h.hexdigest()


def decode_text(data: bytes, path: str | Path | None = None, *, bom: bool = False) -> str:
    """UTF-8 text of ``data`` (a leading byte-order mark dropped when ``bom``).

    Raises
    ------
    InputError
        UTF-16/32 text, an invalid UTF-8 byte (its line) or a NUL byte.
    """
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise InputError(
            "not UTF-8 text: it starts with a UTF-16 byte-order mark; save it as UTF-8",
            path=path,
        )
    try:
        text = data.decode("utf-8-sig" if bom else "utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        raise InputError(
            f"not UTF-8 text ({exc.reason} at byte {exc.start})", path=path, line=line
        ) from None
    nul = text.find("\x00")
    if nul >= 0:
        raise InputError(
            "not a text file: it holds a NUL byte", path=path, line=text.count("\n", 0, nul) + 1
        )
    return text


def read_text(path: str | Path, limit: int, *, what: str = "file", bom: bool = False) -> str:
    """The UTF-8 text of a regular file of at most ``limit`` bytes.

    Raises
    ------
    InputError
        As :func:`read_bytes` and :func:`decode_text`.
    """
    return decode_text(read_bytes(path, limit, what=what), path, bom=bom)


def printable(text: str) -> str:
    """``text`` on one line: whitespace runs become one space, other control
    characters are escaped (a message quoting a damaged file stays one line
    and cannot drive the terminal)."""
    words = " ".join(text.split())
    return "".join(c if c.isprintable() else f"\\x{ord(c):02x}" for c in words)


# ---- structure ---------------------------------------------------------------


def nesting_depth(value: Any) -> int:
    """How deeply lists/tuples and dicts nest in ``value`` (a scalar is 0)."""
    deepest = 0
    stack: list[tuple[Any, int]] = [(value, 0)]
    while stack:
        item, depth = stack.pop()
        if isinstance(item, dict):
            children: Any = item.values()
        elif isinstance(item, (list, tuple)):
            children = item
        else:
            continue
        deepest = max(deepest, depth + 1)
        if deepest > MAX_DEPTH:  # deep enough to refuse: stop looking
            break
        stack.extend((child, depth + 1) for child in children)
    return deepest


def check_depth(value: Any, path: str | Path | None, what: str) -> None:
    """Refuse ``value`` if it nests deeper than :data:`MAX_DEPTH`."""
    if nesting_depth(value) > MAX_DEPTH:
        raise InputError(f"invalid {what}: nested more than {MAX_DEPTH} levels deep", path=path)


class _Refused(ValueError):
    """A value the JSON hooks refuse (turned into an InputError)."""


def _json_int(text: str) -> int:
    if len(text.lstrip("-")) > MAX_INT_DIGITS:
        raise _Refused(f"an integer of {len(text.lstrip('-'))} digits (at most {MAX_INT_DIGITS})")
    return int(text)


def _json_float(allow_nan: bool) -> Callable[[str], float]:
    def parse(text: str) -> float:
        value = float(text)
        if not allow_nan and not math.isfinite(value):
            raise _Refused(f"the number {text[:40]} overflows a float")
        return value

    return parse


class DuplicateKeyError(_Refused):
    """A JSON object holds the same key twice."""


def unique_keys(pairs: list[tuple[str, Any]]) -> dict[str, Any]:
    """``object_pairs_hook`` of every JSON rsolc parses: the object as a dict,
    refusing a key given twice (``json.loads`` would keep the last value without
    a word; a loader that keeps the first would read another document)."""
    out: dict[str, Any] = {}
    for key, value in pairs:
        if key in out:
            shown = key if len(key) <= 40 else key[:40] + "..."
            raise DuplicateKeyError(f"JSON object holds the key {shown!r} more than once")
        out[key] = value
    return out


def _json_constant(allow_nan: bool) -> Callable[[str], float]:
    def parse(name: str) -> float:
        if not allow_nan:
            raise _Refused(f"{name} is not a number JSON allows")
        return float(name)

    return parse


def parse_json(
    text: str, path: str | Path | None = None, *, allow_nan: bool = False, what: str = "JSON"
) -> Any:
    """Parse JSON text within rsolc's limits.

    Parameters
    ----------
    text : str
    path : str or Path, optional
        For messages.
    allow_nan : bool
        Accept ``NaN``, ``Infinity`` and numbers that overflow a float.
    what : str
        What the text is, for messages (``"JSON"``).

    Raises
    ------
    InputError
        Invalid JSON (line and column), a key twice in one object,
        NaN/Infinity, an overflowing number,
        an integer of more than :data:`MAX_INT_DIGITS` digits, nesting
        deeper than :data:`MAX_DEPTH`.
    """
    try:
        value = json.loads(
            text,
            parse_int=_json_int,
            parse_float=_json_float(allow_nan),
            parse_constant=_json_constant(allow_nan),
            object_pairs_hook=unique_keys,
        )
    except _Refused as exc:
        raise InputError(f"invalid {what}: {exc}", path=path) from None
    except json.JSONDecodeError as exc:
        raise InputError(
            f"invalid {what}: {exc.msg}", path=path, line=exc.lineno, column=exc.colno
        ) from None
    except RecursionError:
        raise InputError(
            f"invalid {what}: nested more than {MAX_DEPTH} levels deep", path=path
        ) from None
    check_depth(value, path, what)
    return value


def load_json(
    path: str | Path,
    *,
    what: str = "JSON file",
    limit: int | None = None,
    allow_nan: bool = False,
) -> Any:
    """Read and parse a JSON file (:func:`read_text`, then :func:`parse_json`)."""
    text = read_text(path, LIMITS["json"] if limit is None else limit, what=what)
    return parse_json(text, path, allow_nan=allow_nan)


# ---- TOML --------------------------------------------------------------------

_POSITION = re.compile(r"\(at line (\d+), column (\d+)\)")


def _line_of(text: str, pattern: str) -> int | None:
    match = re.search(pattern, text)
    return None if match is None else text.count("\n", 0, match.start()) + 1


def _check_ints(value: Any, path: str | Path | None) -> None:
    """Refuse integers of more than MAX_INT_DIGITS digits (hexadecimal ones too)."""
    stack = [value]
    bound = 10**MAX_INT_DIGITS
    while stack:
        item = stack.pop()
        if isinstance(item, dict):
            stack.extend(item.values())
        elif isinstance(item, list):
            stack.extend(item)
        elif isinstance(item, int) and not isinstance(item, bool) and abs(item) >= bound:
            raise InputError(
                f"invalid TOML: an integer of more than {MAX_INT_DIGITS} digits", path=path
            )


def parse_toml(text: str, path: str | Path | None = None) -> dict[str, Any]:
    """Parse TOML text within rsolc's limits (depth and integer size).

    Raises
    ------
    InputError
        Invalid TOML (line and column), an integer of more than
        :data:`MAX_INT_DIGITS` digits, nesting deeper than :data:`MAX_DEPTH`.
    """
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        message = str(exc)
        match = _POSITION.search(message)
        line = column = None
        if match:
            line, column = int(match.group(1)), int(match.group(2))
            message = message[: match.start()].strip()
        raise InputError(f"invalid TOML: {message}", path=path, line=line, column=column) from None
    except RecursionError:
        raise InputError(
            f"invalid TOML: nested more than {MAX_DEPTH} levels deep", path=path
        ) from None
    except ValueError:  # int(): more digits than Python converts
        raise InputError(
            f"invalid TOML: an integer of more than {MAX_INT_DIGITS} digits",
            path=path,
            line=_line_of(text, rf"\d[\d_]{{{MAX_INT_DIGITS},}}"),
        ) from None
    check_depth(doc, path, "TOML")
    _check_ints(doc, path)
    return doc


__all__ = [
    "LIMITS",
    "MAX_DEPTH",
    "MAX_INT_DIGITS",
    "check_depth",
    "decode_text",
    "load_json",
    "nesting_depth",
    "parse_json",
    "parse_toml",
    "printable",
    "read_bytes",
    "read_text",
    "regular_file",
]
