"""What every mesh check shares: the tally of counts against the caps, side
files (inside the mesh's folder, regular, within one budget) and bounded reads."""

from __future__ import annotations

import contextlib
import os
import stat
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path

from rsolc.errors import InputError
from rsolc.reading import LIMITS, printable
from rsolc.reflectance.mesh_files import limits


@dataclass
class MeshSummary:
    """What a mesh makes the loader read and build (upper bounds).

    Attributes
    ----------
    format : str
        ``"obj"``, ``"stl"``, ``"ply"``, ``"gltf"`` or ``"glb"``.
    faces, vertices, parts, materials, nodes : int
        As counted against :data:`MAX_FACES` etc.
    decoded_bytes : int
        glTF accessor data decoded (0 for other formats).
    bytes_read : int
        The mesh and its side files (and glTF image bytes), as budgeted.
    side_files : list of Path
        The files the mesh makes the loader open, in order.
    """

    format: str
    faces: int = 0
    vertices: int = 0
    parts: int = 0
    materials: int = 0
    nodes: int = 0
    decoded_bytes: int = 0
    bytes_read: int = 0
    side_files: list[Path] = field(default_factory=list)


def fmt_size(n: int) -> str:
    if n >= limits.MIB:
        return f"{n / limits.MIB:.4g} MiB"
    if n >= limits.KIB:
        return f"{n / limits.KIB:.4g} KiB"
    return f"{n} bytes"


class Tally:
    """The counts of one mesh, each refused (one line) once over its cap."""

    def __init__(self, mesh: Path, fmt: str, size: int) -> None:
        self.mesh = mesh
        self.summary = MeshSummary(fmt, bytes_read=size)
        self._read: dict[str, int] = {}  # side file -> bytes already read through it

    def error(self, message: str, *, line: int | None = None, key: str | None = None) -> InputError:
        return InputError(message, path=self.mesh, line=line, key=key)

    def _cap(
        self, value: int, cap: int, what: str, *, line: int | None, key: str | None, least: bool
    ) -> None:
        if value > cap:
            count = f"at least {value:,}" if least else f"{value:,}"
            raise self.error(f"the mesh has {count} {what}; the cap is {cap:,}", line=line, key=key)

    def faces(
        self, n: int, *, line: int | None = None, key: str | None = None, least: bool = False
    ) -> None:
        self.summary.faces = max(self.summary.faces, n)
        self._cap(n, limits.MAX_FACES, "faces", line=line, key=key, least=least)

    def vertices(
        self, n: int, *, line: int | None = None, key: str | None = None, least: bool = False
    ) -> None:
        self.summary.vertices = max(self.summary.vertices, n)
        self._cap(n, limits.MAX_VERTICES, "vertices", line=line, key=key, least=least)

    def parts(self, n: int, what: str, *, line: int | None = None, key: str | None = None) -> None:
        self.summary.parts = max(self.summary.parts, n)
        self._cap(n, limits.MAX_PARTS, what, line=line, key=key, least=False)

    def materials(self, n: int, *, line: int | None = None, key: str | None = None) -> None:
        self.summary.materials = max(self.summary.materials, n)
        self._cap(n, limits.MAX_MATERIALS, "materials", line=line, key=key, least=False)

    def nodes(self, n: int, what: str = "node instances", *, key: str | None = None) -> None:
        self.summary.nodes = max(self.summary.nodes, n)
        self._cap(n, limits.MAX_NODES, what, line=None, key=key, least=False)

    def decoded(self, n: int, *, key: str | None = None) -> None:
        self.summary.decoded_bytes = n
        if n > limits.MAX_DECODED_BYTES:
            raise self.error(
                f"the mesh's accessors decode to {fmt_size(n)} (every reference counted); "
                f"the cap is {fmt_size(limits.MAX_DECODED_BYTES)}",
                key=key,
            )

    def read(self, n: int, what: str, *, line: int | None = None, key: str | None = None) -> None:
        """Add ``n`` bytes that the mesh makes rsolc read to the budget."""
        total = self.summary.bytes_read + n
        if total > LIMITS["mesh"]:
            raise self.error(
                f"{what} brings what the mesh makes rsolc read to {fmt_size(total)}; the limit "
                f"is {fmt_size(LIMITS['mesh'])} for the mesh and its files together",
                line=line,
                key=key,
            )
        self.summary.bytes_read = total


# ------------------------------------------------------------------ side files


def show_path(path: str | Path) -> str:
    """A path for a one-line message (undecodable bytes and controls escaped)."""
    return printable(str(path).encode("utf-8", "backslashreplace").decode("utf-8"))


def mesh_folder(mesh: Path) -> Path:
    """The folder the loader reads side files from: the mesh path up to its
    last ``/`` (the working directory for a bare name)."""
    head = os.path.dirname(str(mesh))
    return Path(head) if head else Path(".")


def inside_folder(tally: Tally, name: str, what: str, *, line: int | None, key: str | None) -> Path:
    """``folder/name`` once it is known to stay inside the mesh's folder."""

    def refuse(message: str) -> InputError:
        return tally.error(f"{what} {name!r}: {message}", line=line, key=key)

    if not name:
        raise tally.error(f"{what}: an empty file name", line=line, key=key)
    if "\x00" in name:
        raise refuse("a NUL in the file name")
    if "\\" in name:
        raise refuse("a backslash in the file name (the loader reads it as a folder separator)")
    if name.startswith("/"):
        raise refuse("an absolute path (side files are read only from the mesh's folder)")
    folder = mesh_folder(tally.mesh)
    target = Path(os.path.join(str(folder), name))
    real_folder = os.path.realpath(folder)
    real = os.path.realpath(target)
    if os.path.commonpath([real_folder, real]) != real_folder:
        raise refuse(
            f"outside the mesh's folder {show_path(real_folder)} (it is {show_path(real)})"
        )
    return target


def side_file(
    tally: Tally,
    name: str,
    what: str,
    *,
    line: int | None = None,
    key: str | None = None,
    reads: int | None = None,
) -> tuple[Path, int]:
    """A file the mesh makes the loader open: inside the mesh's folder, a
    regular file within the size limit; ``reads`` bytes of it (the whole
    file by default) added to the budget. Returns (path, size)."""
    target = inside_folder(tally, name, what, line=line, key=key)

    def refuse(message: str) -> InputError:
        return tally.error(f"{what} {name!r}: {message} ({show_path(target)})", line=line, key=key)

    try:
        st = os.stat(target)
    except FileNotFoundError:
        raise refuse("not found") from None
    except OSError as exc:
        raise refuse(f"cannot read it: {exc.strerror}") from None
    if not stat.S_ISREG(st.st_mode):
        kind = limits.KINDS.get(stat.S_IFMT(st.st_mode), "not a regular file")
        raise refuse(f"{kind}, not a file")
    if st.st_size > LIMITS["mesh"]:
        raise refuse(f"too large: {fmt_size(st.st_size)} (the limit is {fmt_size(LIMITS['mesh'])})")
    tally.read(st.st_size if reads is None else reads, f"{what} {name!r}", line=line, key=key)
    if target not in tally.summary.side_files:
        tally.summary.side_files.append(target)
    return target, int(st.st_size)


def maybe_side_file(tally: Tally, name: str, what: str, *, key: str) -> None:
    """A file the mesh names but the loader never opens (a glTF image): the
    folder rule holds; if it exists, it must be a regular file."""
    target = inside_folder(tally, name, what, line=None, key=key)
    try:
        st = os.stat(target)
    except OSError:
        return
    if not stat.S_ISREG(st.st_mode):
        kind = limits.KINDS.get(stat.S_IFMT(st.st_mode), "not a regular file")
        raise tally.error(f"{what} {name!r}: {kind}, not a file ({show_path(target)})", key=key)


@contextlib.contextmanager
def opened(path: Path, what: str) -> Iterator[int]:
    """A descriptor of the regular file ``path`` (never blocks: O_NONBLOCK,
    fstat checked)."""
    flags = os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0) | getattr(os, "O_NOCTTY", 0)
    try:
        fd = os.open(path, flags)
    except OSError as exc:
        raise InputError(f"cannot read {what}: {exc.strerror}", path=path) from None
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise InputError(f"cannot read {what}: not a regular file", path=path)
        yield fd
    finally:
        os.close(fd)


def read_at(path: Path, offset: int, n: int, what: str = "mesh") -> bytes:
    """At most ``n`` bytes of ``path`` from ``offset``."""
    with opened(path, what) as fd:
        try:
            return os.pread(fd, n, offset)
        except OSError as exc:
            raise InputError(f"cannot read {what}: {exc.strerror}", path=path) from None
