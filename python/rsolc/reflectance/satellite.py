"""A satellite model: a facet mesh and the material table its faces name."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc import _core
from rsolc.errors import InputError
from rsolc.reading import LIMITS, printable, read_bytes, regular_file
from rsolc.reflectance.materials import MaterialTable, load_material_table


@dataclass(frozen=True)
class SatelliteModel:
    """Facets in the mesh (body) frame, SI units, and their materials.

    Attributes
    ----------
    normals : ndarray, shape (F, 3)
        Outward unit normals.
    areas : ndarray, shape (F,)
        Facet areas, m^2.
    centroids : ndarray, shape (F, 3)
        Facet centroids, m.
    material_index : ndarray of int32, shape (F,)
        Row of each facet's material in ``materials``.
    materials : MaterialTable
    dropped_faces : int
        Zero-area faces removed while loading.
    corners : ndarray, shape (F, 3, 3), optional
        Each facet's three vertices, m (where loaded from a file).
    """

    name: str
    normals: NDArray[np.float64]
    areas: NDArray[np.float64]
    centroids: NDArray[np.float64]
    material_index: NDArray[np.int32]
    materials: MaterialTable
    dropped_faces: int
    #: (F, 3, 3): each triangle's vertices, m (ray casting: self_shadowing).
    corners: NDArray[np.float64] | None = None

    @property
    def n_facets(self) -> int:
        """Number of facets."""
        return int(self.areas.shape[0])

    def reflect(
        self, sun: NDArray[np.float64], observer: NDArray[np.float64], threads: int = 0
    ) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """The light-curve kernel (Eq. 9, 12–14) for mesh-frame unit vectors
        of shape (N, 3) or (P, N, 3): intensity (m^2 sr^-1), the visible-
        illuminated area per material and the projected area."""
        return _core.reflected_intensity(
            self.normals,
            self.areas,
            self.material_index,
            self.materials.parameters(),
            sun,
            observer,
            threads,
        )

    def area_by_material(self) -> dict[str, float]:
        """Total facet area of each material, m^2."""
        sums = np.bincount(
            self.material_index, weights=self.areas, minlength=len(self.materials.names)
        )
        return {name: float(a) for name, a in zip(self.materials.names, sums, strict=True)}


def load_satellite(
    mesh: str | Path,
    materials: str | Path | MaterialTable,
    *,
    scale: float = 1.0,
    default_material: str | None = None,
) -> SatelliteModel:
    """Load a mesh (any format assimp reads) and match it to a material table.

    Parameters
    ----------
    mesh : str or Path
        OBJ (with ``usemtl``), STL, PLY, glTF, ...
    materials : str, Path or MaterialTable
        The material table, or its TOML file.
    scale : float
        File units to metres (0.001 for a mesh in millimetres).
    default_material : str, optional
        Material for faces without one (STL, PLY).

    Returns
    -------
    SatelliteModel
    """
    if not (isinstance(scale, (int, float)) and math.isfinite(scale) and scale > 0):
        raise InputError(f"the mesh scale must be a finite number > 0, got {scale!r}")
    table = materials if isinstance(materials, MaterialTable) else load_material_table(materials)
    path = Path(mesh)
    if not path.exists():
        raise InputError("mesh file not found", path=path)
    _check_mesh_file(path, scale)
    if default_material is not None:
        table.index(default_material)
    else:
        default_material = table.default_material
    try:
        raw = _core.load_mesh(
            str(path), list(table.names), scale, default_material or "", dict(table.aliases)
        )
    except (_core.MeshError, _core.InvalidArgument) as exc:
        # The engine's message starts with the path already.
        message = printable(str(exc).removeprefix(f"{path}: "))
        raise InputError(message, path=path) from None
    _check_facets(raw, path)
    return SatelliteModel(
        name=path.stem,
        normals=raw["normals"],
        areas=raw["areas"],
        centroids=raw["centroids"],
        material_index=raw["material_index"],
        materials=table,
        dropped_faces=int(raw["dropped_faces"]),
        corners=raw["corners"],
    )


#: Largest vertex coordinate accepted, metres (after the scale): far beyond
#: any spacecraft, small enough that areas and normals stay finite.
MAX_EXTENT_M = 1e4


def _check_mesh_file(path: Path, scale: float) -> None:
    """Before assimp opens it: a regular file within the size limit; for OBJ,
    the material libraries it names are regular files (a FIFO would hang the
    loader) and every vertex is finite and within MAX_EXTENT_M."""
    regular_file(path, what="mesh", limit=LIMITS["mesh"])
    if path.suffix.lower() == ".obj":
        _check_obj(path, scale)


def _check_obj(path: Path, scale: float) -> None:
    data = read_bytes(path, LIMITS["mesh"], what="mesh")
    if data.startswith((b"\xff\xfe", b"\xfe\xff")):
        raise InputError("not an OBJ text file: it is UTF-16; save it as UTF-8", path=path)
    nul = data.find(b"\x00")
    if nul >= 0:
        line = data.count(b"\n", 0, nul) + 1
        raise InputError("not an OBJ text file: it holds a NUL byte", path=path, line=line)
    # OBJ is ASCII; names and comments in another 8-bit encoding are harmless.
    for number, raw in enumerate(data.decode("latin-1").splitlines(), start=1):
        fields = raw.split()
        if not fields:
            continue
        if fields[0] == "v":
            _check_vertex(fields[1:4], scale, path, number)
        elif fields[0] == "mtllib":
            for name in fields[1:]:
                library = path.parent / name
                if library.exists():
                    _check_library(library, path, number)


def _check_library(library: Path, mesh: Path, line: int) -> None:
    try:
        regular_file(library, what="material library", limit=LIMITS["mesh"])
    except InputError as exc:
        raise InputError(f"mtllib {library}: {exc.message}", path=mesh, line=line) from None


def _check_vertex(fields: list[str], scale: float, path: Path, line: int) -> None:
    for text in fields:
        try:
            value = float(text)
        except ValueError:
            continue  # assimp's own error
        if not abs(value * scale) <= MAX_EXTENT_M:
            raise InputError(
                f"vertex coordinate {text} is not finite or beyond {MAX_EXTENT_M:g} m "
                f"(scale {scale:g})",
                path=path,
                line=line,
            )


def _check_facets(raw: dict[str, Any], path: Path) -> None:
    """What the engine computed is finite and within MAX_EXTENT_M (any format)."""
    for key in ("normals", "areas", "centroids"):
        values = np.asarray(raw[key], dtype=np.float64)
        if not np.all(np.isfinite(values)):
            raise InputError(f"the mesh's facet {key} are not finite", path=path)
    if np.any(np.abs(np.asarray(raw["centroids"])) > MAX_EXTENT_M):
        raise InputError(f"the mesh extends beyond {MAX_EXTENT_M:g} m", path=path)
