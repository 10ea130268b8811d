"""Optional physics beyond the paper: the effect registry and one module per effect.

Each effect module registers its :class:`~rsolc.physics.registry.Effect` when
imported, and this package imports every module beside it (in name order), so
a new effect is one new file here: ``known_effects()`` sees it, and simulate,
fit-curve, diagnose (its signature) and the diagnose bench (its strengths) read
it from the registry. Effects so far: ``scintillation`` (noise stage),
``time_offset`` (geometry stage), ``twilight_sky`` (radiometry stage),
``earth_shadow`` (geometry stage), ``earthshine`` (reflectance stage),
``saturation`` (noise stage), ``npa_tumbling`` (attitude stage),
``self_shadowing`` (reflectance stage); docs/physics.md §12–19.
"""

from __future__ import annotations

import importlib
import pkgutil

from rsolc.physics.registry import (
    STAGES,
    Effect,
    EffectSetting,
    Parameter,
    Signature,
    Strength,
    effects_from_json,
    effects_to_json,
    get_effect,
    known_effects,
    parse_effects,
    register,
    registered,
)

#: Modules of this package that are not effects.
_NOT_EFFECTS = frozenset({"registry"})

#: The effect modules, in the order they register (their names' order).
EFFECT_MODULES: tuple[str, ...] = tuple(
    sorted(m.name for m in pkgutil.iter_modules(__path__) if m.name not in _NOT_EFFECTS)
)
for _name in EFFECT_MODULES:
    importlib.import_module(f"{__name__}.{_name}")

__all__ = [
    "EFFECT_MODULES",
    "STAGES",
    "Effect",
    "EffectSetting",
    "Parameter",
    "Signature",
    "Strength",
    "effects_from_json",
    "effects_to_json",
    "get_effect",
    "known_effects",
    "parse_effects",
    "register",
    "registered",
]
