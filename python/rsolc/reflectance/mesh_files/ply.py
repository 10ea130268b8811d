"""PLY: the header, element counts against the bytes that hold them, lists
walked, indices in range."""

from __future__ import annotations

import re
import struct
from dataclasses import dataclass, field

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.reading import LIMITS, read_bytes
from rsolc.reflectance.mesh_files import limits
from rsolc.reflectance.mesh_files.common import (
    Tally,
    fmt_size,
)

# ------------------------------------------------------------------ PLY

_PLY_TYPES = {
    "char": "b",
    "int8": "b",
    "uchar": "B",
    "uint8": "B",
    "short": "h",
    "int16": "h",
    "ushort": "H",
    "uint16": "H",
    "int": "i",
    "int32": "i",
    "uint": "I",
    "uint32": "I",
    "float": "f",
    "float32": "f",
    "double": "d",
    "float64": "d",
}
_PLY_INTEGER = {"b", "B", "h", "H", "i", "I"}
_PLY_MAX_PROPERTIES = 64


@dataclass
class _Property:
    name: str
    code: str  # struct code of the value (of each list entry)
    count_code: str | None = None  # struct code of a list's count

    @property
    def size(self) -> int:
        return struct.calcsize(self.code)


@dataclass
class _Element:
    name: str
    count: int
    line: int
    properties: list[_Property] = field(default_factory=list)

    @property
    def lists(self) -> list[_Property]:
        return [p for p in self.properties if p.count_code is not None]

    @property
    def fixed_size(self) -> int:
        return sum(p.size for p in self.properties if p.count_code is None)


@dataclass
class _PlyHeader:
    binary: bool
    endian: str  # "<" or ">"
    elements: list[_Element]
    body: int  # offset of the first byte after end_header's line
    lines: int  # lines of the header


def _ply_header(data: bytes, tally: Tally) -> _PlyHeader:
    end = data.find(b"end_header", 0, limits.PLY_HEADER_LIMIT)
    cut = data.find(b"\n", end) if end >= 0 else -1
    if end < 0 or cut < 0:
        raise tally.error(
            f"not a PLY file: no end_header line in its first {fmt_size(limits.PLY_HEADER_LIMIT)}"
        )
    head = data[: cut + 1]
    bad = re.search(rb"[^\t\n\r\x20-\x7e]|\r(?!\n)", head)
    if bad:
        raise tally.error(
            "the PLY header holds a byte that is not ASCII text (or a lone carriage return)",
            line=head.count(b"\n", 0, bad.start()) + 1,
        )
    text = head.decode("ascii")
    rows = text.split("\n")[:-1]
    if not rows or rows[0].rstrip("\r") != "ply":
        raise tally.error("not a PLY file: its first line is not 'ply'", line=1)
    fmt = _words(rows[1]) if len(rows) > 1 else []
    formats = {"ascii": "<", "binary_little_endian": "<", "binary_big_endian": ">"}
    if len(fmt) != 3 or fmt[0] != "format" or fmt[1] not in formats or fmt[2] != "1.0":
        raise tally.error(
            "the second line must be 'format ascii 1.0' or 'format binary_little_endian 1.0' "
            "(or big endian)",
            line=2,
        )
    binary = fmt[1] != "ascii"
    if binary and "\r" in text:
        raise tally.error("a binary PLY's header must end its lines with \\n alone")
    elements = _ply_elements(rows, tally)
    return _PlyHeader(binary, formats[fmt[1]], elements, cut + 1, len(rows))


def _words(row: str) -> list[str]:
    """A header line's words, split as the loader splits them (spaces, tabs)."""
    return [w for w in re.split(r"[ \t]+", row.removesuffix("\r")) if w]


def _ply_elements(rows: list[str], tally: Tally) -> list[_Element]:
    elements: list[_Element] = []
    for number, row in enumerate(rows[2:], start=3):
        words = _words(row)
        if not words or words[0] in ("comment", "obj_info"):
            continue
        if words[0] == "end_header":
            return elements
        if words[0] == "element":
            elements.append(_ply_element(words, number, tally))
        elif words[0] == "property" and elements:
            elements[-1].properties.append(_ply_property(words, number, tally))
            if len(elements[-1].properties) > _PLY_MAX_PROPERTIES:
                raise tally.error(
                    f"more than {_PLY_MAX_PROPERTIES} properties in one element", line=number
                )
        else:
            raise tally.error(f"not a PLY header line: {row[:60]!r}", line=number)
    raise tally.error("not a PLY file: no end_header line")


def _ply_element(words: list[str], line: int, tally: Tally) -> _Element:
    if len(words) != 3 or not (words[2].isascii() and words[2].isdigit()):
        raise tally.error(
            "an element line is 'element NAME COUNT' (COUNT a whole number)", line=line
        )
    name, count = words[1], int(words[2])
    if name == "tristrips":
        raise tally.error("PLY tristrips are not read: save the mesh with faces", line=line)
    return _Element(name, count, line)


def _ply_property(words: list[str], line: int, tally: Tally) -> _Property:
    if len(words) == 3 and words[1] in _PLY_TYPES:
        return _Property(words[2], _PLY_TYPES[words[1]])
    if (
        len(words) == 5
        and words[1] == "list"
        and _PLY_TYPES.get(words[2]) in _PLY_INTEGER
        and words[3] in _PLY_TYPES
    ):
        return _Property(words[4], _PLY_TYPES[words[3]], _PLY_TYPES[words[2]])
    raise tally.error(
        "a property line is 'property TYPE NAME' or 'property list COUNT_TYPE TYPE NAME' "
        "(TYPE char, uchar, short, ushort, int, uint, float or double)",
        line=line,
    )


def _ply_structure(header: _PlyHeader, tally: Tally) -> tuple[_Element, _Element | None]:
    """One vertex element with x, y, z; at most one face element, whose
    vertex_indices list is the only index list; the counts capped."""
    by_name: dict[str, _Element] = {}
    others = 0
    for element in header.elements:
        if element.name in by_name and element.name in ("vertex", "face"):
            raise tally.error(f"a second '{element.name}' element", line=element.line)
        by_name[element.name] = element
        if element.name not in ("vertex", "face"):
            others += element.count * max(len(element.properties), 1)
            if others > limits.MAX_PLY_OTHER_VALUES:
                raise tally.error(
                    f"elements other than vertex and face hold {others:,} values; the cap is "
                    f"{limits.MAX_PLY_OTHER_VALUES:,}",
                    line=element.line,
                )
        if element.name == "material":
            tally.materials(element.count, line=element.line)
    vertex = by_name.get("vertex")
    names = {p.name for p in vertex.properties if p.count_code is None} if vertex else set()
    if vertex is None or not {"x", "y", "z"} <= names:
        raise tally.error("a PLY mesh needs a 'vertex' element with x, y and z properties")
    tally.vertices(vertex.count, line=vertex.line)
    face = by_name.get("face")
    if face is not None:
        indices = [p for p in face.lists if p.name in ("vertex_indices", "vertex_index")]
        if len(indices) != 1 or indices[0].code not in _PLY_INTEGER:
            raise tally.error(
                "the 'face' element needs one integer list property 'vertex_indices'",
                line=face.line,
            )
        tally.faces(face.count, line=face.line)  # at least one face each
    return vertex, face


def check_ply(tally: Tally, scale: float) -> None:
    """Header, then every element's declared count against the bytes (binary)
    or lines (ASCII) that follow, every list's length against its line or
    the bytes left, and every face's vertex indices against the vertex count
    (the loader does not check them: an index past the end crashes it)."""
    data = read_bytes(tally.mesh, LIMITS["mesh"], what="mesh")
    header = _ply_header(data, tally)
    vertex, _face = _ply_structure(header, tally)
    walk = _PlyBinary(data, header, tally) if header.binary else _PlyAscii(data, header, tally)
    faces = walk.run(vertex.count)
    tally.faces(faces)
    tally.parts(1, "meshes")


class _PlyBinary:
    """Walks a binary PLY body element by element, never past its end."""

    def __init__(self, data: bytes, header: _PlyHeader, tally: Tally) -> None:
        self.data, self.header, self.tally = data, header, tally
        self.offset = header.body
        self.e = header.endian

    def refuse(self, element: _Element, message: str) -> InputError:
        return self.tally.error(f"element {element.name}: {message}", line=element.line)

    def run(self, n_vertices: int) -> int:
        faces = 0
        for element in self.header.elements:
            face = n_vertices if element.name == "face" else None
            if not element.lists:
                size = element.count * element.fixed_size
                if self.offset + size > len(self.data):
                    raise self.refuse(
                        element,
                        f"{element.count:,} x {element.fixed_size} bytes declared, "
                        f"{len(self.data) - self.offset:,} bytes left in the file",
                    )
                self.offset += size
                continue
            uniform = self._uniform(element, face) if len(element.lists) == 1 else None
            faces += self._walk(element, face) if uniform is None else uniform
        return faces

    def _uniform(self, element: _Element, n_vertices: int | None) -> int | None:
        """Faces of a one-list element whose every list is as long as the
        first one's (checked at once); None when they are not."""
        (lst,) = element.lists
        at = element.properties.index(lst)
        pre = sum(p.size for p in element.properties[:at])
        post = sum(p.size for p in element.properties[at + 1 :])
        assert lst.count_code is not None
        csize = struct.calcsize(lst.count_code)
        if element.count == 0 or self.offset + pre + csize > len(self.data):
            return None
        (n,) = struct.unpack_from(self.e + lst.count_code, self.data, self.offset + pre)
        stride = pre + csize + n * lst.size + post
        if n < 0 or self.offset + element.count * stride > len(self.data):
            return None
        counts = np.ndarray(
            (element.count,),
            dtype=np.dtype(self.e + lst.count_code),
            buffer=self.data,
            offset=self.offset + pre,
            strides=(stride,),
        )
        if not np.all(counts == n):
            return None
        faces = 0
        if n_vertices is not None and lst.name in ("vertex_indices", "vertex_index"):
            if n < 3:
                raise self.refuse(element, f"a face of {n} vertices (at least 3)")
            index = np.ndarray(
                (element.count, n),
                dtype=np.dtype(self.e + lst.code),
                buffer=self.data,
                offset=self.offset + pre + csize,
                strides=(stride, lst.size),
            )
            bad = np.flatnonzero(((index < 0) | (index >= n_vertices)).any(axis=1))
            if bad.size:
                raise self.refuse(
                    element, f"face {int(bad[0]):,} names a vertex outside 0..{n_vertices - 1}"
                )
            faces = element.count * (n - 2)
        self.offset += element.count * stride
        return faces

    def _walk(self, element: _Element, n_vertices: int | None) -> int:
        """Instance by instance (lists of different lengths)."""
        faces = 0
        steps = [
            (p, n_vertices is not None and p.name in ("vertex_indices", "vertex_index"))
            for p in element.properties
        ]
        for k in range(element.count):
            for prop, index in steps:
                if prop.count_code is None:
                    self.offset += prop.size
                    continue
                n = self._list_length(element, k, prop)
                if index:
                    faces += self._face(element, k, n, prop.code, n_vertices or 0)
                self.offset += n * prop.size
            if self.offset > len(self.data):
                raise self.refuse(element, f"instance {k:,} runs past the end of the file")
            if faces > limits.MAX_FACES:
                self.tally.faces(faces, line=element.line, least=True)
        return faces

    def _list_length(self, element: _Element, k: int, prop: _Property) -> int:
        assert prop.count_code is not None
        csize = struct.calcsize(prop.count_code)
        if self.offset + csize > len(self.data):
            raise self.refuse(element, f"instance {k:,} runs past the end of the file")
        (n,) = struct.unpack_from(self.e + prop.count_code, self.data, self.offset)
        self.offset += csize
        if n < 0 or self.offset + n * prop.size > len(self.data):
            raise self.refuse(
                element, f"instance {k:,} lists {n:,} values past the end of the file"
            )
        return int(n)

    def _face(self, element: _Element, k: int, n: int, code: str, n_vertices: int) -> int:
        if n < 3:
            raise self.refuse(element, f"face {k:,} has {n} vertices (at least 3)")
        values = struct.unpack_from(f"{self.e}{n}{code}", self.data, self.offset)
        if min(values) < 0 or max(values) >= n_vertices:
            raise self.refuse(element, f"face {k:,} names a vertex outside 0..{n_vertices - 1}")
        return n - 2


class _PlyAscii:
    """Checks an ASCII PLY body: one line per element instance (blank lines
    refused: the loader skips some of them and would read the next element's
    lines), each list no longer than its line."""

    def __init__(self, data: bytes, header: _PlyHeader, tally: Tally) -> None:
        self.data, self.header, self.tally = data, header, tally

    def run(self, n_vertices: int) -> int:
        body = self.header.body
        for byte, name in ((0, "a NUL byte"), (12, "a form feed"), (11, "a vertical tab")):
            at = self.data.find(bytes([byte]), body)
            if at >= 0:  # the loader ends a line at NUL and form feed, not at \v
                raise self.tally.error(
                    f"not an ASCII PLY: it holds {name}", line=self.data.count(b"\n", 0, at) + 1
                )
        lone = re.compile(rb"\r(?!\n)").search(self.data, body)
        if lone:
            raise self.tally.error(
                "a carriage return that ends no line",
                line=self.data.count(b"\n", 0, lone.start()) + 1,
            )
        need = sum(e.count for e in self.header.elements)
        starts, ends = self._lines(need)
        arr = np.frombuffer(self.data, dtype=np.uint8)
        ends = ends - ((ends > starts) & (arr[np.maximum(ends - 1, 0)] == 13))
        blank = np.flatnonzero(ends == starts)
        if blank.size:
            raise self.tally.error(
                "a blank line among the elements (each element is one line)",
                line=self.header.lines + 1 + int(blank[0]),
            )
        first, faces = 0, 0
        for element in self.header.elements:
            if element.lists:
                rows = slice(first, first + element.count)
                face = n_vertices if element.name == "face" else None
                fast = self._fast(element, starts[rows], ends[rows], face)
                if fast is None:  # line by line, for the exact message
                    fast = self._element(element, starts[rows], ends[rows], first, face)
                faces += fast
            first += element.count
        return faces

    def _fast(
        self,
        element: _Element,
        starts: NDArray[np.int64],
        ends: NDArray[np.int64],
        n_vertices: int | None,
    ) -> int | None:
        """Faces of an element that is one list of plain whole numbers, every
        line exactly its count and its entries, checked in batches of lines at
        once; None where any line is otherwise (the line-by-line walk decides)."""
        if len(element.properties) != 1 or not len(starts):
            return None
        faces = 0
        for k in range(0, len(starts), 1 << 19):
            a, b = int(starts[k]), int(ends[min(k + (1 << 19), len(starts)) - 1])
            got = self._batch(self.data[a:b], starts[k : k + (1 << 19)] - a, n_vertices)
            if got is None:
                return None
            faces += got
        return faces

    @staticmethod
    def _batch(seg: bytes, rel: NDArray[np.int64], n_vertices: int | None) -> int | None:
        arr = np.frombuffer(seg, dtype=np.uint8)
        digit = (arr >= ord("0")) & (arr <= ord("9"))
        if not np.all(digit | (arr == 32) | (arr == 9) | (arr == 13) | (arr == 10)):
            return None
        seen = np.concatenate(([0], np.cumsum(digit, dtype=np.int32)))
        if arr.size > 10 and np.any(seen[11:] - seen[:-11] == 11):
            return None  # a number of more than 10 digits
        token = digit & np.concatenate(([True], ~digit[:-1]))
        per_line = np.add.reduceat(token.astype(np.int32), rel).astype(np.int64)
        values = np.fromstring(seg.decode("ascii"), dtype=np.int64, sep=" ")
        if values.size != int(per_line.sum()) or not per_line.all():
            return None
        heads = np.cumsum(per_line) - per_line
        n = values[heads]
        if not np.all(per_line == n + 1):
            return None
        if n_vertices is None:
            return 0
        entries = np.ones(values.size, dtype=bool)
        entries[heads] = False
        if np.any(n < 3) or (entries.any() and int(values[entries].max()) >= n_vertices):
            return None
        return int((n - 2).sum())

    def _lines(self, need: int) -> tuple[NDArray[np.int64], NDArray[np.int64]]:
        """Start and end offsets of the first ``need`` lines of the body."""
        data, start = self.data, self.header.body
        found: list[NDArray[np.int64]] = []
        have, at = 0, start
        while have < need and at < len(data):
            stop = min(at + 16 * limits.MIB, len(data))
            nl = np.flatnonzero(np.frombuffer(data, np.uint8, stop - at, at) == 10) + at
            found.append(nl[: need - have].astype(np.int64))
            have += found[-1].size
            at = stop
        ends = np.concatenate(found) if found else np.zeros(0, np.int64)
        if ends.size < need and (not ends.size or ends[-1] + 1 < len(data)):
            ends = np.append(ends, len(data))  # a last line without its line end
        if ends.size < need:
            raise self.tally.error(
                f"the header declares {need:,} element lines; the file holds {ends.size:,}"
            )
        starts = np.concatenate(([start], ends[:-1] + 1)).astype(np.int64)
        return starts, ends

    def _element(
        self,
        element: _Element,
        starts: NDArray[np.int64],
        ends: NDArray[np.int64],
        first: int,
        n_vertices: int | None,
    ) -> int:
        faces = 0
        for k in range(len(starts)):
            words = self.data[int(starts[k]) : int(ends[k])].replace(b"\t", b" ").split(b" ")
            words = [w for w in words if w]
            line = self.header.lines + 1 + first + k
            faces += self._instance(element, words, line, n_vertices)
            if faces > limits.MAX_FACES:
                self.tally.faces(faces, line=line, least=True)
        return faces

    def _instance(
        self, element: _Element, words: list[bytes], line: int, n_vertices: int | None
    ) -> int:
        at, faces = 0, 0
        for p in element.properties:
            if p.count_code is None:
                at += 1
                continue
            if at >= len(words):
                break  # the loader takes defaults
            n = self._whole(words[at], p.count_code, line)
            listed = words[at + 1 : at + 1 + n]
            if n > len(listed):
                raise self.tally.error(
                    f"a list of {n:,} values on a line holding {len(listed):,} after it", line=line
                )
            if n_vertices is not None and p.name in ("vertex_indices", "vertex_index"):
                faces += self._face(listed, p.code, n_vertices, line)
            at += 1 + n
        return faces

    def _whole(self, word: bytes, code: str, line: int) -> int:
        text = word.removeprefix(b"-") if code in ("b", "h", "i") else word
        if not (text.isdigit() and len(text) <= 10):
            raise self.tally.error(
                f"{word[:20].decode('latin-1')!r} is not a whole number", line=line
            )
        value = int(word)
        if value < 0:
            raise self.tally.error(f"a negative list length or index {value}", line=line)
        return value

    def _face(self, words: list[bytes], code: str, n_vertices: int, line: int) -> int:
        if len(words) < 3:
            raise self.tally.error(f"a face of {len(words)} vertices (at least 3)", line=line)
        for word in words:
            if self._whole(word, code, line) >= n_vertices:
                raise self.tally.error(
                    f"face vertex {word.decode('latin-1')} is outside 0..{n_vertices - 1}",
                    line=line,
                )
        return len(words) - 2
