"""OBJ and its MTL libraries: text, faces and vertices counted, coordinates
bounded, libraries inside the mesh's folder."""

from __future__ import annotations

import os
import re
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from numpy.typing import NDArray

from rsolc.errors import InputError
from rsolc.reading import LIMITS, read_bytes
from rsolc.reflectance.mesh_files import limits
from rsolc.reflectance.mesh_files.common import (
    Tally,
    show_path,
    side_file,
)
from rsolc.reflectance.mesh_files.text import (
    OBJ_ACTIVE,
    VERTEX_BYTES,
    WS,
    Lines,
    chunks,
    text_encoding,
)

# ------------------------------------------------------------------ OBJ


@dataclass
class _ObjCounts:
    vertices: int = 0
    faces: int = 0
    parts: int = 0
    libraries: list[tuple[int, bytes]] = field(default_factory=list)


def check_obj(tally: Tally, scale: float) -> None:
    """Count what the loader makes of an OBJ (vertex records, faces after
    splitting polygons, parts), check each vertex coordinate, and check the
    material libraries it names (and the materials they define)."""
    data = read_bytes(tally.mesh, LIMITS["mesh"], what="mesh")
    text_encoding(data, tally, "OBJ")
    _obj_bom(data, tally)
    _obj_prepass(data, tally)
    counts = _ObjCounts()
    for lines in chunks(data, tally):
        _obj_chunk(lines, counts, tally, scale)
    tally.vertices(counts.vertices)
    tally.faces(counts.faces)
    tally.parts(counts.parts, "parts (o, g, usemtl and mtllib lines)")
    seen: dict[Path, int] = {}
    for line, raw in counts.libraries:
        _obj_library(tally, raw, line, seen)


def _obj_bom(data: bytes, tally: Tally) -> None:
    """A UTF-8 byte-order mark makes the loader skip the first line (it reads
    the mark as the line's keyword): harmless before a comment or a blank
    line, refused before anything the loader reads."""
    if data.startswith(b"\xef\xbb\xbf") and len(data) > 3 and data[3] in b"vflpogsum":
        raise tally.error("starts with a UTF-8 byte-order mark: save it without", line=1)


def _starts(data: bytes, prefix: bytes) -> int:
    """Lines of ``data`` that start with ``prefix``."""
    return data.count(b"\n" + prefix) + (1 if data.startswith(prefix) else 0)


def _obj_prepass(data: bytes, tally: Tally) -> None:
    """Exact line counts, cheap: a file with too many face or vertex lines is
    refused (naming the count) before it is scanned."""
    if _starts(data, b"f") > limits.MAX_FACES:
        tally.faces(sum(_starts(data, p) for p in (b"f", b"l", b"p")))
    if _starts(data, b"v") > limits.MAX_VERTICES:
        vertices = sum(_starts(data, p) for p in (b"v ", b"v\t", b"vt", b"vn"))
        if vertices > limits.MAX_VERTICES:
            tally.vertices(vertices)


def _obj_chunk(lines: Lines, counts: _ObjCounts, tally: Tally, scale: float) -> None:
    first, second = lines.byte(0), lines.byte(1)
    _obj_backslashes(lines, first, tally)
    is_v = (first == ord("v")) & ((second == 32) | (second == 9))
    counts.vertices += int(np.count_nonzero(is_v))
    counts.vertices += int(
        np.count_nonzero((first == ord("v")) & ((second == ord("t")) | (second == ord("n"))))
    )
    if counts.vertices > limits.MAX_VERTICES:
        tally.vertices(counts.vertices, least=True)
    if is_v.any():
        _obj_vertices(lines, is_v, tally, scale)
    is_face = (first == ord("f")) | (first == ord("l")) | (first == ord("p"))
    if is_face.any():
        counts.faces += _obj_faces(lines, is_face, first, tally)
        if counts.faces > limits.MAX_FACES:
            tally.faces(counts.faces, least=True)
    libraries, usemtl = lines.word(b"mtllib", first), lines.word(b"usemtl", first)
    parts = (first == ord("o")) | (first == ord("g")) | usemtl | libraries
    counts.parts += int(np.count_nonzero(parts))
    if counts.parts > limits.MAX_PARTS:
        tally.parts(counts.parts, "parts (o, g, usemtl and mtllib lines)")
    for i in np.flatnonzero(usemtl):
        try:
            lines.text(int(i)).decode("utf-8")
        except UnicodeDecodeError:  # it can match no table name; the engine's message neither
            raise tally.error(
                "a material name that is not UTF-8 text", line=lines.first_line + int(i)
            ) from None
    for i in np.flatnonzero(libraries):
        counts.libraries.append((lines.first_line + int(i), lines.text(int(i))))


def _obj_backslashes(lines: Lines, first: NDArray[np.uint8], tally: Tally) -> None:
    """The loader joins a line holding a backslash with the next one (any
    backslash, not only a last one): refused in the lines it reads."""
    at = np.flatnonzero(lines.arr == 92)
    if not at.size:
        return
    line = np.searchsorted(lines.starts, at, side="right") - 1
    bad = line[OBJ_ACTIVE[first[line]]]
    if bad.size:
        raise tally.error(
            "a backslash, which the loader reads as a line continuation: join the line "
            "and remove it",
            line=lines.first_line + int(bad[0]),
        )


def _vertex_problem(fields: list[bytes], scale: float) -> str | None:
    for raw in fields:
        try:
            value = float(raw)
        except ValueError:
            continue  # the loader's own error
        if not abs(value * scale) <= limits.MAX_EXTENT_M:
            return (
                f"vertex coordinate {raw.decode('latin-1')} is not finite or beyond "
                f"{limits.MAX_EXTENT_M:g} m (scale {scale:g})"
            )
    return None


def _obj_vertices_slow(lines: Lines, rows: NDArray[np.intp], tally: Tally, scale: float) -> None:
    for i in rows:
        problem = _vertex_problem(lines.text(int(i)).split()[1:4], scale)
        if problem:
            raise tally.error(problem, line=lines.first_line + int(i))


def _obj_vertices(lines: Lines, is_v: NDArray[np.bool_], tally: Tally, scale: float) -> None:
    """Each ``v`` line's first three numbers, times ``scale``, finite and
    within limits.MAX_EXTENT_M (parsed at once; line by line where a line holds
    anything but plain numbers)."""
    rows = np.flatnonzero(is_v)
    buf, starts = lines.gather(is_v)
    buf[starts] = 32  # the keyword
    if not VERTEX_BYTES[buf].all():
        _obj_vertices_slow(lines, rows, tally, scale)
        return
    try:
        values = np.fromstring(buf.tobytes().decode("ascii"), dtype=np.float64, sep=" ")
    except ValueError:  # a malformed number: line by line
        _obj_vertices_slow(lines, rows, tally, scale)
        return
    ws = WS[buf]
    token = ~ws & np.concatenate(([True], ws[:-1]))
    per_line = np.add.reduceat(token.astype(np.int64), starts)
    if int(per_line.sum()) != values.size:
        _obj_vertices_slow(lines, rows, tally, scale)
        return
    first = np.cumsum(per_line) - per_line
    three = per_line >= 3
    xyz = values[first[three][:, None] + np.arange(3)]
    bad = ~np.all(np.abs(xyz * scale) <= limits.MAX_EXTENT_M, axis=1)
    if bad.any():
        _obj_vertices_slow(lines, rows[three][bad][:1], tally, scale)


#: An OBJ face word the loader reads as exactly one corner.
_FACE_WORD = re.compile(rb"(?:-?[1-9][0-9]{0,8})?(?:/(?:-?[1-9][0-9]{0,8})?)*")


def _face_error(lines: Lines, i: int, tally: Tally) -> InputError:
    """The one-line error for a face line the fast scan flagged."""
    for word in lines.text(i).split()[1:]:
        if not _FACE_WORD.fullmatch(word):
            shown = word[:40].decode("latin-1")
            return tally.error(
                f"not a face corner: {shown!r} (a vertex index from 1, or from -1 back, "
                "without leading zeros or '+', at most 9 digits; /texture/normal after it)",
                line=lines.first_line + i,
            )
    return tally.error("not a face line the loader reads", line=lines.first_line + i)


def _obj_faces(
    lines: Lines, is_face: NDArray[np.bool_], first: NDArray[np.uint8], tally: Tally
) -> int:
    """Faces the loader makes of the ``f``/``l``/``p`` lines: a corner per word
    (the loader's ``atoi`` steps make ``0001`` four corners, so words must be
    plain indices), an ``f`` of n corners n - 2 triangles."""
    rows = np.flatnonzero(is_face)
    buf, starts = lines.gather(is_face)
    ws = (buf == 32) | (buf == 9) | (buf == 10) | (buf == 13)
    # The keyword (its first word) is not a corner.
    spaces = np.append(np.flatnonzero(ws), buf.size)  # a last line may have none
    stops = spaces[np.searchsorted(spaces, starts)]
    edge = np.zeros(buf.size + 1, dtype=np.int32)
    edge[starts] += 1
    edge[stops] -= 1
    keyword = np.cumsum(edge[:-1]) > 0
    buf[keyword] = 32
    ws |= keyword
    digit = (buf >= ord("0")) & (buf <= ord("9"))
    after_digit = np.concatenate(([False], digit[:-1]))
    before_digit = np.concatenate((digit[1:], [False]))
    minus = buf == ord("-")
    bad = ~(digit | ws | minus | (buf == ord("/")))
    bad |= (buf == ord("0")) & ~after_digit  # a leading zero (or index 0)
    bad |= minus & (after_digit | ~before_digit)
    seen = np.concatenate(([0], np.cumsum(digit, dtype=np.int32)))
    bad[: max(buf.size - 9, 0)] |= (seen[10:] - seen[:-10]) == 10  # 10 digits in a row
    if bad.any():
        at = int(np.flatnonzero(bad)[0])
        raise _face_error(lines, int(rows[np.searchsorted(starts, at, side="right") - 1]), tally)
    corner = ~ws & np.concatenate(([True], ws[:-1])) & (buf != ord("/"))
    corners = np.add.reduceat(corner.astype(np.int32), starts).astype(np.int64)
    triangles = np.where(corners >= 3, corners - 2, np.minimum(corners, 1))
    is_f = first[rows] == ord("f")
    return int(np.where(is_f, triangles, corners).sum())


def _obj_library(tally: Tally, raw: bytes, line: int, seen: dict[Path, int]) -> None:
    """An ``mtllib`` line: the loader opens the rest of the line (spaces
    included) in the mesh's folder, and reads the whole file."""
    name = raw.removesuffix(b"\r")[len(b"mtllib") :].lstrip(b" \t")
    if not name:
        return  # the loader skips it
    text = os.fsdecode(name)
    path, _ = side_file(tally, text, "material library (mtllib)", line=line)
    if path in seen:
        return
    data = read_bytes(path, LIMITS["mesh"], what="material library")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise tally.error(
            f"material library {text!r}: UTF-16; save it as UTF-8 ({show_path(path)})", line=line
        )
    if b"\x00" in data:
        raise tally.error(
            f"material library {text!r}: holds a NUL byte ({show_path(path)})", line=line
        )
    # The loader strips a UTF-8 byte-order mark from a library itself.
    seen[path] = data.count(b"newmtl")  # an upper bound on its materials
    tally.materials(sum(seen.values()), line=line)
