"""rsolc: simulate, fit and diagnose ground-telescope light curves of satellites.

The public API is this package; ``rsolc._core`` is the private native engine.
"""

from __future__ import annotations

from rsolc._version import __version__
from rsolc.engine import Observation, observe
from rsolc.errors import InputError, RsolcError
from rsolc.materials import BeardMaxwell, load_material_table
from rsolc.model import SatelliteModel, load_satellite
from rsolc.profiles import Site, Telescope, load_site, load_telescope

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
]
