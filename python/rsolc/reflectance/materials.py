"""Beard–Maxwell materials and the material table (docs/physics.md §1)."""

from __future__ import annotations

from dataclasses import astuple, dataclass
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rsolc.config import Field, load_toml, validate_table
from rsolc.errors import InputError
from rsolc.reading import load_json

PARAMETER_NAMES: tuple[str, ...] = ("n", "k", "sigma", "psi", "omega", "B", "rho_d", "rho_v")

# Physical validity, not fit bounds: a fit may use narrower ones. The upper
# bounds lie far beyond any real surface (and the fit boxes); they keep the
# engine's arithmetic finite (docs/formats.md, "Limits on input files").
_FIELDS = (
    Field("n", minimum=0.0, limit=1e3, exclusive_minimum=True),
    Field("k", minimum=0.0, limit=1e3),
    Field("sigma", minimum=0.0, limit=1e3, exclusive_minimum=True),
    Field("psi", minimum=0.0, limit=1e3, exclusive_minimum=True, unit="rad"),
    Field("omega", minimum=0.0, limit=1e3, exclusive_minimum=True, unit="rad"),
    Field("B", minimum=0.0, limit=1e6),
    Field("rho_d", minimum=0.0, limit=1e3, unit="sr^-1"),
    Field("rho_v", minimum=0.0, limit=1e3, unit="sr^-1"),
)


@dataclass(frozen=True)
class BeardMaxwell:
    """The eight Beard–Maxwell parameters of one material (paper Eq. 7)."""

    n: float
    k: float
    sigma: float
    psi: float
    omega: float
    B: float
    rho_d: float
    rho_v: float

    def to_array(self) -> NDArray[np.float64]:
        """The parameters in the engine's order, shape (8,)."""
        return np.array(astuple(self), dtype=np.float64)

    @classmethod
    def from_mapping(
        cls, data: dict[str, Any], where: str, path: str | Path | None = None
    ) -> BeardMaxwell:
        """Validate a mapping holding the eight keys (extra keys are kept out)."""
        values = validate_table(
            {k: v for k, v in data.items() if k in PARAMETER_NAMES}, where, _FIELDS, path
        )
        return cls(**values)


@dataclass(frozen=True)
class MaterialTable:
    """Named materials; a mesh's ``usemtl`` names index into it."""

    names: tuple[str, ...]
    materials: tuple[BeardMaxwell, ...]
    sources: tuple[str, ...]
    #: Mesh material names mapped to this table's (``[aliases]``): CAD files name
    #: their materials their own way ("Material", "Aluminum", "None").
    aliases: tuple[tuple[str, str], ...] = ()
    #: The material of faces that name none (STL, PLY, assimp's "DefaultMaterial").
    default_material: str | None = None

    def parameters(self) -> NDArray[np.float64]:
        """All parameters, shape (M, 8), rows in ``names`` order."""
        return np.stack([m.to_array() for m in self.materials])

    def index(self, name: str) -> int:
        """Row of a material, or an InputError naming the known ones."""
        try:
            return self.names.index(name)
        except ValueError:
            known = ", ".join(self.names)
            raise InputError(f"unknown material {name!r}; known: {known}") from None


def load_material_table(path: str | Path) -> MaterialTable:
    """Read a material table.

    Each ``[materials.NAME]`` table holds the eight parameters, or ``file =
    "x.json"``: a JSON file written by ``rsolc fit-brdf`` (relative to the
    table), whose eight keys are used. An optional ``[aliases]`` table maps
    the material names a mesh uses to the table's (``Aluminum =
    "aluminum"``), and an optional top-level ``default_material`` names the
    material of faces that name none.

    Parameters
    ----------
    path : str or Path
        A TOML file.

    Returns
    -------
    MaterialTable
    """
    p = Path(path)
    doc = load_toml(p)
    mats = doc.get("materials")
    if not isinstance(mats, dict) or not mats:
        raise InputError("expected at least one [materials.NAME] table", path=p, key="materials")
    names, materials, sources = [], [], []
    for name, entry in mats.items():
        material, source = _table_entry(p, name, entry)
        names.append(name)
        materials.append(material)
        sources.append(source)
    aliases = _aliases(p, doc.get("aliases", {}), names)
    default = doc.get("default_material")
    if default is not None and default not in names:
        raise InputError(
            f"default_material {default!r} is not a material of this table "
            f"(known: {', '.join(names)})",
            path=p,
            key="default_material",
        )
    extra = set(doc) - {"materials", "aliases", "default_material"}
    if extra:
        raise InputError(
            f"unknown top-level keys {sorted(extra)}; expected materials, aliases, "
            "default_material",
            path=p,
        )
    return MaterialTable(tuple(names), tuple(materials), tuple(sources), aliases, default)


def _aliases(p: Path, raw: Any, names: list[str]) -> tuple[tuple[str, str], ...]:
    """``[aliases]``: mesh material name = table material name.

    An alias names a material of the table directly: its name may not be a
    material's (it would hide, or with a second alias swap, the table's own
    materials), and its target must be a material, not another alias (no
    chains, so no cycles).
    """
    if not isinstance(raw, dict):
        raise InputError("expected a table of mesh name = material name", path=p, key="aliases")
    out = []
    for mesh_name, target in raw.items():
        if mesh_name in names:
            raise InputError(
                f"{mesh_name!r} is a material of this table, so it cannot also be an "
                "alias (a mesh that names it gets that material); remove the alias",
                path=p,
                key=f"aliases.{mesh_name}",
            )
        if isinstance(target, str) and target not in names and target in raw:
            raise InputError(
                f"maps to {target!r}, which is another alias, not a material; aliases "
                f"do not chain: map it to a material (known: {', '.join(names)})",
                path=p,
                key=f"aliases.{mesh_name}",
            )
        if not isinstance(target, str) or target not in names:
            raise InputError(
                f"maps to {target!r}, which is not a material of this table "
                f"(known: {', '.join(names)})",
                path=p,
                key=f"aliases.{mesh_name}",
            )
        out.append((str(mesh_name), target))
    return tuple(out)


def _table_entry(p: Path, name: str, entry: Any) -> tuple[BeardMaxwell, str]:
    """One ``[materials.NAME]`` table: its material and its source text."""
    where = f"materials.{name}"
    if not isinstance(entry, dict):
        raise InputError("expected a table", path=p, key=where)
    source = entry.get("source", None)
    if source is not None and not isinstance(source, str):
        raise InputError(f"expected a string, got {source!r}", path=p, key=f"{where}.source")
    if "file" not in entry:
        validate_table(entry, where, _FIELDS, p, allow_extra=("source",))
        return BeardMaxwell.from_mapping(entry, where, p), "" if source is None else source
    extra = set(entry) - {"file", "source"}
    if extra:
        raise InputError(
            f"a material given by file takes no other parameters, got {sorted(extra)}",
            path=p,
            key=where,
        )
    file = entry["file"]
    if not isinstance(file, str) or not file:
        raise InputError(
            f"expected the path of a JSON file, got {file!r}", path=p, key=f"{where}.file"
        )
    json_path = (p.parent / file).resolve()
    data = _read_json(json_path)
    return BeardMaxwell.from_mapping(data, name, json_path), (
        json_path.name if source is None else source
    )


def read_material_json(path: str | Path) -> BeardMaxwell:
    """A material from a JSON file with the eight keys (as ``rsolc fit-brdf`` writes)."""
    p = Path(path)
    return BeardMaxwell.from_mapping(_read_json(p), p.stem, p)


def _read_json(path: Path) -> dict[str, Any]:
    # NaN is allowed in the keys besides the eight (a fit's metrics); the
    # eight themselves must be finite numbers (validate_table).
    data = load_json(path, what="material file", allow_nan=True)
    if not isinstance(data, dict):
        raise InputError("expected a JSON object with the eight parameters", path=path)
    return data
