"""rsolc: simulate, fit and diagnose ground-telescope light curves of satellites.

The public API is this package; ``rsolc._core`` is the private native engine.
The names below are imported on first use (PEP 562), so that importing
``rsolc`` (and running ``rsolc --help``) loads neither NumPy nor the engine.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from rsolc import reference
    from rsolc._version import __version__
    from rsolc.errors import InputError, RsolcError
    from rsolc.pipeline import Observation, observe
    from rsolc.radiometry.profiles import Site, Telescope, load_site, load_telescope
    from rsolc.reflectance.materials import BeardMaxwell, load_material_table
    from rsolc.reflectance.satellite import SatelliteModel, load_satellite

# Public name -> the module that defines it.
_LAZY: dict[str, str] = {
    "__version__": "rsolc._version",
    "InputError": "rsolc.errors",
    "RsolcError": "rsolc.errors",
    "Observation": "rsolc.pipeline",
    "observe": "rsolc.pipeline",
    "Site": "rsolc.radiometry.profiles",
    "Telescope": "rsolc.radiometry.profiles",
    "load_site": "rsolc.radiometry.profiles",
    "load_telescope": "rsolc.radiometry.profiles",
    "BeardMaxwell": "rsolc.reflectance.materials",
    "load_material_table": "rsolc.reflectance.materials",
    "SatelliteModel": "rsolc.reflectance.satellite",
    "load_satellite": "rsolc.reflectance.satellite",
}
# Public subpackages, imported on first attribute access.
_SUBMODULES = ("reference",)

__all__ = [
    "BeardMaxwell",
    "InputError",
    "Observation",
    "RsolcError",
    "SatelliteModel",
    "Site",
    "Telescope",
    "__version__",
    "load_material_table",
    "load_satellite",
    "load_site",
    "load_telescope",
    "observe",
    "reference",
]


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name]), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # later look-ups skip __getattr__
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
