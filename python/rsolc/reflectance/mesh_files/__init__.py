"""Mesh files, checked before the engine's loader (assimp) opens them.

assimp trusts what a file declares: a 22-byte GLB declaring a 4 GB JSON
chunk costs 4 GB, a glTF buffer URI naming a FIFO hangs, a PLY face naming
vertex 100,000 of 3 crashes the process, an OBJ face token ``0001`` counts
as four corners. So every mesh is read here first, in bounded memory and
time, and refused with one line (an :class:`~rsolc.errors.InputError`)
unless what the loader will open and allocate is bounded
(docs/formats.md, "Meshes: what is read and the limits"):

* **formats:** ``.obj`` (+ ``.mtl``), ``.stl``, ``.ply``, ``.gltf`` (+ its
  buffers), ``.glb``, told by the suffix (assimp guesses among 40 formats
  otherwise);
* **side files** (OBJ ``mtllib``, glTF ``buffers[].uri``): a regular file
  inside the mesh's own folder (symlinks resolved; ``..``, absolute paths and
  backslashes refused), within the size limit, counted in one budget with
  the mesh (``LIMITS["mesh"]``); a missing one is one line naming it and the
  line or key that names it. glTF ``images[].uri`` (never opened by the
  loader) obey the same folder rule, and their bytes count;
* **declared sizes** are checked against the bytes that hold them (GLB
  chunks, glTF accessors/views/buffers, PLY element counts, binary STL
  facets) and the **counts** the loader turns into memory are capped:
  :data:`MAX_FACES`, :data:`MAX_VERTICES`, :data:`MAX_PARTS`,
  :data:`MAX_MATERIALS`, :data:`MAX_NODES`, :data:`MAX_DECODED_BYTES`.

The entry point is :func:`check_mesh_file`.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

from rsolc.errors import InputError
from rsolc.reading import LIMITS, regular_file
from rsolc.reflectance.mesh_files import limits
from rsolc.reflectance.mesh_files.common import MeshSummary, Tally, show_path
from rsolc.reflectance.mesh_files.gltf import check_glb, check_gltf
from rsolc.reflectance.mesh_files.limits import (
    GLTF_JSON_LIMIT,
    MAX_DECODED_BYTES,
    MAX_EXTENT_M,
    MAX_FACES,
    MAX_MATERIALS,
    MAX_NODES,
    MAX_PARTS,
    MAX_VERTICES,
    SUFFIXES,
)
from rsolc.reflectance.mesh_files.obj import check_obj
from rsolc.reflectance.mesh_files.ply import check_ply
from rsolc.reflectance.mesh_files.stl import check_stl

# ------------------------------------------------------------------ entry point


def check_mesh_file(path: str | Path, scale: float = 1.0) -> MeshSummary:
    """Check a mesh file (and every file it makes the loader open) before the
    loader opens it.

    Parameters
    ----------
    path : str or Path
        The mesh, as it will be handed to the loader.
    scale : float
        File units to metres (OBJ vertex coordinates are checked against
        :data:`MAX_EXTENT_M` after it).

    Returns
    -------
    MeshSummary

    Raises
    ------
    InputError
        One line: an unsupported format, a side file that is missing, not a
        regular file, too large or outside the mesh's folder, a declared size
        the file does not hold, or a count over its cap.
    """
    mesh = Path(path)
    size = regular_file(mesh, what="mesh", limit=LIMITS["mesh"])
    suffix = mesh.suffix.lower()
    if suffix not in limits.SUFFIXES:
        raise InputError(
            f"unsupported mesh format {suffix or '(no suffix)'!r}: rsolc reads "
            + ", ".join(limits.SUFFIXES),
            path=mesh,
        )
    if "\\" in mesh.name:
        raise InputError(
            "a backslash in the mesh's file name (the loader reads it as a folder separator)",
            path=mesh,
        )
    try:
        str(mesh).encode("utf-8")
    except UnicodeEncodeError:  # the loader takes a UTF-8 path
        raise InputError(
            "the mesh's path is not UTF-8 text: rename it", path=show_path(mesh)
        ) from None
    tally = Tally(mesh, suffix[1:], size)
    _CHECKS[suffix](tally, scale)
    return tally.summary


_CHECKS: dict[str, Callable[[Tally, float], None]] = {
    ".obj": check_obj,
    ".stl": check_stl,
    ".ply": check_ply,
    ".gltf": check_gltf,
    ".glb": check_glb,
}


__all__ = [
    "GLTF_JSON_LIMIT",
    "MAX_DECODED_BYTES",
    "MAX_EXTENT_M",
    "MAX_FACES",
    "MAX_MATERIALS",
    "MAX_NODES",
    "MAX_PARTS",
    "MAX_VERTICES",
    "SUFFIXES",
    "MeshSummary",
    "check_mesh_file",
]
