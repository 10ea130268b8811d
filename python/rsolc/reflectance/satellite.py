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
from rsolc.reading import printable
from rsolc.reflectance.materials import MaterialTable, load_material_table
from rsolc.reflectance.mesh_files import MAX_EXTENT_M, check_mesh_file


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
    """Load a mesh and match it to a material table.

    The file, and every file it makes the loader open, is checked first
    (:func:`rsolc.reflectance.mesh_files.check_mesh_file`: side files inside
    the mesh's folder, declared sizes against the bytes that hold them,
    faces, vertices, parts and materials capped).

    Parameters
    ----------
    mesh : str or Path
        ``.obj`` (with ``usemtl`` and its ``.mtl``), ``.stl``, ``.ply``,
        ``.gltf`` (with its buffers) or ``.glb``.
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
    check_mesh_file(path, scale)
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
    except UnicodeDecodeError:  # the engine's message quotes bytes that are not UTF-8
        raise InputError(
            "cannot read mesh: the loader's error quotes a name that is not UTF-8 text",
            path=path,
        ) from None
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


def _check_facets(raw: dict[str, Any], path: Path) -> None:
    """What the engine computed is finite and within MAX_EXTENT_M (any format)."""
    for key in ("normals", "areas", "centroids"):
        values = np.asarray(raw[key], dtype=np.float64)
        if not np.all(np.isfinite(values)):
            raise InputError(f"the mesh's facet {key} are not finite", path=path)
    if np.any(np.abs(np.asarray(raw["centroids"])) > MAX_EXTENT_M):
        raise InputError(f"the mesh extends beyond {MAX_EXTENT_M:g} m", path=path)
