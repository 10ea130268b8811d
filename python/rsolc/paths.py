"""Where the shipped data live (installed as rsolc/data beside the package)."""

from __future__ import annotations

from pathlib import Path

_PACKAGE = Path(__file__).resolve().parent


def data_path(*parts: str) -> Path:
    """Path of a shipped data file, e.g. ``data_path("telescope.toml")``.

    The installed package carries a copy of the repository's ``data/``; a
    source checkout without it falls back to the repository's own folder.
    """
    installed = _PACKAGE / "data"
    base = installed if installed.is_dir() else _PACKAGE.parents[1] / "data"
    return base.joinpath(*parts)


DEFAULT_MESH = "meshes/range_a_1p5u.obj"
DEFAULT_MATERIALS = "materials.toml"
DEFAULT_TELESCOPE = "telescope.toml"
DEFAULT_SITE = "site_atlanta.toml"
DEFAULT_TLE = "tle/cryosat2_2010_2022.tle"


def model_path(*parts: str) -> Path:
    """Path of a shipped model (installed as rsolc/models, or the repository's models/)."""
    installed = _PACKAGE / "models"
    base = installed if installed.is_dir() else _PACKAGE.parents[1] / "models"
    return base.joinpath(*parts)


DEFAULT_MODEL = "rsolc.keras"  # needs the geometry columns of an ECSV recording
FALLBACK_MODEL = "counts.keras"  # counts (or magnitudes) and the gap mask alone
