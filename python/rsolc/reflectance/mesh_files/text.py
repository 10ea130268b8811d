"""Line-oriented text of OBJ, MTL, ASCII PLY and ASCII STL, scanned in bounded chunks."""

from __future__ import annotations

import re
from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from rsolc.reflectance.mesh_files import limits
from rsolc.reflectance.mesh_files.common import (
    Tally,
    fmt_size,
)

# ------------------------------------------------------------------ text lines

WS = np.zeros(256, dtype=bool)
WS[[9, 10, 13, 32]] = True
DIGIT = np.zeros(256, dtype=bool)
DIGIT[48:58] = True
#: Bytes of an OBJ vertex line the fast scan parses (others: the slow scan).
VERTEX_BYTES = WS | DIGIT
VERTEX_BYTES[[ord(c) for c in ".eE+-"]] = True
#: Bytes an OBJ face line may hold after its keyword.
FACE_BYTES = WS | DIGIT
FACE_BYTES[[ord("/"), ord("-")]] = True
#: The first bytes of OBJ lines the loader acts on.
OBJ_ACTIVE = np.zeros(256, dtype=bool)
OBJ_ACTIVE[list(b"vflpogsum")] = True


@dataclass
class Lines:
    """The lines of one chunk of text: ``arr[starts[i]:ends[i]]`` (no
    ``\\n``), numbered from ``first_line``."""

    arr: NDArray[np.uint8]
    starts: NDArray[np.int64]
    ends: NDArray[np.int64]
    first_line: int

    @property
    def lengths(self) -> NDArray[np.int64]:
        return self.ends - self.starts

    def byte(self, offset: int) -> NDArray[np.uint8]:
        """The byte ``offset`` into each line (0 past its end)."""
        n = len(self.arr)
        at = np.minimum(self.starts + offset, max(n - 1, 0))
        got = self.arr[at] if n else np.zeros(len(self.starts), np.uint8)
        return np.where(self.lengths > offset, got, 0).astype(np.uint8)

    def word(self, word: bytes, first: NDArray[np.uint8]) -> NDArray[np.bool_]:
        """Lines whose first word is ``word`` (``first``: each line's first byte)."""
        mask = np.zeros(len(self.starts), dtype=bool)
        candidates = np.flatnonzero(first == word[0])
        if not candidates.size:
            return mask
        starts, lengths = self.starts[candidates], self.lengths[candidates]
        last = len(self.arr) - 1
        ok = lengths >= len(word)
        for k, ch in enumerate(word[1:], start=1):
            ok &= self.arr[np.minimum(starts + k, last)] == ch
        after = self.arr[np.minimum(starts + len(word), last)]
        ok &= (lengths == len(word)) | WS[after]
        mask[candidates[ok]] = True
        return mask

    def text(self, i: int) -> bytes:
        return bytes(self.arr[self.starts[i] : self.ends[i]])

    def gather(self, mask: NDArray[np.bool_]) -> tuple[NDArray[np.uint8], NDArray[np.int64]]:
        """A copy of the masked lines' bytes (each with its line end) and
        where each starts in it."""
        seg = np.diff(np.append(self.starts, len(self.arr)))
        picked = np.repeat(mask, seg)
        starts = np.cumsum(seg[mask]) - seg[mask]
        return self.arr[picked].copy(), starts.astype(np.int64)


def chunks(data: bytes, tally: Tally, start: int = 0) -> Iterator[Lines]:
    """``data[start:]`` as chunks of whole lines; a line longer than
    limits.MAX_LINE_BYTES is refused."""
    line = 1 + data.count(b"\n", 0, start)
    n = len(data)
    while start < n:
        cut = data.find(b"\n", min(start + limits.CHUNK, n) - 1)
        end = n if cut < 0 else cut + 1
        if end - start > limits.CHUNK + limits.MAX_LINE_BYTES:
            longest = long_line(data, start, end)
            raise tally.error(
                f"a line longer than {fmt_size(limits.MAX_LINE_BYTES)}", line=line + longest
            )
        arr = np.frombuffer(data, dtype=np.uint8, count=end - start, offset=start)
        nl = np.flatnonzero(arr == 10)
        starts = np.concatenate(([0], nl + 1)).astype(np.int64)
        ends = np.concatenate((nl, [len(arr)])).astype(np.int64)
        if starts[-1] == len(arr):  # the chunk ends with a line end
            starts, ends = starts[:-1], ends[:-1]
        lines = Lines(arr, starts, ends, line)
        long = np.flatnonzero(lines.lengths > limits.MAX_LINE_BYTES)
        if long.size:
            raise tally.error(
                f"a line longer than {fmt_size(limits.MAX_LINE_BYTES)}", line=line + int(long[0])
            )
        yield lines
        line += len(nl)
        start = end


def long_line(data: bytes, start: int, end: int) -> int:
    """Index (from ``start``) of the first line of ``data[start:end]`` over
    MAX_LINE_BYTES."""
    k, at = 0, start
    while at < end:
        cut = data.find(b"\n", at, end)
        stop = end if cut < 0 else cut
        if stop - at > limits.MAX_LINE_BYTES:
            return k
        k, at = k + 1, stop + 1
    return k


def text_encoding(data: bytes, tally: Tally, what: str) -> None:
    """NUL, UTF-16, form feeds and lone carriage returns refused: the loader
    ends a line at each of ``\\0 \\r \\n \\f``, rsolc's scan at ``\\n``."""
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise tally.error(f"not an {what} text file: it is UTF-16; save it as UTF-8")
    for byte, name in ((b"\x00", "a NUL byte"), (b"\x0c", "a form feed")):
        at = data.find(byte)
        if at >= 0:
            raise tally.error(
                f"not an {what} text file: it holds {name}", line=data.count(b"\n", 0, at) + 1
            )
    if data.find(b"\r") >= 0 and data.count(b"\r") != data.count(b"\r\n"):
        lone = re.search(rb"\r(?!\n)", data)
        raise tally.error(
            "a carriage return that ends no line (old Mac line ends): save it with \\n "
            "or \\r\\n line ends",
            line=data.count(b"\n", 0, lone.start()) + 1 if lone else None,
        )
